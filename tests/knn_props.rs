//! KNN behaviour: tree == brute force, exact matches, uniform weights, errors,
//! serde round trip and the k sweep.

use proptest::prelude::*;
use tendon_ik::learn::data::DataError;
use tendon_ik::learn::knn::{Knn, KnnError, KnnParams, MAX_K, Weights, sweep_k};
use tendon_ik::learn::{Learner, Novelty, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

fn mat(n_cols: usize, v: Vec<f64>) -> RowMatrix {
    RowMatrix::from_vec(v.len() / n_cols, n_cols, v).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// On random data of 1 to 10 dimensions, with points snapped to a coarse
    /// grid so that ties and duplicates are common, the k-d tree returns
    /// exactly what the linear scan returns.
    #[test]
    fn tree_equals_brute_force(
        dim in 1usize..=10,
        n in 1usize..120,
        k_raw in 1usize..12,
        seed_vals in prop::collection::vec(-4i32..=4, 10 * 120 + 10 * 8),
        uniform in any::<bool>(),
    ) {
        let k = k_raw.min(n);
        let xs: Vec<f64> = seed_vals[..n * dim].iter().map(|v| *v as f64 * 0.5).collect();
        let ys: Vec<f64> = (0..n * 2).map(|i| (i as f64 * 0.37).sin()).collect();
        let w = if uniform { Weights::Uniform } else { Weights::Distance };
        let model = KnnParams::new(k).weights(w).check().unwrap().fit(&mat(dim, xs), &mat(2, ys)).unwrap();
        for q in seed_vals[10 * 120..].chunks(dim).take(8) {
            let q: Vec<f64> = q.iter().map(|v| *v as f64 * 0.6 + 0.1).collect();
            let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
            model.predict_into(&q, &mut a);
            model.predict_brute_into(&q, &mut b);
            prop_assert_eq!(a, b);
        }
    }
}

#[test]
fn exact_match_returns_that_output_and_duplicates_their_mean() {
    let x = mat(2, vec![0., 0., 1., 0., 1., 0., 5., 5.]);
    let y = mat(1, vec![10., 20., 40., 99.]);
    let mut out = [0.0];
    let m = KnnParams::new(3).check().unwrap().fit(&x, &y).unwrap();
    m.predict_into(&[0.0, 0.0], &mut out);
    assert_eq!(out[0], 10.0);
    m.predict_into(&[1.0, 0.0], &mut out);
    assert_eq!(out[0], 30.0, "two exact matches share the weight");
    assert!(out[0].is_finite());
}

#[test]
fn uniform_weights_give_the_plain_mean() {
    let x = mat(1, vec![0., 1., 3., 10.]);
    let y = mat(1, vec![0., 2., 7., 100.]);
    let m = KnnParams::new(3)
        .weights(Weights::Uniform)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    let mut out = [0.0];
    m.predict_into(&[0.9], &mut out);
    assert!((out[0] - 3.0).abs() < 1e-12);
    let d = KnnParams::new(3).check().unwrap().fit(&x, &y).unwrap();
    d.predict_into(&[0.9], &mut out);
    let w = [1.0 / 0.9, 1.0 / 0.1, 1.0 / 2.1];
    let want = (w[1] * 2.0 + w[0] * 0.0 + w[2] * 7.0) / (w[0] + w[1] + w[2]);
    assert!((out[0] - want).abs() < 1e-12);
}

#[test]
fn bad_parameters_and_data_are_refused_with_position() {
    let x = mat(2, vec![0., 0., 1., 1., 2., 2.]);
    let y = mat(1, vec![0., 1., 2.]);
    assert_eq!(
        KnnParams::new(0)
            .check()
            .and_then(|p| p.fit(&x, &y))
            .unwrap_err(),
        KnnError::ZeroK
    );
    assert_eq!(
        KnnParams::new(4)
            .check()
            .and_then(|p| p.fit(&x, &y))
            .unwrap_err(),
        KnnError::TooFewRows { k: 4, n_rows: 3 }
    );
    assert!(matches!(
        KnnParams::new(MAX_K + 1).check(),
        Err(KnnError::KTooLarge { .. })
    ));
    let mut bad = x.clone();
    bad.set(2, 1, f64::INFINITY);
    let err = KnnParams::new(1)
        .check()
        .and_then(|p| p.fit(&bad, &y))
        .unwrap_err();
    assert!(matches!(
        err,
        KnnError::Data(DataError::NonFinite {
            what: "inputs",
            row: 2,
            column: 1,
            ..
        })
    ));
    assert!(err.to_string().contains("row 3, column 1"));
    let mut bad_y = y.clone();
    bad_y.set(1, 0, f64::NAN);
    assert!(matches!(
        KnnParams::new(1)
            .check()
            .and_then(|p| p.fit(&x, &bad_y))
            .unwrap_err(),
        KnnError::Data(DataError::NonFinite {
            what: "outputs",
            row: 1,
            column: 0,
            ..
        })
    ));
    assert!(matches!(
        KnnParams::new(1)
            .check()
            .and_then(|p| p.fit(&x, &mat(1, vec![0., 1.])))
            .unwrap_err(),
        KnnError::Data(DataError::RowMismatch {
            inputs: 3,
            outputs: 2
        })
    ));
    let m = KnnParams::new(1).check().unwrap().fit(&x, &y).unwrap();
    assert!(matches!(
        m.try_predict_batch(&mat(3, vec![0., 0., 0.])).unwrap_err(),
        KnnError::Data(DataError::WidthMismatch {
            expected: 2,
            found: 3,
            ..
        })
    ));
    assert!(matches!(
        m.try_predict_batch(&mat(2, vec![0., f64::NAN]))
            .unwrap_err(),
        KnnError::Data(DataError::NonFinite {
            what: "queries",
            row: 0,
            column: 1,
            ..
        })
    ));
}

#[test]
fn novelty_is_the_nearest_input_distance() {
    let x = mat(3, vec![0., 0., 0., 10., 0., 0.]);
    let m = KnnParams::new(1)
        .check()
        .unwrap()
        .fit(&x, &mat(1, vec![0., 1.]))
        .unwrap();
    assert_eq!(m.novelty(&[0., 3., 4.]), Novelty::NearestInputDistance(5.0));
}

#[test]
fn serde_round_trip_predicts_the_same_and_refuses_corruption() {
    let x = mat(
        3,
        (0..90).map(|i| ((i * 7919) % 101) as f64 / 10.0).collect(),
    );
    let y = mat(2, (0..60).map(|i| (i as f64).cos()).collect());
    let m = KnnParams::new(2).check().unwrap().fit(&x, &y).unwrap();
    let json = serde_json::to_string(&m).unwrap();
    let back: Knn = serde_json::from_str(&json).unwrap();
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    for q in [[1.0, 2.0, 3.0], [5.5, 0.1, 9.0]] {
        m.predict_into(&q, &mut a);
        back.predict_into(&q, &mut b);
        assert_eq!(a, b);
    }
    let corrupt = json.replacen("\"k\":2", "\"k\":0", 1);
    assert_ne!(corrupt, json);
    let err = serde_json::from_str::<Knn>(&corrupt).unwrap_err();
    assert!(err.to_string().contains("k = 0"), "{err}");
}

#[test]
fn sweep_k_scores_each_k_like_a_separate_fit() {
    let f = |x: f64| (3.0 * x).sin();
    let xs: Vec<f64> = (0..200).map(|i| i as f64 / 100.0 - 1.0).collect();
    let vx: Vec<f64> = (0..50).map(|i| i as f64 / 25.0 - 0.99).collect();
    let (tx, ty) = (
        mat(1, xs.clone()),
        mat(1, xs.iter().map(|x| f(*x)).collect()),
    );
    let (qx, qy) = (
        mat(1, vx.clone()),
        mat(1, vx.iter().map(|x| f(*x)).collect()),
    );
    let scores = sweep_k(&tx, &ty, &qx, &qy, &[1, 2, 8, 40], Weights::Distance).unwrap();
    assert_eq!(
        scores.iter().map(|s| s.k).collect::<Vec<_>>(),
        vec![1, 2, 8, 40]
    );
    for s in &scores {
        let m = KnnParams::new(s.k).check().unwrap().fit(&tx, &ty).unwrap();
        let p = m.predict_batch(&qx);
        let mse: f64 = (0..50)
            .map(|i| (p.get(i, 0) - qy.get(i, 0)).powi(2))
            .sum::<f64>()
            / 50.0;
        assert!((s.rmse_per_output[0] - mse.sqrt()).abs() < 1e-12);
        assert_eq!(s.mean_rmse, s.rmse_per_output[0]);
    }
    // Averaging 40 neighbours over a sine blurs it: worse than 2.
    assert!(scores[3].mean_rmse > scores[1].mean_rmse);
    assert!(sweep_k(&tx, &ty, &qx, &qy, &[0], Weights::Distance).is_err());
}

/// A batch of several rayon blocks (1,000 rows, not a multiple of the block)
/// gives, row for row, the bits of single queries.
#[test]
fn a_parallel_batch_gives_the_bits_of_single_queries() {
    let xs: Vec<f64> = (0..3 * 700).map(|i| (i as f64 * 0.731).sin()).collect();
    let ys: Vec<f64> = (0..2 * 700).map(|i| (i as f64 * 0.377).cos()).collect();
    let model = KnnParams::new(3)
        .check()
        .unwrap()
        .fit(&mat(3, xs), &mat(2, ys))
        .unwrap();
    let q = mat(3, (0..3 * 1000).map(|i| (i as f64 * 0.517).cos()).collect());
    let batch = model.predict_batch(&q);
    assert_eq!((batch.n_rows(), batch.n_cols()), (1000, 2));
    let mut one = [0.0; 2];
    for r in 0..q.n_rows() {
        model.predict_into(q.row(r), &mut one);
        assert_eq!(batch.row(r), &one[..], "row {r}");
    }
}
