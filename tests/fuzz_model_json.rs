//! Bounded, seeded mutation of a valid model file of each learner: byte
//! flips, truncation, field swaps, numeric extremes and shape changes.
//! Whatever the bytes, `IkModel::from_json_bytes` returns (never panics),
//! and a model that loads predicts finite outputs, or refuses, for queries
//! inside its training range. The same seed gives the same cases.

use std::panic::{AssertUnwindSafe, catch_unwind};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use tendon_ik::learn::elm::ElmParams;
use tendon_ik::learn::gmr::GmrParams;
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::model::{Hyperparameters, IkModel};
use tendon_ik::matrix::RowMatrix;

/// Mutated files per learner: 3 x 3,000 = 9,000 cases.
const CASES_PER_LEARNER: usize = 3000;

fn valid_models() -> Vec<(&'static str, Value)> {
    let n = 60;
    let mut x = Vec::new();
    let mut y = Vec::new();
    for i in 0..n {
        let t = i as f64 * 0.21;
        x.extend([t.sin() * 20.0, t.cos() * 20.0, 40.0 + (0.5 * t).sin()]);
        y.extend([10.0 * (0.3 * t).sin(), 10.0 * (0.4 * t).cos()]);
    }
    let x = RowMatrix::from_vec(n, 3, x).unwrap();
    let y = RowMatrix::from_vec(n, 2, y).unwrap();
    let cols_in: Vec<String> = ["x_mm", "y_mm", "z_mm"].map(String::from).to_vec();
    let cols_out: Vec<String> = ["right", "left"].map(String::from).to_vec();
    [
        Hyperparameters::Gmr(GmrParams::new(3).seed(1)),
        Hyperparameters::Knn(KnnParams::new(2)),
        Hyperparameters::Elm(ElmParams::new(8).seed(1)),
    ]
    .iter()
    .map(|h| {
        let m = IkModel::fit(h, &x, &y, &cols_in, &cols_out).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.json");
        m.save(&p).unwrap();
        let v = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
        (m.kind(), v)
    })
    .collect()
}

/// Every path to a leaf of `v` (numbers, strings, ...) and to an array.
fn paths(
    v: &Value,
    here: &mut Vec<PathStep>,
    leaves: &mut Vec<Vec<PathStep>>,
    arrays: &mut Vec<Vec<PathStep>>,
) {
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                here.push(PathStep::Key(k.clone()));
                paths(c, here, leaves, arrays);
                here.pop();
            }
        }
        Value::Array(a) => {
            arrays.push(here.clone());
            for (i, c) in a.iter().enumerate() {
                here.push(PathStep::Index(i));
                paths(c, here, leaves, arrays);
                here.pop();
            }
        }
        _ => leaves.push(here.clone()),
    }
}

#[derive(Clone, Debug)]
enum PathStep {
    Key(String),
    Index(usize),
}

fn at<'a>(v: &'a mut Value, path: &[PathStep]) -> &'a mut Value {
    path.iter().fold(v, |v, s| match s {
        PathStep::Key(k) => &mut v[k.as_str()],
        PathStep::Index(i) => &mut v[*i],
    })
}

const EXTREMES: &[f64] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    1e-320,
    1e150,
    -1e154,
    1e308,
    -1e308,
    f64::MAX,
    f64::MIN,
    4e9,
    1.5,
];

fn mutate(rng: &mut ChaCha8Rng, valid: &Value) -> Vec<u8> {
    let text = valid.to_string().into_bytes();
    let mut v = valid.clone();
    let (mut leaves, mut arrays) = (Vec::new(), Vec::new());
    paths(&v, &mut Vec::new(), &mut leaves, &mut arrays);
    match rng.random_range(0..6) {
        0 => {
            let mut b = text;
            for _ in 0..rng.random_range(1..4) {
                let i = rng.random_range(0..b.len());
                b[i] = rng.random();
            }
            return b;
        }
        1 => {
            let mut b = text;
            b.truncate(rng.random_range(0..b.len()));
            return b;
        }
        2 => {
            // Two leaves or two arrays trade places.
            let pool = if rng.random_bool(0.5) {
                &leaves
            } else {
                &arrays
            };
            let a = &pool[rng.random_range(0..pool.len())];
            let b = &pool[rng.random_range(0..pool.len())];
            let nested = |p: &[PathStep], q: &[PathStep]| {
                p.len() <= q.len() && format!("{p:?}") == format!("{:?}", &q[..p.len()])
            };
            if nested(a, b) || nested(b, a) {
                return text;
            }
            let va = at(&mut v, a).clone();
            let vb = std::mem::replace(at(&mut v, b), va);
            *at(&mut v, a) = vb;
        }
        3 => {
            for _ in 0..rng.random_range(1..4) {
                let p = &leaves[rng.random_range(0..leaves.len())];
                let x = EXTREMES[rng.random_range(0..EXTREMES.len())];
                *at(&mut v, p) = serde_json::json!(x);
            }
        }
        4 => {
            // An array grows, shrinks or empties.
            let p = &arrays[rng.random_range(0..arrays.len())];
            let a = at(&mut v, p).as_array_mut().unwrap();
            match rng.random_range(0..3) {
                0 => {
                    a.pop();
                }
                1 => {
                    let extra = a.last().cloned().unwrap_or(serde_json::json!(1.0));
                    a.push(extra);
                }
                _ => a.clear(),
            }
        }
        _ => {
            // A size field says something else.
            let sizes: Vec<&Vec<PathStep>> = leaves
                .iter()
                .filter(|p| {
                    matches!(p.last(), Some(PathStep::Key(k)) if k.starts_with("n_") || k == "k" || k == "training_rows" || k == "block_rows" || k == "format_version")
                })
                .collect();
            let p = sizes[rng.random_range(0..sizes.len())];
            let n = [0u64, 1, 2, 7, 1000, u32::MAX as u64, u64::MAX][rng.random_range(0..7)];
            *at(&mut v, p) = serde_json::json!(n);
        }
    }
    v.to_string().into_bytes()
}

/// Queries inside the loaded model's own input range.
fn check_predictions(m: &IkModel) -> Result<(), String> {
    let s = m.input_scaler();
    let d_out = m.output_columns().len();
    let mut out = vec![0.0; d_out];
    let mut std = vec![0.0; d_out];
    for t in [0.1, 0.5, 0.9] {
        let q: Vec<f64> = s
            .min
            .iter()
            .zip(&s.max)
            .map(|(lo, hi)| lo + t * (hi - lo))
            .collect();
        if m.predict(&q, &mut out).is_ok() && out.iter().any(|v| !v.is_finite()) {
            return Err(format!("non-finite prediction {out:?} for {q:?}"));
        }
        if let Ok(true) = m.predict_std(&q, &mut std)
            && std.iter().any(|v| !v.is_finite())
        {
            return Err(format!("non-finite spread {std:?} for {q:?}"));
        }
        let batch = RowMatrix::from_vec(1, q.len(), q.clone()).unwrap();
        if let Ok((p, _)) = m.predict_batch(&batch)
            && p.as_slice().iter().any(|v| !v.is_finite())
        {
            return Err(format!("non-finite batch prediction for {q:?}"));
        }
    }
    Ok(())
}

#[test]
fn mutated_model_files_never_panic_and_never_predict_non_finite() {
    let mut loaded = 0;
    let mut cases = 0;
    for (i, (kind, valid)) in valid_models().into_iter().enumerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(16 + i as u64);
        for case in 0..CASES_PER_LEARNER {
            let bytes = mutate(&mut rng, &valid);
            cases += 1;
            let r = catch_unwind(AssertUnwindSafe(|| {
                IkModel::from_json_bytes(&bytes, "fuzz.json").map(|m| check_predictions(&m))
            }));
            match r {
                Err(_) => panic!(
                    "{kind} case {case}: loading or predicting panicked on\n{}",
                    String::from_utf8_lossy(&bytes)
                ),
                Ok(Ok(Err(e))) => panic!(
                    "{kind} case {case}: {e}\n{}",
                    String::from_utf8_lossy(&bytes)
                ),
                Ok(Ok(Ok(()))) => loaded += 1,
                Ok(Err(_)) => {}
            }
        }
    }
    assert!(cases >= 2000);
    // Some mutations are harmless (a swapped pair of equal values, a
    // changed seed): the suite must exercise the prediction path too.
    assert!(loaded > 50, "only {loaded} of {cases} mutated files loaded");
}
