//! `step` allocates nothing: a counting global allocator watches 500 steps.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use tendon_ik::robot::{RobotModel, RobotParams, RobotState, ServoCommand, step};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only this test's thread counts: the harness runs other tests in parallel.
    static WATCHED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if WATCHED.with(|w| w.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_allocates_nothing() {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let mut state = RobotState::new(&model, 1);
    WATCHED.with(|w| w.set(true));
    for k in 0..500 {
        let a = k as f64 * 0.03;
        let cmd = ServoCommand {
            right: 60.0 * a.cos(),
            left: 60.0 * a.sin(),
            insertion_mm: 20.0,
        };
        std::hint::black_box(step(&model, &mut state, cmd, 0.0325).unwrap());
    }
    WATCHED.with(|w| w.set(false));
    assert_eq!(ALLOCS.load(Ordering::SeqCst), 0);
}

#[test]
fn example_robot_file_is_the_default_robot() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/robot.toml");
    let m = RobotModel::from_toml_file(&path).unwrap();
    assert_eq!(m.params(), &RobotParams::default());
}
