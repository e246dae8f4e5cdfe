//! What the CLI tests share: the binary, a run whose stdout is JSON, the
//! files a run left, and a signal sent to a running command.
// Each test binary uses a part of this module.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Child;

use assert_cmd::Command;

pub fn bin() -> Command {
    Command::cargo_bin("tendon-ik").unwrap()
}

/// Runs `cmd`, which must succeed (its stderr is shown if it does not), and
/// parses its stdout as one JSON object.
pub fn success_json(cmd: &mut Command) -> serde_json::Value {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// The names in `dir` (not below it), sorted.
pub fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Every file below `dir`, as its path relative to `dir` and its bytes, sorted.
pub fn files_with_bytes(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                out.push((p.strip_prefix(dir).unwrap().to_path_buf(), bytes));
            }
        }
    }
    out.sort();
    out
}

/// The paths of every file below `dir`, relative to it, sorted.
pub fn files_under(dir: &Path) -> Vec<String> {
    files_with_bytes(dir)
        .into_iter()
        .map(|(p, _)| p.display().to_string())
        .collect()
}

/// Sends `signal` (`"INT"`, `"TERM"`) to `child` with kill(1).
pub fn send_signal(child: &Child, signal: &str) {
    let st = std::process::Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success(), "kill -{signal} failed");
}
