//! The CLI's files: `-` is standard input or output, an output naming an input
//! is refused with the input left as it was, writes go through symlinks and
//! into FIFOs and `/dev/stdout`, a signal exits 128 + its number, columns a
//! command does not use may hold anything, and messages name the user's paths
//! and spreadsheet rows.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use tendon_ik::dataset::Table;
use tendon_ik::dataset::collect::COLUMNS;
use tendon_ik::dataset::io::read_csv_from;

mod common;
use common::{KNN1_ALL_ROWS, files_with_bytes, names_in, predict_std, send_signal, std_bin};

const EXAMPLE_ROBOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/robot.toml");

fn bin() -> Command {
    std_bin()
}

/// Runs `cmd` with `stdin` fed in; returns (success, stdout, stderr).
fn run(cmd: &mut Command, stdin: Option<&[u8]>) -> (bool, Vec<u8>, String) {
    let mut child = cmd
        .stdin(if stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let feeder = stdin.map(|bytes| {
        let bytes = bytes.to_vec();
        let mut pipe = child.stdin.take().unwrap();
        std::thread::spawn(move || {
            use std::io::Write;
            // The child may stop reading early on an error: that is its answer.
            let _ = pipe.write_all(&bytes);
        })
    });
    let out = child.wait_with_output().unwrap();
    if let Some(f) = feeder {
        f.join().unwrap();
    }
    (
        out.status.success(),
        out.stdout,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `cmd`, which must succeed; returns its stdout.
fn ok(cmd: &mut Command, stdin: Option<&[u8]>) -> Vec<u8> {
    let (success, stdout, stderr) = run(cmd, stdin);
    assert!(success, "{stderr}");
    stdout
}

/// Runs `cmd`, which must fail; returns its stderr.
fn fails(cmd: &mut Command) -> String {
    let (success, _, stderr) = run(cmd, None);
    assert!(!success, "expected a failure");
    stderr
}

fn parse(bytes: &[u8]) -> Table {
    read_csv_from(bytes, "output").unwrap_or_else(|e| {
        panic!(
            "not one CSV: {e}\n{}",
            String::from_utf8_lossy(&bytes[..bytes.len().min(2000)])
        )
    })
}

/// Starts `cmd`, sends it SIGTERM half a second later (it must still be
/// running then) and returns how it ended.
fn terminated_mid_run(cmd: &mut Command) -> std::process::ExitStatus {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    let running = child.try_wait().unwrap().is_none();
    if running {
        send_signal(&child, "TERM");
    }
    let st = child.wait().unwrap();
    assert!(running, "the command ended before the signal: {st}");
    st
}

/// `train` of a KNN with k = 1 on every row (no test split); the caller adds
/// `--data` and `--out`.
fn train_knn1() -> Command {
    let mut c = bin();
    c.arg("train").args(KNN1_ALL_ROWS);
    c
}

/// A collected dataset of `rows` rows and a KNN (k = 1) model trained on it.
fn data_and_model(dir: &Path, rows: usize) -> (PathBuf, PathBuf) {
    let data = dir.join("data.csv");
    let model = dir.join("model.json");
    ok(
        bin()
            .args(["collect", "--seed", "3", "--samples", &rows.to_string()])
            .arg("--out")
            .arg(&data),
        None,
    );
    ok(
        train_knn1()
            .arg("--data")
            .arg(&data)
            .arg("--out")
            .arg(&model),
        None,
    );
    (data, model)
}

fn predict_cmd(model: &Path, input: &Path, out: &Path) -> Command {
    predict_std(model, input, out, &[])
}

#[test]
fn collect_to_dash_writes_only_the_csv_to_standard_output() {
    let (success, stdout, stderr) = run(
        bin().args(["collect", "--samples", "300", "--out", "-"]),
        None,
    );
    assert!(success, "{stderr}");
    let t = parse(&stdout);
    assert_eq!(t.columns, COLUMNS);
    assert_eq!(t.n_rows(), 300);
    // The summary moves to stderr and names the stream, not a file called `-`.
    assert!(stderr.contains("300 rows to standard output"), "{stderr}");
}

#[test]
fn predict_reads_dash_and_writes_dash_in_a_pipe() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model) = data_and_model(dir.path(), 300);
    let file_out = dir.path().join("pred.csv");
    ok(&mut predict_cmd(&model, &data, &file_out), None);
    let stdin = std::fs::read(&data).unwrap();
    let (success, piped, stderr) = run(
        &mut predict_cmd(&model, Path::new("-"), Path::new("-")),
        Some(&stdin),
    );
    assert!(success, "{stderr}");
    assert_eq!(parse(&piped).n_rows(), 300);
    assert_eq!(
        piped,
        std::fs::read(&file_out).unwrap(),
        "same bytes as a file"
    );
    assert!(stderr.contains("standard output"), "{stderr}");
    assert_eq!(names_in(dir.path()), ["data.csv", "model.json", "pred.csv"]);
}

#[test]
fn train_and_plot_dataset_read_dash() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model) = data_and_model(dir.path(), 300);
    let stdin = std::fs::read(&data).unwrap();
    let from_pipe = dir.path().join("piped.json");
    ok(
        train_knn1().args(["--data", "-", "--out"]).arg(&from_pipe),
        Some(&stdin),
    );
    let hash = |p: &Path| {
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
        v["training_data_sha256"].clone()
    };
    assert_eq!(hash(&from_pipe), hash(&model), "the same rows were read");
    let svg = ok(
        bin().args(["plot-dataset", "--data", "-", "--out", "-"]),
        Some(&stdin),
    );
    let svg = String::from_utf8(svg).unwrap();
    assert!(svg.trim_start().starts_with("<svg") || svg.starts_with("<?xml"));
    assert!(svg.trim_end().ends_with("</svg>"), "only the SVG on stdout");
}

/// Every output naming an input, plainly, by another spelling or through a
/// symlink, is refused before anything is read or written.
#[cfg(unix)]
#[test]
fn an_output_naming_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model) = data_and_model(dir.path(), 300);
    let robot = dir.path().join("robot.toml");
    std::fs::copy(EXAMPLE_ROBOT, &robot).unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink("data.csv", &link).unwrap();
    let respelled = dir.path().join(".").join("model.json");
    let before: Vec<Vec<u8>> = [&data, &model, &robot]
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    let mut cases: Vec<(Command, &Path)> = vec![
        (predict_cmd(&model, &data, &data), &data),
        (predict_cmd(&model, &data, &respelled), &model),
        (predict_cmd(&model, &data, &link), &data),
    ];
    let mut train = bin();
    train
        .args(["train", "--model", "knn", "--k", "1", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(&data);
    cases.push((train, &data));
    let mut collect = bin();
    collect
        .args(["collect", "--samples", "300", "--robot"])
        .arg(&robot)
        .arg("--out")
        .arg(&robot);
    cases.push((collect, &robot));
    let mut plot = bin();
    plot.arg("plot-dataset")
        .arg("--data")
        .arg(&data)
        .arg("--out")
        .arg(&link);
    cases.push((plot, &data));
    for (mut cmd, input) in cases {
        let err = fails(&mut cmd);
        assert!(err.contains("would destroy the input"), "{err}");
        assert!(err.contains(&*input.to_string_lossy()), "{err}");
    }
    let after: Vec<Vec<u8>> = [&data, &model, &robot]
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    assert!(before == after, "an input changed");
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(
        names_in(dir.path()),
        ["data.csv", "link.csv", "model.json", "robot.toml"]
    );
}

#[cfg(unix)]
#[test]
fn collect_writes_through_a_symlink_and_the_link_stays() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real");
    std::fs::create_dir(&real).unwrap();
    std::fs::write(real.join("data.csv"), b"old").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink("real/data.csv", &link).unwrap();
    ok(
        bin()
            .args(["collect", "--samples", "300", "--out"])
            .arg(&link),
        None,
    );
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(
        parse(&std::fs::read(real.join("data.csv")).unwrap()).n_rows(),
        300
    );
    assert_eq!(names_in(&real), ["data.csv"]);
    assert_eq!(names_in(dir.path()), ["link.csv", "real"]);
}

#[cfg(unix)]
#[test]
fn collect_streams_into_a_fifo_and_it_stays_a_fifo() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(&fifo).unwrap())
    };
    ok(
        bin()
            .args(["collect", "--samples", "300", "--out"])
            .arg(&fifo),
        None,
    );
    assert_eq!(parse(&reader.join().unwrap()).n_rows(), 300);
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    assert_eq!(names_in(dir.path()), ["pipe"]);
}

/// `/dev/stdout` is a link into /proc whose target (`pipe:[..]`) is no path:
/// the write must go into the pipe, not fail on or replace a name.
#[cfg(target_os = "linux")]
#[test]
fn collect_streams_into_dev_stdout() {
    let (success, stdout, stderr) = run(
        bin().args(["collect", "--samples", "300", "--out", "/dev/stdout"]),
        None,
    );
    assert!(success, "{stderr}");
    assert_eq!(parse(&stdout).n_rows(), 300, "only the CSV on stdout");
    assert!(stderr.contains("300 rows to /dev/stdout"), "{stderr}");
}

/// Standard output redirected to a file (`> out.csv`): `--out /dev/stdout`
/// writes into the file the shell opened, not a new one renamed over it,
/// and the summary goes to stderr.
#[cfg(target_os = "linux")]
#[test]
fn collect_to_dev_stdout_redirected_to_a_file_writes_that_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let file = std::fs::File::create(&out).unwrap();
    let st = bin()
        .args(["collect", "--samples", "300", "--out", "/dev/stdout"])
        .stdout(file)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&st.stderr);
    assert!(st.status.success(), "{stderr}");
    assert!(stderr.contains("300 rows to /dev/stdout"), "{stderr}");
    assert_eq!(parse(&std::fs::read(&out).unwrap()).n_rows(), 300);
    assert_eq!(names_in(dir.path()), ["out.csv"]);
}

/// A copy of `data` with columns no command uses: text, empty cells, a name
/// given twice, and `wide` more columns of text, the used ones after them all.
fn with_junk_columns(data: &Path, out: &Path, wide: usize) {
    let text = std::fs::read_to_string(data).unwrap();
    let mut lines = text.lines();
    let extra: String = (0..wide).map(|j| format!("w{j},")).collect();
    let extra_values = "n/a,".repeat(wide);
    let mut s = format!("note,blank,dup,dup,{extra}{}\n", lines.next().unwrap());
    for (i, l) in lines.enumerate() {
        s.push_str(&format!("row {i},,x,,{extra_values}{l}\n"));
    }
    std::fs::write(out, s).unwrap();
}

#[test]
fn columns_a_command_does_not_use_may_hold_anything() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model) = data_and_model(dir.path(), 300);
    let junk = dir.path().join("junk.csv");
    with_junk_columns(&data, &junk, 2000);
    let plain_out = dir.path().join("plain_pred.csv");
    let junk_out = dir.path().join("junk_pred.csv");
    ok(&mut predict_cmd(&model, &data, &plain_out), None);
    ok(&mut predict_cmd(&model, &junk, &junk_out), None);
    assert_eq!(
        std::fs::read(&junk_out).unwrap(),
        std::fs::read(&plain_out).unwrap()
    );
    let junk_model = dir.path().join("junk.json");
    ok(
        train_knn1()
            .arg("--data")
            .arg(&junk)
            .arg("--out")
            .arg(&junk_model),
        None,
    );
    let json = |p: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
    };
    assert_eq!(
        json(&junk_model)["training_data_sha256"],
        json(&model)["training_data_sha256"]
    );
    ok(
        bin()
            .args(["train", "--model", "knn", "--k", "1", "--denoise", "--data"])
            .arg(&junk)
            .arg("--out")
            .arg(dir.path().join("denoised.json")),
        None,
    );
    ok(
        bin()
            .arg("plot-dataset")
            .arg("--data")
            .arg(&junk)
            .arg("--out")
            .arg(dir.path().join("fig.svg")),
        None,
    );
}

/// `evaluate` reads only the model's columns: junk beside them changes
/// nothing in its report.
#[test]
fn evaluate_ignores_columns_the_model_does_not_use() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model) = data_and_model(dir.path(), 300);
    let junk = dir.path().join("junk.csv");
    with_junk_columns(&data, &junk, 50);
    let report = |csv: &Path| {
        ok(
            bin()
                .args(["evaluate", "--json", "--model"])
                .arg(&model)
                .arg("--data")
                .arg(csv),
            None,
        )
    };
    assert_eq!(report(&junk), report(&data));
}

/// `train --out -` puts the model file alone on stdout (it loads), and its
/// report, text or JSON, on stderr.
#[test]
fn train_to_dash_writes_only_the_model_to_standard_output() {
    let dir = tempfile::tempdir().unwrap();
    let (data, _) = data_and_model(dir.path(), 300);
    for json in [false, true] {
        let mut cmd = bin();
        cmd.args([
            "train", "--model", "knn", "--k", "2", "--out", "-", "--data",
        ])
        .arg(&data);
        if json {
            cmd.arg("--json");
        }
        let (success, stdout, stderr) = run(&mut cmd, None);
        assert!(success, "{stderr}");
        let m = tendon_ik::learn::model::IkModel::from_json_bytes(&stdout, "stdout")
            .unwrap_or_else(|e| panic!("stdout is not one model file: {e}"));
        assert_eq!(m.kind(), "knn");
        let said = if json {
            "\"model\": \"knn\""
        } else {
            "trained knn"
        };
        assert!(stderr.contains(said), "{stderr}");
    }
}

/// `select --out` naming its data is refused before the sweep, the data kept.
#[test]
fn select_refuses_an_output_naming_its_data() {
    let dir = tempfile::tempdir().unwrap();
    let (data, _) = data_and_model(dir.path(), 300);
    let before = std::fs::read(&data).unwrap();
    let err = fails(
        bin()
            .args(["select", "--model", "knn", "--range", "1-2", "--data"])
            .arg(&data)
            .arg("--out")
            .arg(&data),
    );
    assert!(err.contains(&*data.to_string_lossy()), "{err}");
    assert_eq!(std::fs::read(&data).unwrap(), before);
}

/// The model's inputs after 100,000 columns of text: read right, whatever the
/// width (the header is checked with a set, linear in the columns).
#[test]
fn a_very_wide_header_is_read_right() {
    let dir = tempfile::tempdir().unwrap();
    let (full, model) = data_and_model(dir.path(), 300);
    // Five rows keep the file at a few megabytes.
    let data = dir.path().join("head.csv");
    let text = std::fs::read_to_string(&full).unwrap();
    let head: String = text.lines().take(6).map(|l| format!("{l}\n")).collect();
    std::fs::write(&data, head).unwrap();
    let wide = dir.path().join("wide.csv");
    with_junk_columns(&data, &wide, 100_000);
    let plain_out = dir.path().join("plain_pred.csv");
    let wide_out = dir.path().join("wide_pred.csv");
    ok(&mut predict_cmd(&model, &data, &plain_out), None);
    ok(&mut predict_cmd(&model, &wide, &wide_out), None);
    assert_eq!(
        std::fs::read(&wide_out).unwrap(),
        std::fs::read(&plain_out).unwrap()
    );
}

#[test]
fn a_used_column_named_twice_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model) = data_and_model(dir.path(), 300);
    // The header gains a second y_mm, each row a copy of its y_mm value.
    let text = std::fs::read_to_string(&data).unwrap();
    let mut lines = text.lines();
    let mut twice = format!("{},y_mm\n", lines.next().unwrap());
    for l in lines {
        twice.push_str(&format!("{l},{}\n", l.split(',').nth(2).unwrap()));
    }
    let p = dir.path().join("twice.csv");
    std::fs::write(&p, twice).unwrap();
    let err = fails(&mut predict_cmd(&model, &p, &dir.path().join("pred.csv")));
    assert!(err.contains("'y_mm'"), "{err}");
    assert!(err.contains(&*p.to_string_lossy()), "{err}");
    assert!(!dir.path().join("pred.csv").exists());
}

/// Rows in messages are counted as a spreadsheet counts them: the header is
/// row 1, so the second data row is row 3.
#[test]
fn a_repeated_row_is_named_by_its_spreadsheet_row() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("dup.csv");
    std::fs::write(
        &p,
        "x_mm,y_mm,z_mm,right,left\n1,2,3,4,5\n2,3,4,5,6\n1,2,3,4,5\n3,1,2,3,4\n",
    )
    .unwrap();
    let err = fails(
        bin()
            .args(["train", "--model", "knn", "--k", "1", "--data"])
            .arg(&p)
            .arg("--out")
            .arg(dir.path().join("m.json")),
    );
    assert!(err.contains("row 4 repeats row 2"), "{err}");
}

/// A SIGTERM while `collect` still simulates (before any write) exits 143,
/// as a shell reports a job the signal ended, and writes nothing.
#[cfg(unix)]
#[test]
fn a_signal_before_any_write_exits_with_its_status() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let st = terminated_mid_run(
        bin()
            .args(["collect", "--samples", "500000", "--out"])
            .arg(&out),
    );
    assert_eq!(st.code(), Some(143), "{st}");
    assert!(names_in(dir.path()).is_empty());
}

#[test]
fn a_failed_write_names_the_users_path_never_a_temp_file() {
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("plain");
    std::fs::write(&plain, b"x").unwrap();
    let out = plain.join("out.csv");
    let err = fails(
        bin()
            .args(["collect", "--samples", "300", "--out"])
            .arg(&out),
    );
    assert!(err.contains(&*out.to_string_lossy()), "{err}");
    // Temp files are `.out.csv.tmp-...` beside the target (the test's own
    // folder is a `.tmpXXXX` too, so that alone proves nothing).
    assert!(!err.contains(".out.csv."), "{err}");
    let results = plain.join("results");
    let err = fails(
        bin()
            .args(["reproduce", "--quick", "--quiet", "--out"])
            .arg(&results),
    );
    assert!(err.contains(&*results.to_string_lossy()), "{err}");
    assert!(!err.contains(".results."), "{err}");
    assert_eq!(names_in(dir.path()), ["plain"]);
}

/// `reproduce` replaces its whole results folder: a `--robot` file inside it
/// would be deleted, so it is refused before any work.
#[test]
fn reproduce_refuses_a_robot_file_inside_its_results_folder() {
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("results");
    std::fs::create_dir(&results).unwrap();
    // A previous run's folder, which a run may replace.
    std::fs::write(results.join("table1.json"), b"{}").unwrap();
    let robot = results.join("robot.toml");
    std::fs::copy(EXAMPLE_ROBOT, &robot).unwrap();
    let err = fails(
        bin()
            .args(["reproduce", "--quick", "--quiet", "--robot"])
            .arg(&robot)
            .arg("--out")
            .arg(&results),
    );
    assert!(err.contains("would delete it"), "{err}");
    assert!(err.contains(&*robot.to_string_lossy()), "{err}");
    assert_eq!(
        std::fs::read(&robot).unwrap(),
        std::fs::read(EXAMPLE_ROBOT).unwrap()
    );
    assert_eq!(names_in(&results), ["robot.toml", "table1.json"]);
}

/// `reproduce` interrupted by SIGTERM exits 143 and leaves the previous run's
/// folder exactly as it was, with nothing staged beside it.
#[cfg(unix)]
#[test]
fn an_interrupted_reproduction_keeps_the_old_results() {
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("results");
    ok(
        bin()
            .args(["reproduce", "--quick", "--quiet", "--seed", "1", "--out"])
            .arg(&results),
        None,
    );
    let before = files_with_bytes(&results);
    assert!(before.iter().any(|(p, _)| p == Path::new("table1.json")));
    let st = terminated_mid_run(
        bin()
            .args(["reproduce", "--quick", "--quiet", "--seed", "2", "--out"])
            .arg(&results),
    );
    assert_eq!(st.code(), Some(143), "{st}");
    assert!(
        files_with_bytes(&results) == before,
        "the old results changed"
    );
    assert_eq!(names_in(dir.path()), ["results"]);
}

/// `plot-dataset` drew 1.7e308, which `train` refuses, as a figure with
/// empty ticks and every point in one place, and exited 0.
#[test]
fn plot_dataset_refuses_what_train_refuses_beyond_scaling() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("far.csv");
    std::fs::write(
        &data,
        "x_mm,y_mm,z_mm,right,left\n45,1,2,3,4\n46,2,3,4,5\n1.7e308,3,4,5,6\n",
    )
    .unwrap();
    let out = dir.path().join("fig.svg");
    let err = fails(
        bin()
            .arg("plot-dataset")
            .arg("--data")
            .arg(&data)
            .arg("--out")
            .arg(&out),
    );
    assert!(
        err.contains("far.csv: row 4, column 'x_mm' is 1.7e308: beyond"),
        "{err}"
    );
    assert!(!out.exists());
}
