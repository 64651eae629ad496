//! The per-receiver radio model: decides, for each message heard, whether it is lost and when it
//! is delivered.

use std::ops::Add;

use super::counter_hash::{LinkKey, Stream, uniform_inclusive};
use super::gilbert_elliott::GilbertElliott;
use super::impairments::{RadioError, RadioImpairments, probability, whole_ticks};

/// Senders whose Gilbert–Elliott state is cached; larger ids are computed from scratch (counted).
pub const MAX_SENDERS: usize = 256;

/// Largest sequence gap bridged by replaying the cached chain; longer gaps use coupling from the past.
pub const MAX_REPLAY: u64 = 1024;

/// What the radio does with one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admission {
    /// Lost: the receiver never sees it.
    Lost,
    /// Delivered to the receiver at simulation tick `tick`.
    DeliverAt {
        /// Delivery tick (send tick + latency + jitter, in ticks).
        tick: u64,
    },
}

/// What happened to the messages heard so far; sums with `+` across a model and its queue.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RadioCounters {
    /// Lost by the independent (Bernoulli) loss.
    pub lost_independent: u64,
    /// Lost by the Gilbert–Elliott channel.
    pub lost_burst: u64,
    /// Admitted with a delay of at least one tick.
    pub delayed: u64,
    /// Admitted (not lost) by the model.
    pub admitted: u64,
    /// Handed out by the delay queue.
    pub delivered: u64,
    /// Refused by a full delay queue.
    pub overflowed: u64,
    /// Decisions for senders with id ≥ [`MAX_SENDERS`] (channel state recomputed, not cached).
    pub uncached_senders: u64,
    /// Channel states whose coupling did not meet within the window (see `gilbert_elliott`).
    pub inexact_channel: u64,
}

impl Add for RadioCounters {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            lost_independent: self.lost_independent + o.lost_independent,
            lost_burst: self.lost_burst + o.lost_burst,
            delayed: self.delayed + o.delayed,
            admitted: self.admitted + o.admitted,
            delivered: self.delivered + o.delivered,
            overflowed: self.overflowed + o.overflowed,
            uncached_senders: self.uncached_senders + o.uncached_senders,
            inexact_channel: self.inexact_channel + o.inexact_channel,
        }
    }
}

/// Cached channel state of one incoming link.
#[derive(Debug, Clone, Copy)]
struct Link {
    key: LinkKey,
    /// Sequence number whose state `bad` holds, when `known`.
    last: u64,
    bad: bool,
    known: bool,
}

/// One receiver's radio: impairments for every message it hears, deterministic per
/// (seed, sender, receiver, sequence).
#[derive(Debug, Clone)]
pub struct RadioModel {
    seed: u64,
    receiver: u32,
    latency_ticks: u64,
    jitter_ticks: u64,
    loss_probability: f64,
    channel: Option<GilbertElliott>,
    links: [Link; MAX_SENDERS],
    counters: RadioCounters,
}

impl RadioModel {
    /// The radio of receiver `receiver_id` in the run seeded by `seed`, on a clock of `tick_ms`.
    pub fn new(
        impairments: RadioImpairments,
        seed: u64,
        receiver_id: u32,
        tick_ms: u32,
    ) -> Result<Self, RadioError> {
        let latency_ticks = whole_ticks("latency_ms", impairments.latency_ms, tick_ms)?;
        let jitter_ticks = whole_ticks("jitter_ms", impairments.jitter_ms, tick_ms)?;
        let loss_probability = probability("loss_probability", impairments.loss_probability)?;
        let channel = impairments
            .burst
            .as_ref()
            .map(GilbertElliott::from_burst)
            .transpose()?;
        let mut links = [Link {
            key: LinkKey::new(seed, 0, receiver_id),
            last: 0,
            bad: false,
            known: false,
        }; MAX_SENDERS];
        for (sender, link) in (0u32..).zip(links.iter_mut()) {
            link.key = LinkKey::new(seed, sender, receiver_id);
        }
        Ok(Self {
            seed,
            receiver: receiver_id,
            latency_ticks,
            jitter_ticks,
            loss_probability,
            channel,
            links,
            counters: RadioCounters::default(),
        })
    }

    /// The receiver this model belongs to.
    pub fn receiver(&self) -> u32 {
        self.receiver
    }

    /// Fixed latency in ticks.
    pub fn latency_ticks(&self) -> u64 {
        self.latency_ticks
    }

    /// Largest jitter in ticks.
    pub fn jitter_ticks(&self) -> u64 {
        self.jitter_ticks
    }

    /// The derived Gilbert–Elliott chain, when burst loss is on.
    pub fn channel(&self) -> Option<&GilbertElliott> {
        self.channel.as_ref()
    }

    /// Losses, delays and admissions so far (`delivered` and `overflowed` live in the queue).
    pub fn counters(&self) -> RadioCounters {
        self.counters
    }

    /// Decides the fate of message `sequence` of `sender`, sent at `send_tick`.
    ///
    /// The result depends only on (seed, sender, receiver, sequence) and `send_tick`, never on
    /// which other messages this model was asked about or in what order.
    pub fn admit(&mut self, sender: u32, sequence: u64, send_tick: u64) -> Admission {
        let key = match self.links.get(sender as usize) {
            Some(link) => link.key,
            None => LinkKey::new(self.seed, sender, self.receiver),
        };
        if let Some(channel) = self.channel {
            let bad = self.channel_state(&channel, sender, key, sequence);
            if channel.loses(key, sequence, bad) {
                self.counters.lost_burst += 1;
                return Admission::Lost;
            }
        }
        if key.unit(sequence, Stream::IndependentLoss) < self.loss_probability {
            self.counters.lost_independent += 1;
            return Admission::Lost;
        }
        let jitter = match self.jitter_ticks {
            0 => 0,
            j => uniform_inclusive(key.bits(sequence, Stream::Jitter), j),
        };
        let delay = self.latency_ticks + jitter;
        if delay > 0 {
            self.counters.delayed += 1;
        }
        self.counters.admitted += 1;
        Admission::DeliverAt {
            tick: send_tick.saturating_add(delay),
        }
    }

    /// Channel state (`true` = bad) of message `sequence`, from the cache when it is close.
    fn channel_state(&mut self, channel: &GilbertElliott, sender: u32, key: LinkKey, sequence: u64) -> bool {
        let Some(link) = self.links.get_mut(sender as usize) else {
            self.counters.uncached_senders += 1;
            let (bad, exact) = channel.state_at(key, sequence);
            self.counters.inexact_channel += u64::from(!exact);
            return bad;
        };
        let bad = if link.known && sequence >= link.last && sequence - link.last <= MAX_REPLAY {
            channel.advance(key, link.bad, link.last, sequence)
        } else {
            let (bad, exact) = channel.state_at(key, sequence);
            self.counters.inexact_channel += u64::from(!exact);
            bad
        };
        *link = Link {
            key,
            last: sequence,
            bad,
            known: true,
        };
        bad
    }
}
