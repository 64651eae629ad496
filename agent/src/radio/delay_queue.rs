//! A fixed-capacity queue that holds admitted messages until their delivery tick.
//!
//! Messages come out by (delivery tick, sender id, sequence number), ties by order of arrival,
//! so the order an agent sees does not depend on the order the transport drained them in. The
//! queue is a binary min-heap on two inline arrays: no allocation after construction, O(log N)
//! per push and pop. A push into a full queue is refused and counted, never a panic.

use thiserror::Error;

use super::model::RadioCounters;

/// A message the queue can order: who sent it and its sequence number.
pub trait Sequenced: Copy {
    /// Sender's vehicle id.
    fn sender(&self) -> u32;
    /// Sender's broadcast sequence number.
    fn sequence(&self) -> u64;
}

impl Sequenced for config::wire::VehicleState {
    fn sender(&self) -> u32 {
        self.id
    }
    fn sequence(&self) -> u64 {
        self.sequence
    }
}

/// The queue was full; the message was dropped and counted as overflowed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("radio delay queue full; raise its capacity")]
pub struct Full;

/// Order of one queued message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord)]
struct Key {
    tick: u64,
    sender: u32,
    sequence: u64,
    arrival: u64,
}

/// Holds up to `N` messages until their delivery tick.
#[derive(Debug, Clone)]
pub struct DelayQueue<T: Sequenced, const N: usize> {
    keys: [Key; N],
    items: [Option<T>; N],
    len: usize,
    arrivals: u64,
    counters: RadioCounters,
}

impl<T: Sequenced, const N: usize> Default for DelayQueue<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Sequenced, const N: usize> DelayQueue<T, N> {
    /// An empty queue.
    pub fn new() -> Self {
        Self {
            keys: [Key::default(); N],
            items: [None; N],
            len: 0,
            arrivals: 0,
            counters: RadioCounters::default(),
        }
    }

    /// Number of messages waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no message is waiting.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The capacity `N`.
    pub const fn capacity(&self) -> usize {
        N
    }

    /// Delivery tick of the next message out, if any.
    pub fn next_tick(&self) -> Option<u64> {
        (self.len > 0).then(|| self.keys[0].tick)
    }

    /// `delivered` (popped) and `overflowed` (refused) so far; the other counters stay zero.
    pub fn counters(&self) -> RadioCounters {
        self.counters
    }

    /// Queues `item` for delivery at `deliver_tick`; refuses (and counts) it when full.
    pub fn push(&mut self, deliver_tick: u64, item: T) -> Result<(), Full> {
        if self.len == N {
            self.counters.overflowed += 1;
            return Err(Full);
        }
        let key = Key {
            tick: deliver_tick,
            sender: item.sender(),
            sequence: item.sequence(),
            arrival: self.arrivals,
        };
        self.arrivals += 1;
        let mut at = self.len;
        self.keys[at] = key;
        self.items[at] = Some(item);
        self.len += 1;
        while at > 0 {
            let parent = (at - 1) / 2;
            if self.keys[parent] <= self.keys[at] {
                break;
            }
            self.swap(parent, at);
            at = parent;
        }
        Ok(())
    }

    /// The next message whose delivery tick is ≤ `now_tick`, in (tick, sender, sequence) order.
    pub fn pop_due(&mut self, now_tick: u64) -> Option<T> {
        if self.len == 0 || self.keys[0].tick > now_tick {
            return None;
        }
        self.len -= 1;
        self.swap(0, self.len);
        let item = self.items[self.len].take();
        let mut at = 0;
        loop {
            let (left, right) = (2 * at + 1, 2 * at + 2);
            let mut least = at;
            if left < self.len && self.keys[left] < self.keys[least] {
                least = left;
            }
            if right < self.len && self.keys[right] < self.keys[least] {
                least = right;
            }
            if least == at {
                break;
            }
            self.swap(at, least);
            at = least;
        }
        if item.is_some() {
            self.counters.delivered += 1;
        }
        item
    }

    /// Drops every waiting message (e.g. on a restart); counters are kept.
    pub fn clear(&mut self) {
        self.items[..self.len].fill(None);
        self.len = 0;
    }

    fn swap(&mut self, a: usize, b: usize) {
        self.keys.swap(a, b);
        self.items.swap(a, b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Msg(u32, u64);

    impl Sequenced for Msg {
        fn sender(&self) -> u32 {
            self.0
        }
        fn sequence(&self) -> u64 {
            self.1
        }
    }

    #[test]
    fn yields_by_tick_then_sender_then_sequence_whatever_the_push_order() {
        let mut q: DelayQueue<Msg, 16> = DelayQueue::new();
        let pushes = [
            (5, Msg(2, 1)),
            (3, Msg(9, 0)),
            (5, Msg(1, 7)),
            (5, Msg(1, 3)),
            (4, Msg(0, 0)),
            (3, Msg(2, 4)),
        ];
        for (tick, m) in pushes {
            q.push(tick, m).expect("room");
        }
        assert_eq!(q.next_tick(), Some(3));
        assert_eq!(q.pop_due(2), None, "nothing is due before tick 3");
        let mut out = Vec::new();
        while let Some(m) = q.pop_due(5) {
            out.push(m);
        }
        assert_eq!(
            out,
            [Msg(2, 4), Msg(9, 0), Msg(0, 0), Msg(1, 3), Msg(1, 7), Msg(2, 1)]
        );
        assert_eq!(q.counters().delivered, 6);
        assert!(q.is_empty());
    }

    #[test]
    fn pops_only_what_is_due() {
        let mut q: DelayQueue<Msg, 4> = DelayQueue::new();
        q.push(10, Msg(0, 0)).expect("room");
        q.push(12, Msg(0, 1)).expect("room");
        assert_eq!(q.pop_due(9), None);
        assert_eq!(q.pop_due(11), Some(Msg(0, 0)));
        assert_eq!(q.pop_due(11), None);
        assert_eq!(q.pop_due(100), Some(Msg(0, 1)));
        assert_eq!(q.pop_due(100), None);
    }

    #[test]
    fn a_full_queue_refuses_and_counts_and_keeps_its_order() {
        let mut q: DelayQueue<Msg, 3> = DelayQueue::new();
        for s in 0..3 {
            q.push(7 - s, Msg(1, s)).expect("room");
        }
        assert_eq!(q.push(1, Msg(0, 99)), Err(Full));
        assert_eq!(q.push(1, Msg(0, 100)), Err(Full));
        assert_eq!(q.counters().overflowed, 2);
        assert_eq!(q.len(), 3);
        assert_eq!(q.pop_due(u64::MAX), Some(Msg(1, 2)));
        q.push(6, Msg(0, 5)).expect("room after a pop");
        let rest: Vec<_> = std::iter::from_fn(|| q.pop_due(u64::MAX)).collect();
        assert_eq!(rest, [Msg(0, 5), Msg(1, 1), Msg(1, 0)]);
    }

    #[test]
    fn equal_keys_come_out_in_arrival_order() {
        let mut q: DelayQueue<(u32, u64, char), 8> = DelayQueue::new();
        for c in ['a', 'b', 'c', 'd'] {
            q.push(1, (3, 3, c)).expect("room");
        }
        let out: String = std::iter::from_fn(|| q.pop_due(1)).map(|m| m.2).collect();
        assert_eq!(out, "abcd");
    }

    #[test]
    fn many_random_pushes_come_out_sorted() {
        let mut q: DelayQueue<Msg, 256> = DelayQueue::new();
        let mut h = 1u64;
        for i in 0..256u64 {
            h = crate::radio::counter_hash::mix64(h + i);
            q.push(h % 50, Msg((h >> 8) as u32 % 16, h >> 32)).expect("room");
        }
        let mut last = (0, 0, 0);
        let mut n = 0;
        for now in 0..50 {
            while let Some(m) = q.pop_due(now) {
                let key = (now, m.0, m.1);
                assert!(key >= last, "{key:?} after {last:?}");
                last = key;
                n += 1;
            }
        }
        assert_eq!(n, 256);
    }

    impl Sequenced for (u32, u64, char) {
        fn sender(&self) -> u32 {
            self.0
        }
        fn sequence(&self) -> u64 {
            self.1
        }
    }
}
