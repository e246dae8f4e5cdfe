//! Nothing in a 1 kHz control loop touches the heap: a counting global
//! allocator, in this test binary only, shows zero allocations per robot
//! `step`, and per `predict_into`, `predict_variance_into` and `novelty` after
//! warm-up for KNN, ELM, GMR and LWR (and LWR's `jacobian_into`), both bare and wrapped in an [`IkModel`]
//! (scaling to [-1, 1] and clamping), which is the path a control loop calls.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use tendon_ik::learn::elm::{Activation, ElmParams};
use tendon_ik::learn::gmr::GmrParams;
use tendon_ik::learn::knn::{KnnParams, Weights};
use tendon_ik::learn::lwr::{Kernel, LwrParams, MAX_K as MAX_LWR_K};
use tendon_ik::learn::model::{History, Hyperparameters, IkModel};
use tendon_ik::learn::{Learner, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

mod common;
use common::golden_scatter;
use tendon_ik::robot::{RobotModel, RobotParams, RobotState, ServoCommand, step};

struct Counting;

thread_local! {
    // Counts only this thread's allocations, so the test harness's own
    // threads cannot disturb the figure.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

/// 3 -> 2 training data on a jittered grid, and queries around and beyond it.
fn data() -> (RowMatrix, RowMatrix, Vec<[f64; 3]>) {
    let n = 2000;
    let (x, y) = golden_scatter(n);
    let mut queries: Vec<[f64; 3]> = (0..200)
        .map(|i| {
            let t = i as f64 * 0.1;
            [t.sin(), (1.3 * t).cos(), 0.5 * (0.7 * t).sin()]
        })
        .collect();
    queries.push([x.get(5, 0), x.get(5, 1), x.get(5, 2)]); // an exact match
    queries.push([40.0, -40.0, 40.0]); // far outside the data
    (x, y, queries)
}

fn models(x: &RowMatrix, y: &RowMatrix) -> Vec<(String, Box<dyn Regressor>)> {
    let mut v: Vec<(String, Box<dyn Regressor>)> = Vec::new();
    for k in [1, 2, 5, 64] {
        for w in [Weights::Distance, Weights::Uniform] {
            v.push((
                format!("knn k={k} {w:?}"),
                Box::new(
                    KnnParams::new(k)
                        .weights(w)
                        .check()
                        .unwrap()
                        .fit(x, y)
                        .unwrap(),
                ),
            ));
        }
    }
    for (k, kernel, degree) in [
        (1, Kernel::Tricube, 1),
        (24, Kernel::Tricube, 1),
        (24, Kernel::Gaussian, 0),
        (MAX_LWR_K, Kernel::Gaussian, 1),
    ] {
        v.push((
            format!("lwr k={k} {kernel:?} degree {degree}"),
            Box::new(
                LwrParams::new(k)
                    .kernel(kernel)
                    .degree(degree)
                    .check()
                    .unwrap()
                    .fit(x, y)
                    .unwrap(),
            ),
        ));
    }
    for act in [Activation::Sigmoid, Activation::Tanh, Activation::Rbf] {
        v.push((
            format!("elm {act:?}"),
            Box::new(
                ElmParams::new(45)
                    .activation(act)
                    .check()
                    .unwrap()
                    .fit(x, y)
                    .unwrap(),
            ),
        ));
    }
    v.push((
        "elm ensemble of 3".into(),
        Box::new(
            ElmParams::new(45)
                .ensemble(3)
                .check()
                .unwrap()
                .fit(x, y)
                .unwrap(),
        ),
    ));
    v.push((
        "gmr K=9".into(),
        Box::new(
            GmrParams::new(9)
                .seed(1)
                .check()
                .unwrap()
                .fit(x, y)
                .unwrap(),
        ),
    ));
    let cols = |p: &str, n: usize| (0..n).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
    for hyper in [
        Hyperparameters::Knn(KnnParams::new(2)),
        Hyperparameters::Elm(ElmParams::new(45)),
        Hyperparameters::Gmr(GmrParams::new(9).seed(1)),
        Hyperparameters::Lwr(LwrParams::new(24)),
    ] {
        let m = IkModel::fit(&hyper, x, y, &cols("x", 3), &cols("y", 2)).unwrap();
        v.push((format!("IkModel {}", hyper.kind()), Box::new(m)));
    }
    v
}

#[test]
fn predict_into_and_novelty_allocate_nothing_after_warm_up() {
    let (x, y, queries) = data();
    for (name, model) in models(&x, &y) {
        let mut out = [0.0; 2];
        let mut var = [0.0; 2];
        // Warm-up: anything lazily initialised per thread happens here.
        model.predict_into(&queries[0], &mut out);
        let _ = model.predict_variance_into(&queries[0], &mut var);
        let _ = model.novelty(&queries[0]);
        let before = allocations();
        let mut checksum = 0.0;
        for q in &queries {
            model.predict_into(q, &mut out);
            checksum += out[0] + out[1];
            if model.predict_variance_into(q, &mut var) {
                checksum += var[0] + var[1];
            }
            let _ = std::hint::black_box(model.novelty(q));
        }
        let after = allocations();
        assert!(checksum.is_finite(), "{name}: non-finite prediction");
        assert_eq!(
            after - before,
            0,
            "{name}: {} allocations in {} queries",
            after - before,
            queries.len()
        );
    }
}

/// Models with history inputs (the tip, then the previous command, then the
/// previous tip; or the weighted direction of motion): GMR conditions on 5 and on 8 inputs (a joint of 7, one of
/// the compiled dimensions, and of 10, the run-time one), through the
/// tracking loop's query building and the model's scaling and clamping.
#[test]
fn single_queries_with_history_allocate_nothing() {
    let (x, y, queries) = data();
    let cols = |p: &str, n: usize| (0..n).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
    for spec in [
        "prev-command",
        "prev-command,prev-tip",
        "direction,lag=3,weight=0.5",
    ] {
        let history = History::parse(spec).unwrap();
        let n = x.n_rows();
        let t: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let d = history.derive(&t, &x, &y).unwrap();
        let (xh, yh) = (d.widen(&x), y.select_rows(&d.rows));
        for hyper in [
            Hyperparameters::Knn(KnnParams::new(4)),
            Hyperparameters::Elm(ElmParams::new(45)),
            Hyperparameters::Gmr(GmrParams::new(6).seed(1)),
            Hyperparameters::Lwr(LwrParams::new(24)),
        ] {
            let m =
                IkModel::fit_with_history(&hyper, history, &xh, &yh, &cols("x", 3), &cols("y", 2))
                    .unwrap();
            let name = format!("{} {spec}", hyper.kind());
            let mut query = [0.0; 16];
            let (mut out, mut std) = ([0.0; 2], [0.0; 2]);
            let (mut prev_cmd, mut prev_tip) = ([0.0; 2], [0.0; 3]);
            let w = history.fill_query(&queries[0], &prev_cmd, &prev_tip, &mut query);
            assert_eq!(w, m.query_width(), "{name}");
            m.predict(&query[..w], &mut out).unwrap();
            let _ = m.predict_std(&query[..w], &mut std);
            let before = allocations();
            let mut checksum = 0.0;
            for q in &queries[..200] {
                let w = history.fill_query(q, &prev_cmd, &prev_tip, &mut query);
                let info = m.predict(&query[..w], &mut out).unwrap();
                let _ = std::hint::black_box(m.predict_std(&query[..w], &mut std));
                std::hint::black_box(info);
                m.predict_into(&query[..w], &mut out);
                checksum += out[0] + out[1];
                prev_cmd = out;
                prev_tip = *q;
            }
            let after = allocations();
            assert!(checksum.is_finite(), "{name}: non-finite prediction");
            assert_eq!(after - before, 0, "{name}: {} allocations", after - before);
        }
    }
}

#[test]
fn the_lwr_jacobian_allocates_nothing() {
    let (x, y, queries) = data();
    let lwr = LwrParams::new(24).check().unwrap().fit(&x, &y).unwrap();
    let mut jac = [0.0; 6];
    lwr.jacobian_into(&queries[0], &mut jac).unwrap();
    let before = allocations();
    let mut checksum = 0.0;
    for q in &queries {
        lwr.jacobian_into(q, &mut jac).unwrap();
        checksum += jac.iter().sum::<f64>();
    }
    assert_eq!(allocations() - before, 0);
    assert!(checksum.is_finite() && checksum != 0.0, "{checksum}");
}

#[test]
fn robot_step_allocates_nothing() {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let mut state = RobotState::new(&model, 1);
    let cmd = |k: usize| {
        let a = k as f64 * 0.03;
        ServoCommand {
            right_deg: 60.0 * a.cos(),
            left_deg: 60.0 * a.sin(),
            insertion_mm: 20.0,
        }
    };
    step(&model, &mut state, cmd(0), 0.0325).unwrap();
    let before = allocations();
    for k in 1..500 {
        std::hint::black_box(step(&model, &mut state, cmd(k), 0.0325).unwrap());
    }
    assert_eq!(allocations() - before, 0);
}

#[test]
fn the_counter_sees_allocations() {
    // Guards the test above against a counter that never counts.
    let before = allocations();
    let v: Vec<u64> = std::hint::black_box((0..100).collect());
    assert!(allocations() > before);
    drop(v);
}

/// The model-level paths a researcher's loop calls per query: the
/// prediction with its calibrated novelty, the standard deviation and the
/// novelty score alone, for every learner with a spread.
#[test]
fn model_std_and_calibrated_novelty_allocate_nothing() {
    let (x, y, queries) = data();
    let cols = |p: &str, n: usize| (0..n).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
    for hyper in [
        Hyperparameters::Knn(KnnParams::new(5)),
        Hyperparameters::Elm(ElmParams::new(45).ensemble(3)),
        Hyperparameters::Gmr(GmrParams::new(9).seed(1)),
    ] {
        let m = IkModel::fit(&hyper, &x, &y, &cols("x", 3), &cols("y", 2)).unwrap();
        let (mut out, mut std) = ([0.0; 2], [0.0; 2]);
        let _ = m.predict(&queries[0], &mut out).unwrap();
        assert!(m.predict_std(&queries[0], &mut std).unwrap());
        let _ = m.novelty_score(&queries[0]).unwrap();
        let before = allocations();
        let mut checksum = 0.0;
        for q in &queries {
            let info = m.predict(q, &mut out).unwrap();
            checksum += out[0] + info.novelty_score.unwrap();
            m.predict_std(q, &mut std).unwrap();
            checksum += std[0] + std[1];
            checksum += m.novelty_score(q).unwrap().unwrap();
        }
        let after = allocations();
        assert!(checksum.is_finite(), "{}", hyper.kind());
        assert_eq!(after - before, 0, "{}: allocations", hyper.kind());
    }
}
