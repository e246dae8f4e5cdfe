//! The ABI's contract: the same bits as the library, errors instead of
//! undefined behaviour, concurrent readers, and a header that is not stale.

use std::ffi::CString;
use std::ptr::{null, null_mut};

use tendon_ik::learn::elm::ElmParams;
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::model::{History, Hyperparameters, IkModel};
use tendon_ik::learn::select::ModelKind;
use tendon_ik::matrix::RowMatrix;
use tendon_ik::workflow::{RowsConfig, Silent, train_rows};

use super::*;

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// A KNN model from three inputs to two outputs, saved to a file.
fn saved_model(dir: &Path) -> (IkModel, CString) {
    saved_model_of(dir, Hyperparameters::Knn(KnnParams::new(2)))
}

/// A model of `hyper` from three inputs to two outputs, saved to a file.
fn saved_model_of(dir: &Path, hyper: Hyperparameters) -> (IkModel, CString) {
    let n = 60;
    let x: Vec<f64> = (0..n * 3)
        .map(|i| ((i * 7919) % 101) as f64 / 10.0)
        .collect();
    let y: Vec<f64> = (0..n)
        .flat_map(|i| [x[3 * i] + x[3 * i + 1], x[3 * i + 2] * 2.0])
        .collect();
    let model = IkModel::fit(
        &hyper,
        &RowMatrix::from_vec(n, 3, x).unwrap(),
        &RowMatrix::from_vec(n, 2, y).unwrap(),
        &names(&["x_mm", "y_mm", "z_mm"]),
        &names(&["right", "left"]),
    )
    .unwrap();
    let path = dir.join(format!("{}.json", model.kind()));
    model.save(&path).unwrap();
    (model, CString::new(path.to_str().unwrap()).unwrap())
}

fn load(path: &CString) -> *mut TikModel {
    let mut m = null_mut();
    let mut err = null_mut();
    assert_eq!(
        unsafe { tik_model_load(path.as_ptr(), &mut m, &mut err) },
        TikStatus::Ok
    );
    assert!(err.is_null() && !m.is_null());
    m
}

#[test]
fn predictions_are_the_librarys_bits() {
    let dir = tempfile::tempdir().unwrap();
    let (model, path) = saved_model(dir.path());
    let m = load(&path);
    assert_eq!(unsafe { tik_model_n_inputs(m) }, 3);
    assert_eq!(unsafe { tik_model_n_outputs(m) }, 2);
    for q in [[1.0, 2.0, 3.0], [0.5, 9.0, 4.25], [100.0, -3.0, 0.0]] {
        let mut want = [0.0; 2];
        model.predict_clamped(&q, &mut want).unwrap();
        let mut got = [0.0; 2];
        assert_eq!(
            unsafe { tik_model_predict(m, q.as_ptr(), 3, got.as_mut_ptr(), 2) },
            TikStatus::Ok
        );
        assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits));
        let (mut nov, mut kind) = (0.0, TikNoveltyKind::None);
        assert_eq!(
            unsafe { tik_model_novelty(m, q.as_ptr(), 3, &mut nov, &mut kind) },
            TikStatus::Ok
        );
        assert_eq!(kind, TikNoveltyKind::NearestInputDistance);
        assert_eq!(
            Novelty::NearestInputDistance(nov),
            model.predict(&q, &mut want).unwrap().novelty
        );
        // KNN's variance is the square of the library's standard deviation.
        let mut var = [0.0; 2];
        assert_eq!(
            unsafe { tik_model_variance(m, q.as_ptr(), 3, var.as_mut_ptr(), 2) },
            TikStatus::Ok
        );
        let mut std = [0.0; 2];
        assert!(model.predict_std(&q, &mut std).unwrap());
        assert_eq!(var.map(f64::to_bits), std.map(|s| (s * s).to_bits()));
    }
    unsafe { tik_model_free(m) };
}

#[test]
fn a_model_without_a_spread_says_so_and_leaves_nan() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = saved_model_of(dir.path(), Hyperparameters::Elm(ElmParams::new(10)));
    let m = load(&path);
    let q = [1.0, 2.0, 3.0];
    let mut var = [0.0; 2];
    assert_eq!(
        unsafe { tik_model_variance(m, q.as_ptr(), 3, var.as_mut_ptr(), 2) },
        TikStatus::NoVariance
    );
    assert!(var.iter().all(|v| v.is_nan()));
    unsafe { tik_model_free(m) };
}

#[test]
fn concurrent_readers_get_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let (model, path) = saved_model(dir.path());
    let m = load(&path) as usize;
    let threads: Vec<_> = (0..4)
        .map(|t| {
            let model = model.clone();
            std::thread::spawn(move || {
                for i in 0..2000 {
                    let q = [(i % 97) as f64 / 9.0, t as f64, (i % 13) as f64];
                    let mut want = [0.0; 2];
                    model.predict_clamped(&q, &mut want).unwrap();
                    let mut got = [0.0; 2];
                    let s = unsafe {
                        tik_model_predict(m as *const TikModel, q.as_ptr(), 3, got.as_mut_ptr(), 2)
                    };
                    assert_eq!(s, TikStatus::Ok);
                    assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits));
                }
            })
        })
        .collect();
    for t in threads {
        t.join().unwrap();
    }
    unsafe { tik_model_free(m as *mut TikModel) };
}

#[test]
fn null_pointers_and_wrong_sizes_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = saved_model(dir.path());
    let m = load(&path);
    let q = [1.0, 2.0, 3.0];
    let mut out = [0.0; 2];
    unsafe {
        assert_eq!(
            tik_model_predict(null(), q.as_ptr(), 3, out.as_mut_ptr(), 2),
            TikStatus::NullPointer
        );
        assert_eq!(
            tik_model_predict(m, null(), 3, out.as_mut_ptr(), 2),
            TikStatus::NullPointer
        );
        assert_eq!(
            tik_model_predict(m, q.as_ptr(), 3, null_mut(), 2),
            TikStatus::NullPointer
        );
        assert_eq!(
            tik_model_predict(m, q.as_ptr(), 2, out.as_mut_ptr(), 2),
            TikStatus::Size
        );
        assert!(out.iter().all(|v| v.is_nan()), "{out:?}");
        out = [0.0; 2];
        assert_eq!(
            tik_model_predict(m, q.as_ptr(), 3, out.as_mut_ptr(), 1),
            TikStatus::Size
        );
        assert!(
            out[0].is_nan() && out[1] == 0.0,
            "only the n_out given are written"
        );
        let nan = [1.0, f64::NAN, 3.0];
        assert_eq!(
            tik_model_predict(m, nan.as_ptr(), 3, out.as_mut_ptr(), 2),
            TikStatus::BadInput
        );
        assert!(out.iter().all(|v| v.is_nan()));
        let mut nov = 0.0;
        assert_eq!(
            tik_model_novelty(m, nan.as_ptr(), 3, &mut nov, null_mut()),
            TikStatus::BadInput
        );
        assert_eq!(
            tik_model_novelty(m, q.as_ptr(), 4, &mut nov, null_mut()),
            TikStatus::Size
        );
        assert_eq!(
            tik_model_novelty(m, q.as_ptr(), 3, null_mut(), null_mut()),
            TikStatus::NullPointer
        );
        assert_eq!(tik_model_n_inputs(null()), 0);
        assert!(tik_error_message(null()).is_null());
        tik_model_free(null_mut());
        tik_error_free(null_mut());
        assert_eq!(
            tik_model_load(path.as_ptr(), null_mut(), null_mut()),
            TikStatus::NullPointer
        );
        let mut h = null_mut();
        assert_eq!(
            tik_model_load(null(), &mut h, null_mut()),
            TikStatus::NullPointer
        );
        assert!(h.is_null());
        tik_model_free(m);
    }
}

#[test]
fn a_bad_file_is_refused_with_the_librarys_message() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, b"{\"format\": \"something-else\"}").unwrap();
    for (path, want) in [
        (bad.clone(), "bad.json"),
        (dir.path().join("missing.json"), "missing.json"),
    ] {
        let c = CString::new(path.to_str().unwrap()).unwrap();
        let mut m = null_mut();
        let mut err = null_mut();
        assert_eq!(
            unsafe { tik_model_load(c.as_ptr(), &mut m, &mut err) },
            TikStatus::Load
        );
        assert!(m.is_null() && !err.is_null());
        let msg = unsafe { CStr::from_ptr(tik_error_message(err)) }
            .to_str()
            .unwrap()
            .to_string();
        let lib = IkModel::load(&path).unwrap_err();
        assert!(
            msg.contains(want) && msg.starts_with(&lib.to_string()),
            "{msg}"
        );
        unsafe { tik_error_free(err) };
    }
}

#[test]
fn a_panic_becomes_a_status() {
    let prev = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let s = guard(|| panic!("a bug"));
    std::panic::set_hook(prev);
    assert_eq!(s, TikStatus::Panic);
}

#[test]
fn names_and_the_history_lag_say_how_to_fill_a_query() {
    let dir = tempfile::tempdir().unwrap();
    let (_, path) = saved_model(dir.path());
    let m = load(&path);
    let name = |p: *const c_char| unsafe { CStr::from_ptr(p) }.to_str().unwrap().to_string();
    let inputs: Vec<String> = (0..3)
        .map(|i| name(unsafe { tik_model_input_name(m, i) }))
        .collect();
    assert_eq!(inputs, ["x_mm", "y_mm", "z_mm"]);
    assert_eq!(name(unsafe { tik_model_output_name(m, 1) }), "left");
    assert!(unsafe { tik_model_input_name(m, 3) }.is_null());
    assert!(unsafe { tik_model_output_name(m, 2) }.is_null());
    assert_eq!(unsafe { tik_model_history_lag(m) }, 0);
    unsafe { tik_model_free(m) };
    assert!(unsafe { tik_model_input_name(null(), 0) }.is_null());
    assert_eq!(unsafe { tik_model_history_lag(null()) }, 0);

    // A history-aware model: its query is the tip, then the history.
    let n = 80;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
    let x =
        RowMatrix::from_vec(n, 3, (0..n * 3).map(|i| ((i * 37) % 29) as f64).collect()).unwrap();
    let y =
        RowMatrix::from_vec(n, 2, (0..n * 2).map(|i| ((i * 13) % 17) as f64).collect()).unwrap();
    let history = History::parse("prev-command,direction,lag=3").unwrap();
    let rows = RowsConfig {
        value: Some(2),
        test_fraction: 0.0,
        history,
        ..RowsConfig::new(ModelKind::Knn)
    };
    let (cols_in, cols_out) = (names(&["x_mm", "y_mm", "z_mm"]), names(&["right", "left"]));
    let fit = train_rows(&x, &y, Some(&t), &cols_in, &cols_out, &rows, &Silent).unwrap();
    let file = dir.path().join("history.json");
    fit.model.save(&file).unwrap();
    let m = load(&CString::new(file.to_str().unwrap()).unwrap());
    let width = unsafe { tik_model_n_inputs(m) };
    let query: Vec<String> = (0..width)
        .map(|i| name(unsafe { tik_model_input_name(m, i) }))
        .collect();
    assert_eq!(
        query,
        [
            "x_mm",
            "y_mm",
            "z_mm",
            "prev_right",
            "prev_left",
            "dir_x_mm",
            "dir_y_mm",
            "dir_z_mm"
        ]
    );
    assert_eq!(unsafe { tik_model_history_lag(m) }, 3);
    unsafe { tik_model_free(m) };
}

#[test]
fn version_is_the_crates() {
    let v = unsafe { CStr::from_ptr(tik_version()) }.to_str().unwrap();
    assert_eq!(v, env!("CARGO_PKG_VERSION"));
}

/// Regenerates the header from this crate and compares it with the checked-in
/// one; `TIK_BLESS=1` writes it instead.
#[test]
fn header() {
    let crate_dir = env!("CARGO_MANIFEST_DIR");
    let config = cbindgen::Config::from_file(format!("{crate_dir}/cbindgen.toml")).unwrap();
    let mut fresh = Vec::new();
    cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .expect("cbindgen parses the crate")
        .write(&mut fresh);
    let path = Path::new(crate_dir).join("../include/tendon_ik.h");
    if std::env::var_os("TIK_BLESS").is_some() {
        std::fs::write(&path, &fresh).unwrap();
        return;
    }
    let checked_in = std::fs::read(&path).unwrap_or_default();
    assert!(
        checked_in == fresh,
        "include/tendon_ik.h is stale: regenerate it with `TIK_BLESS=1 cargo test -p tendon-ik-capi header` and commit it"
    );
}
