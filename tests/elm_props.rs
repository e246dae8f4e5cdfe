//! ELM: output weights against an independent least-squares solve, seeds,
//! streaming equivalence, activations, errors, serde and the hidden-size sweep.

use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tendon_ik::learn::data::DataError;
use tendon_ik::learn::elm::{Activation, Elm, ElmError, ElmParams, sweep_hidden};
use tendon_ik::learn::{Learner, Novelty, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

/// `n x 3` inputs uniform in [-1, 1] and `n x 2` outputs of a nonlinear map
/// (the shape of the paper's tip -> commands problem).
fn data(n: usize, seed: u64) -> (RowMatrix, RowMatrix) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f64> = (0..3 * n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let x = RowMatrix::from_vec(n, 3, x).unwrap();
    let mut y = RowMatrix::zeros(n, 2);
    for i in 0..n {
        let r = x.row(i);
        y.set(i, 0, (2.0 * r[0]).sin() + r[1] * r[2]);
        y.set(i, 1, (1.5 * r[1]).cos() - r[0] * r[0]);
    }
    (x, y)
}

fn to_na(m: &RowMatrix) -> DMatrix<f64> {
    DMatrix::from_row_slice(m.n_rows(), m.n_cols(), m.as_slice())
}

fn max_abs_diff(a: &DMatrix<f64>, b: &RowMatrix) -> f64 {
    (a - to_na(b)).abs().max()
}

#[test]
fn output_weights_equal_a_direct_pseudo_inverse_solve_of_the_same_h() {
    let (x, y) = data(400, 1);
    for act in [Activation::Sigmoid, Activation::Tanh, Activation::Rbf] {
        let elm = ElmParams::new(20)
            .activation(act)
            .seed(3)
            .block_rows(64)
            .check()
            .unwrap()
            .fit(&x, &y)
            .unwrap();
        let h = to_na(&elm.hidden_matrix(&x));
        assert_eq!(h.shape(), (400, 20));
        let pinv = h.clone().pseudo_inverse(1e-12).unwrap();
        let direct = pinv * to_na(&y);
        let d = max_abs_diff(&direct, elm.output_weights());
        assert!(d < 1e-8, "{act:?}: |beta - H^+ Y| = {d}");
    }
}

#[test]
fn ridge_output_weights_equal_a_direct_regularised_solve() {
    let (x, y) = data(300, 2);
    let lambda = 0.3;
    let elm = ElmParams::new(25)
        .ridge(lambda)
        .seed(5)
        .block_rows(50)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    let h = to_na(&elm.hidden_matrix(&x));
    // Independent route: least squares on [H; sqrt(lambda) I] beta = [Y; 0] by SVD.
    let mut aug = DMatrix::zeros(300 + 25, 25);
    aug.rows_mut(0, 300).copy_from(&h);
    aug.rows_mut(300, 25)
        .copy_from(&(DMatrix::identity(25, 25) * lambda.sqrt()));
    let mut rhs = DMatrix::zeros(325, 2);
    rhs.rows_mut(0, 300).copy_from(&to_na(&y));
    let direct = aug.svd(true, true).solve(&rhs, 1e-14).unwrap();
    let d = max_abs_diff(&direct, elm.output_weights());
    assert!(d < 1e-8, "|beta - ridge solve| = {d}");
}

#[test]
fn same_seed_gives_the_same_bits_and_another_seed_differs() {
    let (x, y) = data(500, 3);
    let a = ElmParams::new(45)
        .seed(11)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    let b = ElmParams::new(45)
        .seed(11)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    let c = ElmParams::new(45)
        .seed(12)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    assert_eq!(a.input_weights(), b.input_weights());
    assert_eq!(a.biases(), b.biases());
    let bits = |m: &RowMatrix| m.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(a.output_weights()), bits(b.output_weights()));
    assert_ne!(a.input_weights(), c.input_weights());
    // Weights and biases are drawn from [-1, 1].
    assert!(
        a.input_weights()
            .as_slice()
            .iter()
            .all(|w| (-1.0..=1.0).contains(w))
    );
    assert!(a.biases().iter().all(|b| (-1.0..=1.0).contains(b)));
}

/// The least-squares plane with intercept, the baseline a nonlinear model must beat.
fn linear_rmse(x: &RowMatrix, y: &RowMatrix, tx: &RowMatrix, ty: &RowMatrix) -> f64 {
    let design = |m: &RowMatrix| {
        DMatrix::from_fn(m.n_rows(), m.n_cols() + 1, |i, j| {
            if j == 0 { 1.0 } else { m.get(i, j - 1) }
        })
    };
    let coef = design(x).svd(true, true).solve(&to_na(y), 1e-12).unwrap();
    let err = design(tx) * coef - to_na(ty);
    (err.norm_squared() / err.len() as f64).sqrt()
}

fn rmse(model: &Elm, tx: &RowMatrix, ty: &RowMatrix) -> f64 {
    let err = to_na(&model.predict_batch(tx)) - to_na(ty);
    (err.norm_squared() / err.len() as f64).sqrt()
}

#[test]
fn every_activation_beats_a_linear_fit_on_a_nonlinear_map() {
    let (x, y) = data(2000, 4);
    let (tx, ty) = data(500, 5);
    let lin = linear_rmse(&x, &y, &tx, &ty);
    for act in [Activation::Sigmoid, Activation::Tanh, Activation::Rbf] {
        let elm = ElmParams::new(45)
            .activation(act)
            .seed(1)
            .check()
            .unwrap()
            .fit(&x, &y)
            .unwrap();
        let e = rmse(&elm, &tx, &ty);
        assert!(e < 0.2 * lin, "{act:?}: ELM test RMSE {e} vs linear {lin}");
    }
}

/// Blocks of 1,000 rows against one block of all 50,000: the QR path (ridge 0)
/// and the normal-equations path (ridge > 0) both agree to 1e-8 relative.
/// (With a ridge near zero the normal equations square H's condition number
/// and lose that agreement, which is why ridge 0 goes through QR.)
#[test]
fn streaming_in_blocks_equals_the_single_block_solve_on_50k_rows() {
    let (x, y) = data(50_000, 6);
    for ridge in [0.0, 1e-2] {
        let base = ElmParams::new(45).seed(2).ridge(ridge);
        let whole = base
            .block_rows(50_000)
            .check()
            .unwrap()
            .fit(&x, &y)
            .unwrap();
        let streamed = base.block_rows(1_000).check().unwrap().fit(&x, &y).unwrap();
        let (a, b) = (
            to_na(whole.output_weights()),
            to_na(streamed.output_weights()),
        );
        let rel = (&a - &b).norm() / a.norm();
        assert!(rel < 1e-8, "ridge {ridge}: relative difference {rel}");
    }
}

#[test]
fn fewer_rows_than_neurons_interpolates_with_the_minimum_norm_solution() {
    let (x, y) = data(10, 7);
    let elm = ElmParams::new(45).check().unwrap().fit(&x, &y).unwrap();
    let p = elm.predict_batch(&x);
    for (a, b) in p.as_slice().iter().zip(y.as_slice()) {
        assert!((a - b).abs() < 1e-8, "{a} vs {b}");
    }
    let h = to_na(&elm.hidden_matrix(&x));
    let min_norm = h.pseudo_inverse(1e-12).unwrap() * to_na(&y);
    assert!(max_abs_diff(&min_norm, elm.output_weights()) < 1e-6);
}

#[test]
fn bad_parameters_and_data_are_refused_with_position() {
    let (x, y) = data(20, 8);
    assert_eq!(ElmParams::new(0).check().unwrap_err(), ElmError::ZeroHidden);
    assert!(matches!(
        ElmParams::new(5).ridge(-1.0).check(),
        Err(ElmError::BadRidge(_))
    ));
    assert!(matches!(
        ElmParams::new(5).ridge(f64::NAN).check(),
        Err(ElmError::BadRidge(_))
    ));
    assert_eq!(
        ElmParams::new(5).block_rows(0).check().unwrap_err(),
        ElmError::ZeroBlockRows
    );
    let mut bad = x.clone();
    bad.set(13, 2, f64::NAN);
    let err = ElmParams::new(5)
        .check()
        .unwrap()
        .fit(&bad, &y)
        .unwrap_err();
    assert!(matches!(
        err,
        ElmError::Data(DataError::NonFinite {
            what: "inputs",
            row: 13,
            column: 2,
            ..
        })
    ));
    assert!(err.to_string().contains("row 14, column 2"));
    let short = RowMatrix::zeros(19, 2);
    assert!(matches!(
        ElmParams::new(5)
            .check()
            .unwrap()
            .fit(&x, &short)
            .unwrap_err(),
        ElmError::Data(DataError::RowMismatch {
            inputs: 20,
            outputs: 19
        })
    ));
    assert_eq!(
        ElmParams::new(5)
            .check()
            .unwrap()
            .fit(&RowMatrix::zeros(0, 3), &RowMatrix::zeros(0, 2))
            .unwrap_err(),
        ElmError::Empty
    );
    let elm = ElmParams::new(5).check().unwrap().fit(&x, &y).unwrap();
    assert!(matches!(
        elm.try_predict_batch(&RowMatrix::zeros(1, 4)).unwrap_err(),
        ElmError::Data(DataError::WidthMismatch {
            expected: 3,
            found: 4,
            ..
        })
    ));
    let mut q = RowMatrix::zeros(2, 3);
    q.set(1, 0, f64::INFINITY);
    assert!(matches!(
        elm.try_predict_batch(&q).unwrap_err(),
        ElmError::Data(DataError::NonFinite {
            what: "queries",
            row: 1,
            column: 0,
            ..
        })
    ));
}

#[test]
fn serde_round_trip_predicts_the_same_bits_and_refuses_bad_shapes() {
    let (x, y) = data(200, 9);
    let elm = ElmParams::new(12)
        .activation(Activation::Rbf)
        .seed(4)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    let json = serde_json::to_string(&elm).unwrap();
    let back: Elm = serde_json::from_str(&json).unwrap();
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    for q in [[0.1, -0.3, 0.9], [0.0, 0.0, 0.0]] {
        elm.predict_into(&q, &mut a);
        back.predict_into(&q, &mut b);
        assert_eq!(a, b);
        assert_eq!(elm.novelty(&q), back.novelty(&q));
    }
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["biases"].as_array_mut().unwrap().pop();
    let err = serde_json::from_value::<Elm>(v).unwrap_err();
    assert!(err.to_string().contains("biases"), "{err}");
}

#[test]
fn novelty_is_the_distance_to_the_nearest_training_input() {
    let x = RowMatrix::from_vec(2, 3, vec![0., 0., 0., 10., 10., 10.]).unwrap();
    let y = RowMatrix::from_vec(2, 1, vec![0., 1.]).unwrap();
    let elm = ElmParams::new(3).check().unwrap().fit(&x, &y).unwrap();
    assert_eq!(
        elm.novelty(&[0.0, 3.0, 4.0]),
        Novelty::NearestInputDistance(5.0)
    );
}

#[test]
fn sweep_hidden_is_deterministic_and_matches_separate_fits() {
    let (x, y) = data(600, 10);
    let (vx, vy) = data(200, 11);
    let base = ElmParams::default().seed(100);
    let a = sweep_hidden(&x, &y, &vx, &vy, &[2, 10, 40], 4, &base).unwrap();
    let b = sweep_hidden(&x, &y, &vx, &vy, &[2, 10, 40], 4, &base).unwrap();
    assert_eq!(a, b);
    assert_eq!(
        a.iter().map(|s| s.n_hidden).collect::<Vec<_>>(),
        vec![2, 10, 40]
    );
    // The seeds are base.seed + r: recompute the four 10-neuron fits by hand.
    let runs: Vec<f64> = (0..4)
        .map(|r| {
            let m = ElmParams::new(10)
                .seed(100 + r)
                .check()
                .unwrap()
                .fit(&x, &y)
                .unwrap();
            let p = m.predict_batch(&vx);
            ((0..200)
                .map(|i| (p.get(i, 0) - vy.get(i, 0)).powi(2))
                .sum::<f64>()
                / 200.0)
                .sqrt()
        })
        .collect();
    let mean = runs.iter().sum::<f64>() / 4.0;
    let s = &a[1].test_rmse[0];
    assert!((s.mean - mean).abs() < 1e-12);
    assert!(s.std > 0.0 && s.min <= s.mean && s.mean <= s.max);
    assert!(a[2].mean_test_rmse.mean < a[0].mean_test_rmse.mean);
    assert!(a[2].train_rmse[0].mean < a[0].train_rmse[0].mean);
}

#[test]
fn fits_are_bit_identical_on_one_thread_and_on_many() {
    let (x, y) = data(5_000, 12);
    for ridge in [0.0, 1e-2] {
        let params = ElmParams::new(30)
            .ridge(ridge)
            .block_rows(500)
            .seed(9)
            .check()
            .unwrap();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let four = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        let a = one.install(|| params.fit(&x, &y).unwrap());
        let b = four.install(|| params.fit(&x, &y).unwrap());
        assert_eq!(a.output_weights(), b.output_weights(), "ridge {ridge}");
        // From outside any pool (the fit moves onto a worker of the global one).
        let c = params.fit(&x, &y).unwrap();
        assert_eq!(a.output_weights(), c.output_weights(), "ridge {ridge}");
    }
}
