//! The calibrated novelty: one score on one scale for every learner, 0 on
//! a training point and 1 far away, monotone outward, the same after a save
//! and a load, and model files written before it still loading.

use std::path::Path;

use tendon_ik::dataset::io::read_csv;
use tendon_ik::learn::elm::ElmParams;
use tendon_ik::learn::gmr::GmrParams;
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::model::{Hyperparameters, IkModel};
use tendon_ik::matrix::RowMatrix;

/// 3 -> 2 data in raw units (the scaling to [-1, 1] is part of what is tested).
/// Uniform in [0, 1), the `i`-th of a fixed pseudo-random stream (SplitMix64).
fn uniform(i: u64) -> f64 {
    let mut z = i.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Independent rows, uniform over a box: row `r` is the same for every `n`.
fn data(n: usize) -> (RowMatrix, RowMatrix) {
    let x: Vec<f64> = (0..n as u64)
        .flat_map(|r| {
            let u = [0, 1, 2].map(|j| uniform(3 * r + j));
            [20.0 + 50.0 * u[0], -40.0 + 80.0 * u[1], 10.0 * u[2]]
        })
        .collect();
    let x = RowMatrix::from_vec(n, 3, x).unwrap();
    let y: Vec<f64> = x
        .rows()
        .flat_map(|r| {
            [
                r[1] * 1.5 + 0.01 * r[0] * r[0],
                r[2] * 3.0 - 0.02 * r[1] * r[1],
            ]
        })
        .collect();
    (x, RowMatrix::from_vec(n, 2, y).unwrap())
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// `h` fitted on the tip columns to the two servo commands.
fn fit(h: &Hyperparameters, x: &RowMatrix, y: &RowMatrix) -> IkModel {
    IkModel::fit(
        h,
        x,
        y,
        &names(&["x_mm", "y_mm", "z_mm"]),
        &names(&["right", "left"]),
    )
    .unwrap()
}

fn models(x: &RowMatrix, y: &RowMatrix) -> Vec<IkModel> {
    [
        Hyperparameters::Gmr(GmrParams::new(4).seed(2)),
        Hyperparameters::Knn(KnnParams::new(3)),
        Hyperparameters::Elm(ElmParams::new(20).seed(2)),
        Hyperparameters::Elm(ElmParams::new(20).seed(2).ensemble(3)),
    ]
    .iter()
    .map(|h| fit(h, x, y))
    .collect()
}

/// The definition, by brute force in the scaled inputs: the fraction of
/// training points whose nearest other training point is closer than the
/// query's nearest training point.
fn brute_score(m: &IkModel, x: &RowMatrix, q: &[f64]) -> f64 {
    let s = m.input_scaler();
    let xs = s.transform(x);
    let mut qs = vec![0.0; q.len()];
    s.transform_into(q, &mut qs);
    let d = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum::<f64>();
    let dq = xs.rows().map(|r| d(r, &qs)).fold(f64::INFINITY, f64::min);
    let below = (0..xs.n_rows())
        .filter(|&i| {
            let loo = (0..xs.n_rows())
                .filter(|&j| j != i)
                .map(|j| d(xs.row(i), xs.row(j)))
                .fold(f64::INFINITY, f64::min);
            loo.sqrt() < dq.sqrt()
        })
        .count();
    below as f64 / xs.n_rows() as f64
}

#[test]
fn the_score_is_its_definition_and_the_same_for_every_learner() {
    let (x, y) = data(500);
    let ms = models(&x, &y);
    for i in 0..30 {
        let t = i as f64 * 0.41;
        let q = [
            45.0 + 30.0 * t.sin(),
            50.0 * (0.7 * t).cos(),
            5.0 + 8.0 * t.cos(),
        ];
        let want = brute_score(&ms[0], &x, &q);
        for m in &ms {
            let got = m.novelty_score(&q).unwrap().expect("calibrated");
            assert_eq!(got, want, "{} at {q:?}", m.kind());
        }
    }
}

#[test]
fn a_training_point_scores_0_a_far_query_1_and_outward_is_monotone() {
    let (x, y) = data(500);
    for m in models(&x, &y) {
        for i in [0, 17, 499] {
            assert_eq!(
                m.novelty_score(x.row(i)).unwrap(),
                Some(0.0),
                "{}",
                m.kind()
            );
        }
        let mut out = [0.0; 2];
        let info = m.predict(&[1e4, -1e4, 1e4], &mut out).unwrap();
        assert_eq!(info.novelty_score, Some(1.0), "{}", m.kind());
        // Along a ray leaving the data from its largest x_mm outward, every
        // training point only recedes: the score never falls, and ends at 1.
        let i_max = (0..x.n_rows())
            .max_by(|&a, &b| x.get(a, 0).total_cmp(&x.get(b, 0)))
            .unwrap();
        let start = x.row(i_max).to_vec();
        let mut last = -1.0;
        for s in 0..200 {
            let q = [start[0] + 0.25 * s as f64, start[1], start[2]];
            let score = m.novelty_score(&q).unwrap().unwrap();
            assert!(
                score >= last,
                "{}: {score} after {last} at step {s}",
                m.kind()
            );
            last = score;
        }
        assert_eq!(last, 1.0, "{}: 50 mm beyond the data", m.kind());
        // A query drawn as the training rows were is, by symmetry, as far
        // from them as a training row is from the others: its score is
        // uniform, so a tenth of such queries score above 0.9.
        let (fresh, _) = data(1000);
        let scores: Vec<f64> = (500..1000)
            .map(|i| m.novelty_score(fresh.row(i)).unwrap().unwrap())
            .collect();
        let mean = scores.iter().sum::<f64>() / scores.len() as f64;
        assert!(
            (0.4..0.6).contains(&mean),
            "{}: mean score {mean}",
            m.kind()
        );
        let above = scores.iter().filter(|s| **s > 0.9).count() as f64 / 500.0;
        assert!(
            (0.05..0.15).contains(&above),
            "{}: {above} above 0.9",
            m.kind()
        );
    }
}

#[test]
fn saved_and_loaded_models_score_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = data(400);
    for m in models(&x, &y) {
        let p = dir.path().join(format!("{}.json", m.kind()));
        m.save(&p).unwrap();
        let back = IkModel::load(&p).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
        let cal = &v["novelty_calibration"];
        assert_eq!(cal["loo_distances"].as_array().unwrap().len(), 400);
        // Only GMR, which does not keep its training inputs, stores them here.
        assert_eq!(cal.get("inputs").is_some(), m.kind() == "gmr", "{cal}");
        for i in 0..40 {
            let t = i as f64 * 0.29;
            let q = [
                45.0 + 40.0 * t.sin(),
                60.0 * t.cos(),
                5.0 + 9.0 * (2.0 * t).sin(),
            ];
            let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
            let (ia, ib) = (
                m.predict(&q, &mut a).unwrap(),
                back.predict(&q, &mut b).unwrap(),
            );
            assert_eq!((a, ia), (b, ib), "{}", m.kind());
            let (mut sa, mut sb) = ([0.0; 2], [0.0; 2]);
            assert_eq!(
                m.predict_std(&q, &mut sa).unwrap(),
                back.predict_std(&q, &mut sb).unwrap()
            );
            assert_eq!(sa, sb, "{}", m.kind());
        }
    }
}

#[test]
fn a_corrupt_calibration_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = data(100);
    let m = &models(&x, &y)[1];
    let p = dir.path().join("knn.json");
    m.save(&p).unwrap();
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    v["novelty_calibration"]["loo_distances"][0] = serde_json::json!(99.0);
    std::fs::write(&p, serde_json::to_vec(&v).unwrap()).unwrap();
    let e = IkModel::load(&p).unwrap_err();
    let chain = format!("{e}: {}", std::error::Error::source(&e).unwrap());
    assert!(
        chain.contains("novelty_calibration") && chain.contains("loo_distances value 2"),
        "{chain}"
    );
}

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/models")
        .join(name)
}

/// Files written before calibrated novelty and ensembles load, predict what
/// they predicted then, and keep their learner's part of the file as it was.
#[test]
fn model_files_written_before_still_load_and_predict_the_same() {
    let queries = read_csv(&fixture("queries.csv")).unwrap();
    let x = queries.select(&names(&["x_mm", "y_mm", "z_mm"])).unwrap();
    for kind in ["gmr", "knn", "elm"] {
        let file = fixture(&format!("{kind}_v1.json"));
        let m = IkModel::load(&file).unwrap();
        let old = read_csv(&fixture(&format!("pred_{kind}_v1.csv"))).unwrap();
        let want = old.select(&names(&["right", "left"])).unwrap();
        let (got, _) = m.predict_batch(&x).unwrap();
        assert_eq!(got, want, "{kind}");
        if kind == "gmr" {
            let std = m.predict_std_batch(&x).unwrap().unwrap();
            assert_eq!(std, old.select(&names(&["right_std", "left_std"])).unwrap());
            // No training inputs to calibrate on: not calibrated, said so.
            assert!(m.novelty_calibration().is_none());
            assert_eq!(m.novelty_score(x.row(0)).unwrap(), None);
        } else {
            // Calibrated on load from the inputs the learner keeps.
            assert_eq!(m.novelty_calibration().unwrap().loo_distances().len(), 180);
            assert!(m.novelty_score(x.row(0)).unwrap().is_some());
        }
        // Enum values are written as the CLI spells them since these files
        // were made; the old spelling loads, and only it changes.
        let mut text = String::from_utf8(std::fs::read(&file).unwrap()).unwrap();
        for (old, new) in [
            ("\"Distance\"", "\"distance\""),
            ("\"Uniform\"", "\"uniform\""),
            ("\"Sigmoid\"", "\"sigmoid\""),
            ("\"Tanh\"", "\"tanh\""),
            ("\"Rbf\"", "\"rbf\""),
        ] {
            text = text.replace(old, new);
        }
        let before: serde_json::Value = serde_json::from_str(&text).unwrap();
        let after = serde_json::to_value(&m).unwrap();
        for field in ["hyperparameters", "fitted", "input_scaler", "output_scaler"] {
            assert_eq!(before[field], after[field], "{kind}: {field}");
        }
    }
}

/// A KNN, LWR or ELM model's calibration searches the learner's own index
/// (the ELM's novelty tree; one index per model, fitted or loaded), and its
/// distances and scores are bit for bit those of a calibration with an
/// index of its own.
#[test]
fn knn_lwr_and_elm_calibrations_share_the_learners_index_with_the_same_bits() {
    use tendon_ik::learn::lwr::LwrParams;
    use tendon_ik::learn::model::Fitted;
    use tendon_ik::learn::novelty::NoveltyCalibration;
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = data(300);
    for h in [
        Hyperparameters::Knn(KnnParams::new(3)),
        Hyperparameters::Lwr(LwrParams::new(12)),
        Hyperparameters::Elm(ElmParams::new(20)),
    ] {
        let m = fit(&h, &x, &y);
        let p = dir.path().join(format!("{}.json", m.kind()));
        m.save(&p).unwrap();
        let back = IkModel::load(&p).unwrap();
        let separate = NoveltyCalibration::fit(&m.input_scaler().transform(&x)).unwrap();
        let bits = |v: &[f64]| v.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        for model in [&m, &back] {
            let learner = match model.fitted() {
                Fitted::Knn(k) => k.index(),
                Fitted::Lwr(l) => l.index(),
                Fitted::Elm(e) => e.index().expect("the ELM's novelty tree"),
                _ => unreachable!("a KNN, LWR or ELM model"),
            };
            let cal = model.novelty_calibration().expect("calibrated");
            assert!(cal.index().shares_arrays_with(learner), "{}", m.kind());
            assert!(!separate.index().shares_arrays_with(learner));
            assert_eq!(bits(cal.loo_distances()), bits(separate.loo_distances()));
            for i in 0..40 {
                let t = i as f64 * 0.37;
                let q = [45.0 + 40.0 * t.sin(), 60.0 * t.cos(), 5.0 + 9.0 * t.sin()];
                let mut qs = [0.0; 3];
                model.input_scaler().transform_into(&q, &mut qs);
                let got = model.novelty_score(&q).unwrap().unwrap();
                assert_eq!(got.to_bits(), separate.score(&qs).to_bits(), "{q:?}");
            }
        }
    }
}
