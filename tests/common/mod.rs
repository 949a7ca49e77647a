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

/// Whether `LIGHTBAKE_SKIP_GPU` asks to skip the GPU tests when no adapter is found (set and
/// not `0`; `LIGHTBAKE_SKIP_GPU=0` means "do not skip").
pub fn skip_gpu() -> bool {
    std::env::var("LIGHTBAKE_SKIP_GPU").is_ok_and(|v| v != "0")
}

/// Records a skipped test loudly: a line on stderr, and one in `target/skipped-tests.log`,
/// which `scripts/test.sh` counts and prints at the end of the suite.
pub fn skipped(test: &str, why: &str) {
    eprintln!("SKIPPED {test}: {why}");
    let log = root().join("target/skipped-tests.log");
    if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(log) {
        use std::io::Write;
        let _ = writeln!(f, "{test}: {}", why.lines().next().unwrap_or(""));
    }
}

/// An empty temporary folder for one test, `lb-<suite>-<pid>-<name>` (removed first if a
/// previous run left it).
pub fn tmp(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lb-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}
