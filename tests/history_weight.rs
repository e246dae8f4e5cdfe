//! The history weight (issue 18): how much a model's history inputs count
//! against its tip, recorded in the model file and applied alike at fit and
//! at query.

use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::model::{History, Hyperparameters, IkModel};
use tendon_ik::matrix::RowMatrix;

fn cols(v: &[&str]) -> Vec<String> {
    v.iter().map(|c| c.to_string()).collect()
}

/// One tip column and its direction; the command is the tip plus a branch
/// offset the direction's sign tells (a hysteresis loop in one line).
fn rows() -> (RowMatrix, RowMatrix) {
    let n = 2000;
    let mut x = RowMatrix::zeros(n, 2);
    let mut y = RowMatrix::zeros(n, 1);
    for i in 0..n {
        let tip_mm = 10.0 * (i as f64 * 0.37).sin();
        let dir_mm = if (i / 7) % 2 == 0 { 0.1 } else { -0.1 };
        x.row_mut(i).copy_from_slice(&[tip_mm, dir_mm]);
        y.row_mut(i)[0] = 3.0 * tip_mm + 40.0 * dir_mm;
    }
    (x, y)
}

fn knn(weight: f64) -> IkModel {
    let (x, y) = rows();
    let h = History {
        weight,
        ..History::parse("direction").unwrap()
    };
    IkModel::fit_with_history(
        &Hyperparameters::Knn(KnnParams::new(4)),
        h,
        &x,
        &y,
        &cols(&["x_mm"]),
        &cols(&["right"]),
    )
    .unwrap()
}

#[test]
fn a_weighted_model_saves_its_weight_and_loads_to_the_same_predictions() {
    let dir = tempfile::tempdir().unwrap();
    let m = knn(0.5);
    let path = dir.path().join("m.json");
    m.save(&path).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(json["history"]["weight"], 0.5, "{}", json["history"]);
    let back = IkModel::load(&path).unwrap();
    assert_eq!(back.history(), m.history());
    assert_eq!(back.history().to_string(), "direction,weight=0.5");
    let (mut a, mut b) = ([0.0], [0.0]);
    for q in [[1.0, 0.1], [-4.0, -0.1], [7.5, 0.03]] {
        m.predict(&q, &mut a).unwrap();
        back.predict(&q, &mut b).unwrap();
        assert_eq!(a, b);
    }
    // Weight 1 writes no field: a file from before the weight existed is a
    // weight-1 model, and loads as one.
    let one = knn(1.0);
    one.save(&path).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert!(
        json["history"].get("weight").is_none(),
        "{}",
        json["history"]
    );
    assert_eq!(IkModel::load(&path).unwrap().history().weight, 1.0);
}

#[test]
fn a_small_weight_lets_the_tip_alone_choose_the_neighbours() {
    // The branch offset is +-4 (40 x 0.1 mm). With the direction drowned,
    // the neighbours mix both branches; with it counted, they share the
    // query's branch and the offset is recovered.
    let err = |m: &IkModel| {
        let mut out = [0.0];
        let mut worst: f64 = 0.0;
        for k in 0..50 {
            let tip = -9.0 + 0.37 * k as f64;
            for dir in [0.1, -0.1] {
                m.predict(&[tip, dir], &mut out).unwrap();
                worst = worst.max((out[0] - (3.0 * tip + 40.0 * dir)).abs());
            }
        }
        worst
    };
    let (drowned, counted) = (err(&knn(1e-6)), err(&knn(1.0)));
    assert!(drowned > 2.0, "{drowned}");
    assert!(counted < 1.0, "{counted}");
}
