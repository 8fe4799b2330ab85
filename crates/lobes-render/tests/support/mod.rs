//! Helpers shared by the test binaries that include them (`mod support;`).

pub mod glb;
