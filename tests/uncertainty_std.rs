//! The predictive standard deviation of every learner: KNN's weighted spread
//! of the neighbours against a hand computation, the ELM ensemble against its
//! members fitted one by one, and the model's figure in the outputs' units.

use tendon_ik::learn::elm::{Activation, Elm, ElmError, ElmParams};
use tendon_ik::learn::gmr::GmrParams;
use tendon_ik::learn::knn::{KnnParams, Weights};
use tendon_ik::learn::model::{Hyperparameters, IkModel, ModelError};
use tendon_ik::learn::{Learner, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

mod common;
use common::golden_scatter;

/// Inputs 0, 1, 2, 4 on a line; two outputs per row.
fn line_data() -> (RowMatrix, RowMatrix) {
    let x = RowMatrix::from_vec(4, 1, vec![0.0, 1.0, 2.0, 4.0]).unwrap();
    let y = RowMatrix::from_vec(4, 2, vec![0.0, 10.0, 2.0, 10.0, 6.0, 13.0, 100.0, 0.0]).unwrap();
    (x, y)
}

#[test]
fn knn_std_is_the_weighted_spread_of_the_neighbours_by_hand() {
    let (x, y) = line_data();
    let knn = KnnParams::new(3).check().unwrap().fit(&x, &y).unwrap();
    // Query 0.5: rows 0 and 1 at 0.5 (weight 2 each), row 2 at 1.5 (2/3).
    // Means 12/7 and 73/7; variances 192/49 and 54/49 (exact fractions).
    let (mut mean, mut var) = ([0.0; 2], [0.0; 2]);
    knn.predict_into(&[0.5], &mut mean);
    assert!(knn.predict_variance_into(&[0.5], &mut var));
    for (got, want) in mean.iter().zip([12.0 / 7.0, 73.0 / 7.0]) {
        assert!((got - want).abs() < 1e-12, "{mean:?}");
    }
    for (got, want) in var.iter().zip([192.0 / 49.0, 54.0 / 49.0]) {
        assert!((got - want).abs() < 1e-12, "{var:?}");
    }
    // Uniform weights, k = 2, query 3.5: rows 3 and 2, outputs (100, 0) and
    // (6, 13): variances 47^2 and 6.5^2.
    let uniform = KnnParams::new(2)
        .weights(Weights::Uniform)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    assert!(uniform.predict_variance_into(&[3.5], &mut var));
    assert_eq!(var, [2209.0, 42.25]);
    // On a training input the prediction is that row's output: no spread.
    assert!(knn.predict_variance_into(&[2.0], &mut var));
    assert_eq!(var, [0.0, 0.0]);
}

#[test]
fn knn_std_through_the_tree_equals_the_brute_force_scan() {
    let n = 500;
    let (x, y) = golden_scatter(n);
    for k in [1, 4, 17] {
        let m = KnnParams::new(k).check().unwrap().fit(&x, &y).unwrap();
        for i in 0..50 {
            let t = i as f64 * 0.37;
            let q = [t.sin(), (1.1 * t).cos(), 0.3 * t.sin()];
            let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
            assert!(m.predict_variance_into(&q, &mut a));
            m.predict_variance_brute_into(&q, &mut b);
            assert_eq!(a, b, "k = {k}, query {q:?}");
            assert!(a.iter().all(|v| *v >= 0.0));
            if k == 1 {
                assert_eq!(a, [0.0, 0.0], "one neighbour has no spread");
            }
        }
    }
}

/// 3 -> 2 training data spread evenly over [-1, 1]^3 (the R3 sequence).
fn grid(n: usize) -> (RowMatrix, RowMatrix) {
    let alpha = [0.819_172_513_4, 0.671_043_606_7, 0.549_700_477_9];
    let x: Vec<f64> = (0..n)
        .flat_map(|r| alpha.map(|a| (0.5 + r as f64 * a).fract() * 2.0 - 1.0))
        .collect();
    let x = RowMatrix::from_vec(n, 3, x).unwrap();
    let y: Vec<f64> = x
        .rows()
        .flat_map(|r| [(2.0 * r[0]).sin() * r[1], r[2] * r[2] - r[0]])
        .collect();
    (x, RowMatrix::from_vec(n, 2, y).unwrap())
}

fn elm(params: ElmParams, x: &RowMatrix, y: &RowMatrix) -> Elm {
    params.check().unwrap().fit(x, y).unwrap()
}

#[test]
fn an_elm_ensemble_of_one_is_todays_elm_bit_for_bit() {
    let (x, y) = grid(400);
    let plain = elm(ElmParams::new(25).seed(3), &x, &y);
    let one = elm(ElmParams::new(25).seed(3).ensemble(1), &x, &y);
    assert_eq!(plain.output_weights(), one.output_weights());
    assert_eq!(plain.predict_batch(&x), one.predict_batch(&x));
    assert_eq!(
        serde_json::to_string(&plain).unwrap(),
        serde_json::to_string(&one).unwrap()
    );
    let text = serde_json::to_string(&one).unwrap();
    assert!(
        !text.contains("ensemble") && !text.contains("members"),
        "{text}"
    );
    let mut var = [7.0; 2];
    assert!(!one.predict_variance_into(&[0.1, 0.2, 0.3], &mut var));
    assert_eq!(var, [7.0; 2], "a single ELM has no spread to write");
}

#[test]
fn an_ensemble_predicts_the_mean_and_the_spread_of_its_seeds() {
    let (x, y) = grid(400);
    let ens = elm(ElmParams::new(25).seed(3).ensemble(3), &x, &y);
    assert_eq!(ens.params().ensemble(), 3);
    let members: Vec<Elm> = (3..6)
        .map(|s| elm(ElmParams::new(25).seed(s), &x, &y))
        .collect();
    // Member 0 is the plain ELM of the same seed.
    assert_eq!(ens.output_weights(), members[0].output_weights());
    let (mut p, mut v) = ([0.0; 2], [0.0; 2]);
    for q in x.rows().take(40).chain([[1.5, -2.0, 0.3].as_slice()]) {
        ens.predict_into(q, &mut p);
        assert!(ens.predict_variance_into(q, &mut v));
        let each: Vec<[f64; 2]> = members
            .iter()
            .map(|m| {
                let mut o = [0.0; 2];
                m.predict_into(q, &mut o);
                o
            })
            .collect();
        for j in 0..2 {
            // The same sum in the same order: the same bits.
            let mean = (each[0][j] + each[1][j] + each[2][j]) / 3.0;
            assert_eq!(p[j], mean, "output {j}");
            let var = each.iter().map(|o| (o[j] - mean).powi(2)).sum::<f64>() / 3.0;
            // Two ways of summing: equal up to rounding in the deviations.
            let tol = 1e-14 * (mean.abs() + 1.0) * var.sqrt();
            assert!((v[j] - var).abs() <= tol, "{} vs {var}", v[j]);
            assert!(v[j] > 0.0, "different seeds disagree somewhere");
        }
    }
    // The batch gives the bits of the single queries.
    let batch = ens.predict_batch(&x);
    for (i, q) in x.rows().enumerate() {
        ens.predict_into(q, &mut p);
        assert_eq!(batch.row(i), &p[..]);
    }
}

#[test]
fn members_that_coincide_have_no_spread() {
    let (x, y) = grid(300);
    let a = elm(ElmParams::new(20).seed(9), &x, &y);
    let same = Elm::from_members(vec![a.clone(), a.clone(), a.clone()]).unwrap();
    assert_eq!(same.params().ensemble(), 3);
    let (mut p, mut pa, mut v) = ([0.0; 2], [0.0; 2], [1.0; 2]);
    for q in x.rows().take(50) {
        assert!(same.predict_variance_into(q, &mut v));
        assert_eq!(v, [0.0, 0.0]);
        same.predict_into(q, &mut p);
        a.predict_into(q, &mut pa);
        for j in 0..2 {
            assert!((p[j] - pa[j]).abs() <= 1e-15 * pa[j].abs().max(1.0));
        }
    }
    let b = elm(ElmParams::new(21).seed(9), &x, &y);
    assert!(matches!(
        Elm::from_members(vec![a.clone(), b]),
        Err(ElmError::Shape { .. })
    ));
    // A member of another activation would be read back with the first's.
    let tanh = elm(
        ElmParams::new(20).seed(9).activation(Activation::Tanh),
        &x,
        &y,
    );
    assert!(matches!(
        Elm::from_members(vec![a.clone(), tanh]),
        Err(ElmError::Shape {
            what: "members' activation",
            ..
        })
    ));
    assert_eq!(
        Elm::from_members(vec![]).unwrap_err(),
        ElmError::BadEnsemble(0)
    );
    assert_eq!(
        ElmParams::new(5).ensemble(0).check().unwrap_err(),
        ElmError::BadEnsemble(0)
    );
}

#[test]
fn an_ensemble_file_round_trips_and_a_missing_member_is_refused() {
    let (x, y) = grid(300);
    let ens = elm(ElmParams::new(20).seed(4).ensemble(3), &x, &y);
    let text = serde_json::to_string(&ens).unwrap();
    let back: Elm = serde_json::from_str(&text).unwrap();
    assert_eq!(back.predict_batch(&x), ens.predict_batch(&x));
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    assert!(ens.predict_variance_into(x.row(3), &mut a));
    assert!(back.predict_variance_into(x.row(3), &mut b));
    assert_eq!(a, b);
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["params"]["ensemble"], 3);
    v["members"].as_array_mut().unwrap().pop();
    let e = serde_json::from_value::<Elm>(v).unwrap_err().to_string();
    assert!(e.contains("members"), "{e}");
}

fn names(p: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{p}{i}")).collect()
}

#[test]
fn the_models_std_is_in_the_outputs_own_units() {
    // Outputs in raw units far from [-1, 1]: the spread must come back in them.
    let (x, y) = line_data();
    let y = RowMatrix::from_vec(
        4,
        2,
        y.as_slice().iter().map(|v| 1000.0 + 3.0 * v).collect(),
    )
    .unwrap();
    let x =
        RowMatrix::from_vec(4, 1, x.as_slice().iter().map(|v| 50.0 + 10.0 * v).collect()).unwrap();
    let m = IkModel::fit(
        &Hyperparameters::Knn(KnnParams::new(3)),
        &x,
        &y,
        &names("x", 1),
        &names("y", 2),
    )
    .unwrap();
    let mut std = [0.0; 2];
    assert!(m.predict_std(&[55.0], &mut std).unwrap());
    // The hand computation above, times the outputs' factor 3.
    for (got, want) in std.iter().zip([192.0f64 / 49.0, 54.0 / 49.0]) {
        let want = 3.0 * want.sqrt();
        assert!((got - want).abs() < 1e-9 * want, "{std:?}");
    }
}

#[test]
fn every_learner_but_a_single_elm_has_a_std() {
    let (x, y) = grid(400);
    for (hyper, has) in [
        (Hyperparameters::Gmr(GmrParams::new(4).seed(1)), true),
        (Hyperparameters::Knn(KnnParams::new(5)), true),
        (Hyperparameters::Elm(ElmParams::new(20).ensemble(4)), true),
        (Hyperparameters::Elm(ElmParams::new(20)), false),
    ] {
        let m = IkModel::fit(&hyper, &x, &y, &names("x", 3), &names("y", 2)).unwrap();
        // Between the training rows (on one, KNN's spread is 0).
        let q = RowMatrix::from_vec(
            x.n_rows(),
            3,
            x.as_slice().iter().map(|v| 0.97 * v + 0.01).collect(),
        )
        .unwrap();
        let mut std = [0.0; 2];
        assert_eq!(m.predict_std(q.row(7), &mut std).unwrap(), has, "{hyper:?}");
        let batch = m.predict_std_batch(&q).unwrap();
        assert_eq!(batch.is_some(), has);
        if let Some(b) = batch {
            assert!(b.as_slice().iter().all(|s| s.is_finite() && *s >= 0.0));
            assert!(b.as_slice().iter().any(|s| *s > 0.0), "{hyper:?}");
            assert_eq!(b.row(7), &std[..]);
        }
        assert!(matches!(
            m.predict_std(&[f64::NAN, 0.0, 0.0], &mut std),
            Err(ModelError::NonFiniteQuery { .. })
        ));
    }
}
