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
/// which `scripts/test.sh` counts and prints at the end of the suite. Under `CI=true` a skip
/// fails the test unless `tests/skip-allowed.toml` lists it with its reason.
pub fn skipped(test: &str, why: &str) {
    eprintln!("SKIPPED {test}: {why}");
    let log = root().join("target/skipped-tests.log");
    if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(log) {
        use std::io::Write;
        let _ = writeln!(f, "{test}: {}", why.lines().next().unwrap_or(""));
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") && !skip_allowed(test) {
        panic!(
            "{test} skipped under CI=true ({why}); it is not in tests/skip-allowed.toml, so the \
             tool it needs must be installed by scripts/test.sh"
        );
    }
}

/// Whether `tests/skip-allowed.toml` lists `test` (a `[[skip]]` with `test = "..."`, and a
/// `reason`).
pub fn skip_allowed(test: &str) -> bool {
    let path = root().join("tests/skip-allowed.toml");
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let table: toml::Table =
        text.parse().unwrap_or_else(|e| panic!("{}: not valid TOML: {e}", path.display()));
    table.get("skip").and_then(|s| s.as_array()).is_some_and(|list| {
        list.iter().any(|e| e.get("test").and_then(|t| t.as_str()) == Some(test))
    })
}

/// A third-party scene from the data folder `$LIGHTBAKE_SCENES` (McGuire's breakfast room and
/// the original Cornell box as glTF: see docs/scenes.md for how to get them), or the reason it
/// is not there.
pub fn data_scene(relative: &str) -> Result<PathBuf, String> {
    let Some(dir) = std::env::var_os("LIGHTBAKE_SCENES") else {
        return Err(format!(
            "needs the data folder of third-party scenes: set LIGHTBAKE_SCENES (docs/scenes.md) \
             to read {relative}"
        ));
    };
    let path = PathBuf::from(dir).join(relative);
    if path.is_file() {
        Ok(path)
    } else {
        Err(format!("{} is missing (LIGHTBAKE_SCENES, docs/scenes.md)", path.display()))
    }
}

/// The expected figures `tests/expected/NAME.toml`: the rows (`[[row]]`) a test compares with.
pub fn expected_rows(name: &str) -> Vec<toml::Table> {
    let path = root().join("tests/expected").join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let table: toml::Table =
        text.parse().unwrap_or_else(|e| panic!("{}: not valid TOML: {e}", path.display()));
    table
        .get("row")
        .and_then(|r| r.as_array())
        .unwrap_or_else(|| panic!("{}: no [[row]]", path.display()))
        .iter()
        .map(|r| r.as_table().cloned().unwrap_or_else(|| panic!("{}: a row", path.display())))
        .collect()
}

/// A number of an expected row (integers read as floats).
pub fn num(row: &toml::Table, key: &str) -> f64 {
    match row.get(key) {
        Some(toml::Value::Float(f)) => *f,
        Some(toml::Value::Integer(i)) => *i as f64,
        other => panic!("expected row {row:?}: {key} is {other:?}, not a number"),
    }
}

/// Writes measured rows as `target/expected/NAME.toml`, and over `tests/expected/NAME.toml`
/// when `LIGHTBAKE_WRITE_EXPECTED=1` (then `scripts/expected.py to-md NAME` renders docs/results/).
/// `comment` heads the file (each line a `#` comment); `[source]` stamps the commit, the
/// hardware and the command that measured them, and the table's column headers in order.
pub fn write_expected(
    name: &str,
    comment: &str,
    command: &str,
    columns: &[&str],
    rows: &[toml::Table],
) {
    let mut doc = toml::Table::new();
    let mut source = toml::Table::new();
    source.insert("commit".into(), commit().into());
    source.insert("hardware".into(), hardware().into());
    source.insert("command".into(), command.into());
    let columns: Vec<toml::Value> = columns.iter().map(|c| (*c).into()).collect();
    source.insert("columns".into(), columns.into());
    doc.insert("source".into(), source.into());
    doc.insert("row".into(), toml::Value::Array(rows.iter().cloned().map(Into::into).collect()));
    let mut text: String = comment.lines().map(|l| format!("# {l}\n")).collect();
    text += &toml::to_string(&doc).expect("rows serialise");
    let dir = root().join("target/expected");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("{name}.toml")), &text).unwrap();
    if std::env::var("LIGHTBAKE_WRITE_EXPECTED").is_ok_and(|v| v == "1") {
        std::fs::write(root().join("tests/expected").join(format!("{name}.toml")), &text).unwrap();
    }
}

/// `git rev-parse --short HEAD` (`+dirty` with uncommitted changes to tracked files).
pub fn commit() -> String {
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .current_dir(root())
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let Some(head) = git(&["rev-parse", "--short", "HEAD"]) else { return "unknown".into() };
    match git(&["status", "--porcelain", "--untracked-files=no"]) {
        Some(s) if !s.is_empty() => format!("{head}+dirty"),
        _ => head,
    }
}

/// The CPU model and the logical cores the figures were measured on.
pub fn hardware() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    format!("{model}, {cores} logical cores")
}

/// An empty temporary folder for one test, `lb-<suite>-<pid>-<name>` (removed first if a
/// previous run left it).
pub fn tmp(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lb-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}
