//! Loading a model starts no threads (the C and Python hosts load models
//! into control processes of their own): a KNN's or LWR's k-d tree is built
//! on the calling thread when a file is read, and only a fit splits it on
//! rayon's pool. One test in its own binary, so no other test has started
//! the pool first.

mod common;

use common::{collect, train_cmd};
use tendon_ik::learn::model::IkModel;

/// The threads of this process, as Linux lists them.
fn threads() -> usize {
    std::fs::read_dir("/proc/self/task").unwrap().count()
}

#[test]
#[cfg(target_os = "linux")]
fn loading_a_model_of_many_rows_starts_no_threads() {
    let dir = tempfile::tempdir().unwrap();
    // Above the tree's parallel split of 4,096 points.
    let data = collect(
        dir.path(),
        "data.csv",
        &["--samples", "6000", "--seed", "2"],
    );
    let mut models = Vec::new();
    for (model, k) in [("knn", "4"), ("lwr", "24")] {
        let out = dir.path().join(format!("{model}.json"));
        train_cmd(
            &data,
            &out,
            &["--model", model, "--k", k, "--test-fraction", "0"],
        )
        .assert()
        .success();
        models.push(out);
    }
    let before = threads();
    for path in &models {
        let m = IkModel::load(path).unwrap();
        let mut out = [0.0; 2];
        m.predict(&[30.0, 1.0, 1.0], &mut out).unwrap();
        assert!(out.iter().all(|v| v.is_finite()));
    }
    assert_eq!(threads(), before, "loading started threads");
}
