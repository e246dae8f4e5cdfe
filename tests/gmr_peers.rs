//! Our GMM/GMR against scikit-learn's GaussianMixture and gmr 2.0.3 on the
//! fixture written by peers/fixtures_gmr.py.

use nalgebra::{DMatrix, DVector};
use serde::Deserialize;
use tendon_ik::learn::Regressor;
use tendon_ik::learn::gmr::{GmmParams, Gmr};
use tendon_ik::learn::{Learner, Novelty, ParamGuard};
use tendon_ik::matrix::RowMatrix;

#[derive(Deserialize)]
struct Fixture {
    n_inputs: usize,
    joint: Vec<Vec<f64>>,
    queries: Vec<Vec<f64>>,
    fits: Vec<Fit>,
}

#[derive(Deserialize)]
struct Fit {
    n_components: usize,
    weights: Vec<f64>,
    means: Vec<Vec<f64>>,
    covariances: Vec<Vec<Vec<f64>>>,
    sklearn_score: f64,
    sklearn_bic: f64,
    sklearn_aic: f64,
    gmr_predict: Vec<Vec<f64>>,
    gmr_conditional_covariance: Vec<Vec<Vec<f64>>>,
    gmr_input_log_density: Vec<f64>,
}

fn fixture() -> Fixture {
    let text = include_str!("fixtures/gmr/toy_tendon.json");
    serde_json::from_str(text).expect("fixture parses")
}

fn joint(f: &Fixture) -> RowMatrix {
    RowMatrix::from_rows(f.joint[0].len(), &f.joint).unwrap()
}

fn gmr_of(fit: &Fit, n_inputs: usize) -> Gmr {
    let d = fit.means[0].len();
    Gmr::from_parts(
        fit.weights.clone(),
        fit.means
            .iter()
            .map(|m| DVector::from_column_slice(m))
            .collect(),
        fit.covariances
            .iter()
            .map(|c| DMatrix::from_row_iterator(d, d, c.iter().flatten().copied()))
            .collect(),
        n_inputs,
    )
    .unwrap()
}

#[test]
fn gmr_conditional_means_equal_gmr_python_to_1e9() {
    let f = fixture();
    for fit in &f.fits {
        let model = gmr_of(fit, f.n_inputs);
        let mut out = vec![0.0; model.n_outputs()];
        for (q, expected) in f.queries.iter().zip(&fit.gmr_predict) {
            model.predict_into(q, &mut out);
            for (a, b) in out.iter().zip(expected) {
                assert!(
                    (a - b).abs() < 1e-9,
                    "K={} query {q:?}: {a} vs gmr {b}",
                    fit.n_components
                );
            }
        }
    }
}

#[test]
fn gmr_conditional_covariance_equals_gmr_collapsed_mixture() {
    // gmr's GMM.condition(...).to_mvn() is the law of total covariance.
    let f = fixture();
    for fit in &f.fits {
        let model = gmr_of(fit, f.n_inputs);
        let mut var = vec![0.0; model.n_outputs()];
        for (q, expected) in f.queries.iter().zip(&fit.gmr_conditional_covariance) {
            let (_, cov) = model.conditional(q).unwrap();
            assert!(model.predict_variance_into(q, &mut var));
            for (i, row) in expected.iter().enumerate() {
                for (j, e) in row.iter().enumerate() {
                    let tol = 1e-9 * (1.0 + e.abs());
                    assert!(
                        (cov[(i, j)] - e).abs() < tol,
                        "K={} cov[{i},{j}]",
                        fit.n_components
                    );
                }
                assert!((var[i] - row[i]).abs() < 1e-9 * (1.0 + row[i].abs()));
            }
        }
    }
}

#[test]
fn novelty_is_the_input_marginal_log_density_of_gmr_python() {
    let f = fixture();
    for fit in &f.fits {
        let model = gmr_of(fit, f.n_inputs);
        for (q, expected) in f.queries.iter().zip(&fit.gmr_input_log_density) {
            let Novelty::InputLogDensity(ld) = model.novelty(q) else {
                panic!("GMR novelty must be a log density");
            };
            assert!(
                (ld - expected).abs() < 1e-9 * (1.0 + expected.abs()),
                "{ld} vs {expected}"
            );
        }
    }
}

#[test]
fn score_bic_aic_of_sklearn_parameters_equal_sklearn() {
    let f = fixture();
    let x = joint(&f);
    for fit in &f.fits {
        let gmm = gmr_of(fit, f.n_inputs).gmm().clone();
        let score = gmm.mean_log_likelihood(&x).unwrap();
        assert!(
            (score - fit.sklearn_score).abs() < 1e-10,
            "{score} vs {}",
            fit.sklearn_score
        );
        let bic = gmm.bic(&x).unwrap();
        let aic = gmm.aic(&x).unwrap();
        assert!((bic - fit.sklearn_bic).abs() < 1e-7 * fit.sklearn_bic.abs().max(1.0));
        assert!((aic - fit.sklearn_aic).abs() < 1e-7 * fit.sklearn_aic.abs().max(1.0));
    }
}

#[test]
fn our_em_reaches_at_least_sklearns_log_likelihood() {
    let f = fixture();
    let x = joint(&f);
    for fit in &f.fits {
        let gmm = GmmParams::new(fit.n_components)
            .seed(5)
            .n_restarts(4)
            .check()
            .unwrap()
            .fit(&x)
            .unwrap();
        let ours = gmm.mean_log_likelihood(&x).unwrap();
        eprintln!(
            "K={} ours {ours} (n_iter {}) sklearn {}",
            fit.n_components,
            gmm.n_iter(),
            fit.sklearn_score
        );
        assert!(
            ours >= fit.sklearn_score - 1e-3,
            "K={}: ours {ours} < sklearn {}",
            fit.n_components,
            fit.sklearn_score
        );
    }
}

#[test]
fn learner_fit_on_split_columns_equals_fit_on_joint_rows() {
    let f = fixture();
    let x = joint(&f);
    let inputs = x.select_cols(&[0, 1, 2]);
    let outputs = x.select_cols(&[3, 4]);
    let params = tendon_ik::learn::gmr::GmrParams::new(3).seed(2);
    let params = params.check().unwrap();
    let model = params.fit(&inputs, &outputs).unwrap();
    let gmm = params.gmm().fit(&x).unwrap();
    assert_eq!(model.gmm(), &gmm);
    assert_eq!((model.n_inputs(), model.n_outputs()), (3, 2));
}
