//! Zero-allocation proof for the score VAE's hot paths (paper, "Technical Approach"; STYLE:
//! "a counting allocator test proves it"): `VaeEncoder::encode` and `VaeTrainer::step` after
//! one warm-up call, counted on every thread of the process (the step uses a helper thread).
//!
//! Its own test binary (`harness = false`) so the global allocator touches no other test and
//! no libtest thread (which allocates when it blocks or reports) runs while we count.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use cotrate_core::vae::{
    paper_spec, Adam, TrainBatch, VaeEncoder, VaeParams, VaeShape, VaeTrainer,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::SeqCst) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::SeqCst) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count<R>(f: impl FnOnce() -> R) -> (R, usize) {
    ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let r = f();
    COUNTING.store(false, Ordering::SeqCst);
    (r, ALLOCS.load(Ordering::SeqCst))
}

fn batch(shape: VaeShape, n: usize) -> TrainBatch {
    let mut b = TrainBatch::new(shape, n);
    let wl = shape.window_len();
    for i in 0..n {
        let a: Vec<f32> = (0..wl)
            .map(|k| ((k * 7 + i * 13) % 17) as f32 / 8.0 - 1.0)
            .collect();
        let p: Vec<f32> = a.iter().map(|v| v * 0.9).collect();
        let inc = (i % 5 == 0).then(|| vec![0.2; shape.latent]);
        b.push(&a, &p, inc.as_deref()).unwrap();
    }
    b
}

fn main() {
    // `cargo test <filter>` passes the filter through; honour it like libtest would.
    let filter = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    if filter
        .as_deref()
        .is_some_and(|f| !"vae_hot_paths_allocate_nothing".contains(f))
    {
        return;
    }
    encode_allocates_nothing();
    step_allocates_nothing_after_warm_up();
    println!("test vae_hot_paths_allocate_nothing ... ok (0 allocations in encode and step)");
}

fn encode_allocates_nothing() {
    // The counter works: a Vec is one allocation.
    let (v, n) = count(|| vec![1u8; 10]);
    assert_eq!((v.len(), n), (10, 1));
    let shape = VaeShape::new(120, 9, 16, 64, 64, 11, 7).unwrap();
    let params = VaeParams::init(shape, 1);
    let mut enc = VaeEncoder::new(shape);
    let window = vec![0.3f32; shape.window_len()];
    let mut mu = vec![0.0; shape.latent];
    let (_, n) = count(|| {
        for _ in 0..10 {
            enc.encode(&params, &window, &mut mu).unwrap();
        }
    });
    assert_eq!(n, 0, "VaeEncoder::encode allocated {n} times");
    assert!(mu.iter().all(|v| v.is_finite()));
}

fn step_allocates_nothing_after_warm_up() {
    let shape = VaeShape::new(120, 9, 16, 64, 64, 11, 7).unwrap();
    let spec = paper_spec();
    let b = batch(shape, 16);
    for threads in [1, 2] {
        let mut params = VaeParams::init(shape, 1);
        let mut adam = Adam::new(&params);
        let mut tr = VaeTrainer::with_threads(shape, 16, threads).unwrap();
        assert_eq!(tr.threads(), threads);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        tr.step(&mut params, &mut adam, &b, 1e-3, &spec, &mut rng)
            .unwrap();
        let (r, n) = count(|| {
            let mut last = None;
            for _ in 0..5 {
                last = Some(
                    tr.step(&mut params, &mut adam, &b, 1e-3, &spec, &mut rng)
                        .unwrap(),
                );
            }
            last
        });
        assert_eq!(
            n, 0,
            "VaeTrainer::step ({threads} threads) allocated {n} times after warm-up"
        );
        assert!(r.unwrap().total.is_finite());
    }
}
