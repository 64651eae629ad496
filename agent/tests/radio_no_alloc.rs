//! The radio's hot path (admit, push, pop) allocates nothing, measured by a counting allocator.

#[path = "counting/mod.rs"]
mod counting;

use agent::radio::{BurstLoss, DelayQueue, ImpairedInbox, RadioImpairments, RadioModel};
use counting::allocations;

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
