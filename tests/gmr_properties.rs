//! Properties of the mixture fit and the regression that need no peer.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tendon_ik::learn::data::DataError;
use tendon_ik::learn::gmr::{GmmParams, Gmr, GmrError, GmrParams, best_by_bic, sweep_components};
use tendon_ik::learn::{Learner, Novelty, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// `n` rows of a correlated 3-D Gaussian: x0, x1 free, x2 = 0.5 x0 - x1 + noise.
fn correlated(n: usize, seed: u64) -> RowMatrix {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Vec::with_capacity(3 * n);
    for _ in 0..n {
        let a = 1.0 + normal(&mut rng);
        let b = -2.0 + 0.5 * normal(&mut rng) + 0.3 * a;
        let c = 0.5 * a - b + 0.2 * normal(&mut rng);
        data.extend([a, b, c]);
    }
    RowMatrix::from_vec(n, 3, data).unwrap()
}

/// Three well separated 2-D blobs of `per` rows each.
fn three_blobs(per: usize, seed: u64) -> RowMatrix {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres = [[0.0, 0.0], [6.0, 1.0], [2.0, 7.0]];
    let mut data = Vec::new();
    for c in centres {
        for _ in 0..per {
            data.push(c[0] + 0.8 * normal(&mut rng));
            data.push(c[1] + 0.5 * normal(&mut rng) + 0.3 * (data[data.len() - 1] - c[0]));
        }
    }
    RowMatrix::from_vec(3 * per, 2, data).unwrap()
}

#[test]
fn one_component_is_the_sample_gaussian_and_its_closed_form_conditional() {
    let x = correlated(500, 1);
    let reg = 1e-6;
    let gmm = GmmParams::new(1)
        .reg_covar(reg)
        .check()
        .unwrap()
        .fit(&x)
        .unwrap();
    let n = x.n_rows() as f64;
    let mean = DVector::from_fn(3, |j, _| x.column(j).iter().sum::<f64>() / n);
    let mut cov = DMatrix::zeros(3, 3);
    for r in x.rows() {
        let d = DVector::from_column_slice(r) - &mean;
        cov += &d * d.transpose() / n;
    }
    cov += DMatrix::identity(3, 3) * reg;
    assert!((&gmm.means()[0] - &mean).amax() < 1e-12);
    assert!((&gmm.covariances()[0] - &cov).amax() < 1e-12);

    // Closed form through an explicit inverse (a different path from the
    // Cholesky solves inside Gmr).
    let model = Gmr::from_gmm(gmm, 2).unwrap();
    let see_inv = cov.view((0, 0), (2, 2)).into_owned().try_inverse().unwrap();
    let sme = cov.view((2, 0), (1, 2)).into_owned();
    let a = &sme * &see_inv;
    let cond_var = cov[(2, 2)] - (&a * cov.view((0, 2), (2, 1)))[(0, 0)];
    for q in [[1.0, -2.0], [0.0, -1.5], [3.0, 0.0]] {
        let dx = DVector::from_column_slice(&q) - mean.rows(0, 2);
        let expected = mean[2] + (&a * dx)[0];
        let mut y = [0.0];
        model.predict_into(&q, &mut y);
        assert!((y[0] - expected).abs() < 1e-10, "{} vs {expected}", y[0]);
        let mut v = [0.0];
        assert!(model.predict_variance_into(&q, &mut v));
        assert!((v[0] - cond_var).abs() < 1e-12);
        let (m, c) = model.conditional(&q).unwrap();
        assert!((m[0] - expected).abs() < 1e-10 && (c[(0, 0)] - cond_var).abs() < 1e-12);
    }
}

#[test]
fn bic_picks_three_components_on_three_blobs() {
    let x = three_blobs(150, 4);
    let scores = sweep_components(&x, 1..=6, &GmmParams::new(1).seed(3)).unwrap();
    assert_eq!(
        scores.iter().map(|s| s.k).collect::<Vec<_>>(),
        vec![1, 2, 3, 4, 5, 6]
    );
    assert_eq!(best_by_bic(&scores).unwrap().k, 3, "{scores:?}");
    // More components never fit the training rows much worse.
    assert!(scores[2].mean_log_likelihood > scores[0].mean_log_likelihood + 0.5);
    for s in &scores {
        assert!(s.aic <= s.bic, "ln(450) > 2, so BIC penalises more");
    }
}

#[test]
fn same_seed_gives_the_same_bits_whatever_the_thread_count() {
    let x = three_blobs(100, 9);
    let params = GmmParams::new(4).seed(11).n_restarts(3);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let gmm = params.clone().check().unwrap().fit(&x).unwrap();
            let sweep = sweep_components(&x, 2..=4, &params).unwrap();
            (serde_json::to_string(&gmm).unwrap(), sweep)
        })
    };
    let (a, sa) = run(1);
    let (b, sb) = run(2);
    assert_eq!(a, b);
    for (p, q) in sa.iter().zip(&sb) {
        assert_eq!(
            (p.bic.to_bits(), p.aic.to_bits(), p.n_iter),
            (q.bic.to_bits(), q.aic.to_bits(), q.n_iter)
        );
    }
    // The seed matters: another seed starts k-means elsewhere.
    let other = serde_json::to_string(
        &params
            .clone()
            .seed(12)
            .n_restarts(1)
            .check()
            .unwrap()
            .fit(&x)
            .unwrap(),
    )
    .unwrap();
    let first = serde_json::to_string(
        &params
            .clone()
            .n_restarts(1)
            .check()
            .unwrap()
            .fit(&x)
            .unwrap(),
    )
    .unwrap();
    assert_ne!(other, first);
}

#[test]
fn more_restarts_never_lower_the_training_likelihood() {
    let x = three_blobs(60, 2);
    let one = GmmParams::new(5)
        .seed(7)
        .n_restarts(1)
        .check()
        .unwrap()
        .fit(&x)
        .unwrap();
    let many = GmmParams::new(5)
        .seed(7)
        .n_restarts(6)
        .check()
        .unwrap()
        .fit(&x)
        .unwrap();
    let (l1, l6) = (
        one.mean_log_likelihood(&x).unwrap(),
        many.mean_log_likelihood(&x).unwrap(),
    );
    assert!(l6 >= l1, "{l6} < {l1}");
}

#[test]
fn duplicated_rows_and_collapsing_components_stay_finite() {
    let same = RowMatrix::from_rows(3, &[[0.5, -1.0, 2.0]; 20]).unwrap();
    let gmm = GmmParams::new(3).check().unwrap().fit(&same).unwrap();
    assert!(
        gmm.covariances()
            .iter()
            .all(|c| c.iter().all(|v| v.is_finite()))
    );
    assert!(gmm.mean_log_likelihood(&same).unwrap().is_finite());

    // A blob plus five copies of one far point: one component collapses onto
    // the copies and only reg_covar keeps its covariance invertible.
    let mut rows: Vec<[f64; 3]> = correlated(200, 3)
        .rows()
        .map(|r| [r[0], r[1], r[2]])
        .collect();
    rows.extend([[20.0, 20.0, 20.0]; 5]);
    let x = RowMatrix::from_rows(3, &rows).unwrap();
    let model = GmrParams::new(3)
        .seed(1)
        .check()
        .unwrap()
        .fit(&x.select_cols(&[0, 1]), &x.select_cols(&[2]))
        .unwrap();
    let smallest = model
        .gmm()
        .covariances()
        .iter()
        .map(|c| c.trace())
        .fold(f64::INFINITY, f64::min);
    assert!(
        smallest < 1e-4,
        "a component should have collapsed, traces >= {smallest}"
    );
    let mut y = [0.0];
    let mut v = [0.0];
    for q in [[20.0, 20.0], [1.0, -2.0], [5.0, 5.0]] {
        model.predict_into(&q, &mut y);
        assert!(model.predict_variance_into(&q, &mut v));
        assert!(
            y[0].is_finite() && v[0].is_finite() && v[0] >= 0.0,
            "{q:?} -> {y:?} {v:?}"
        );
    }
}

#[test]
fn a_query_beyond_every_component_gives_a_finite_answer_and_minus_infinite_density() {
    let x = correlated(200, 5);
    let model = GmrParams::new(2)
        .check()
        .unwrap()
        .fit(&x.select_cols(&[0, 1]), &x.select_cols(&[2]))
        .unwrap();
    let far = [1e160, -1e160];
    let mut y = [0.0];
    model.predict_into(&far, &mut y);
    assert!(y[0].is_finite());
    assert_eq!(
        model.novelty(&far),
        Novelty::InputLogDensity(f64::NEG_INFINITY)
    );
    let near = [1.0, -2.0];
    let Novelty::InputLogDensity(ld) = model.novelty(&near) else {
        panic!()
    };
    assert!(ld > -5.0, "{ld}");
}

#[test]
fn serde_round_trip_is_exact_and_tampered_files_are_errors() {
    let x = correlated(200, 6);
    let model = GmrParams::new(3)
        .seed(4)
        .check()
        .unwrap()
        .fit(&x.select_cols(&[0, 1]), &x.select_cols(&[2]))
        .unwrap();
    let json = serde_json::to_string(&model).unwrap();
    let back: Gmr = serde_json::from_str(&json).unwrap();
    assert_eq!(back, model);
    let (mut a, mut b) = ([0.0], [0.0]);
    model.predict_into(&[0.3, -1.0], &mut a);
    back.predict_into(&[0.3, -1.0], &mut b);
    assert_eq!(a[0].to_bits(), b[0].to_bits());

    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["gmm"]["covariances"][0][0][0] = serde_json::json!(-1.0);
    let err = serde_json::from_value::<Gmr>(value)
        .unwrap_err()
        .to_string();
    assert!(err.contains("positive definite"), "{err}");

    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["gmm"]["weights"][0] = serde_json::json!(0.9);
    let err = serde_json::from_value::<Gmr>(value)
        .unwrap_err()
        .to_string();
    assert!(err.contains("sum to"), "{err}");

    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["n_inputs"] = serde_json::json!(3);
    assert!(serde_json::from_value::<Gmr>(value).is_err());

    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["gmm"]["means"][1] = serde_json::json!([0.0, 1.0]);
    let err = serde_json::from_value::<Gmr>(value)
        .unwrap_err()
        .to_string();
    assert!(err.contains("mean 1 has length 2"), "{err}");

    assert!(serde_json::from_str::<Gmr>(&json[..json.len() / 2]).is_err());
}

#[test]
fn bad_hyperparameters_name_the_field() {
    let cases = [
        (GmmParams::new(0), "n_components"),
        (GmmParams::new(2).n_restarts(0), "n_restarts"),
        (GmmParams::new(2).max_iter(0), "max_iter"),
        (GmmParams::new(2).tol(f64::NAN), "tol"),
        (GmmParams::new(2).reg_covar(-1e-6), "reg_covar"),
    ];
    let x = correlated(20, 0);
    for (p, field) in cases {
        let err = p.check().and_then(|p| p.fit(&x)).unwrap_err();
        assert!(
            matches!(&err, GmrError::InvalidParam { field: f, .. } if *f == field),
            "{err}"
        );
        assert!(err.to_string().contains(field));
    }
    let (lo, hi) = (3, 2);
    let err = sweep_components(&x, lo..=hi, &GmmParams::new(1)).unwrap_err();
    assert!(err.to_string().contains("non-empty range"));
}

#[test]
fn bad_data_is_refused_with_row_and_column() {
    let x = correlated(10, 0);
    assert_eq!(
        GmmParams::new(11)
            .check()
            .and_then(|p| p.fit(&x))
            .unwrap_err(),
        GmrError::TooFewRows {
            rows: 10,
            n_components: 11
        }
    );
    let mut bad = x.clone();
    bad.set(7, 2, f64::INFINITY);
    assert_eq!(
        GmmParams::new(2)
            .check()
            .and_then(|p| p.fit(&bad))
            .unwrap_err(),
        GmrError::Data(DataError::NonFinite {
            what: "data",
            row: 7,
            column: 2,
            value: f64::INFINITY
        })
    );
    let inputs = x.select_cols(&[0, 1]);
    let mut outputs = x.select_cols(&[2]);
    outputs.set(4, 0, f64::NAN);
    let err = GmrParams::new(2)
        .check()
        .and_then(|p| p.fit(&inputs, &outputs))
        .unwrap_err();
    // matches!, not assert_eq!: the stored value is NaN, which equals nothing.
    assert!(matches!(
        err,
        GmrError::Data(DataError::NonFinite {
            what: "outputs",
            row: 4,
            column: 0,
            value
        }) if value.is_nan()
    ));
    assert!(err.to_string().contains("row 5, column 0"));
    let short = x.select_rows(&[0, 1, 2]).select_cols(&[2]);
    assert!(matches!(
        GmrParams::new(2)
            .check()
            .and_then(|p| p.fit(&inputs, &short))
            .unwrap_err(),
        GmrError::Data(DataError::RowMismatch {
            inputs: 10,
            outputs: 3
        })
    ));

    let model = GmrParams::new(1)
        .check()
        .unwrap()
        .fit(&inputs, &x.select_cols(&[2]))
        .unwrap();
    let mut y = [0.0];
    assert!(matches!(
        model.predict_checked(&[1.0], &mut y).unwrap_err(),
        GmrError::Data(DataError::WidthMismatch {
            expected: 2,
            found: 1,
            ..
        })
    ));
    assert!(matches!(
        model.predict_checked(&[1.0, f64::NAN], &mut y).unwrap_err(),
        GmrError::Data(DataError::NonFinite { column: 1, .. })
    ));
    assert!(model.gmm().mean_log_likelihood(&inputs).is_err());
    assert!(Gmr::from_gmm(model.gmm().clone(), 0).is_err());
}

#[test]
fn one_component_fit_is_the_sample_moments_in_1_5_and_10_dimensions() {
    // 1 and 10 run the run-time-dimension kernels, 5 a compile-time one.
    for d in [1usize, 5, 10] {
        let mut rng = ChaCha8Rng::seed_from_u64(d as u64);
        let n = 300;
        let data: Vec<f64> = (0..n * d)
            .map(|i| (i % d) as f64 + normal(&mut rng) * (1.0 + (i % d) as f64 * 0.1))
            .collect();
        let x = RowMatrix::from_vec(n, d, data).unwrap();
        let gmm = GmmParams::new(1)
            .reg_covar(0.0)
            .check()
            .unwrap()
            .fit(&x)
            .unwrap();
        let mean = DVector::from_fn(d, |j, _| x.column(j).iter().sum::<f64>() / n as f64);
        let mut cov = DMatrix::zeros(d, d);
        let mut ll = 0.0;
        for r in x.rows() {
            let dx = DVector::from_column_slice(r) - &mean;
            cov += &dx * dx.transpose() / n as f64;
        }
        let inv = cov.clone().try_inverse().unwrap();
        for r in x.rows() {
            let dx = DVector::from_column_slice(r) - &mean;
            let q = (dx.transpose() * &inv * &dx)[(0, 0)];
            ll +=
                -0.5 * (q + d as f64 * (2.0 * std::f64::consts::PI).ln() + cov.determinant().ln());
        }
        assert!((&gmm.means()[0] - &mean).amax() < 1e-12, "d={d}");
        assert!((&gmm.covariances()[0] - &cov).amax() < 1e-12, "d={d}");
        let ours = gmm.mean_log_likelihood(&x).unwrap();
        assert!(
            (ours - ll / n as f64).abs() < 1e-10,
            "d={d}: {ours} vs {}",
            ll / n as f64
        );
    }
}

#[test]
fn outputs_wider_than_the_stack_buffer_still_get_their_variance() {
    // 1 input, 17 outputs: the heap fallback of predict_variance_into.
    let d = 18;
    let mut cov = DMatrix::<f64>::identity(d, d);
    for j in 1..d {
        cov[(0, j)] = 0.2;
        cov[(j, 0)] = 0.2;
    }
    let model = Gmr::from_parts(vec![1.0], vec![DVector::zeros(d)], vec![cov], 1).unwrap();
    let mut var = vec![0.0; d - 1];
    assert!(model.predict_variance_into(&[2.0], &mut var));
    // Conditional variance 1 - 0.2^2 / 1 for every output; mean 0.2 * 2.
    assert!(var.iter().all(|v| (v - 0.96).abs() < 1e-14), "{var:?}");
    let mut mean = vec![0.0; d - 1];
    model.predict_into(&[2.0], &mut mean);
    assert!(mean.iter().all(|m| (m - 0.4).abs() < 1e-14));
}
