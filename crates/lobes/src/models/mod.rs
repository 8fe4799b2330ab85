//! The models: one file each, each opening with its citation and parameter table.

pub mod ashikhmin_shirley;
pub mod banks;
pub mod blinn_phong;
pub mod cook_torrance;
pub mod fakefur;
pub mod kajiya_kay;
pub mod lafortune;
pub mod lambert;
pub mod measured;
pub mod phong;
pub mod ward;
