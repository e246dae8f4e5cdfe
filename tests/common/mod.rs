//! What the CLI tests share: the binary and its commands on files, a run
//! whose stdout is JSON, a collected dataset, a CSV written or read back, the
//! files a run left, and a signal sent to a running command.
// Each test binary uses a part of this module.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Child;

use assert_cmd::Command;
use tendon_ik::matrix::RowMatrix;

pub fn bin() -> Command {
    Command::from_std(std_bin())
}

/// The binary as a plain `std::process::Command`, for a test that feeds or
/// reads its pipes itself.
pub fn std_bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_tendon-ik"))
}

/// `train`'s flags for a KNN with k = 1 fitted on every row (no test
/// split): at a training input it answers that row's outputs.
pub const KNN1_ALL_ROWS: [&str; 6] = ["--model", "knn", "--k", "1", "--test-fraction", "0"];

/// `train` with `args` on `data`, writing the model to `out`; the caller
/// runs it and asserts.
pub fn train_cmd(data: &Path, out: &Path, args: &[&str]) -> Command {
    on_data("train", data, out, args)
}

/// `select` with `args` on `data`, drawing the curve to `out`.
pub fn select_cmd(data: &Path, out: &Path, args: &[&str]) -> Command {
    on_data("select", data, out, args)
}

fn on_data(command: &str, data: &Path, out: &Path, args: &[&str]) -> Command {
    let mut c = bin();
    c.arg(command)
        .args(args)
        .arg("--data")
        .arg(data)
        .arg("--out")
        .arg(out);
    c
}

/// The virtual robot's rows the learning tests share, `collect --samples
/// 1500 --seed 3`: collected once per test binary run (seeded, so every test
/// reads the bytes it would have collected itself) rather than once per
/// test, and only read. It lives under the target's scratch folder, named
/// after the test binary, and is written whole before it is named.
pub fn dataset() -> PathBuf {
    static DATA: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DATA.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(env!("CARGO_CRATE_NAME"));
        std::fs::create_dir_all(&dir).unwrap();
        let part = format!("data.csv.part-{}", std::process::id());
        let staged = collect(&dir, &part, &["--samples", "1500", "--seed", "3"]);
        let data = dir.join("data.csv");
        std::fs::rename(&staged, &data).unwrap();
        data
    })
    .clone()
}

/// `predict` with `args`, of `model` on the queries in `input`, writing `out`.
pub fn predict_cmd(model: &Path, input: &Path, out: &Path, args: &[&str]) -> Command {
    Command::from_std(predict_std(model, input, out, args))
}

/// [`predict_cmd`] as a plain `std::process::Command`.
pub fn predict_std(model: &Path, input: &Path, out: &Path, args: &[&str]) -> std::process::Command {
    let mut c = std_bin();
    c.arg("predict")
        .args(args)
        .arg("--model")
        .arg(model)
        .arg("--input")
        .arg(input)
        .arg("--out")
        .arg(out);
    c
}

/// `evaluate` with `args`, of `model` on `data`.
pub fn evaluate_cmd(model: &Path, data: &Path, args: &[&str]) -> Command {
    let mut c = bin();
    c.arg("evaluate")
        .args(args)
        .arg("--model")
        .arg(model)
        .arg("--data")
        .arg(data);
    c
}

/// Runs `collect` with `args` into `dir/name`, which must succeed; the file.
pub fn collect(dir: &Path, name: &str, args: &[&str]) -> PathBuf {
    let out = dir.join(name);
    bin()
        .arg("collect")
        .args(args)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    out
}

/// Writes `text` to `dir/name`; the file.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A CSV of numbers the binary wrote: its header and its rows, every value
/// checked finite (a non-finite value written with success is a bug).
pub fn read_numbers(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|f| {
                    let v: f64 = f.parse().unwrap_or_else(|e| panic!("{f:?} in {l}: {e}"));
                    assert!(v.is_finite(), "{l}");
                    v
                })
                .collect()
        })
        .collect();
    (header, rows)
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

/// `n` inputs spread over [-1, 1]^3 by steps of the golden ratio's
/// fraction, and two outputs: the sines of the first `2 n` input values.
/// A smooth 3 -> 2 map without ties, for the learners' own tests.
pub fn golden_scatter(n: usize) -> (RowMatrix, RowMatrix) {
    let x: Vec<f64> = (0..3 * n)
        .map(|i| (i as f64 * 0.618_033_988_7).fract() * 2.0 - 1.0)
        .collect();
    let x = RowMatrix::from_vec(n, 3, x).unwrap();
    let y = RowMatrix::from_vec(
        n,
        2,
        x.as_slice()[..2 * n].iter().map(|v| v.sin()).collect(),
    )
    .unwrap();
    (x, y)
}
