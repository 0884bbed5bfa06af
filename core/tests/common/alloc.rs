//! A counting global allocator for the zero-allocation tests (STYLE: "a counting allocator
//! test proves it"). Counted on the calling thread only (a thread-local flag), so tests
//! running in parallel cannot disturb the count. A test binary installs it with
//! `common::alloc::install_counting_allocator!();` (which also adds a test that it counts).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

pub struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn note() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations made by `f` on this thread (the binary must install [`Counting`]).
pub fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

/// Installs [`Counting`] as the test binary's global allocator, with a test that it counts.
#[allow(unused_macros)] // test binaries that count nothing include `common` too
macro_rules! install_counting_allocator {
    () => {
        #[global_allocator]
        static GLOBAL: $crate::common::alloc::Counting = $crate::common::alloc::Counting;

        #[test]
        fn counting_allocator_sees_allocations() {
            let counted = $crate::common::alloc::allocations_in(|| {
                drop(std::hint::black_box(vec![1u8; 16]));
            });
            assert!(counted >= 1);
        }
    };
}
#[allow(unused_imports)]
pub(crate) use install_counting_allocator;
