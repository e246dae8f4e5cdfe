//! Selection by the tip reached (`--score tip`): on a redundant inverse the
//! error of the predicted commands and the error of the tip they reach
//! disagree, and scored by the tip the search picks the candidate whose
//! commands reach the tip.
//!
//! The synthetic robot: two commands `q` and one tip coordinate `r = |q|^2`,
//! the commands of a row anywhere on the circle of radius `sqrt(r)`. Every
//! command on that circle reaches the tip; their mean, the command of least
//! squared error for that tip, is the centre, which reaches `r = 0`. So the
//! commands' error rewards averaging many neighbours (a large k) and the
//! tip rewards one neighbour's command.

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tendon_ik::learn::model::IkModel;
use tendon_ik::learn::select::{
    ModelKind, Score, Search, Sweep, Validation, ValidationSplit, search,
};
use tendon_ik::matrix::RowMatrix;

mod common;

/// `n` rows of the ring robot: tip `r` in [1, 4], commands on its circle at
/// a random angle.
fn ring(n: usize, seed: u64) -> (RowMatrix, RowMatrix) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tip = RowMatrix::zeros(n, 1);
    let mut q = RowMatrix::zeros(n, 2);
    for i in 0..n {
        let rho: f64 = rng.random_range(1.0..2.0);
        let theta: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        q.set(i, 0, rho * theta.cos());
        q.set(i, 1, rho * theta.sin());
        tip.set(i, 0, rho * rho);
    }
    (tip, q)
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

fn knn_search(score: Score) -> Sweep {
    let (tip, q) = ring(600, 11);
    let (ic, oc) = (names(&["r"]), names(&["q1", "q2"]));
    let splits = ValidationSplit::folds(&tip, &q, 5, Validation::Blocked, 2);
    let data: Vec<_> = splits.iter().map(|s| s.data(&ic, &oc)).collect();
    let mut plan = Search::wide(ModelKind::Knn, 1);
    plan.score = score;
    search(ModelKind::Knn, &plan, &data, &|| {}).unwrap()
}

/// RMS error of the true tip the model's commands reach, on fresh queries.
fn true_tip_error(sweep: &Sweep) -> f64 {
    let (tip, q) = ring(600, 11);
    let model = IkModel::fit(
        &sweep.hyperparameters,
        &tip,
        &q,
        &names(&["r"]),
        &names(&["q1", "q2"]),
    )
    .unwrap();
    let (queries, _) = ring(300, 12);
    let (commands, _) = model.predict_batch(&queries).unwrap();
    let se: f64 = (0..queries.n_rows())
        .map(|i| {
            let reached = commands.get(i, 0).powi(2) + commands.get(i, 1).powi(2);
            (reached - queries.get(i, 0)).powi(2)
        })
        .sum();
    (se / queries.n_rows() as f64).sqrt()
}

#[test]
fn scored_by_the_tip_the_search_picks_the_k_whose_commands_reach_it() {
    let by_outputs = knn_search(Score::Outputs);
    let by_tip = knn_search(Score::Tip);
    assert_eq!(by_outputs.score, Score::Outputs);
    assert_eq!(by_tip.score, Score::Tip);
    assert!(
        by_outputs
            .points
            .iter()
            .all(|p| p.validation_tip_accuracy_pct.is_none())
    );
    assert!(by_tip.points.iter().all(|p| {
        p.validation_tip_accuracy_pct
            .as_ref()
            .is_some_and(|t| t.len() == 1 && t[0].is_finite())
    }));
    // The two criteria disagree: the commands' error wants many neighbours.
    assert!(
        by_outputs.best >= 16,
        "scored by the commands chose k = {}",
        by_outputs.best
    );
    assert!(
        by_tip.best <= 4,
        "scored by the tip chose k = {}",
        by_tip.best
    );
    // And the tip's choice is the one that reaches the tip, by the true
    // forward map rather than the judge.
    let (e_outputs, e_tip) = (true_tip_error(&by_outputs), true_tip_error(&by_tip));
    assert!(
        e_tip < 0.25 * e_outputs,
        "true tip RMSE: scored by the tip {e_tip:.3}, by the commands {e_outputs:.3}"
    );
}

#[test]
fn every_learner_can_be_scored_by_the_tip() {
    let (tip, q) = ring(300, 5);
    let (ic, oc) = (names(&["r"]), names(&["q1", "q2"]));
    let splits = ValidationSplit::folds(&tip, &q, 3, Validation::Blocked, 2);
    let data: Vec<_> = splits.iter().map(|s| s.data(&ic, &oc)).collect();
    for (kind, values) in [
        (ModelKind::Gmr, vec![1, 2, 3]),
        (ModelKind::Elm, vec![5, 10]),
        (ModelKind::Lwr, vec![4, 8]),
    ] {
        let mut plan = Search::fixed(&values, 1, 3);
        plan.score = Score::Tip;
        if kind == ModelKind::Gmr {
            plan.reg_covar = vec![1e-6, 1e-2];
        }
        let s = search(kind, &plan, &data, &|| {}).unwrap();
        assert!(s.criterion.contains("tip"), "{kind:?}: {}", s.criterion);
        assert!(
            s.points
                .iter()
                .all(|p| p.validation_tip_accuracy_pct.is_some()),
            "{kind:?}"
        );
        if kind == ModelKind::Gmr {
            assert!(
                s.reg_covar_curve
                    .iter()
                    .all(|p| p.validation_tip_accuracy_pct.is_some())
            );
        }
    }
}

fn write_ring(dir: &Path) -> std::path::PathBuf {
    let (tip, q) = ring(400, 11);
    let mut text = String::from("r,q1,q2\n");
    for i in 0..tip.n_rows() {
        text += &format!("{},{},{}\n", tip.get(i, 0), q.get(i, 0), q.get(i, 1));
    }
    common::write(dir, "ring.csv", &text)
}

#[test]
fn train_and_select_take_score_tip_and_report_it() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let data = write_ring(dir);
    let io = [
        "--model",
        "knn",
        "--inputs",
        "r",
        "--outputs",
        "q1,q2",
        "--json",
    ];
    let mut args = io.to_vec();
    args.extend(["--score", "tip"]);
    let tip = common::success_json(&mut common::train_cmd(&data, &dir.join("t.json"), &args));
    let outputs = common::success_json(&mut common::train_cmd(&data, &dir.join("o.json"), &io));
    let sweep = |v: &serde_json::Value| v["selected"]["sweep"].clone();
    assert_eq!(sweep(&tip)["score"], "tip");
    assert_eq!(sweep(&outputs)["score"], "outputs");
    let k = |v: &serde_json::Value| v["hyperparameters"]["k"].as_u64().unwrap();
    assert!(
        k(&tip) < k(&outputs),
        "tip k {} outputs k {}",
        k(&tip),
        k(&outputs)
    );
    // `select` makes the same choice with the same flags.
    let sel = common::success_json(&mut common::select_cmd(&data, &dir.join("s.svg"), &args));
    assert_eq!(sel["sweep"]["best"].as_u64().unwrap(), k(&tip));
    // An unknown score is refused by name.
    common::train_cmd(&data, &dir.join("x.json"), &["--score", "tendons"])
        .assert()
        .failure()
        .stderr(predicates::str::contains("tendons"));
}
