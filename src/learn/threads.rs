//! Starting rayon's worker threads before the first parallel fit needs them.
//!
//! The ELM fit, the EM and every batch prediction run on rayon's global
//! pool, which rayon creates on first use: the first fit in a fresh process
//! then waits for the operating system to start and schedule every worker,
//! which on a busy machine costs more than a small fit itself. A program
//! that calls [`start_worker_threads`] when it starts (the `tendon-ik`
//! binary does, before it reads any file) has its workers ready by the time
//! the data is loaded; [`warm_up_worker_threads`] waits for them instead.

/// Creates rayon's global pool now, without waiting for its threads to run.
/// Cheap, and a no-op once the pool exists.
pub fn start_worker_threads() {
    rayon::spawn(|| {});
}

/// Creates rayon's global pool and returns once every worker has run a
/// task, so the next parallel call finds them all awake.
pub fn warm_up_worker_threads() {
    rayon::broadcast(|_| ());
}
