//! A team of threads that stays awake through the stages of many steps.
//!
//! rayon starts a parallel region per stage; between two regions its idle workers go to sleep
//! and must be woken (a system call and, on a virtual machine, often tens of microseconds) for
//! the next one. A [`Team`] instead runs one job on all its threads at once, and the job divides
//! each stage among the threads itself, separated by [`SpinBarrier::wait`]: the threads spin
//! between stages and sleep only between jobs.
//!
//! The team's helper threads are its own, not rayon's: a job never waits on a rayon worker, so
//! teams of different pipelines (tests run several at once) cannot block each other.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

/// Spins before a waiting thread starts to yield its core (about 20 µs).
const SPINS_BEFORE_YIELD: u32 = 1 << 10;

/// Yields before a waiting thread sleeps between its checks (tens of milliseconds): only a
/// partner that is off its core for long (far more threads than cores) makes a waiter sleep.
/// Sleeping any sooner costs the normal runs: a sleep lasts 50 µs or more, and waits of that
/// length occur between well-balanced stages too (10–13 % slower with 64 yields).
const YIELDS_BEFORE_SLEEP: u32 = 1 << 14;

/// How long a waiting thread sleeps between two checks once it has yielded enough.
const SLEEP: std::time::Duration = std::time::Duration::from_micros(50);

/// One pause of a thread that has waited `waited` times so far: a spin, a yield, or a short
/// sleep, in that order as the wait grows.
fn pause(waited: &mut u32) {
    if *waited < SPINS_BEFORE_YIELD {
        std::hint::spin_loop();
    } else if *waited < SPINS_BEFORE_YIELD + YIELDS_BEFORE_SLEEP {
        std::thread::yield_now();
    } else {
        std::thread::sleep(SLEEP);
    }
    *waited = waited.saturating_add(1);
}

/// A barrier for a fixed number of threads that waits by spinning (then yielding). A thread
/// whose job panics poisons it, so that the others panic too instead of waiting for ever.
#[derive(Debug)]
pub(crate) struct SpinBarrier {
    threads: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
    poisoned: AtomicBool,
}

impl SpinBarrier {
    fn new(threads: usize) -> Self {
        Self {
            threads,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
            poisoned: AtomicBool::new(false),
        }
    }

    /// Panics (with [`POISONED`]) when another thread of the team has panicked.
    pub(crate) fn check(&self) {
        if self.poisoned.load(Ordering::Relaxed) {
            std::panic::panic_any(POISONED);
        }
    }

    /// Spins (then yields) until `done()` holds; panics when the team is poisoned.
    pub(crate) fn spin_until(&self, done: impl Fn() -> bool) {
        let mut waited = 0u32;
        while !done() {
            if waited >= SPINS_BEFORE_YIELD {
                self.check();
            }
            pause(&mut waited);
        }
    }

    /// Returns once every thread of the team has called it. Everything a thread wrote before
    /// the call is visible to every thread after it.
    pub(crate) fn wait(&self) {
        let generation = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.threads {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.store(generation.wrapping_add(1), Ordering::Release);
            return;
        }
        self.spin_until(|| self.generation.load(Ordering::Acquire) != generation);
    }
}

/// The panic of a thread that stopped because another one panicked (not the cause).
const POISONED: &str = "another thread of the engine's team panicked";

/// `true` for the panic of a thread stopped by another's ([`POISONED`]).
fn is_poisoned(payload: &(dyn std::any::Any + Send)) -> bool {
    payload.downcast_ref::<&str>().is_some_and(|m| *m == POISONED)
}

/// The job of one [`Team::run`]: called once on every thread with the thread's index.
type Job<'a> = &'a (dyn Fn(usize, &SpinBarrier) + Sync);

/// State shared by the team's threads.
struct Shared {
    threads: usize,
    barrier: SpinBarrier,
    /// The posted job (its lifetime erased; see [`Team::run`]) and the job count, under a lock
    /// the helpers sleep on between jobs.
    post: Mutex<(Option<Job<'static>>, u64, bool)>,
    wake: Condvar,
    /// Helpers that finished the current job.
    finished: AtomicUsize,
    /// A helper's job panicked.
    panicked: AtomicBool,
    /// The first panic of a helper that was not [`POISONED`]: the cause, passed on to the caller.
    cause: Mutex<Option<Box<dyn std::any::Any + Send>>>,
}

/// A fixed set of threads: the caller of [`Team::run`] and `threads - 1` helpers.
pub(crate) struct Team {
    shared: Arc<Shared>,
    helpers: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Team {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Team").field("threads", &self.shared.threads).finish()
    }
}

impl Team {
    /// A team of `threads` threads (at least 2).
    pub(crate) fn new(threads: usize) -> Self {
        assert!(threads >= 2, "a team needs two threads or more");
        let shared = Arc::new(Shared {
            threads,
            barrier: SpinBarrier::new(threads),
            post: Mutex::new((None, 0, false)),
            wake: Condvar::new(),
            finished: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            cause: Mutex::new(None),
        });
        let helpers = (1..threads)
            .map(|index| {
                let shared = Arc::clone(&shared);
                std::thread::Builder::new()
                    .name(format!("granmix-team-{index}"))
                    .spawn(move || helper(&shared, index))
                    .expect("the engine's team threads start")
            })
            .collect();
        Self { shared, helpers }
    }

    /// Threads in the team.
    pub(crate) fn threads(&self) -> usize {
        self.shared.threads
    }

    /// Runs `job(index, barrier)` on every thread of the team (index 0 on the caller) and returns
    /// when all have returned. The job must call `barrier.wait()` equally often on every thread.
    pub(crate) fn run(&self, job: &(dyn Fn(usize, &SpinBarrier) + Sync)) {
        let shared = &*self.shared;
        // Every thread is idle: a barrier left mid-way by a panic starts afresh.
        shared.finished.store(0, Ordering::Relaxed);
        shared.barrier.arrived.store(0, Ordering::Relaxed);
        shared.barrier.poisoned.store(false, Ordering::Relaxed);
        {
            let mut post = shared.post.lock().expect("team lock");
            // SAFETY: the reference is erased to 'static only while this call runs: the
            // helpers drop it before they count themselves finished, and this call returns only
            // after every helper has (the loop below), so the job outlives every use of it.
            #[allow(unsafe_code)]
            let erased: Job<'static> = unsafe { std::mem::transmute::<Job<'_>, Job<'static>>(job) };
            post.0 = Some(erased);
            post.1 += 1;
        }
        shared.wake.notify_all();
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(0, &shared.barrier)));
        if outcome.is_err() {
            shared.barrier.poisoned.store(true, Ordering::Relaxed);
        }
        // Not `spin_until`: the helpers finish (or panic) even when the team is poisoned.
        let mut waited = 0u32;
        while shared.finished.load(Ordering::Acquire) != shared.threads - 1 {
            pause(&mut waited);
        }
        shared.post.lock().expect("team lock").0 = None;
        let helper_panicked = shared.panicked.swap(false, Ordering::Relaxed);
        let cause = shared.cause.lock().expect("team lock").take();
        // The caller gets the panic that started it: the lead's own, else a helper's.
        match (outcome, cause) {
            (Err(own), _) if !is_poisoned(&*own) => std::panic::resume_unwind(own),
            (_, Some(cause)) => std::panic::resume_unwind(cause),
            (Err(own), None) => std::panic::resume_unwind(own),
            (Ok(()), None) => assert!(!helper_panicked, "a thread of the engine's team panicked"),
        }
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.post.lock().expect("team lock").2 = true;
        self.shared.wake.notify_all();
        for h in self.helpers.drain(..) {
            let _ = h.join();
        }
    }
}

/// A helper thread: waits for a job, runs it, counts itself finished; until the team is dropped.
fn helper(shared: &Shared, index: usize) {
    let mut seen = 0u64;
    loop {
        let job = {
            let mut post = shared.post.lock().expect("team lock");
            while post.1 == seen && !post.2 {
                post = shared.wake.wait(post).expect("team lock");
            }
            if post.2 {
                return;
            }
            seen = post.1;
            post.0.expect("a posted job")
        };
        if let Err(payload) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(index, &shared.barrier))) {
            shared.panicked.store(true, Ordering::Relaxed);
            shared.barrier.poisoned.store(true, Ordering::Relaxed);
            if !is_poisoned(&*payload) {
                shared.cause.lock().expect("team lock").get_or_insert(payload);
            }
        }
        shared.finished.fetch_add(1, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_on_one_thread_reaches_the_caller_instead_of_hanging_the_others() {
        let team = Team::new(2);
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            team.run(&|index, barrier| {
                if index == 1 {
                    panic!("a failing stage");
                }
                barrier.wait();
            })
        }));
        // The caller gets the helper's own panic, not the lead's "another thread panicked".
        let payload = result.expect_err("the panic reaches the caller");
        assert_eq!(payload.downcast_ref::<&str>(), Some(&"a failing stage"));
        // The team still works afterwards.
        let count = AtomicUsize::new(0);
        team.run(&|_, barrier| {
            count.fetch_add(1, Ordering::Relaxed);
            barrier.wait();
        });
        assert_eq!(count.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn every_thread_runs_the_job_and_the_barrier_orders_the_stages() {
        let team = Team::new(3);
        let cells: Vec<AtomicUsize> = (0..3).map(|_| AtomicUsize::new(0)).collect();
        for round in 1..=50 {
            team.run(&|index, barrier| {
                cells[index].store(round, Ordering::Relaxed);
                barrier.wait();
                // After the barrier every thread sees every thread's write.
                for c in &cells {
                    assert_eq!(c.load(Ordering::Relaxed), round);
                }
                barrier.wait();
            });
        }
    }
}
