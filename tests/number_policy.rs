//! One number policy for every file and `--json` output tendon-ik writes:
//! the shortest text that reads back as the same value, never a negative
//! zero, in JSON as in CSV (`tendon_ik::dataset::json::json_number`).

use std::path::Path;

use tendon_ik::dataset::json::json_number;
use tendon_ik::learn::Regressor;
use tendon_ik::learn::elm::ElmParams;
use tendon_ik::learn::gmr::GmrParams;
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::lwr::LwrParams;
use tendon_ik::learn::model::{Hyperparameters, IkModel};
use tendon_ik::matrix::RowMatrix;

mod common;
use common::bin;

fn data() -> (RowMatrix, RowMatrix) {
    let n = 400;
    let mut x = Vec::new();
    let mut y = Vec::new();
    for i in 0..n {
        let t = i as f64 * 0.013;
        let (a, b) = (t.sin() * 30.0, (1.7 * t).cos() * 30.0);
        x.extend([45.0 + 5.0 * (0.3 * t).sin(), a, b]);
        y.extend([a * 1.5 + 0.01 * b * b, b * 1.5 - 0.01 * a * a]);
    }
    (
        RowMatrix::from_vec(n, 3, x).unwrap(),
        RowMatrix::from_vec(n, 2, y).unwrap(),
    )
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// The numbers of a JSON text as written, outside strings.
fn number_tokens(text: &str) -> Vec<&str> {
    let bytes = text.as_bytes();
    let (mut out, mut i, mut in_string) = (Vec::new(), 0, false);
    while i < bytes.len() {
        let b = bytes[i];
        if in_string {
            match b {
                b'\\' => i += 1,
                b'"' => in_string = false,
                _ => {}
            }
            i += 1;
        } else if b == b'"' {
            in_string = true;
            i += 1;
        } else if b == b'-' || b.is_ascii_digit() {
            let start = i;
            while i < bytes.len()
                && matches!(bytes[i], b'-' | b'+' | b'.' | b'e' | b'E' | b'0'..=b'9')
            {
                i += 1;
            }
            out.push(&text[start..i]);
        } else {
            i += 1;
        }
    }
    out
}

/// Every float in `text` is written as the policy writes it, and no number is
/// a negative zero.
fn assert_number_policy(text: &str, what: &str) {
    let tokens = number_tokens(text);
    assert!(!tokens.is_empty(), "{what}: no numbers");
    for t in tokens {
        let v: f64 = t
            .parse()
            .unwrap_or_else(|_| panic!("{what}: '{t}' is no number"));
        assert!(
            !(v == 0.0 && t.starts_with('-')),
            "{what}: negative zero '{t}'"
        );
        if t.contains(['.', 'e', 'E']) {
            assert_eq!(t, json_number(v), "{what}: '{t}' is not the policy's text");
        }
    }
}

/// Sets a few numbers of each numeric array under `fitted` to -0.0, as an
/// old file may hold them; not the mixture weights (they must sum to 1) nor
/// the covariances (they must stay positive definite).
fn negate_zero_some(v: &mut serde_json::Value, seen: &mut usize) {
    match v {
        serde_json::Value::Array(items) if items.iter().all(|i| i.is_f64()) => {
            for item in items.iter_mut().step_by(7) {
                *item = serde_json::json!(-0.0);
                *seen += 1;
            }
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(|i| negate_zero_some(i, seen)),
        serde_json::Value::Object(map) => map
            .iter_mut()
            .filter(|(k, _)| !matches!(k.as_str(), "weights" | "covariances"))
            .for_each(|(_, i)| negate_zero_some(i, seen)),
        _ => {}
    }
}

fn predictions(m: &IkModel, x: &RowMatrix) -> Vec<u64> {
    let mut out = [0.0; 2];
    let mut bits = Vec::new();
    for q in x.rows() {
        m.predict_into(q, &mut out);
        // -0 and 0 are one value: compare what a file would hold.
        bits.extend(out.map(|v| if v == 0.0 { 0 } else { v.to_bits() }));
    }
    bits
}

#[test]
fn a_model_with_negative_zero_weights_saves_without_it_and_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = data();
    for h in [
        Hyperparameters::Gmr(GmrParams::new(3).seed(2)),
        Hyperparameters::Knn(KnnParams::new(2)),
        Hyperparameters::Elm(ElmParams::new(12).seed(2)),
        Hyperparameters::Lwr(LwrParams::new(12)),
    ] {
        let kind = h.kind();
        let m = IkModel::fit(
            &h,
            &x,
            &y,
            &names(&["x_mm", "y_mm", "z_mm"]),
            &names(&["right", "left"]),
        )
        .unwrap();
        let fresh = dir.path().join(format!("{kind}_fresh.json"));
        m.save(&fresh).unwrap();

        // An old file: serde_json's own writer, -0.0 in the fitted weights.
        let mut v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&fresh).unwrap()).unwrap();
        let mut seen = 0;
        negate_zero_some(&mut v["fitted"], &mut seen);
        assert!(seen > 0, "{kind}: no weights set to -0");
        let old = dir.path().join(format!("{kind}_old.json"));
        std::fs::write(&old, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
        let with_negative_zero = IkModel::load(&old).unwrap();

        let once = dir.path().join(format!("{kind}_once.json"));
        with_negative_zero.save(&once).unwrap();
        let once_text = std::fs::read_to_string(&once).unwrap();
        let negative_zero = |text: &str| {
            number_tokens(text)
                .into_iter()
                .filter(|t| t.starts_with('-') && t.parse::<f64>() == Ok(0.0))
                .count()
        };
        assert!(negative_zero(&std::fs::read_to_string(&old).unwrap()) > 0);
        assert_eq!(negative_zero(&once_text), 0, "{kind}: -0 saved");

        let reloaded = IkModel::load(&once).unwrap();
        let twice = dir.path().join(format!("{kind}_twice.json"));
        reloaded.save(&twice).unwrap();
        assert_eq!(
            std::fs::read(&twice).unwrap(),
            once_text.as_bytes(),
            "{kind}: save, load, save changed the bytes"
        );
        assert_eq!(
            predictions(&reloaded, &x),
            predictions(&with_negative_zero, &x),
            "{kind}: -0 read back as 0 changed a prediction"
        );
        assert_number_policy(&once_text, &format!("{kind} model saved from -0 weights"));
        assert_number_policy(
            &std::fs::read_to_string(&fresh).unwrap(),
            &format!("{kind} model"),
        );
    }
}

fn written(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn json_outputs_and_state_files_follow_the_policy() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("d.csv");
    let state = dir.path().join("state.json");
    bin()
        .args(["collect", "--samples", "600", "--seed", "3", "--out"])
        .arg(&data)
        .arg("--state")
        .arg(&state)
        .assert()
        .success();
    assert_number_policy(&written(&state), "collect --state");
    let model = dir.path().join("m.json");
    let train = bin()
        .args([
            "train",
            "--model",
            "gmr",
            "--components",
            "3",
            "--json",
            "--data",
        ])
        .arg(&data)
        .arg("--out")
        .arg(&model)
        .assert()
        .success();
    assert_number_policy(
        &String::from_utf8_lossy(&train.get_output().stdout),
        "train --json",
    );
    assert_number_policy(&written(&model), "train's model");
    let eval = bin()
        .args(["evaluate", "--json", "--model"])
        .arg(&model)
        .arg("--data")
        .arg(&data)
        .assert()
        .success();
    assert_number_policy(
        &String::from_utf8_lossy(&eval.get_output().stdout),
        "evaluate --json",
    );
}

/// TOML files go through the same policy: a state saved under a `.toml`
/// name and a results folder's `robot.toml` read back as the same values,
/// hold no negative zero, and a non-finite value is refused naming the field
/// and the file, with nothing written.
#[test]
fn toml_files_follow_the_policy_and_refuse_non_finite_values() {
    use tendon_ik::robot::{RobotModel, RobotParams, RobotState, SavedState};
    let dir = tempfile::tempdir().unwrap();
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let mut s = RobotState::new(&model, 0).saved();
    s.pull_mm = [-0.0, 0.1 + 0.2, -1.5e-12, 0.0];
    let path = dir.path().join("state.toml");
    s.save(&path).unwrap();
    let text = written(&path);
    assert!(!text.contains("-0.0,") && !text.contains("-0.0]"), "{text}");
    let back = SavedState::load(&path).unwrap();
    for (a, b) in s.pull_mm.iter().zip(&back.pull_mm) {
        assert_eq!((a + 0.0).to_bits(), b.to_bits(), "{a:e} read back as {b:e}");
    }
    s.creep_mm[2] = f64::NAN;
    let bad = dir.path().join("bad.toml");
    let e = s.save(&bad).unwrap_err();
    let chain = format!("{e} / {}", std::error::Error::source(&e).unwrap());
    assert!(
        chain.contains("bad.toml") && chain.contains("creep_mm[2]") && chain.contains("NaN"),
        "{chain}"
    );
    assert!(!bad.exists(), "nothing written");

    let params = RobotParams::default();
    let text = tendon_ik::report::results::robot_toml(&params).unwrap();
    let again: RobotParams = toml::from_str(&text).unwrap();
    assert_eq!(again, params, "robot.toml reads back as the same robot");
    let mut broken = params.clone();
    broken.tracker_jitter_rms_mm = f64::INFINITY;
    let e = tendon_ik::report::results::robot_toml(&broken).unwrap_err();
    let chain = format!("{e} / {}", std::error::Error::source(&e).unwrap());
    assert!(chain.contains("tracker_jitter_rms_mm"), "{chain}");
}
