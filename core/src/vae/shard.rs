//! Runs the trainer's two fixed batch shards side by side (paper's batch of 128 pairs:
//! anchors on one shard, positives on the other) on a persistent helper thread.
//!
//! A scoped thread per call would allocate (thread handle, stack); this helper thread is
//! spawned once in `new` and woken through a `Mutex`/`Condvar` pair, which on Linux are
//! futex words: no allocation per call. With `threads == 1` the shards run one after the
//! other on the caller's thread; the arithmetic is identical either way.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

/// A job for the helper: a type-erased `FnMut` living on the caller's stack.
struct JobPtr(*mut (dyn FnMut() + Send + 'static));
// SAFETY: the pointee is `Send`, and `ShardRunner::join` keeps it alive (and does not touch
// it) until the helper reports it finished.
unsafe impl Send for JobPtr {}

#[derive(Default)]
struct Slot {
    job: Option<JobPtr>,
    finished: bool,
    panicked: bool,
    quit: bool,
}

#[derive(Default)]
struct Shared {
    slot: Mutex<Slot>,
    wake: Condvar,
    done: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        self.slot.lock().unwrap_or_else(|e| e.into_inner())
    }
}

pub(crate) struct ShardRunner {
    shared: Option<Arc<Shared>>,
    handle: Option<JoinHandle<()>>,
}

impl ShardRunner {
    /// `threads >= 2` spawns the helper thread.
    pub fn new(threads: usize) -> Self {
        if threads < 2 {
            return Self {
                shared: None,
                handle: None,
            };
        }
        let shared = Arc::new(Shared::default());
        let s = Arc::clone(&shared);
        let handle = std::thread::Builder::new()
            .name("vae-shard".into())
            .spawn(move || helper(&s))
            .ok();
        match handle {
            Some(h) => Self {
                shared: Some(shared),
                handle: Some(h),
            },
            // No thread available: run serially, same results.
            None => Self {
                shared: None,
                handle: None,
            },
        }
    }

    pub fn threads(&self) -> usize {
        if self.shared.is_some() {
            2
        } else {
            1
        }
    }

    /// Run `a` on this thread and `b` on the helper; return when both are done.
    pub fn join<A: FnOnce(), B: FnOnce() + Send>(&self, a: A, b: B) {
        let Some(shared) = &self.shared else {
            a();
            b();
            return;
        };
        let mut b = Some(b);
        let mut tramp = move || {
            if let Some(f) = b.take() {
                f()
            }
        };
        let job: &mut (dyn FnMut() + Send + '_) = &mut tramp;
        // SAFETY: only the lifetime is erased. `Wait` below blocks (also when `a` unwinds)
        // until the helper has finished with the job, so it never outlives `tramp`.
        let job: *mut (dyn FnMut() + Send + 'static) = unsafe { std::mem::transmute(job) };
        {
            let mut slot = shared.lock();
            slot.job = Some(JobPtr(job));
            slot.finished = false;
        }
        shared.wake.notify_one();

        struct Wait<'a>(&'a Shared);
        impl Drop for Wait<'_> {
            fn drop(&mut self) {
                let mut slot = self.0.lock();
                while !slot.finished {
                    slot = self.0.done.wait(slot).unwrap_or_else(|e| e.into_inner());
                }
            }
        }
        let wait = Wait(shared);
        a();
        drop(wait);
        if std::mem::take(&mut shared.lock().panicked) {
            panic!("VAE shard helper thread panicked");
        }
    }
}

fn helper(shared: &Shared) {
    loop {
        let job = {
            let mut slot = shared.lock();
            loop {
                if let Some(job) = slot.job.take() {
                    break job;
                }
                if slot.quit {
                    return;
                }
                slot = shared.wake.wait(slot).unwrap_or_else(|e| e.into_inner());
            }
        };
        // SAFETY: see `ShardRunner::join`; the job is alive until `finished` is set.
        let result = catch_unwind(AssertUnwindSafe(|| unsafe { (*job.0)() }));
        let mut slot = shared.lock();
        slot.panicked = result.is_err();
        slot.finished = true;
        drop(slot);
        shared.done.notify_one();
    }
}

impl Drop for ShardRunner {
    fn drop(&mut self) {
        if let Some(shared) = &self.shared {
            shared.lock().quit = true;
            shared.wake.notify_one();
        }
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

impl core::fmt::Debug for ShardRunner {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ShardRunner")
            .field("threads", &self.threads())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vae_shard_runner_runs_both_sides() {
        for threads in [1, 2] {
            let r = ShardRunner::new(threads);
            for i in 0..50u64 {
                let (mut x, mut y) = (0u64, 0u64);
                r.join(|| x = i * 2, || y = i * 3);
                assert_eq!((x, y), (i * 2, i * 3));
            }
        }
    }
}
