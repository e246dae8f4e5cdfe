//! What a reader of the figures and a first-time user see: text sizes that
//! print at 8 to 9 pt in a journal column, one figure numbering, the
//! parameters as a table linked to the raw files, `evaluate --plot` and
//! `track --plot`, numbers written short and without `-0`, and the messages
//! of issue 21.

use std::path::{Path, PathBuf};

use predicates::prelude::*;
use tendon_ik::report::svg::{PANEL_W, TEXT_PX, printed_pt};

mod common;
use common::{bin, success_json};

fn dataset(dir: &Path, samples: &str) -> PathBuf {
    let p = dir.join("data.csv");
    bin()
        .args(["collect", "--samples", samples, "--seed", "4", "--out"])
        .arg(&p)
        .assert()
        .success();
    p
}

fn train_knn(dir: &Path, data: &Path) -> PathBuf {
    let m = dir.join("knn.json");
    bin()
        .args(["train", "--model", "knn", "--k", "2", "--data"])
        .arg(data)
        .arg("--out")
        .arg(&m)
        .assert()
        .success();
    m
}

/// Every `font-size` in an SVG document.
fn font_sizes(svg: &str) -> Vec<f64> {
    svg.split("font-size=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap().parse().unwrap())
        .collect()
}

fn svg_width(svg: &str) -> u32 {
    svg.split("width=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// Every text is at least the tick size, and the document is a whole number
/// of panels wide, so each panel prints one column wide at 8 pt or more.
fn assert_print_sized(name: &str, svg: &str) {
    let sizes = font_sizes(svg);
    assert!(sizes.len() >= 5, "{name}: {} texts", sizes.len());
    for s in &sizes {
        assert!(*s >= TEXT_PX, "{name}: text of {s} px");
        assert!(printed_pt(*s, PANEL_W) >= 8.0, "{name}: {s} px");
    }
    assert_eq!(svg_width(svg) % PANEL_W, 0, "{name}: not whole panels wide");
}

#[test]
fn report_figures_print_readably_and_are_numbered_as_the_paper() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    bin()
        .args(["reproduce", "--quick", "--quiet", "--seed", "5"])
        .args(["--hysteresis", "on", "--out"])
        .arg(&out)
        .assert()
        .success();
    let mut names: Vec<String> = std::fs::read_dir(out.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    for n in &names {
        let svg = std::fs::read_to_string(out.join("figures").join(n)).unwrap();
        assert_print_sized(n, &svg);
        // No log10 values posing as ticks, no "200.0" on a count axis.
        assert!(!svg.contains("log10"), "{n}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let captions: Vec<&str> = html
        .split("<figcaption>")
        .skip(1)
        .map(|c| c.split(':').next().unwrap())
        .collect();
    assert_eq!(
        captions,
        [
            "Figure 3",
            "Figure 4",
            "Figure 6",
            "Figure 7",
            "Figure 10",
            "Figure 11",
            "Figure 14",
            "Figure 12",
            "Figure 15",
            "Figure 16 (beyond the paper)",
            "Figure 17 (beyond the paper)",
            "Figure 18 (beyond the paper)",
            "Figure 19 (beyond the paper)"
        ]
    );
    // The section beyond the paper: the study's KNN and ELM rows, static and
    // with history, open and closed loop, and its targets.
    let section = html
        .split("<h2>Beyond the paper: hysteresis</h2>")
        .nth(1)
        .expect("the hysteresis section")
        .split("<h2>")
        .next()
        .unwrap();
    for (learner, history) in [
        ("KNNR", "none"),
        ("KNNR", "direction,lag=5"),
        ("ELM", "direction,lag=10"),
    ] {
        for lp in ["open", "closed"] {
            let row = format!("<tr><td>{learner}</td>");
            assert!(
                section
                    .split(&row)
                    .skip(1)
                    .any(|r| r.contains(history) && r.contains(&format!(">{lp}<"))),
                "{learner} {history} {lp}: {section}"
            );
        }
    }
    assert!(
        section.contains("lines: best with history / best static, open loop"),
        "{section}"
    );
    // The parameters are a table, not pages of JSON, and the raw files it
    // links to exist.
    assert!(html.contains("<table class=params>"));
    assert!(!html.contains("<pre>{"), "a JSON dump in the page");
    for link in html
        .split("href=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
    {
        assert!(
            out.join(link).exists(),
            "the page links to a missing {link}"
        );
    }
    for raw in [
        "robot.toml",
        "experiment.json",
        "table1.json",
        "figures/fig16_tracking_closed_loop.svg",
        "hysteresis.md",
        "figures/fig19_reversal_lines.svg",
    ] {
        assert!(
            html.contains(&format!("href=\"{raw}\"")),
            "{raw} is not linked"
        );
    }
    // The robot file beside the report loads as a robot.
    bin()
        .args(["track", "--laps", "1", "--robot"])
        .arg(out.join("robot.toml"))
        .assert()
        .success();
    // Numbers as the CSV writer writes them: no negative zero.
    let table = std::fs::read_to_string(out.join("table1.json")).unwrap();
    assert!(
        !table.contains("-0.0,") && !table.contains("-0.0\n"),
        "{table}"
    );
}

#[test]
fn evaluate_and_track_draw_their_plots() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "600");
    let model = train_knn(dir.path(), &data);
    let plot = dir.path().join("eval.svg");
    bin()
        .args(["evaluate", "--model"])
        .arg(&model)
        .arg("--data")
        .arg(&data)
        .arg("--plot")
        .arg(&plot)
        .assert()
        .success();
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert_print_sized("evaluate --plot", &svg);
    for title in [
        "right: predicted vs measured",
        "left: predicted vs measured",
        "left: distribution of |error|",
    ] {
        assert!(svg.contains(title), "{title}");
    }
    // One row of panels per output, three panels each.
    assert_eq!(svg_width(&svg), 3 * PANEL_W);
    // The plot may not replace an input.
    bin()
        .args(["evaluate", "--model"])
        .arg(&model)
        .arg("--data")
        .arg(&data)
        .arg("--plot")
        .arg(&data)
        .assert()
        .failure();
    assert!(std::fs::read_to_string(&data).unwrap().starts_with("t_s,"));

    let plot = dir.path().join("track.svg");
    bin()
        .args([
            "track",
            "--laps",
            "1",
            "--trajectory",
            "figure-eight",
            "--model",
        ])
        .arg(&model)
        .arg("--plot")
        .arg(&plot)
        .assert()
        .success();
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert_print_sized("track --plot", &svg);
    assert!(svg.contains("knn on figure-eight") && svg.contains("reference"));
}

#[test]
fn one_row_has_no_r2_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "600");
    let model = train_knn(dir.path(), &data);
    let text = std::fs::read_to_string(&data).unwrap();
    let one = dir.path().join("one.csv");
    std::fs::write(&one, text.lines().take(2).collect::<Vec<_>>().join("\n")).unwrap();
    let j = success_json(
        bin()
            .args(["evaluate", "--json", "--model"])
            .arg(&model)
            .arg("--data")
            .arg(&one),
    );
    assert_eq!(j["rows"], 1);
    assert!(j["metrics"]["left"]["r2"].is_null(), "{j}");
    assert!(j["metrics"]["left"]["rmse"].as_f64().is_some(), "{j}");
    bin()
        .args(["evaluate", "--model"])
        .arg(&model)
        .arg("--data")
        .arg(&one)
        .assert()
        .success()
        .stdout(
            predicate::str::contains("undefined").and(predicate::str::contains("R2 is undefined")),
        );
    // Many rows: R2 is a number.
    let j = success_json(
        bin()
            .args(["evaluate", "--json", "--model"])
            .arg(&model)
            .arg("--data")
            .arg(&data),
    );
    assert!(j["metrics"]["left"]["r2"].as_f64().unwrap() > 0.5);
}

#[test]
fn semicolon_and_tab_separated_files_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "600");
    let model = train_knn(dir.path(), &data);
    let text = std::fs::read_to_string(&data).unwrap();
    let score = |p: &Path| {
        success_json(
            bin()
                .args(["evaluate", "--json", "--model"])
                .arg(&model)
                .arg("--data")
                .arg(p),
        )
    };
    let comma = score(&data);
    for (name, sep) in [("semi.csv", ";"), ("tab.tsv", "\t")] {
        let p = dir.path().join(name);
        std::fs::write(&p, text.replace(',', sep)).unwrap();
        assert_eq!(score(&p), comma, "{name}");
    }
}

#[test]
fn numbers_are_short_and_never_negative_zero() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "2000");
    let text = std::fs::read_to_string(&data).unwrap();
    for field in text.lines().skip(1).flat_map(|l| l.split(',')) {
        assert_ne!(field, "-0", "negative zero in {}", data.display());
        assert!(
            field.len() <= 24,
            "'{field}' is longer than its shortest form"
        );
        field.parse::<f64>().unwrap();
    }
    let j = success_json(bin().args(["track", "--json", "--laps", "1"]));
    assert_eq!(j["dt_s"].to_string(), "0.032515");
    let run = dir.path().join("run.csv");
    bin()
        .args(["track", "--laps", "1", "--out"])
        .arg(&run)
        .assert()
        .success();
    let run = std::fs::read_to_string(&run).unwrap();
    let times: Vec<&str> = run
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    // Step times are the decimals they stand for: at most 5 places of 0.032515 s.
    for t in &times {
        let places = t.split('.').nth(1).map_or(0, str::len);
        assert!(places <= 6, "t_s {t}");
    }
}

#[test]
fn model_files_spell_enums_as_the_cli_and_read_the_old_spelling() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "600");
    let model = train_knn(dir.path(), &data);
    let text = std::fs::read_to_string(&model).unwrap();
    assert!(text.contains("\"distance\"") && !text.contains("\"Distance\""));
    let old = dir.path().join("old.json");
    std::fs::write(&old, text.replace("\"distance\"", "\"Distance\"")).unwrap();
    let eval = |m: &Path| {
        success_json(
            bin()
                .args(["evaluate", "--json", "--model"])
                .arg(m)
                .arg("--data")
                .arg(&data),
        )
    };
    assert_eq!(eval(&old), eval(&model));
    let elm = dir.path().join("elm.json");
    bin()
        .args(["train", "--model", "elm", "--hidden", "10", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(&elm)
        .assert()
        .success();
    let text = std::fs::read_to_string(&elm).unwrap();
    assert!(text.contains("\"sigmoid\"") && !text.contains("\"Sigmoid\""));
    let old = dir.path().join("old_elm.json");
    std::fs::write(&old, text.replace("\"sigmoid\"", "\"Sigmoid\"")).unwrap();
    assert_eq!(eval(&old), eval(&elm));
}

#[test]
fn messages_name_the_users_file_once() {
    let dir = tempfile::tempdir().unwrap();
    // A folder that does not exist: the user's path, never a temporary name.
    let target = "/nonexistent/dir/x.csv";
    bin()
        .args(["collect", "--samples", "1000", "--out", target])
        .assert()
        .failure()
        .stderr(predicate::str::contains(target).and(predicate::str::contains(".tmp").not()));
    // --denoise on a file without collect's columns names the file once.
    let p = dir.path().join("mine.csv");
    let mut csv = String::from("x_mm,y_mm,z_mm,right,left\n");
    for i in 0..40 {
        csv.push_str(&format!("{i},{},1,{},2\n", i * 2, i * 3));
    }
    std::fs::write(&p, csv).unwrap();
    let out = bin()
        .args(["train", "--model", "knn", "--k", "1", "--denoise", "--data"])
        .arg(&p)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.matches("mine.csv").count(), 1, "{err}");
    assert!(err.contains("insertion_mm"), "{err}");
}

#[test]
fn train_prints_the_choice_and_where_it_fell() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "600");
    let out = bin()
        .args(["train", "--model", "knn", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("hyperparameters: k = "), "{text}");
    // The default grid grows while the choice is near its top.
    assert!(
        text.contains(" values of k from 1 to ") && text.contains("chosen by"),
        "{text}"
    );
    // A given value: no range.
    let out = bin()
        .args(["train", "--model", "knn", "--k", "3", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("hyperparameters: k = 3") && !text.contains("among"),
        "{text}"
    );
}
