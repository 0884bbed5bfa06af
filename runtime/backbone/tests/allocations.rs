//! How many heap allocations one backbone inference makes after warm-up, measured with a
//! counting global allocator. The count must be the same on every call (bounded, no growth);
//! its value is printed and recorded in BENCHMARKS.md. This is why the backbone runs in the
//! vision rate group and not inside the zero-allocation realtime cycle.
//!
//! One test in this binary only, so no other test thread allocates while it counts.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use cotrate_backbone::{Backbone, BackboneOptions};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(layout.size(), Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(new_size, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn one_inference_allocates_a_fixed_bounded_amount() {
    let options = BackboneOptions {
        input_size: Some((224, 224)),
        ..Default::default()
    };
    let mut backbone = Backbone::load(&common::tiny_model(), &options).unwrap();
    let nodes = backbone.plan().model().nodes().len();
    let image = image::open(common::wvn_images_dir().join("mpi_outdoor_raw.png"))
        .unwrap()
        .to_rgb8();
    let mut features = vec![0.0; backbone.features_len()];
    for _ in 0..2 {
        backbone.features_image(&image, &mut features).unwrap();
    }
    let mut counts = Vec::new();
    for _ in 0..5 {
        let (a0, b0) = (
            ALLOCS.load(Ordering::Relaxed),
            BYTES.load(Ordering::Relaxed),
        );
        backbone.features_image(&image, &mut features).unwrap();
        counts.push((
            ALLOCS.load(Ordering::Relaxed) - a0,
            BYTES.load(Ordering::Relaxed) - b0,
        ));
    }
    println!(
        "tiny model 224x224, {nodes} plan nodes: allocations per inference {:?} (count, bytes)",
        counts
    );
    let (allocs, _) = counts[0];
    assert!(
        counts.iter().all(|&c| c == counts[0]),
        "allocations vary between calls: {counts:?}"
    );
    // Bounded by the graph: the input tensor plus a few per node.
    assert!(
        allocs > 0 && allocs <= 4 * nodes + 8,
        "{allocs} allocations for {nodes} nodes"
    );
}
