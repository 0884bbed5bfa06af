//! Zero allocations per executive cycle after warm-up, trainer hand-over included.
//!
//! A counting global allocator counts allocations made *on the executive's thread* while it
//! is inside `advance_to` / `push_sample` (the trainer thread allocates freely; the log
//! reader and the output collection are the driver's, outside the cycle). Warm-up is the base
//! training and the first online hand-over; the measured stretch contains further online
//! job submissions and weight adoptions.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

use cotrate_adapters::mcap_reader::McapLog;
use cotrate_adapters::profile::load_profile;
use cotrate_runtime::executive::{Executive, ExecutiveConfig, Sample};
use cotrate_tests::jackal_log;

struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);
thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.try_with(|a| a.get()).unwrap_or(false) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ARMED.try_with(|a| a.get()).unwrap_or(false) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn armed<R>(f: impl FnOnce() -> R) -> R {
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    r
}

#[test]
fn executive_cycle_allocates_nothing_after_warmup() {
    // Both score metrics: the paper's cosine (jackal's default) and the latent distance.
    let cosine = load_profile("jackal").unwrap();
    let mut distance = cosine.clone();
    distance.score.metric = cotrate_core::profile::ScoreMetric::Distance;
    for profile in [cosine, distance] {
        cycles_allocate_nothing(&profile);
    }
}

fn cycles_allocate_nothing(profile: &cotrate_core::profile::Profile) {
    let mut log = McapLog::open(jackal_log(), profile).unwrap();
    let mut exec = Executive::new(profile, ExecutiveConfig::default()).unwrap();
    let mut values = Vec::with_capacity(64);
    let mut scores = Vec::with_capacity(100_000);
    let mut t_start = None;
    let warmup_s = profile.schedule.base_train_s + profile.schedule.online_period_s + 2.0;
    let mut measured_cycles = 0u64;
    let mut adoptions_at_arm = None;
    while let Some((_, t_ns)) = log.next_stamped(&mut values) {
        let t = t_ns as f64 * 1e-9;
        let t0 = *t_start.get_or_insert(t);
        let measure = t - t0 > warmup_s;
        if measure && adoptions_at_arm.is_none() {
            adoptions_at_arm = Some(exec.counters().weight_adoptions);
        }
        let before = exec.cycle_index();
        let step = |exec: &mut Executive| {
            exec.advance_to(t).unwrap();
            for &(channel, value) in &values {
                exec.push_sample(Sample { channel, t, value });
            }
        };
        if measure {
            armed(|| step(&mut exec));
            measured_cycles += exec.cycle_index() - before;
        } else {
            step(&mut exec);
        }
        exec.drain_outputs(|t, s| scores.push((t, s)));
    }
    let c = exec.counters();
    let adoptions_measured = c.weight_adoptions - adoptions_at_arm.unwrap();
    assert!(measured_cycles > 1000, "measured {measured_cycles} cycles");
    assert!(
        adoptions_measured >= 1,
        "hand-over must be inside the measured stretch: {c:?}"
    );
    assert!(c.windows_scored > 100, "{c:?}");
    assert_eq!(
        ALLOCS.load(Ordering::Relaxed),
        0,
        "allocations inside cycles after warm-up"
    );
}
