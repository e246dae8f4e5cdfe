//! KNN predictions against scikit-learn's KNeighborsRegressor on the fixtures
//! written by peers/fixtures_knn.py (3 -> 2, with exact and duplicated matches).

use std::path::Path;

use tendon_ik::dataset::io::read_csv;
use tendon_ik::learn::knn::{KnnParams, Weights};
use tendon_ik::learn::{Learner, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

fn fixture(name: &str) -> tendon_ik::dataset::Table {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/knn")
        .join(name);
    read_csv(&path).unwrap()
}

fn check(weights: Weights, k: usize, file: &str) {
    let train = fixture("train.csv");
    let x = train.select(&["x0", "x1", "x2"]).unwrap();
    let y = train.select(&["y0", "y1"]).unwrap();
    let queries: RowMatrix = fixture("queries.csv").data;
    let expected = fixture(file);
    let model = KnnParams::new(k)
        .weights(weights)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    assert!(expected.n_rows() > 60, "{file} lost its rows");
    let mut out = [0.0; 2];
    let mut brute = [0.0; 2];
    for row in expected.data.rows() {
        let q = queries.row(row[0] as usize);
        model.predict_into(q, &mut out);
        model.predict_brute_into(q, &mut brute);
        for j in 0..2 {
            let want = row[1 + j];
            assert!(
                (out[j] - want).abs() <= 1e-9,
                "{file}: query {} output {j}: ours {} sklearn {want}",
                row[0],
                out[j]
            );
            assert_eq!(out[j], brute[j], "tree and brute force differ");
        }
    }
}

#[test]
fn distance_weighted_k1_matches_sklearn() {
    check(Weights::Distance, 1, "pred_distance_k1.csv");
}

#[test]
fn distance_weighted_k2_matches_sklearn() {
    check(Weights::Distance, 2, "pred_distance_k2.csv");
}

#[test]
fn distance_weighted_k5_matches_sklearn_including_triplicated_exact_match() {
    check(Weights::Distance, 5, "pred_distance_k5.csv");
}

#[test]
fn uniform_k3_matches_sklearn() {
    check(Weights::Uniform, 3, "pred_uniform_k3.csv");
}
