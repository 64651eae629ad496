//! The radio as the receiver experiences it: latency, jitter, independent loss and burst loss,
//! decided per message without any shared random state.
//!
//! # Model
//!
//! A message `sequence` from `sender`, sent at tick `send_tick`, passes three independent tests,
//! in this order:
//!
//! 1. **Burst loss** (optional, [`BurstLoss`]): a Gilbert–Elliott channel per (sender, receiver)
//!    link, with a good and a bad state. The chain advances once per sequence number of the
//!    sender; in state good the message is lost with `loss_in_good`, in bad with `loss_in_bad`.
//!    P(bad → good) = 1 / `mean_burst_length`; P(good → bad) is given, or derived from the
//!    stationary loss rate q as p = r·π_b / (1 − π_b) with π_b = (q − loss_in_good) /
//!    (loss_in_bad − loss_in_good). Counted as `lost_burst`.
//! 2. **Independent loss** with probability `loss_probability`. Counted as `lost_independent`.
//! 3. **Delay**: delivery tick = send tick + latency_ticks + jitter_ticks, where latency_ticks =
//!    `latency_ms / tick_ms` and jitter_ticks is uniform on the integers {0, …, `jitter_ms /
//!    tick_ms`}. Both must be whole ticks: in lockstep nothing happens between ticks.
//!
//! The sensing range is not an impairment: it is an exact distance test by the caller
//! ([`within_range`]), done before [`RadioModel::admit`], so messages from out of range leave no
//! trace here — except that the channel of that link still advances over them (below).
//!
//! # Seeding, and why
//!
//! In lockstep the whole run must be bit-identical for the same scenario and seed (DESIGN.md §4),
//! yet sixteen processes drain their subscribers in whatever order the scheduler allows. So no
//! decision may depend on a generator's position. Every random number is a hash
//! ([`counter_hash`], SplitMix64's finaliser) of (run seed, sender id, receiver id, sequence
//! number, decision), and the Gilbert–Elliott state of message s is a fixed function of those
//! numbers too: a receiver that skipped messages (sender out of range, or simply not asked)
//! replays the missing transitions (up to [`MAX_REPLAY`]) or recovers the state by coupling from
//! the past (see [`gilbert_elliott`]), and lands in the state a receiver that heard everything
//! has. Consequences: any drain order, any interleaving of links, and any subset of messages heard
//! give the same decision for the same message; the receiver id makes two receivers of the same
//! broadcast lose it independently.
//!
//! # Hot path
//!
//! [`RadioModel`] keeps per-link channel state in a fixed table of [`MAX_SENDERS`] entries and
//! [`DelayQueue`] holds up to `N` admitted messages inline; after construction nothing allocates.
//! [`ImpairedInbox`] wires the two together.
//!
//! ```
//! use agent::radio::{BurstLoss, ImpairedInbox, RadioImpairments};
//! let impairments = RadioImpairments {
//!     latency_ms: 40,
//!     jitter_ms: 20,
//!     loss_probability: 0.05,
//!     burst: Some(BurstLoss::gilbert(4.0, 0.1)),
//! };
//! let mut inbox: ImpairedInbox<(u32, u64), 64> = ImpairedInbox::new(impairments, 7, 0, 20)?;
//! for tick in 0..100u64 {
//!     // For each state heard this tick (already filtered by sensing range):
//!     let _ = inbox.offer((3, tick), tick);
//!     while let Some((sender, sequence)) = inbox.pop_due(tick) {
//!         assert!(tick >= sequence + 2 && tick <= sequence + 3 && sender == 3);
//!     }
//! }
//! # Ok::<(), agent::radio::RadioError>(())
//! ```

pub mod counter_hash;
mod delay_queue;
pub mod gilbert_elliott;
mod impairments;
pub mod link;
pub mod message_check;
mod model;

use nalgebra::Vector3;

pub use delay_queue::{DelayQueue, Full, Sequenced};
pub use gilbert_elliott::{GilbertElliott, MAX_COUPLING_WINDOW};
pub use impairments::{BurstFrequency, BurstLoss, RadioError, RadioImpairments};
pub use model::{Admission, MAX_REPLAY, MAX_SENDERS, RadioCounters, RadioModel};

/// Whether `other_m` is within `range_m` of `own_m` (Euclidean, boundary included).
pub fn within_range(own_m: &Vector3<f64>, other_m: &Vector3<f64>, range_m: f64) -> bool {
    (own_m - other_m).norm_squared() <= range_m * range_m
}

impl Sequenced for (u32, u64) {
    fn sender(&self) -> u32 {
        self.0
    }
    fn sequence(&self) -> u64 {
        self.1
    }
}

/// A [`RadioModel`] and a [`DelayQueue`] of capacity `N`: what one agent's receive path needs.
#[derive(Debug, Clone)]
pub struct ImpairedInbox<T: Sequenced, const N: usize> {
    model: RadioModel,
    queue: DelayQueue<T, N>,
}

impl<T: Sequenced, const N: usize> ImpairedInbox<T, N> {
    /// An empty inbox for receiver `receiver_id`; arguments as [`RadioModel::new`].
    pub fn new(
        impairments: RadioImpairments,
        seed: u64,
        receiver_id: u32,
        tick_ms: u32,
    ) -> Result<Self, RadioError> {
        Ok(Self {
            model: RadioModel::new(impairments, seed, receiver_id, tick_ms)?,
            queue: DelayQueue::new(),
        })
    }

    /// Passes `item`, sent at `send_tick`, through the radio; queues it unless lost.
    /// `Err(Full)` when admitted but the queue had no room (counted as overflowed).
    pub fn offer(&mut self, item: T, send_tick: u64) -> Result<Admission, Full> {
        let admission = self.model.admit(item.sender(), item.sequence(), send_tick);
        if let Admission::DeliverAt { tick } = admission {
            self.queue.push(tick, item)?;
        }
        Ok(admission)
    }

    /// The next message due at `now_tick`, in (delivery tick, sender, sequence) order.
    pub fn pop_due(&mut self, now_tick: u64) -> Option<T> {
        self.queue.pop_due(now_tick)
    }

    /// All counters of the model and the queue.
    pub fn counters(&self) -> RadioCounters {
        self.model.counters() + self.queue.counters()
    }

    /// The model.
    pub fn model(&self) -> &RadioModel {
        &self.model
    }

    /// The queue.
    pub fn queue(&self) -> &DelayQueue<T, N> {
        &self.queue
    }

    /// Drops every queued message (the model's channel state is a function of the sequence
    /// numbers and needs no reset).
    pub fn clear(&mut self) {
        self.queue.clear();
    }
}

/// The radio cell (ix, iy) of a horizontal position for cells of side `side_m`.
pub fn radio_cell(position_m: Vector3<f64>, side_m: f64) -> (i32, i32) {
    config::layout::radio_cell(position_m.into(), side_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_range_includes_the_boundary_only() {
        let a = Vector3::new(0.0, 0.0, 0.0);
        assert!(within_range(&a, &Vector3::new(3.0, 4.0, 0.0), 5.0));
        assert!(!within_range(&a, &Vector3::new(3.0, 4.0, 0.1), 5.0));
    }

    #[test]
    fn delays_that_are_not_whole_ticks_are_refused() {
        let imp = RadioImpairments {
            jitter_ms: 30,
            ..RadioImpairments::PERFECT
        };
        assert_eq!(
            RadioModel::new(imp, 0, 0, 20).err(),
            Some(RadioError::NotTickMultiple {
                field: "jitter_ms",
                value_ms: 30,
                tick_ms: 20
            })
        );
        assert_eq!(
            RadioModel::new(RadioImpairments::PERFECT, 0, 0, 0).err(),
            Some(RadioError::ZeroTick)
        );
        let imp = RadioImpairments {
            loss_probability: 1.5,
            ..RadioImpairments::PERFECT
        };
        assert!(matches!(
            RadioModel::new(imp, 0, 0, 20),
            Err(RadioError::ProbabilityOutOfRange { .. })
        ));
    }
}
