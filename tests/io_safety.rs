//! Inputs are never destroyed and outputs are whole: writes go through a symlink
//! to its target, stream to FIFOs and `-`, refuse an output naming an input,
//! leave no temp file after a signal, and swap a results folder in whole.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod common;
use common::{files_under, names_in};
use tendon_ik::dataset::io::read_csv;
use tendon_ik::fsutil::{ensure_writable_dir, write_atomic};

#[cfg(unix)]
#[test]
fn write_through_a_symlink_keeps_the_link_and_replaces_the_target() {
    let dir = tempfile::tempdir().unwrap();
    let real_dir = dir.path().join("real");
    std::fs::create_dir(&real_dir).unwrap();
    let target = real_dir.join("data.csv");
    std::fs::write(&target, b"old").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    write_atomic(&link, b"new").unwrap();
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink(),
        "the link must stay a link"
    );
    assert_eq!(std::fs::read(&target).unwrap(), b"new");
    assert_eq!(names_in(&real_dir), ["data.csv"], "no temp file left");
    assert_eq!(names_in(dir.path()), ["link.csv", "real"]);
}

#[cfg(unix)]
#[test]
fn write_through_a_relative_dangling_symlink_creates_its_target() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let link = dir.path().join("out.csv");
    std::os::unix::fs::symlink("sub/made.csv", &link).unwrap();
    write_atomic(&link, b"x").unwrap();
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(
        std::fs::read(dir.path().join("sub/made.csv")).unwrap(),
        b"x"
    );
}

#[cfg(unix)]
#[test]
fn write_to_a_fifo_streams_into_it_and_leaves_it_a_fifo() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let st = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(st.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(&fifo).unwrap())
    };
    write_atomic(&fifo, b"through the pipe").unwrap();
    assert_eq!(reader.join().unwrap(), b"through the pipe");
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    assert_eq!(names_in(dir.path()), ["pipe"]);
}

#[test]
fn a_failed_write_names_the_users_path_never_the_temp_file() {
    let missing = Path::new("/nonexistent/dir/out.csv");
    let e = write_atomic(missing, b"x").unwrap_err();
    let mut chain = String::new();
    let mut cur: Option<&dyn std::error::Error> = Some(&e);
    while let Some(c) = cur {
        chain.push_str(&c.to_string());
        chain.push('\n');
        cur = c.source();
    }
    assert!(chain.contains("/nonexistent/dir/out.csv"), "{chain}");
    assert!(!chain.contains(".tmp"), "temp name leaked: {chain}");
    let e = ensure_writable_dir(Path::new("/proc/self/unwritable-dir")).unwrap_err();
    let mut chain = e.to_string();
    if let Some(s) = std::error::Error::source(&e) {
        chain.push_str(&s.to_string());
    }
    assert!(!chain.contains(".tmp"), "temp name leaked: {chain}");
}

#[test]
fn a_wide_header_is_checked_in_linear_time() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wide.csv");
    let n = 100_000;
    let header: Vec<String> = (0..n).map(|j| format!("c{j}")).collect();
    let row: Vec<&str> = vec!["1"; n];
    std::fs::write(&p, format!("{}\n{}\n", header.join(","), row.join(","))).unwrap();
    let t0 = Instant::now();
    let t = read_csv(&p).unwrap();
    let took = t0.elapsed();
    assert_eq!(t.columns.len(), n);
    // The pairwise check took tens of seconds here; linear work takes well under one.
    assert!(took < Duration::from_secs(5), "took {took:?}");
}

#[test]
fn dash_reads_standard_input() {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "stdin_child", "--nocapture", "--include-ignored"])
        .env("IO_SAFETY_STDIN_CHILD", "1")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .and_then(|mut c| {
            use std::io::Write;
            c.stdin.take().unwrap().write_all(b"x,y\n1,2\n3,4\n")?;
            c.wait_with_output()
        })
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("STDIN-TABLE 2x2 sum=10"), "{text}");
    assert!(
        text.contains("x,y\n1,2\n3,4\n"),
        "- writes to standard output: {text}"
    );
}

/// Runs in a child process whose standard input the parent feeds.
#[test]
#[ignore = "run by dash_reads_standard_input in a child process"]
fn stdin_child() {
    if std::env::var_os("IO_SAFETY_STDIN_CHILD").is_none() {
        return;
    }
    let t = read_csv(Path::new("-")).unwrap();
    assert_eq!(t.source, tendon_ik::dataset::io::STDIN_NAME);
    let sum: f64 = t.data.rows().flatten().sum();
    println!("STDIN-TABLE {}x{} sum={sum}", t.n_rows(), t.columns.len());
    tendon_ik::dataset::io::write_csv(Path::new("-"), &t).unwrap();
}

#[test]
fn an_output_naming_an_input_is_refused_before_anything_is_written() {
    use tendon_ik::fsutil::refuse_output_naming_input;
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data.csv");
    std::fs::write(&data, b"x\n1\n").unwrap();
    let model = dir.path().join("model.json");
    std::fs::write(&model, b"{}").unwrap();
    let out = dir.path().join(".").join("model.json");
    let e = refuse_output_naming_input(&out, &[&data, &model]).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains(&*out.to_string_lossy()), "{msg}");
    assert!(msg.contains(&*model.to_string_lossy()), "{msg}");
    assert_eq!(std::fs::read(&model).unwrap(), b"{}");
    assert!(refuse_output_naming_input(&dir.path().join("pred.csv"), &[&data, &model]).is_ok());
}

fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_tendon-ik"))
}

/// `collect` killed by `signal` while its temp file is being written: exits
/// 128 + signal, leaves no temp file and the old output as it was.
///
/// The signal comes from a shell started beside `collect` and blocked on its
/// standard input, so it leaves one pipe write after the temp file is seen
/// instead of after a process start; the write of this many rows stays far
/// longer than that, and the collection before it short.
#[cfg(unix)]
fn interrupted_collect_leaves_old_output(signal: &str, code: i32) {
    use std::io::Write;
    use std::process::{Command, Stdio};

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    std::fs::write(&out, b"OLD").unwrap();
    let mut child = Command::new(bin())
        .args(["collect", "--samples", "12000", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut killer = Command::new("sh")
        .args(["-c", r#"read -r _ && kill -s "$0" "$1""#, signal])
        .arg(child.id().to_string())
        .stdin(Stdio::piped())
        .spawn()
        .unwrap();
    let mut go = killer.stdin.take().unwrap();
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut sent = false;
    while Instant::now() < deadline {
        if let Some(st) = child.try_wait().unwrap() {
            panic!("collect ended ({st}) before its temp file was seen");
        }
        if names_in(dir.path()).len() > 1 {
            go.write_all(b"go\n").unwrap();
            sent = true;
            break;
        }
    }
    // Without a line the shell's `read` sees the end of its input and sends nothing.
    drop(go);
    if !sent {
        let _ = child.kill();
    }
    let st = child.wait().unwrap();
    let killed = killer.wait().unwrap();
    assert!(sent, "no temp file appeared in time");
    assert!(killed.success(), "kill -s {signal} failed: {killed}");
    assert_eq!(st.code(), Some(code), "{st}");
    assert_eq!(names_in(dir.path()), ["out.csv"], "temp file left behind");
    assert_eq!(std::fs::read(&out).unwrap(), b"OLD");
}

#[cfg(unix)]
#[test]
fn sigint_mid_write_removes_the_temp_file_and_exits_130() {
    interrupted_collect_leaves_old_output("INT", 130);
}

#[cfg(unix)]
#[test]
fn sigterm_mid_write_removes_the_temp_file_and_exits_143() {
    interrupted_collect_leaves_old_output("TERM", 143);
}

/// A second run into a results folder replaces it whole: a file only the
/// first run had (planted here as a stale figure) is gone, every file is the
/// new seed's, and no staging or old folder is left beside it.
#[test]
fn a_new_reproduction_replaces_the_results_folder_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    let run = |seed: &str| {
        let st = std::process::Command::new(bin())
            .args(["reproduce", "--quick", "--quiet", "--seed", seed, "--out"])
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .status()
            .unwrap();
        assert!(st.success());
    };
    run("1");
    let first = files_under(&out);
    std::fs::write(out.join("figures/stale.svg"), b"<svg/>").unwrap();
    run("2");
    assert_eq!(files_under(&out), first, "exactly the new run's files");
    let t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("table1.json")).unwrap()).unwrap();
    assert_eq!(t["seed"], 2);
    assert_eq!(names_in(dir.path()), ["results"]);
}

/// A folder with files no reproduction wrote is refused before any work,
/// since the swap would delete them.
#[test]
fn a_reproduction_refuses_a_folder_of_other_files() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("notes.txt"), b"mine").unwrap();
    let out = std::process::Command::new(bin())
        .args(["reproduce", "--quick", "--quiet", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("table1.json"), "{err}");
    assert_eq!(names_in(dir.path()), ["notes.txt"]);
}

/// The run's files in `dir`, sorted by name.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// `track` of one scored lap and no warm-up, and `collect` of the fewest
/// samples: the quickest runs that write every output.
const ONE_LAP: &[&str] = &["track", "--laps", "1", "--warmup-laps", "0"];
const COLLECT_130: &[&str] = &["collect", "--samples", "130"];

/// The binary run with `args` in the folder `d`.
fn run_in(d: &Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(bin())
        .current_dir(d)
        .args(args)
        .output()
        .unwrap()
}

/// A run with several outputs writes all of them or none: the tracking CSV
/// was written, and the state file advanced, before a plot path in a missing
/// folder failed the run with exit 2.
#[test]
fn a_run_whose_last_output_fails_writes_none_of_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |args: &[&str]| run_in(d, args);
    let made = run(&[COLLECT_130, &["--out", "c.csv", "--state", "st.json"]].concat());
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let state = std::fs::read(d.join("st.json")).unwrap();
    let before = listing(d);
    let tracked = run(&[
        ONE_LAP,
        &[
            "--state",
            "st.json",
            "--out",
            "t.csv",
            "--plot",
            "nodir/t.svg",
        ],
    ]
    .concat());
    assert_eq!(tracked.status.code(), Some(2));
    let err = String::from_utf8_lossy(&tracked.stderr);
    assert!(err.contains("nodir/t.svg"), "{err}");
    assert_eq!(listing(d), before, "{err}");
    assert_eq!(std::fs::read(d.join("st.json")).unwrap(), state);
    let collected = run(&[COLLECT_130, &["--out", "o.csv", "--state", "nodir/st.json"]].concat());
    assert_eq!(collected.status.code(), Some(2));
    assert_eq!(listing(d), before);
}

/// Two outputs naming one file: the second replaced the first (`--out x
/// --plot x` left an SVG in the CSV's place) and the run exited 0.
#[test]
fn two_outputs_naming_one_file_are_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = run_in(
        d,
        &[ONE_LAP, &["--out", "x.csv", "--plot", "./x.csv"]].concat(),
    );
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("x.csv") && err.contains("same file"), "{err}");
    assert!(listing(d).is_empty(), "{:?}", listing(d));
}

/// `--state -` read no standard input and ran a new robot, exit 0: a worn
/// robot piped in was silently a new one.
#[test]
fn a_state_from_standard_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for args in [
        [COLLECT_130, &["--out", "o.csv", "--state", "-"]].concat(),
        [ONE_LAP, &["--out", "t.csv", "--state", "-"]].concat(),
    ] {
        let out = run_in(d, &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--state -: the state is resumed from a file"),
            "{err}"
        );
        assert!(listing(d).is_empty(), "{:?}", listing(d));
    }
}
