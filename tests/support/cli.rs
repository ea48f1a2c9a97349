//! Running the binary from tests: a scratch directory per test and the JSON of a run.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs `rigid-tmin` with `args` in the crate's directory.
pub fn rigid_tmin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

/// An empty scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `text` to `dir/name`; the path as a string, for an argument.
pub fn write_file(dir: &std::path::Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

/// `transcribe FILE --json ARGS…`, parsed; panics with the error output when the run does
/// not print JSON.
pub fn transcribe_json(file: &str, args: &[&str]) -> serde_json::Value {
    let mut all = vec!["transcribe", file, "--json"];
    all.extend_from_slice(args);
    let out = rigid_tmin(&all);
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{file}: no JSON ({e}); stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// Whether every check of a run's certificate passed (false without one).
pub fn certified(v: &serde_json::Value) -> bool {
    match v["certificate"].as_array() {
        Some(checks) => !checks.is_empty() && checks.iter().all(|c| c["passed"] == true),
        None => false,
    }
}
