//! Helpers shared by the end-to-end tests that run the `lightbake` binary.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The repository root (where `scenes/` lives).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the binary under test with `args` and returns what it did.
pub fn lightbake(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lightbake")).args(args).output().expect("run lightbake")
}

/// An empty temporary folder for one test, `lb-<suite>-<pid>-<name>` (removed first if a
/// previous run left it).
pub fn tmp(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lb-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}
