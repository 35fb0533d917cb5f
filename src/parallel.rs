//! Where the parallel work runs: inside rayon's pool.
//!
//! A parallel iterator started from a thread outside the pool (a program's main thread, a
//! Python caller's) hands its work to the pool and sleeps until it is done: a futex wait and
//! wake-up per call. The harmonic-balance sweeps start one per speed point and per harmonic
//! batch (thousands per sweep), and on one thread that handing over cost 0.15 s of system time
//! of a 1.2 s two-stage sweep (docs/sweep.md, "Speed, sixth session"). Started from inside the
//! pool, a parallel iterator runs its first part on the calling worker without waking
//! anyone, and the others' work is stolen as before: the results are the same.
//!
//! The command line runs each command this way, on a pool whose threads have a main thread's
//! 8 MiB stacks. The library's entry points do not: a sweep wrapped by the library itself
//! would, called from several threads at once (a Python program releases its lock for each),
//! have its workers pick up the other callers' whole sweeps while they wait inside their own,
//! and would run on the pool's 2 MiB default stacks. An embedder that runs one sweep at a
//! time wraps it in [`in_pool`] (or `ThreadPool::install`) for the same saving.

/// Runs `op` on a worker thread of rayon's global pool, unless the calling thread already is
/// one (then it runs in place), and returns its result.
pub fn in_pool<R: Send>(op: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        op()
    } else {
        rayon::scope(|_| op())
    }
}

#[cfg(test)]
mod tests {
    use super::in_pool;

    #[test]
    fn work_runs_on_a_worker_of_the_pool() {
        assert_eq!(rayon::current_thread_index(), None);
        let inside = in_pool(rayon::current_thread_index);
        assert!(inside.is_some());
        // Nested: in place, on the same worker.
        let nested = in_pool(|| {
            (
                rayon::current_thread_index(),
                in_pool(rayon::current_thread_index),
            )
        });
        assert_eq!(nested.0, nested.1);
    }
}
