//! What the radio does to a message (the parameters), checked once when the model is built.

use thiserror::Error;

/// Receiver-side impairments of the state broadcast.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadioImpairments {
    /// Fixed delivery latency (ms); a multiple of the clock tick.
    pub latency_ms: u32,
    /// Largest extra delay (ms), drawn uniformly per message in whole ticks; a multiple of the tick.
    pub jitter_ms: u32,
    /// Probability that a message is lost independently of every other message.
    pub loss_probability: f64,
    /// Bursty loss by a Gilbert–Elliott channel per link, on top of the independent loss.
    pub burst: Option<BurstLoss>,
}

impl RadioImpairments {
    /// A perfect radio: no latency, no jitter, no loss.
    pub const PERFECT: Self = Self {
        latency_ms: 0,
        jitter_ms: 0,
        loss_probability: 0.0,
        burst: None,
    };
}

impl Default for RadioImpairments {
    fn default() -> Self {
        Self::PERFECT
    }
}

/// Parameters of the Gilbert–Elliott two-state (good/bad) channel of one link.
///
/// The chain advances once per sequence number of the sender. `mean_burst_length` is the mean
/// number of consecutive messages spent in the bad state, so P(bad → good) = 1 / mean_burst_length;
/// `frequency` fixes how often bursts start. In the bad state a message is lost with
/// `loss_in_bad`, in the good state with `loss_in_good`. With the classic Gilbert choice
/// (`loss_in_good` = 0, `loss_in_bad` = 1, see [`BurstLoss::gilbert`]) a burst of losses is
/// exactly a stay in the bad state, so the mean run of consecutive losses is `mean_burst_length`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BurstLoss {
    /// Mean stay in the bad state, in messages (≥ 1).
    pub mean_burst_length: f64,
    /// How often the channel enters the bad state.
    pub frequency: BurstFrequency,
    /// Loss probability of a message sent while the link is good.
    pub loss_in_good: f64,
    /// Loss probability of a message sent while the link is bad.
    pub loss_in_bad: f64,
}

impl BurstLoss {
    /// The Gilbert channel: lossless when good, every message lost when bad, with the given mean
    /// burst length (messages) and long-run fraction of lost messages.
    pub const fn gilbert(mean_burst_length: f64, stationary_loss_rate: f64) -> Self {
        Self {
            mean_burst_length,
            frequency: BurstFrequency::StationaryLossRate(stationary_loss_rate),
            loss_in_good: 0.0,
            loss_in_bad: 1.0,
        }
    }
}

/// The second parameter of the Gilbert–Elliott chain, besides the mean burst length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BurstFrequency {
    /// Long-run fraction of messages lost by the channel (π_good·loss_in_good + π_bad·loss_in_bad);
    /// P(good → bad) is derived from it.
    StationaryLossRate(f64),
    /// P(good → bad) per message, given directly.
    GoodToBadProbability(f64),
}

/// Why a [`RadioImpairments`] cannot be turned into a radio model.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum RadioError {
    /// The clock tick is zero.
    #[error("clock tick must be > 0 ms")]
    ZeroTick,
    /// A delay is not a whole number of clock ticks.
    #[error("radio {field} = {value_ms} ms is not a multiple of the clock tick ({tick_ms} ms)")]
    NotTickMultiple {
        /// Which parameter.
        field: &'static str,
        /// Its value (ms).
        value_ms: u32,
        /// The clock tick (ms).
        tick_ms: u32,
    },
    /// A probability is outside [0, 1] or not a number.
    #[error("radio {field} = {value} must lie in [0, 1]")]
    ProbabilityOutOfRange {
        /// Which parameter.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The mean burst length is below one message or not finite.
    #[error("radio burst mean_burst_length = {value} must be a finite number >= 1 (messages)")]
    BurstTooShort {
        /// Its value.
        value: f64,
    },
    /// The requested stationary loss rate cannot be reached with these state loss probabilities
    /// and mean burst length.
    #[error(
        "radio burst stationary loss rate {rate} is unreachable: it must lie in [{min}, {max}] \
         (loss_in_good < loss_in_bad, and at most mean/(mean+1) of the time bad); \
         raise mean_burst_length or lower the rate"
    )]
    UnreachableLossRate {
        /// Requested rate.
        rate: f64,
        /// Smallest reachable rate (`loss_in_good`).
        min: f64,
        /// Largest reachable rate.
        max: f64,
    },
}

/// Checks that `value` is a probability.
pub(crate) fn probability(field: &'static str, value: f64) -> Result<f64, RadioError> {
    if (0.0..=1.0).contains(&value) {
        Ok(value)
    } else {
        Err(RadioError::ProbabilityOutOfRange { field, value })
    }
}

/// `value_ms` in whole ticks of `tick_ms`.
pub(crate) fn whole_ticks(field: &'static str, value_ms: u32, tick_ms: u32) -> Result<u64, RadioError> {
    if tick_ms == 0 {
        return Err(RadioError::ZeroTick);
    }
    if value_ms.is_multiple_of(tick_ms) {
        Ok(u64::from(value_ms / tick_ms))
    } else {
        Err(RadioError::NotTickMultiple {
            field,
            value_ms,
            tick_ms,
        })
    }
}
