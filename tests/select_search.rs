//! The search `train` and `select` share: it grows past its starting grid
//! until the choice is inside, says when a choice is at the edge, and is
//! deterministic with folds; the ELM's linear part.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tendon_ik::learn::elm::ElmParams;
use tendon_ik::learn::model::Hyperparameters;
use tendon_ik::learn::select::{
    GMR_REG_COVAR_GRID, ModelKind, Search, Stop, Validation, ValidationSplit, search,
};
use tendon_ik::learn::{Learner, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

fn columns(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// `n` rows of a 2-D mixture of 20 well separated round components (a 5 x 4
/// grid of centres), split into one input and one output column.
fn mixture_of_20(n: usize, seed: u64) -> (RowMatrix, RowMatrix) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = RowMatrix::zeros(n, 1);
    let mut y = RowMatrix::zeros(n, 1);
    for i in 0..n {
        let c = i % 20;
        let (cx, cy) = ((c % 5) as f64 * 10.0, (c / 5) as f64 * 10.0);
        // A sum of uniforms: round, light-tailed, sd about 0.6.
        let g = |rng: &mut ChaCha8Rng| (0..4).map(|_| rng.random_range(-0.5..0.5)).sum::<f64>();
        x.set(i, 0, cx + 1.2 * g(&mut rng));
        y.set(i, 0, cy + 1.2 * g(&mut rng));
    }
    (x, y)
}

fn gmr_search(values: Vec<usize>, grow: bool) -> tendon_ik::learn::select::Sweep {
    gmr_search_on(2000, values, grow, GMR_REG_COVAR_GRID.to_vec())
}

/// The GMR search on `n` rows of the 20-component mixture, with the
/// regularisations `regs` (empty: BIC chooses, under the plain cap).
fn gmr_search_on(
    n: usize,
    values: Vec<usize>,
    grow: bool,
    regs: Vec<f64>,
) -> tendon_ik::learn::select::Sweep {
    let (x, y) = mixture_of_20(n, 5);
    let split = ValidationSplit::new(&x, &y, 1);
    let (ic, oc) = (columns(&["a"]), columns(&["b"]));
    let mut plan = Search::wide(ModelKind::Gmr, 3);
    plan.values = values;
    plan.grow = grow;
    plan.reg_covar = regs;
    search(ModelKind::Gmr, &plan, &[split.data(&ic, &oc)], &|| {}).unwrap()
}

/// BIC's search (no regularisation grid), the density's criterion: on a
/// mixture of 20 components it grows past the starting grid's 15.
#[test]
fn the_gmr_search_grows_past_15_until_bic_turns_on_a_20_component_mixture() {
    let s = gmr_search_on(2000, ModelKind::Gmr.default_range(), true, Vec::new());
    let values: Vec<usize> = s.points.iter().map(|p| p.value).collect();
    assert!(s.best > 15, "chose {} over {values:?}", s.best);
    assert_eq!(s.stop, Stop::Turned, "{values:?}");
    assert!(!s.at_edge && s.warning.is_none(), "{:?}", s.warning);
    assert!(s.criterion.contains("BIC"), "{}", s.criterion);
    // The whole curve: the starting grid and the values grown past it,
    // at least EDGE_WINDOW of them after the choice.
    assert_eq!(&values[..15], &(1..=15).collect::<Vec<_>>()[..]);
    let at = values.iter().position(|&v| v == s.best).unwrap();
    assert!(values.len() - at > 3, "{values:?}");
    assert!(s.points.iter().all(|p| p.bic.is_some()));
    assert!(s.point_reg_covar.is_empty());
}

/// `n` rows of y = sin(8 pi x) on [0, 1] with a little noise: a regression
/// whose validation accuracy keeps improving with the components (each
/// holds a short, nearly straight piece) well past 15.
fn wave(n: usize, seed: u64) -> (RowMatrix, RowMatrix) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = RowMatrix::zeros(n, 1);
    let mut y = RowMatrix::zeros(n, 1);
    for i in 0..n {
        let t: f64 = rng.random_range(0.0..1.0);
        x.set(i, 0, t);
        y.set(
            i,
            0,
            (8.0 * std::f64::consts::PI * t).sin() + 0.01 * rng.random_range(-1.0..1.0),
        );
    }
    (x, y)
}

/// Two fitting rows per free parameter of a full covariance cap the
/// unregularised search (BIC's); with the covariance regularisation chosen
/// by validation, the cap is a component's dimension plus one rows per
/// component, and the search passes the plain cap while validation keeps
/// improving. 200 rows: 180 fitting rows, six free parameters per
/// component of the 2-D joint, a plain cap of 15.
#[test]
fn a_regularised_gmr_search_grows_past_the_plain_cap() {
    assert_eq!(ModelKind::Gmr.cap(180, 2).0, 15);
    assert_eq!(ModelKind::Gmr.regularised_cap(180, 2).0, 60);
    assert_eq!(ModelKind::Gmr.cap(815, 12).0, 4);
    assert_eq!(ModelKind::Gmr.regularised_cap(815, 12).0, 62);
    assert_eq!(
        ModelKind::Knn.regularised_cap(815, 12),
        ModelKind::Knn.cap(815, 12)
    );
    let (x, y) = wave(200, 9);
    let split = ValidationSplit::new(&x, &y, 1);
    let (ic, oc) = (columns(&["a"]), columns(&["b"]));
    let run = |regs: Vec<f64>| {
        let mut plan = Search::wide(ModelKind::Gmr, 3);
        plan.reg_covar = regs;
        search(ModelKind::Gmr, &plan, &[split.data(&ic, &oc)], &|| {}).unwrap()
    };
    let plain = run(Vec::new());
    let plain_values: Vec<usize> = plain.points.iter().map(|p| p.value).collect();
    assert!(plain_values.iter().all(|&v| v <= 15), "{plain_values:?}");
    let grown = run(GMR_REG_COVAR_GRID.to_vec());
    let values: Vec<usize> = grown.points.iter().map(|p| p.value).collect();
    assert!(grown.best > 15, "chose {} over {values:?}", grown.best);
    // Whether the curve turns before the regularised cap depends on EM's
    // draws; either way the search stopped on its own rule, never past
    // that cap.
    assert!(
        matches!(grown.stop, Stop::Turned | Stop::Cap),
        "{:?} over {values:?}",
        grown.stop
    );
    assert!(values.iter().all(|&v| v <= 60), "{values:?}");
    assert!(
        grown.criterion.contains("regularisation"),
        "{}",
        grown.criterion
    );
    assert_eq!(grown.point_reg_covar.len(), values.len());
}

#[test]
fn a_range_too_small_gives_an_edge_warning() {
    // BIC's choice on the 20-component mixture (the edge rule is the same
    // whatever the criterion).
    let s = gmr_search_on(2000, (1..=6).collect(), false, Vec::new());
    assert_eq!((s.best, s.stop), (6, Stop::FixedRange));
    assert!(s.at_edge);
    let w = s.warning.expect("a warning");
    assert!(w.contains("components = 6") && w.contains("--range"), "{w}");
    // The same range from below: k = 25..30 on this mixture is past BIC's
    // optimum.
    let low = gmr_search_on(2000, (25..=28).collect(), false, Vec::new());
    assert_eq!(low.best, 25);
    assert!(low.at_edge && low.warning.unwrap().contains("smallest"));
}

/// A smooth 3 -> 2 map with a little noise, for KNN and the ELM.
fn smooth(n: usize, seed: u64) -> (RowMatrix, RowMatrix) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = RowMatrix::zeros(n, 3);
    let mut y = RowMatrix::zeros(n, 2);
    for i in 0..n {
        let v: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        x.row_mut(i).copy_from_slice(&v);
        let e: f64 = rng.random_range(-0.02..0.02);
        y.row_mut(i)
            .copy_from_slice(&[(2.0 * v[0]).sin() + v[1] * v[2] + e, v[0] * v[1] - e]);
    }
    (x, y)
}

#[test]
fn k_fold_search_is_deterministic_per_seed() {
    let (x, y) = smooth(400, 2);
    let (ic, oc) = (columns(&["a", "b", "c"]), columns(&["u", "v"]));
    let run = |split_seed: u64| {
        let folds = ValidationSplit::folds(&x, &y, 4, Validation::Random, split_seed);
        let data: Vec<_> = folds.iter().map(|f| f.data(&ic, &oc)).collect();
        let plan = Search::fixed(&[1, 3, 6, 12], 1, 7);
        let s = search(ModelKind::Knn, &plan, &data, &|| {}).unwrap();
        assert_eq!(s.folds, 4);
        s.points
            .iter()
            .map(|p| (p.value, p.validation_accuracy_pct.clone()))
            .collect::<Vec<_>>()
    };
    assert_eq!(run(11), run(11));
    assert_ne!(run(11), run(12), "the folds do not depend on the seed");
}

#[test]
fn the_elm_search_chooses_a_ridge_per_size_and_carries_it_into_the_choice() {
    let (x, y) = smooth(600, 4);
    let (ic, oc) = (columns(&["a", "b", "c"]), columns(&["u", "v"]));
    let split = ValidationSplit::new(&x, &y, 1);
    let mut plan = Search::wide(ModelKind::Elm, 1);
    plan.values = vec![10, 40, 160];
    plan.grow = false;
    plan.repeats = 2;
    plan.linear = true;
    let s = search(ModelKind::Elm, &plan, &[split.data(&ic, &oc)], &|| {}).unwrap();
    assert!(s.points.iter().all(|p| p.ridge.is_some_and(|r| r > 0.0)));
    let Hyperparameters::Elm(p) = &s.hyperparameters else {
        panic!("{:?}", s.hyperparameters)
    };
    let p = p.check_ref().unwrap();
    let point = s.points.iter().find(|q| q.value == s.best).unwrap();
    assert_eq!((p.n_hidden(), Some(p.ridge())), (s.best, point.ridge));
    assert!(p.linear());
}

/// Exactly affine data: the linear part fits it exactly, with any hidden
/// layer and with the least-squares or a (negligible) ridge solve; without
/// the linear part the sigmoids only approximate it.
#[test]
fn an_elm_with_a_linear_part_is_exact_on_affine_data() {
    let (x, _) = smooth(300, 9);
    let y = RowMatrix::from_vec(
        300,
        2,
        x.rows()
            .flat_map(|r| [0.5 + 2.0 * r[0] - r[1] + 0.25 * r[2], -1.0 + 3.0 * r[2]])
            .collect(),
    )
    .unwrap();
    let (q, _) = smooth(50, 10);
    let truth = |r: &[f64]| [0.5 + 2.0 * r[0] - r[1] + 0.25 * r[2], -1.0 + 3.0 * r[2]];
    let worst = |elm: &tendon_ik::learn::elm::Elm| {
        q.rows()
            .map(|r| {
                let mut out = [0.0; 2];
                elm.predict_into(r, &mut out);
                let t = truth(r);
                (out[0] - t[0]).abs().max((out[1] - t[1]).abs())
            })
            .fold(0.0, f64::max)
    };
    for ridge in [1e-12, 0.0] {
        let elm = ElmParams::new(8)
            .linear(true)
            .ridge(ridge)
            .seed(2)
            .check()
            .unwrap()
            .fit(&x, &y)
            .unwrap();
        assert!(worst(&elm) < 1e-9, "ridge {ridge}: {}", worst(&elm));
        assert_eq!(elm.linear_weights().unwrap().n_rows(), 4);
        // A batch gives the bits of single queries.
        let batch = elm.predict_batch(&q);
        for (i, r) in q.rows().enumerate() {
            let mut out = [0.0; 2];
            elm.predict_into(r, &mut out);
            assert_eq!(batch.row(i), &out);
        }
    }
    let plain = ElmParams::new(8)
        .seed(2)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    assert!(worst(&plain) > 1e-6, "{}", worst(&plain));
}

/// The ridge criterion reaches every candidate and the report: PRESS and GCV
/// score the same penalties on the same rows and may pick different ones,
/// each sweep says which criterion chose, and the choice keeps the penalty
/// its criterion measured at the chosen size.
#[test]
fn the_ridge_criterion_chooses_each_candidates_penalty_and_is_reported() {
    use tendon_ik::learn::elm::RidgeCriterion;
    let (x, y) = smooth(400, 6);
    let (ic, oc) = (columns(&["a", "b", "c"]), columns(&["u", "v"]));
    let split = ValidationSplit::new(&x, &y, 1);
    let run = |criterion| {
        let mut plan = Search::wide(ModelKind::Elm, 1);
        plan.values = vec![20, 80, 320];
        plan.grow = false;
        plan.repeats = 1;
        plan.ridge_criterion = Some(criterion);
        search(ModelKind::Elm, &plan, &[split.data(&ic, &oc)], &|| {}).unwrap()
    };
    let (gcv, press) = (run(RidgeCriterion::Gcv), run(RidgeCriterion::Press));
    assert_eq!(gcv.ridge_criterion, Some(RidgeCriterion::Gcv));
    assert_eq!(press.ridge_criterion, Some(RidgeCriterion::Press));
    let json = serde_json::to_value(&press).unwrap();
    assert_eq!(json["ridge_criterion"], "press");
    for s in [&gcv, &press] {
        let Hyperparameters::Elm(p) = &s.hyperparameters else {
            panic!("{:?}", s.hyperparameters)
        };
        let point = s.points.iter().find(|q| q.value == s.best).unwrap();
        assert_eq!(Some(p.check_ref().unwrap().ridge()), point.ridge);
        assert!(point.ridge.is_some_and(|r| r > 0.0));
    }
    // Each criterion's penalty is the one ridge_path picks on the fitting rows.
    let ridges = |s: &tendon_ik::learn::select::Sweep| -> Vec<f64> {
        s.points.iter().map(|p| p.ridge.unwrap()).collect()
    };
    eprintln!("GCV {:?}, PRESS {:?}", ridges(&gcv), ridges(&press));
    // A non-ELM sweep names no ridge criterion.
    let knn = search(
        ModelKind::Knn,
        &Search::fixed(&[1, 2], 1, 1),
        &[split.data(&ic, &oc)],
        &|| {},
    )
    .unwrap();
    assert!(knn.ridge_criterion.is_none());
    assert!(
        serde_json::to_value(&knn)
            .unwrap()
            .get("ridge_criterion")
            .is_none()
    );
}

/// On a time-ordered recording whose noise drifts with the motion, shuffled
/// folds reward an interpolating choice (every validation row's neighbours
/// in time, which share its noise, are fitted on) while blocked folds see
/// the error of a stretch never fitted on and choose a smoother model,
/// with several times the k.
#[test]
fn blocked_folds_see_new_motions_where_shuffled_rows_see_neighbours_in_time() {
    // A slow random walk of the input along a noisy output: consecutive
    // rows nearly repeat each other, as a recording at a high rate does.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 1000;
    let (mut x, mut y) = (RowMatrix::zeros(n, 2), RowMatrix::zeros(n, 1));
    let (mut a, mut b) = (0.0f64, 0.0f64);
    let mut noise = 0.0;
    for i in 0..n {
        a = (a + rng.random_range(-0.02..0.02)).clamp(-1.0, 1.0);
        b = (b + rng.random_range(-0.02..0.02)).clamp(-1.0, 1.0);
        // Noise correlated in time: it drifts with the motion.
        noise = 0.95 * noise + rng.random_range(-0.05..0.05);
        x.row_mut(i).copy_from_slice(&[a, b]);
        y.set(i, 0, a + 0.5 * b + noise);
    }
    let (ic, oc) = (columns(&["a", "b"]), columns(&["u"]));
    let choose = |validation| {
        let folds = ValidationSplit::folds(&x, &y, 5, validation, 2);
        let data: Vec<_> = folds.iter().map(|f| f.data(&ic, &oc)).collect();
        let plan = Search::fixed(&[1, 2, 4, 8, 16, 32, 64], 1, 1);
        search(ModelKind::Knn, &plan, &data, &|| {}).unwrap().best
    };
    let (random, blocked) = (choose(Validation::Random), choose(Validation::Blocked));
    eprintln!("k by shuffled folds {random}, by blocked folds {blocked}");
    assert!(
        blocked >= 2 * random,
        "blocked folds chose k = {blocked}, shuffled k = {random}"
    );
}

/// A grid that starts above the optimum grows downward: KNN's k from
/// 20, 25, 32 on smooth data whose best k is a few neighbours. Before the
/// search grew downward it kept k = 20, the smallest value it had, and
/// only warned.
#[test]
fn a_search_started_above_the_optimum_grows_downward_until_it_turns() {
    let (x, y) = smooth(600, 8);
    let (ic, oc) = (columns(&["a", "b", "c"]), columns(&["u", "v"]));
    let split = ValidationSplit::new(&x, &y, 1);
    let mut plan = Search::wide(ModelKind::Knn, 1);
    plan.values = vec![20, 25, 32];
    let s = search(ModelKind::Knn, &plan, &[split.data(&ic, &oc)], &|| {}).unwrap();
    let values: Vec<usize> = s.points.iter().map(|p| p.value).collect();
    assert!(s.best < 20, "chose {} over {values:?}", s.best);
    assert!(values.windows(2).all(|w| w[0] < w[1]), "{values:?}");
    assert!(values.contains(&20) && values.contains(&32), "{values:?}");
    // Inside on both sides: EDGE_WINDOW values below the choice, or 1.
    let at = values.iter().position(|&v| v == s.best).unwrap();
    assert!(at >= 3 || values[0] == 1, "{values:?}");
    assert!(values.len() - at > 3, "{values:?}");
    assert_eq!(s.stop, Stop::Turned);
    assert!(!s.at_edge && s.warning.is_none(), "{:?}", s.warning);
    // The steps downward keep the grid's spacing and end at 1.
    let down: Vec<usize> =
        std::iter::successors(Some(20), |&v| ModelKind::Knn.prev_value(v)).collect();
    assert_eq!(*down.last().unwrap(), 1);
    assert!(
        down.windows(2).all(|w| w[1] < w[0] && w[1] * 2 >= w[0]),
        "{down:?}"
    );
    assert_eq!(ModelKind::Elm.prev_value(25), Some(12));
    assert_eq!(ModelKind::Elm.prev_value(1), None);
}

/// The GMR search tries each covariance regularisation of its grid at the
/// chosen component count, keeps the one of the highest validation
/// accuracy (the first on a tie) in the hyperparameters it returns, and
/// reports the curve; the paper's fixed protocol tries none.
#[test]
fn the_gmr_search_chooses_its_covariance_regularisation_by_validation() {
    let s = gmr_search((1..=6).collect(), false);
    let regs: Vec<f64> = s.reg_covar_curve.iter().map(|p| p.reg_covar).collect();
    assert_eq!(regs, GMR_REG_COVAR_GRID.to_vec());
    let best = s.reg_covar_curve.iter().fold(s.reg_covar_curve[0], |b, q| {
        if q.validation_accuracy_pct > b.validation_accuracy_pct {
            *q
        } else {
            b
        }
    });
    let Hyperparameters::Gmr(p) = &s.hyperparameters else {
        panic!("{:?}", s.hyperparameters)
    };
    let p = p.check_ref().unwrap();
    assert_eq!((p.n_components(), p.reg_covar()), (s.best, best.reg_covar));
    // The regularisation moves the accuracy: the curve is not one value.
    let accs: Vec<f64> = s
        .reg_covar_curve
        .iter()
        .map(|q| q.validation_accuracy_pct)
        .collect();
    assert!(accs.iter().any(|&a| a != accs[0]), "{accs:?}");
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["reg_covar_curve"].as_array().unwrap().len(), 5);

    let (x, y) = mixture_of_20(600, 5);
    let split = ValidationSplit::new(&x, &y, 1);
    let (ic, oc) = (columns(&["a"]), columns(&["b"]));
    let fixed = search(
        ModelKind::Gmr,
        &Search::fixed(&[2, 4], 1, 3),
        &[split.data(&ic, &oc)],
        &|| {},
    )
    .unwrap();
    assert!(fixed.reg_covar_curve.is_empty());
    let Hyperparameters::Gmr(p) = &fixed.hyperparameters else {
        panic!()
    };
    assert_eq!(p.check_ref().unwrap().reg_covar(), 1e-6);
    assert!(
        serde_json::to_value(&fixed)
            .unwrap()
            .get("reg_covar_curve")
            .is_none()
    );
}
