//! What the CLI tests share: the binary, and a run whose stdout is JSON.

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
