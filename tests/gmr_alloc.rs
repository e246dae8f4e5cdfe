//! The single-query GMR path touches no heap: a 1 kHz control loop calls it.
//! Allocations are counted per thread: the fit's rayon workers may still be
//! allocating while the test thread runs its queries.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use tendon_ik::learn::gmr::GmrParams;
use tendon_ik::learn::{Learner, Novelty, Regressor};
use tendon_ik::matrix::RowMatrix;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

/// Allocations made so far by the calling thread.
fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // try_with: the thread's counter may already be gone at thread exit.
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn predict_variance_and_novelty_allocate_nothing() {
    let n = 300;
    let mut inputs = Vec::with_capacity(n * 3);
    let mut outputs = Vec::with_capacity(n * 2);
    for i in 0..n {
        let t = i as f64 / n as f64 * 6.0;
        inputs.extend([t.cos(), t.sin(), 0.1 * t]);
        outputs.extend([t.sin() * t.cos(), (0.5 * t).cos()]);
    }
    let inputs = RowMatrix::from_vec(n, 3, inputs).unwrap();
    let outputs = RowMatrix::from_vec(n, 2, outputs).unwrap();
    let model = GmrParams::new(6)
        .n_restarts(1)
        .fit(&inputs, &outputs)
        .unwrap();
    let mut y = [0.0; 2];
    let mut v = [0.0; 2];
    let mut checksum = 0.0;

    let before = allocations();
    for i in 0..1000 {
        let q = inputs.row(i % n);
        model.predict_into(q, &mut y);
        assert!(model.predict_variance_into(q, &mut v));
        if let Novelty::InputLogDensity(ld) = model.novelty(q) {
            checksum += ld;
        }
        checksum += y[0] + v[1];
    }
    let after = allocations();
    assert!(checksum.is_finite());
    assert_eq!(
        after - before,
        0,
        "the query path allocated {} times",
        after - before
    );

    // The counter does see allocations (the test would pass vacuously otherwise).
    let _probe = model.responsibilities(inputs.row(0)).unwrap();
    assert!(allocations() > after);
}
