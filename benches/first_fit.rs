//! The first fit in a fresh process against the second (issue 19, "timing
//! honesty"): where the cold start goes and what cuts it.
//!
//! `cargo bench --bench first_fit -- --runs 9` starts nine fresh copies of
//! itself per case and prints, per case, the median first and second fit
//! and the page faults each took. A child (`--child LEARNER MODE`) does one
//! case (see [`child`] for the modes), then fits
//! twice and prints one line `first_s second_s first_faults second_faults
//! pool_s`. Page faults are the minor faults of the whole process
//! (`/proc/self/stat`, all threads), so a fit's own count includes what its
//! worker threads touched.

use std::process::Command;
use std::time::Instant;

use tendon_ik::learn::elm::ElmParams;
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::lwr::LwrParams;
use tendon_ik::learn::{Learner, ParamGuard};
use tendon_ik::matrix::RowMatrix;

mod common;
use common::data;

/// Minor page faults of this process so far (field 10 of `/proc/self/stat`).
fn minor_faults() -> u64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // The command name (field 2) may hold spaces; fields after it are plain.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    rest.split_whitespace()
        .nth(7)
        .and_then(|f| f.parse().ok())
        .unwrap_or(0)
}

fn fit_once(learner: &str, x: &RowMatrix, y: &RowMatrix) {
    match learner {
        "elm" => drop(ElmParams::new(45).check().unwrap().fit(x, y).unwrap()),
        "knn" => drop(KnnParams::new(2).check().unwrap().fit(x, y).unwrap()),
        "lwr" => drop(LwrParams::new(24).check().unwrap().fit(x, y).unwrap()),
        other => panic!("unknown learner {other}"),
    }
}

/// `cold`: the data, then the fits. `start`: the pool started (not waited
/// for) before the data is made, as the binary does before it reads a file.
/// `pool`: the data, then the pool started and waited for.
fn child(learner: &str, mode: &str) {
    let mut pool_s = 0.0;
    if mode == "start" {
        let t = Instant::now();
        tendon_ik::learn::threads::start_worker_threads();
        pool_s = t.elapsed().as_secs_f64();
    }
    let (x, y) = data(18_000, 1);
    if mode == "pool" {
        let t = Instant::now();
        tendon_ik::learn::threads::warm_up_worker_threads();
        pool_s = t.elapsed().as_secs_f64();
    }
    let mut times = [0.0; 2];
    let mut faults = [0u64; 2];
    for (t, f) in times.iter_mut().zip(&mut faults) {
        let f0 = minor_faults();
        let t0 = Instant::now();
        fit_once(learner, &x, &y);
        *t = t0.elapsed().as_secs_f64();
        *f = minor_faults() - f0;
    }
    println!(
        "{} {} {} {} {}",
        times[0], times[1], faults[0], faults[1], pool_s
    );
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--child") {
        child(&args[i + 1], &args[i + 2]);
        return;
    }
    let runs: usize = args
        .iter()
        .position(|a| a == "--runs")
        .and_then(|i| args.get(i + 1)?.parse().ok())
        .unwrap_or(9);
    let exe = std::env::current_exe().expect("own path");
    println!(
        "learner mode  first_ms second_ms ratio first_faults second_faults pool_ms (medians of {runs} fresh processes)"
    );
    for learner in ["elm", "knn", "lwr"] {
        for mode in ["cold", "start", "pool"] {
            let mut cols: [Vec<f64>; 5] = Default::default();
            for _ in 0..runs {
                let out = Command::new(&exe)
                    .args(["--child", learner, mode])
                    .output()
                    .expect("child runs");
                let line = String::from_utf8_lossy(&out.stdout);
                for (c, v) in cols.iter_mut().zip(line.split_whitespace()) {
                    c.push(v.parse().expect("a number"));
                }
            }
            let m: Vec<f64> = cols.iter_mut().map(|c| median(c)).collect();
            println!(
                "{learner:7} {mode:5} {:8.3} {:9.3} {:5.2} {:12} {:13} {:7.3}",
                1e3 * m[0],
                1e3 * m[1],
                m[0] / m[1],
                m[2],
                m[3],
                1e3 * m[4]
            );
        }
    }
}
