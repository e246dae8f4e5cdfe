//! The Rust side of python/bench/bench_predict.py: the same model files and
//! rows, the calls the bindings make (`IkModel::predict_clamped` for one row,
//! `IkModel::predict_batch` for the 2,000-row batch), so the Python and C
//! overheads read as the difference.
//!
//! The Python bench writes the files and runs this bench between its own
//! rounds; by hand:
//!
//!     TENDON_IK_BENCH_DIR=dir cargo bench -p tendon-ik-capi --bench bindings
//!
//! where `dir` holds `knn.json`, `elm.json`, `gmr.json`, `lwr.json`,
//! `batch.csv` (the batch's rows) and `one.csv` (the single row), as the
//! Python bench leaves them.

use std::path::PathBuf;

use divan::{Bencher, black_box};
use tendon_ik::dataset::io::read_csv;
use tendon_ik::learn::model::IkModel;
use tendon_ik::matrix::RowMatrix;

fn main() {
    divan::main();
}

const KINDS: [&str; 4] = ["knn", "elm", "gmr", "lwr"];

fn dir() -> PathBuf {
    PathBuf::from(std::env::var_os("TENDON_IK_BENCH_DIR").expect(
        "TENDON_IK_BENCH_DIR names the folder python/bench/bench_predict.py writes its models and rows to",
    ))
}

fn model(kind: &str) -> IkModel {
    let path = dir().join(format!("{kind}.json"));
    IkModel::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn rows(name: &str) -> RowMatrix {
    let path = dir().join(name);
    read_csv(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .data
}

#[divan::bench(args = KINDS)]
fn predict_one(bencher: Bencher, kind: &str) {
    let model = model(kind);
    let one = rows("one.csv");
    let mut out = vec![0.0; model.output_columns().len()];
    bencher.bench_local(|| {
        model
            .predict_clamped(black_box(one.row(0)), &mut out)
            .unwrap();
        black_box(&out);
    });
}

#[divan::bench(args = KINDS, sample_count = 30, sample_size = 1)]
fn predict_batch_2000(bencher: Bencher, kind: &str) {
    let model = model(kind);
    let batch = rows("batch.csv");
    bencher.bench_local(|| model.predict_batch(black_box(&batch)).unwrap());
}
