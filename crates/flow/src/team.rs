//! The threads of one flow computation, kept awake between its parallel stages.
//!
//! A Farnebäck call is a dozen parallel stages (the pyramid, the expansions, and per level an
//! upsampling and the solve), many of them a few hundred µs long. Between two of rayon's
//! parallel loops an idle worker soon goes to sleep, and on a virtual machine waking it takes
//! longer than such a stage: measured here, two 100 µs jobs forked 50 µs after the last one
//! took 195 µs (one thread's time) instead of 101 µs back to back. A [`Team`] spawns, for the
//! length of one call, one helper task per other worker of the pool; each spins (then yields)
//! waiting for the next stage and claims bands from it, so a stage starts on every thread
//! within microseconds. The calling thread claims bands too and waits for the stage to end, so
//! if no helper ever runs (every worker busy elsewhere, as in a parallel batch of runs) it
//! simply does all the bands itself: a team never waits for a thread that is not there.

use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};

/// A stage's work: `(band, thread)` → done, where `thread` (0 for the caller, 1 ..
/// [`Team::threads`] for the helpers) is the running thread's own index, e.g. for scratch that
/// belongs to a thread.
type Job<'a> = &'a (dyn Fn(usize, usize) + Sync);

/// Most bands in one stage.
pub(crate) const MAX_BANDS: usize = 0xFFFF;

/// The shared state of a team.
struct State {
    /// The current stage in one word, `stage << 32 | bands << 16 | next unclaimed band`, so
    /// that a claim sees the band count of the stage it claims from.
    claim: AtomicU64,
    /// Bands finished in the current stage.
    done: AtomicUsize,
    /// The current stage's [`Job`] (a pointer to the caller's `&dyn Fn`).
    job: AtomicPtr<()>,
    /// Set when the call is over: helpers return.
    quit: AtomicBool,
    /// Set when a band panicked on a helper.
    poisoned: AtomicBool,
}

/// The threads running the bands of one computation (made by [`with_team`]).
pub(crate) struct Team<'a> {
    state: &'a State,
    threads: usize,
}

impl Team<'_> {
    /// Threads in the team, the caller included: the thread indices a job sees are below this.
    pub(crate) fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `job(0..bands, thread)` on the team, the calling thread included, and returns when
    /// every band is done.
    pub(crate) fn run(&self, bands: usize, job: Job<'_>) {
        let s = self.state;
        if bands == 0 {
            return;
        }
        assert!(bands <= MAX_BANDS, "{bands} bands in one stage");
        let stage = (s.claim.load(Ordering::Relaxed) >> 32).wrapping_add(1) & 0xFFFF_FFFF;
        s.job
            .store(&job as *const Job<'_> as *mut (), Ordering::Relaxed);
        s.done.store(0, Ordering::Relaxed);
        // Publishes the job with the new stage and its band count.
        s.claim
            .store(stage << 32 | (bands as u64) << 16, Ordering::Release);
        while let Some((i, j)) = claim(s) {
            j(i, 0);
            s.done.fetch_add(1, Ordering::Release);
        }
        let mut spins = 0u32;
        while s.done.load(Ordering::Acquire) < bands {
            if s.poisoned.load(Ordering::Relaxed) {
                panic!("a band of the flow computation panicked on a helper thread");
            }
            backoff(&mut spins);
        }
    }
}

/// Claims the next band of the current stage: its index and the stage's job.
///
/// The claim is a compare-and-swap on `(stage, bands, next band)`: it succeeds only while the
/// stage whose job was read here (published before that word, read after it) is still open,
/// with a band unclaimed; a stage ends only when all its bands are done, so the job outlives
/// every band run with it.
fn claim(s: &State) -> Option<(usize, Job<'_>)> {
    loop {
        let c = s.claim.load(Ordering::Acquire);
        let (bands, i) = ((c >> 16) & 0xFFFF, c & 0xFFFF);
        if i >= bands {
            return None;
        }
        let job = s.job.load(Ordering::Acquire) as *const Job<'_>;
        if s.claim
            .compare_exchange_weak(c, c + 1, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
        {
            // SAFETY: the swap succeeded on the stage whose job pointer was read after it was
            // published (acquire on `claim`); that stage cannot end, and its `run` frame (which
            // owns the `&dyn Fn` pointed to) cannot return, before this band is counted done.
            return Some((i as usize, unsafe { *job }));
        }
    }
}

/// Spins briefly, then yields the CPU (so a helper that shares a core with the caller, or
/// outlives the work, does not starve it).
fn backoff(spins: &mut u32) {
    if *spins < 2000 {
        *spins += 1;
        std::hint::spin_loop();
    } else {
        std::thread::yield_now();
    }
}

/// Helper `id` (1 ..): claims and runs bands of every stage until the call is over.
fn help(s: &State, id: usize) {
    /// Counts the band done even if it panics, and marks the team poisoned then.
    struct Done<'a>(&'a State);
    impl Drop for Done<'_> {
        fn drop(&mut self) {
            if std::thread::panicking() {
                self.0.poisoned.store(true, Ordering::Relaxed);
            }
            self.0.done.fetch_add(1, Ordering::Release);
        }
    }
    let mut spins = 0u32;
    while !s.quit.load(Ordering::Acquire) {
        match claim(s) {
            Some((i, job)) => {
                let _done = Done(s);
                job(i, id);
                spins = 0;
            }
            None => backoff(&mut spins),
        }
    }
}

/// Runs `f` with a team of the current rayon pool's threads, at most `max_threads` (the caller
/// and one helper task per other worker); the helpers end when `f` returns (or unwinds).
/// Called from outside the pool, the whole of `f` moves into it. Allocates nothing (the helper
/// tasks are `rayon::join` halves, on the stack).
pub(crate) fn with_team<R: Send>(max_threads: usize, f: impl FnOnce(&Team<'_>) -> R + Send) -> R {
    let state = State {
        claim: AtomicU64::new(0),
        done: AtomicUsize::new(0),
        job: AtomicPtr::new(std::ptr::null_mut()),
        quit: AtomicBool::new(false),
        poisoned: AtomicBool::new(false),
    };
    let threads = rayon::current_num_threads().min(max_threads).max(1);
    with_helpers(threads - 1, threads, &state, f)
}

/// Forks `n` helpers (each the second half of a `rayon::join`, which an idle worker steals or
/// the caller runs, finding the call over, after `f`), then runs `f`.
fn with_helpers<R: Send>(
    n: usize,
    threads: usize,
    state: &State,
    f: impl FnOnce(&Team<'_>) -> R + Send,
) -> R {
    /// Sends the helpers home when `f` is done, also when it unwinds.
    struct Quit<'a>(&'a State);
    impl Drop for Quit<'_> {
        fn drop(&mut self) {
            self.0.quit.store(true, Ordering::Release);
        }
    }
    if n == 0 {
        let _quit = Quit(state);
        return f(&Team { state, threads });
    }
    rayon::join(|| with_helpers(n - 1, threads, state, f), || help(state, n)).0
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    /// Every band of every stage runs exactly once, whether helpers join or not, and a stage
    /// sees the writes of the one before.
    #[test]
    fn every_band_runs_once_per_stage() {
        for threads in [1usize, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            pool.install(|| {
                let counts: Vec<AtomicU32> = (0..40).map(|_| AtomicU32::new(0)).collect();
                with_team(usize::MAX, |team| {
                    assert_eq!(team.threads(), threads);
                    for stage in 0..200u32 {
                        let bands = (stage as usize % 37) + 1;
                        let job = |i: usize, t: usize| {
                            assert!(t < threads);
                            assert_eq!(counts[i].load(Ordering::Relaxed), stage);
                            counts[i].fetch_add(1, Ordering::Relaxed);
                        };
                        team.run(bands, &job);
                        // Bands beyond this stage's count stay behind; bring them level.
                        for c in &counts[bands..] {
                            c.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                });
                assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 200));
            });
        }
    }

    /// A team inside a parallel batch whose workers are all busy still finishes (the caller
    /// does the bands itself).
    #[test]
    fn a_busy_pool_does_not_deadlock() {
        use rayon::prelude::*;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("pool");
        let sums: Vec<usize> = pool.install(|| {
            (0..8usize)
                .into_par_iter()
                .map(|k| {
                    with_team(2, |team| {
                        let total = AtomicUsize::new(0);
                        for _ in 0..50 {
                            team.run(5, &|i, _| {
                                total.fetch_add(i + k, Ordering::Relaxed);
                            });
                        }
                        total.load(Ordering::Relaxed)
                    })
                })
                .collect()
        });
        for (k, s) in sums.iter().enumerate() {
            assert_eq!(*s, 50 * (10 + 5 * k));
        }
    }
}
