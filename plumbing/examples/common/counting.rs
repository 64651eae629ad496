//! A global allocator that counts the bytes the process holds on the heap, and the most it held,
//! for the memory probes among the examples.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts the bytes this process holds on the heap.
pub struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let held = HELD.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(held, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        HELD.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Bytes held on the heap now.
pub fn held() -> usize {
    HELD.load(Ordering::Relaxed)
}

/// The most bytes held since the last [`reset_peak`].
#[allow(dead_code)] // Not every probe reads the peak.
pub fn peak() -> usize {
    PEAK.load(Ordering::Relaxed)
}

/// Starts counting the peak from what is held now.
#[allow(dead_code)]
pub fn reset_peak() {
    PEAK.store(held(), Ordering::Relaxed);
}
