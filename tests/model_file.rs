//! The model file and the IkModel wrapper: round trips, query checks,
//! clamping to the actuator range seen in training, and novelty.

use tendon_ik::learn::Novelty;
use tendon_ik::learn::elm::ElmParams;
use tendon_ik::learn::gmr::GmrParams;
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::model::{Hyperparameters, IkModel, ModelError};
use tendon_ik::matrix::RowMatrix;

fn data() -> (RowMatrix, RowMatrix) {
    let n = 600;
    let mut x = Vec::new();
    let mut y = Vec::new();
    for i in 0..n {
        let t = i as f64 * 0.01;
        let (a, b, c) = (
            t.sin() * 30.0,
            (1.7 * t).cos() * 30.0,
            45.0 + 5.0 * (0.3 * t).sin(),
        );
        x.extend([c, a, b]);
        y.extend([a * 1.5 + 0.01 * b * b, b * 1.5 - 0.01 * a * a]);
    }
    (
        RowMatrix::from_vec(n, 3, x).unwrap(),
        RowMatrix::from_vec(n, 2, y).unwrap(),
    )
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

fn all_models() -> Vec<IkModel> {
    let (x, y) = data();
    [
        Hyperparameters::Gmr(GmrParams::new(5).seed(2)),
        Hyperparameters::Knn(KnnParams::new(2)),
        Hyperparameters::Elm(ElmParams::new(30).seed(2)),
    ]
    .iter()
    .map(|h| {
        IkModel::fit(
            h,
            &x,
            &y,
            &names(&["x_mm", "y_mm", "z_mm"]),
            &names(&["right", "left"]),
        )
        .unwrap()
    })
    .collect()
}

#[test]
fn saved_and_loaded_models_predict_the_same_bits() {
    let dir = tempfile::tempdir().unwrap();
    let (x, _) = data();
    for m in all_models() {
        let p = dir.path().join(format!("{}.json", m.kind()));
        m.save(&p).unwrap();
        let back = IkModel::load(&p).unwrap();
        assert_eq!(back.training_data_sha256(), m.training_data_sha256());
        assert_eq!(back.hyperparameters(), m.hyperparameters());
        let (a, _) = m.predict_batch(&x).unwrap();
        let (b, _) = back.predict_batch(&x).unwrap();
        assert_eq!(a, b, "{}", m.kind());
    }
}

#[test]
fn queries_of_the_wrong_width_or_with_nan_are_refused() {
    for m in all_models() {
        let mut out = [0.0; 2];
        assert!(matches!(
            m.predict(&[1.0, 2.0], &mut out),
            Err(ModelError::WidthMismatch {
                expected: 3,
                got: 2,
                ..
            })
        ));
        let e = m.predict(&[45.0, f64::NAN, 0.0], &mut out).unwrap_err();
        assert!(e.to_string().contains("'y_mm'"), "{e}");
        assert!(m.predict(&[45.0, 0.0, 0.0], &mut [0.0; 3]).is_err());
    }
}

/// Up to `FAR_LIMIT` half-ranges from the training inputs every learner
/// still answers with numbers (the limit's promise); beyond it, and where the
/// scaling itself overflows, the query is refused naming its column, where
/// KNN's weights would otherwise be 0/0 and GMR's responsibilities NaN.
#[test]
fn queries_beyond_the_far_limit_are_refused_and_inside_it_give_numbers() {
    use tendon_ik::learn::model::FAR_LIMIT;
    for m in all_models() {
        let s = m.input_scaler();
        let raw = |j: usize, scaled: f64| s.min[j] + (scaled + 1.0) * 0.5 * (s.max[j] - s.min[j]);
        let centre = [0, 1, 2].map(|j| raw(j, 0.0));
        for j in 0..3 {
            for sign in [-1.0, 1.0] {
                let mut q = centre;
                q[j] = raw(j, sign * 0.9 * FAR_LIMIT);
                let (mut out, mut std) = ([0.0; 2], [0.0; 2]);
                let info = m.predict(&q, &mut out).unwrap();
                assert!(out.iter().all(|v| v.is_finite()), "{}: {out:?}", m.kind());
                let novelty = match info.novelty {
                    Novelty::InputLogDensity(v) | Novelty::NearestInputDistance(v) => v,
                    other => panic!("{}: unexpected novelty {other:?}", m.kind()),
                };
                assert!(novelty.is_finite(), "{}: novelty {novelty}", m.kind());
                if m.predict_std(&q, &mut std).unwrap() {
                    assert!(std.iter().all(|v| v.is_finite()), "{}: {std:?}", m.kind());
                }
                q[j] = raw(j, sign * 2.0 * FAR_LIMIT);
                let column = ["'x_mm'", "'y_mm'", "'z_mm'"][j];
                for value in [q[j], sign * f64::MAX] {
                    q[j] = value;
                    let e = m.predict(&q, &mut out).unwrap_err();
                    assert!(matches!(e, ModelError::FarQuery { index, .. } if index == j));
                    assert!(e.to_string().contains(column), "{e}");
                    assert!(m.predict_std(&q, &mut std).is_err());
                }
            }
        }
    }
}

#[test]
fn far_targets_are_clamped_and_flagged_as_novel() {
    for m in all_models() {
        let mut near = [0.0; 2];
        let mut far = [0.0; 2];
        let info_near = m.predict(&[45.0, 0.0, 30.0], &mut near).unwrap();
        let info_far = m.predict(&[45.0, 900.0, -900.0], &mut far).unwrap();
        for (j, v) in far.iter().enumerate() {
            assert!(v.is_finite());
            assert!(*v >= m.output_scaler().min[j] - 1e-9 && *v <= m.output_scaler().max[j] + 1e-9);
        }
        match (info_near.novelty, info_far.novelty) {
            (Novelty::InputLogDensity(a), Novelty::InputLogDensity(b)) => assert!(b < a),
            (Novelty::NearestInputDistance(a), Novelty::NearestInputDistance(b)) => {
                assert!(b > 10.0 * a.max(1e-3))
            }
            other => panic!("{}: unexpected novelty {other:?}", m.kind()),
        }
        // KNN averages training outputs and cannot leave their range; the others extrapolate.
        if m.kind() != "knn" {
            assert!(
                info_far.clamped,
                "{}: a target 900 mm away must hit the clamp",
                m.kind()
            );
        }
    }
}

#[test]
fn the_training_hash_changes_with_the_data() {
    let (x, mut y) = data();
    let cols_in = names(&["x_mm", "y_mm", "z_mm"]);
    let cols_out = names(&["right", "left"]);
    let h = Hyperparameters::Knn(KnnParams::new(2));
    let a = IkModel::fit(&h, &x, &y, &cols_in, &cols_out).unwrap();
    y.set(7, 1, y.get(7, 1) + 1e-9);
    let b = IkModel::fit(&h, &x, &y, &cols_in, &cols_out).unwrap();
    assert_ne!(a.training_data_sha256(), b.training_data_sha256());
    assert_eq!(a.training_data_sha256().len(), 64);
}

/// A batch of several rayon blocks, with every 97th query far outside the
/// workspace: row for row the bits of single queries, and the clamped rows
/// counted exactly; a NaN anywhere refuses the whole batch, naming its column.
#[test]
fn a_parallel_batch_matches_single_queries_and_counts_clamping() {
    let n = 1000;
    let q: Vec<f64> = (0..n)
        .flat_map(|i| {
            let t = i as f64 * 0.013;
            let far = if i % 97 == 0 { 900.0 } else { 0.0 };
            [
                45.0 + 4.0 * t.cos(),
                25.0 * t.sin() + far,
                25.0 * (1.3 * t).cos() - far,
            ]
        })
        .collect();
    let q = RowMatrix::from_vec(n, 3, q).unwrap();
    for m in all_models() {
        let (batch, n_clamped) = m.predict_batch(&q).unwrap();
        let mut expected_clamped = 0;
        let mut one = [0.0; 2];
        for r in 0..n {
            expected_clamped += usize::from(m.predict_clamped(q.row(r), &mut one).unwrap());
            assert_eq!(batch.row(r), &one[..], "{} row {r}", m.kind());
        }
        assert_eq!(n_clamped, expected_clamped, "{}", m.kind());
        if m.kind() != "knn" {
            assert!(n_clamped > 0, "{}: the far rows should clamp", m.kind());
        }
        let mut bad = q.clone();
        bad.set(700, 2, f64::NAN);
        let e = m.predict_batch(&bad).unwrap_err();
        assert!(e.to_string().contains("'z_mm'"), "{e}");
    }
}

/// A learner's refusal stays whole beneath the model's error: a caller can
/// downcast the `source()` to the learner's own error type, and the shape
/// checks shared with the learners come through as `DataError`.
#[test]
fn fit_errors_keep_the_learners_error_as_their_source() {
    use std::error::Error as _;
    use tendon_ik::learn::data::DataError;
    use tendon_ik::learn::knn::KnnError;
    let (x, y) = data();
    let cols_in = names(&["x_mm", "y_mm", "z_mm"]);
    let cols_out = names(&["right", "left"]);
    let (x2, y2) = (x.select_rows(&[0, 1]), y.select_rows(&[0, 1]));
    let e = IkModel::fit(
        &Hyperparameters::Knn(KnnParams::new(5)),
        &x2,
        &y2,
        &cols_in,
        &cols_out,
    )
    .unwrap_err();
    assert!(matches!(e, ModelError::Fit { kind: "knn", .. }), "{e:?}");
    let source = e.source().expect("the learner's error is the source");
    assert!(source.downcast_ref::<KnnError>().is_some(), "{source:?}");
    assert!(
        source.to_string().contains("only 2 training rows"),
        "{source}"
    );
    assert!(!e.to_string().contains("only 2"), "not repeated: {e}");

    let e = IkModel::fit(
        &Hyperparameters::Elm(ElmParams::new(0)),
        &x,
        &y,
        &cols_in,
        &cols_out,
    )
    .unwrap_err();
    assert!(matches!(e, ModelError::Params { kind: "elm", .. }), "{e:?}");
    assert!(e.source().is_some());

    let e = IkModel::fit(
        &Hyperparameters::Knn(KnnParams::new(2)),
        &x,
        &y.select_rows(&[0, 1, 2]),
        &cols_in,
        &cols_out,
    )
    .unwrap_err();
    assert!(
        matches!(e, ModelError::Data(DataError::RowMismatch { .. })),
        "{e:?}"
    );

    let mut bad = x.clone();
    bad.set(0, 1, f64::INFINITY);
    let e = IkModel::fit(
        &Hyperparameters::Knn(KnnParams::new(2)),
        &bad,
        &y,
        &cols_in,
        &cols_out,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("row 1, column 'y_mm' is inf"),
        "1-based, by name: {e}"
    );
}

/// A saved model of each learner as JSON, for the loading tests to corrupt.
fn model_json() -> Vec<(IkModel, serde_json::Value)> {
    all_models()
        .into_iter()
        .map(|m| {
            let dir = tempfile::tempdir().unwrap();
            let p = dir.path().join("m.json");
            m.save(&p).unwrap();
            let v = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
            (m, v)
        })
        .collect()
}

fn load_err(v: &serde_json::Value) -> String {
    let e = IkModel::from_json_bytes(v.to_string().as_bytes(), "m.json")
        .expect_err("the corrupt model must be refused");
    let mut text = e.to_string();
    let mut s = std::error::Error::source(&e);
    while let Some(inner) = s {
        text.push_str(": ");
        text.push_str(&inner.to_string());
        s = inner.source();
    }
    text
}

/// Scalers whose `min` and `max` differ in length used to pass loading and
/// index past the shorter one at the first query.
#[test]
fn scalers_with_min_and_max_of_different_lengths_are_refused_naming_the_field() {
    for (_, v) in model_json() {
        for field in ["input_scaler", "output_scaler"] {
            for side in ["min", "max"] {
                let mut bad = v.clone();
                bad[field][side].as_array_mut().unwrap().pop();
                let e = load_err(&bad);
                assert!(e.contains(field) && e.contains(side), "{field}.{side}: {e}");
            }
        }
    }
}

/// +-1e308 is finite, but its span is not: every prediction came back
/// `NaN` or `inf`.
#[test]
fn a_scaler_whose_span_overflows_is_refused() {
    for (_, v) in model_json() {
        let mut bad = v.clone();
        bad["output_scaler"]["min"][0] = serde_json::json!(-1e308);
        bad["output_scaler"]["max"][0] = serde_json::json!(1e308);
        let e = load_err(&bad);
        assert!(e.contains("output_scaler") && e.contains("overflow"), "{e}");
    }
}

#[test]
fn repeated_or_shared_column_names_and_a_wrong_kind_are_refused() {
    for (m, v) in model_json() {
        let mut dup = v.clone();
        dup["input_columns"][1] = dup["input_columns"][0].clone();
        let e = load_err(&dup);
        assert!(
            e.contains("input_columns") && e.contains("'x_mm' twice"),
            "{e}"
        );
        let mut dup = v.clone();
        dup["output_columns"][1] = dup["output_columns"][0].clone();
        let e = load_err(&dup);
        assert!(
            e.contains("output_columns") && e.contains("'right' twice"),
            "{e}"
        );
        let mut both = v.clone();
        both["output_columns"][0] = serde_json::json!("y_mm");
        let e = load_err(&both);
        assert!(e.contains("'y_mm' is both an input and an output"), "{e}");
        let other = if m.kind() == "knn" { "elm" } else { "knn" };
        let mut kind = v.clone();
        kind["hyperparameters"] = match other {
            "knn" => serde_json::to_value(Hyperparameters::Knn(KnnParams::new(2))).unwrap(),
            _ => serde_json::to_value(Hyperparameters::Elm(ElmParams::new(30))).unwrap(),
        };
        let e = load_err(&kind);
        assert!(
            e.contains(&format!("hyperparameters.kind is '{other}'"))
                && e.contains(&format!("fitted learner is '{}'", m.kind())),
            "{e}"
        );
    }
}

#[test]
fn a_negative_or_fractional_format_version_is_reported_as_what_it_is() {
    let (_, v) = model_json().remove(1);
    for (version, shown) in [
        (serde_json::json!(-1), "-1"),
        (serde_json::json!(1.5), "1.5"),
        (serde_json::json!("1"), "\"1\""),
    ] {
        let mut bad = v.clone();
        bad["format_version"] = version;
        let e = load_err(&bad);
        assert!(
            e.contains(&format!("'format_version' is {shown}")) && !e.contains("missing"),
            "{e}"
        );
    }
    let mut rows = v.clone();
    rows["training_rows"] = serde_json::json!(u64::MAX);
    assert!(load_err(&rows).contains("training_rows is 18446744073709551615"));
    let mut none = v.clone();
    none.as_object_mut().unwrap().remove("format_version");
    assert!(load_err(&none).contains("missing 'format_version'"));
}

/// The format was shown in Rust's debug form: `'format' is
/// Some("something-else")`, and `None` for a file without one.
#[test]
fn a_foreign_format_is_shown_as_the_file_spells_it() {
    let (_, v) = model_json().remove(1);
    for (format, shown) in [
        (
            Some(serde_json::json!("something-else")),
            "'format' is \"something-else\",",
        ),
        (Some(serde_json::json!(5)), "'format' is 5,"),
        (None, "'format' is missing,"),
    ] {
        let mut bad = v.clone();
        match format {
            Some(f) => bad["format"] = f,
            None => drop(bad.as_object_mut().unwrap().remove("format")),
        }
        let e = load_err(&bad);
        assert!(
            e.contains(shown) && !e.contains("Some(") && !e.contains("None"),
            "{e}"
        );
    }
}

/// A model file with a byte-order mark was "not a valid model file:
/// expected value at line 1 column 1", though CSV and TOML files with one
/// are read.
#[test]
fn a_model_file_with_a_byte_order_mark_loads() {
    for (m, v) in model_json() {
        let mut bytes = b"\xef\xbb\xbf".to_vec();
        bytes.extend(serde_json::to_vec(&v).unwrap());
        let back = IkModel::from_json_bytes(&bytes, "bom.json").unwrap();
        assert_eq!(back.hyperparameters(), m.hyperparameters());
    }
}

/// A KNN file whose stored rows were 1e300 loaded, and then every
/// prediction was NaN, blamed on the query file's row 2.
#[test]
fn stored_training_inputs_outside_the_scaled_range_are_refused_at_loading() {
    let mut refused = 0;
    for (m, v) in model_json() {
        let mut bad = v.clone();
        let Some(kind) = ["knn", "lwr"]
            .into_iter()
            .find(|k| bad["fitted"][*k]["inputs"]["data"].is_array())
        else {
            continue;
        };
        bad["fitted"][kind]["inputs"]["data"][3] = serde_json::json!(1e300);
        let e = load_err(&bad);
        assert!(
            e.contains("m.json") && e.contains("stored training input at row 2, column 1 is 1e300"),
            "{}: {e}",
            m.hyperparameters().summary()
        );
        refused += 1;
    }
    assert!(refused > 0, "no KNN or LWR model among the fixtures");
}

/// 1e308 is finite, so it passed the training checks, but `2 (x - min)`
/// overflowed: the learner then reported "inputs row 48, column 0 is inf".
#[test]
fn a_training_value_that_overflows_scaling_is_named_as_such() {
    let (mut x, y) = data();
    x.set(47, 0, 1.7e308);
    let e = IkModel::fit(
        &Hyperparameters::Knn(KnnParams::new(2)),
        &x,
        &y,
        &names(&["x_mm", "y_mm", "z_mm"]),
        &names(&["right", "left"]),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("row 48, column 'x_mm'") && e.contains("overflowed"),
        "{e}"
    );
}
