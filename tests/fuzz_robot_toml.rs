//! Bounded, seeded mutation fuzz of the robot TOML (issue 16, "Keep it so"):
//! byte flips, truncation, swapped values, numeric extremes, missing and
//! repeated fields, one or two stacked. Every mutant is parsed, checked and stepped a
//! few times at the library level. Asserted: no panic; a refusal names what is
//! wrong; an accepted robot's steps give finite tips, tensions and bends, or
//! fail with `SimError::NonConvergence`, never NaN with success.

use std::panic::{AssertUnwindSafe, catch_unwind};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tendon_ik::robot::{RobotModel, RobotState, ServoCommand, SimError, step};

const EXAMPLE: &str = include_str!("../examples/robot.toml");
const CASES: usize = 2_400;
const STEPS: usize = 6;

const EXTREMES: [&str; 22] = [
    "0",
    "0.0",
    "-0.0",
    "-1",
    "-1e-300",
    "5e-324",
    "1e-300",
    "1e-12",
    "0.5",
    "2.0",
    "499.9",
    "1e20",
    "1e300",
    "1.7976931348623157e308",
    "-1.7976931348623157e308",
    "nan",
    "inf",
    "-inf",
    "18446744073709551615",
    "9223372036854775807",
    "\"text\"",
    "true",
];

/// Lines of the form `key = value`.
fn assignments(text: &str) -> Vec<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && l.contains(" = "))
        .map(|(i, _)| i)
        .collect()
}

fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let idx = assignments(text);
    let kind = rng.random_range(0..7u32);
    if (idx.is_empty() && kind >= 2) || text.is_empty() {
        return text.to_string();
    }
    match kind {
        0 => {
            let mut bytes = text.as_bytes().to_vec();
            for _ in 0..rng.random_range(1..=4) {
                let at = rng.random_range(0..bytes.len());
                bytes[at] = rng.random_range(0..=255u8);
            }
            return String::from_utf8_lossy(&bytes).into_owned();
        }
        1 => {
            let mut end = rng.random_range(0..text.len());
            while !text.is_char_boundary(end) {
                end -= 1;
            }
            return text[..end].to_string();
        }
        2 => {
            // Swap the values of two fields.
            let (a, b) = (
                idx[rng.random_range(0..idx.len())],
                idx[rng.random_range(0..idx.len())],
            );
            let va = lines[a].split_once(" = ").unwrap().1.to_string();
            let vb = lines[b].split_once(" = ").unwrap().1.to_string();
            let ka = lines[a].split_once(" = ").unwrap().0.to_string();
            let kb = lines[b].split_once(" = ").unwrap().0.to_string();
            lines[a] = format!("{ka} = {vb}");
            lines[b] = format!("{kb} = {va}");
        }
        3 | 4 => {
            // A numeric extreme, or a value scaled by a random power of ten.
            let a = idx[rng.random_range(0..idx.len())];
            let (k, v) = lines[a].split_once(" = ").unwrap();
            let new = if rng.random_range(0..2u32) == 0 {
                EXTREMES[rng.random_range(0..EXTREMES.len())].to_string()
            } else if let Ok(x) = v.parse::<f64>() {
                let e = rng.random_range(-6i32..=6);
                let y = x * 10f64.powi(e);
                if v.contains('.') || v.contains('e') {
                    format!("{y:?}")
                } else {
                    format!("{}", y.round())
                }
            } else {
                EXTREMES[rng.random_range(0..EXTREMES.len())].to_string()
            };
            lines[a] = format!("{k} = {new}");
        }
        5 => {
            lines.remove(idx[rng.random_range(0..idx.len())]);
        }
        _ => {
            let a = idx[rng.random_range(0..idx.len())];
            let dup = lines[a].clone();
            lines.insert(rng.random_range(0..=lines.len()), dup);
        }
    }
    let mut out = lines.join("\n");
    out.push('\n');
    out
}

/// Parses, checks and steps one robot description.
fn exercise(text: &str, seed: u64) -> Result<&'static str, String> {
    let model = match RobotModel::from_toml_str(text) {
        Ok(m) => m,
        Err(e) => {
            let msg = e.to_string();
            if msg.trim().is_empty() {
                return Err("an empty refusal".into());
            }
            return Ok("refused");
        }
    };
    let mut state = RobotState::new(&model, seed);
    for k in 0..STEPS {
        let a = k as f64 * 0.4;
        let cmd = ServoCommand {
            right_deg: 70.0 * a.cos(),
            left_deg: -50.0 * a.sin(),
            insertion_mm: 15.0 + k as f64,
        };
        match step(&model, &mut state, cmd, 0.0325) {
            Ok(out) => {
                let finite = out
                    .tip_true_mm
                    .iter()
                    .chain(&out.tip_measured_mm)
                    .chain(&out.tension_n)
                    .chain(&out.tip_tension_n)
                    .chain(&out.total_bend_rad)
                    .all(|v| v.is_finite())
                    && state.bend_rad().iter().flatten().all(|v| v.is_finite());
                if !finite {
                    return Err(format!("step {k} succeeded with non-finite output {out:?}"));
                }
            }
            Err(SimError::NonConvergence { .. }) => return Ok("did not converge"),
            Err(e) => return Err(format!("step {k}: unexpected error {e}")),
        }
    }
    Ok("stepped")
}

#[test]
fn mutated_robot_files_never_panic_and_never_succeed_with_nan() {
    assert_eq!(exercise(EXAMPLE, 0), Ok("stepped"));
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let mut counts = std::collections::BTreeMap::new();
    for case in 0..CASES {
        let mut text = EXAMPLE.to_string();
        for _ in 0..rng.random_range(1..=2) {
            text = mutate(&text, &mut rng);
        }
        let outcome = catch_unwind(AssertUnwindSafe(|| exercise(&text, case as u64)));
        match outcome {
            Ok(Ok(what)) => *counts.entry(what).or_insert(0usize) += 1,
            Ok(Err(why)) => panic!("case {case}: {why}\n--- robot file ---\n{text}"),
            Err(_) => panic!("case {case} panicked\n--- robot file ---\n{text}"),
        }
    }
    // The fuzz must reach the simulator, not only the parser.
    assert!(
        counts.get("stepped").copied().unwrap_or(0) > CASES / 20,
        "{counts:?}"
    );
    assert!(
        counts.get("refused").copied().unwrap_or(0) > CASES / 10,
        "{counts:?}"
    );
}
