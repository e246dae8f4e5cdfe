//! The global pool [`start_worker_threads`] builds: one worker per CPU of
//! the process, each pinned to its own CPU (see `learn::threads`). Its own
//! test binary, so no other test has created the pool first.

use tendon_ik::learn::threads::start_worker_threads;

/// The CPUs the calling thread may run on.
#[cfg(target_os = "linux")]
fn affinity() -> Vec<usize> {
    // SAFETY: `set` is a plain bit mask of the size passed, which the call
    // only writes.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        assert_eq!(
            libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set),
            0
        );
        (0..8 * std::mem::size_of::<libc::cpu_set_t>())
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

#[cfg(target_os = "linux")]
#[test]
fn every_worker_runs_on_its_own_cpu_of_the_process() {
    let cpus = affinity();
    let parallelism = std::thread::available_parallelism().unwrap().get();
    let configured = [
        "RAYON_NUM_THREADS",
        "RAYON_RS_NUM_CPUS",
        "TENDON_IK_PIN_THREADS",
    ]
    .iter()
    .any(|v| std::env::var_os(v).is_some());
    start_worker_threads();
    let workers = rayon::broadcast(|_| affinity());
    if cpus.len() < 2 || parallelism != cpus.len() || configured {
        // Not pinned: rayon's default pool, every worker free to move.
        assert!(workers.iter().all(|w| *w == cpus), "{workers:?}");
        return;
    }
    let pinned: Vec<usize> = workers
        .iter()
        .map(|w| match w[..] {
            [cpu] => cpu,
            _ => panic!("a worker may run on {w:?}, not one CPU"),
        })
        .collect();
    assert_eq!(pinned, cpus, "one worker per CPU, in order");
    // The calling thread keeps every CPU.
    assert_eq!(affinity(), cpus);
}
