//! Starting rayon's worker threads before the first parallel fit needs them,
//! one per CPU and each kept on its own CPU.
//!
//! The ELM fit, the EM and every batch prediction run on rayon's global
//! pool, which rayon creates on first use: the first fit in a fresh process
//! then waits for the operating system to start and schedule every worker,
//! which on a busy machine costs more than a small fit itself. A program
//! that calls [`start_worker_threads`] when it starts (the `tendon-ik`
//! binary does, before it reads any file) has its workers ready by the time
//! the data is loaded; [`warm_up_worker_threads`] waits for them instead.
//!
//! [`start_worker_threads`] also builds that pool with one worker per CPU
//! the process may run on, each pinned to its CPU. A parallel fit wakes its
//! second worker from the first, which is busy; a scheduler that packs
//! wakeups onto busy CPUs to leave idle ones halted (as virtual machines'
//! schedulers may) then queues the second worker behind the first while
//! the other CPU idles, and the whole fit runs on one thread. Pinned, the
//! wakeup has to go to the worker's own CPU. With fewer workers than CPUs
//! (`RAYON_NUM_THREADS`) nothing is pinned, so several such processes
//! still spread over a large machine; `TENDON_IK_PIN_THREADS=0` turns
//! pinning off.

/// Creates rayon's global pool now, without waiting for its threads to run:
/// one worker per CPU this process may run on, pinned to it (see the module
/// documentation), unless the pool exists already. Cheap, and a no-op once
/// the pool exists.
pub fn start_worker_threads() {
    build_global_pool();
    rayon::spawn(|| {});
}

/// Creates rayon's global pool (as [`start_worker_threads`] does) and
/// returns once every worker has run a task, so the next parallel call
/// finds them all awake.
pub fn warm_up_worker_threads() {
    build_global_pool();
    rayon::broadcast(|_| ());
}

/// Builds the global pool with pinned workers where [`pinned_cpus`] allows;
/// otherwise leaves it to rayon's defaults. An existing pool is kept.
fn build_global_pool() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let Some(cpus) = pinned_cpus() else {
            return;
        };
        // Fails only when the pool exists: then it stays as it is.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(cpus.len())
            .start_handler(move |i| pin_current_thread(cpus[i]))
            .build_global();
    });
}

/// The CPU of each worker, from the process's affinity mask and the
/// environment (see [`pin_plan`]); None where the platform cannot pin.
fn pinned_cpus() -> Option<Vec<usize>> {
    let cpus = allowed_cpus()?;
    let parallelism = std::thread::available_parallelism().map_or(1, |n| n.get());
    let var = |name| std::env::var(name).ok();
    let threads = rayon_threads(
        var("RAYON_NUM_THREADS").as_deref(),
        var("RAYON_RS_NUM_CPUS").as_deref(),
        parallelism,
    );
    pin_plan(
        cpus,
        parallelism,
        threads,
        var("TENDON_IK_PIN_THREADS").as_deref(),
    )
}

/// The size rayon gives its global pool by default: `RAYON_NUM_THREADS`
/// (0 for `parallelism`), else the older `RAYON_RS_NUM_CPUS`, else
/// `parallelism`; values that do not parse are ignored, as rayon does.
fn rayon_threads(
    num_threads: Option<&str>,
    rs_num_cpus: Option<&str>,
    parallelism: usize,
) -> usize {
    match num_threads.and_then(|v| v.parse::<usize>().ok()) {
        Some(0) => return parallelism,
        Some(n) => return n,
        None => {}
    }
    match rs_num_cpus.and_then(|v| v.parse::<usize>().ok()) {
        Some(n @ 1..) => n,
        _ => parallelism,
    }
}

/// `cpus` (the affinity mask, in order) as the workers' CPUs, one each,
/// when the pool gets one worker per CPU: at least two CPUs, all of them
/// usable (`parallelism`, which a CPU quota lowers, equal to their number),
/// `threads` workers (see [`rayon_threads`]) for as many CPUs, and
/// `TENDON_IK_PIN_THREADS` not `0`. None otherwise: the pool is then
/// rayon's default.
fn pin_plan(
    cpus: Vec<usize>,
    parallelism: usize,
    threads: usize,
    pin_threads: Option<&str>,
) -> Option<Vec<usize>> {
    let wanted = pin_threads.is_none_or(|v| v.trim() != "0");
    let n = cpus.len();
    (wanted && n >= 2 && parallelism == n && threads == n).then_some(cpus)
}

/// The CPUs this thread may run on, in increasing order.
#[cfg(target_os = "linux")]
fn allowed_cpus() -> Option<Vec<usize>> {
    // SAFETY: `set` is a plain bit mask of the size passed; the call only
    // writes into it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return None;
        }
        let max = 8 * std::mem::size_of::<libc::cpu_set_t>();
        Some((0..max).filter(|&c| libc::CPU_ISSET(c, &set)).collect())
    }
}

#[cfg(not(target_os = "linux"))]
fn allowed_cpus() -> Option<Vec<usize>> {
    None
}

/// Keeps the calling thread on `cpu`; a failure leaves it unpinned, which
/// costs speed only.
#[cfg(target_os = "linux")]
fn pin_current_thread(cpu: usize) {
    // SAFETY: as in `allowed_cpus`; `cpu` is below the mask's size.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

#[cfg(not(target_os = "linux"))]
fn pin_current_thread(_cpu: usize) {}

#[cfg(test)]
mod tests {
    use super::{pin_plan, rayon_threads};

    #[test]
    fn the_pool_size_is_rayons() {
        assert_eq!(rayon_threads(None, None, 2), 2);
        assert_eq!(rayon_threads(Some("3"), Some("5"), 2), 3);
        assert_eq!(rayon_threads(Some("0"), Some("5"), 2), 2);
        assert_eq!(rayon_threads(Some("many"), Some("5"), 2), 5);
        assert_eq!(rayon_threads(Some(" 3"), Some("0"), 2), 2);
    }

    #[test]
    fn workers_are_pinned_only_with_one_per_usable_cpu() {
        assert_eq!(pin_plan(vec![0, 1], 2, 2, None), Some(vec![0, 1]));
        assert_eq!(pin_plan(vec![2, 5], 2, 2, Some("1")), Some(vec![2, 5]));
        // Turned off, fewer or more workers than CPUs, a quota, one CPU.
        assert_eq!(pin_plan(vec![0, 1], 2, 2, Some("0")), None);
        assert_eq!(pin_plan(vec![0, 1, 2, 3], 4, 2, None), None);
        assert_eq!(pin_plan(vec![0, 1], 2, 3, None), None);
        assert_eq!(pin_plan(vec![0, 1, 2, 3], 2, 2, None), None);
        assert_eq!(pin_plan(vec![3], 1, 1, None), None);
    }
}
