//! Helpers shared by the CLI's integration tests: run the built binary, check it succeeded, and
//! make a scratch folder.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the built `lobes` binary with `args`.
pub fn lobes(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lobes")).args(args).output().expect("the lobes binary runs")
}

/// Asserts that a run succeeded, showing its output otherwise.
pub fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "lobes failed: {}\n{}",
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
}

/// A fresh, empty folder for one test, named after the test file and `name`.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lobes-{}-test-{}-{name}", env!("CARGO_CRATE_NAME"), std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
