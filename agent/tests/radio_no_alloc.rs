//! The radio's hot path (admit, push, pop) allocates nothing, measured by a counting allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use agent::radio::{BurstLoss, DelayQueue, ImpairedInbox, RadioImpairments, RadioModel};

/// Counts the allocations of the current thread, so parallel tests do not disturb each other.
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded unchanged to the system allocator; counting only touches a
// const-initialised thread-local `Cell`, which itself never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

fn impairments() -> RadioImpairments {
    RadioImpairments {
        latency_ms: 40,
        jitter_ms: 60,
        loss_probability: 0.1,
        burst: Some(BurstLoss::gilbert(6.0, 0.15)),
    }
}

#[test]
fn admit_push_and_pop_allocate_nothing() {
    let mut model = RadioModel::new(impairments(), 9, 0, 20).expect("valid");
    let mut queue: Box<DelayQueue<(u32, u64), 64>> = Box::default();
    let before = allocations();
    let mut delivered = 0u64;
    for tick in 0..20_000u64 {
        for sender in 1..16u32 {
            // Every 5th tick a sender is out of range: its channel must bridge the gap.
            if (tick + u64::from(sender)).is_multiple_of(5) {
                continue;
            }
            if let agent::Admission::DeliverAt { tick: at } = model.admit(sender, tick, tick) {
                let _ = queue.push(at, (sender, tick));
            }
        }
        // A sender first heard late in the run (coupling from the past) and one beyond the table.
        let _ = model.admit(200, 1_000_000 + tick * 5_000, tick);
        let _ = model.admit(100_000, tick, tick);
        while queue.pop_due(tick).is_some() {
            delivered += 1;
        }
    }
    assert_eq!(allocations() - before, 0);
    assert!(delivered > 100_000, "delivered {delivered}");
    assert_eq!(queue.counters().overflowed, 0);
}

#[test]
fn an_inbox_offer_and_pop_allocate_nothing_even_when_full() {
    let mut inbox: Box<ImpairedInbox<(u32, u64), 16>> =
        Box::new(ImpairedInbox::new(impairments(), 3, 1, 20).expect("valid"));
    let before = allocations();
    for tick in 0..5_000u64 {
        for sender in 0..40u32 {
            let _ = inbox.offer((sender, tick), tick);
        }
        while inbox.pop_due(tick).is_some() {}
    }
    assert_eq!(allocations() - before, 0);
    assert!(inbox.counters().overflowed > 0, "the queue was meant to overflow");
}
