//! The Gilbert–Elliott channel of one link, as a pure function of the sequence number.
//!
//! State X_s ∈ {good, bad} of message s is defined by the chain X₋₁ ~ stationary (drawn from
//! stream [`Stream::ChannelStart`] at s = 0), then X_s = T(X_{s−1}, u_s) with
//! u_s from stream [`Stream::ChannelTransition`] at s: from good, bad iff u_s < P(good → bad);
//! from bad, bad iff u_s ≥ P(bad → good). Since every u_s is a hash of (seed, sender, receiver, s),
//! X_s is fixed by those four numbers alone — not by which messages the receiver heard.
//!
//! Computing X_s: a receiver that heard s − k advances the chain k steps ([`GilbertElliott::advance`]).
//! For a long gap, or a first contact late in the run, [`GilbertElliott::state_at`] uses coupling
//! from the past (Propp & Wilson 1996): run the chain from *both* states from s − w + 1 to s,
//! doubling w from 1; once the two runs agree at s, X_s does not depend on anything before, so
//! it equals the state the fully informed chain has. The two runs fail to meet within w steps
//! with probability |1 − P(g→b) − P(b→g)|^w; past [`MAX_COUPLING_WINDOW`] steps the chain is
//! restarted from a stationary draw at s − w + 1 (deterministic, but no longer equal to the
//! fully informed chain — for a burst of mean length 50 at 10 % loss this happens with
//! probability below 10⁻³⁶).

use super::counter_hash::{LinkKey, Stream};
use super::impairments::{BurstFrequency, BurstLoss, RadioError, probability};

/// Largest coupling-from-the-past window (messages); bounds the work of one decision.
pub const MAX_COUPLING_WINDOW: u64 = 4096;

/// The derived transition and loss probabilities of the two-state channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GilbertElliott {
    /// P(good → bad) per message.
    pub good_to_bad: f64,
    /// P(bad → good) per message (1 / mean burst length).
    pub bad_to_good: f64,
    /// Loss probability in the good state.
    pub loss_in_good: f64,
    /// Loss probability in the bad state.
    pub loss_in_bad: f64,
}

impl GilbertElliott {
    /// Derives the chain from the user's parametrisation, or says why it cannot exist.
    pub fn from_burst(burst: &BurstLoss) -> Result<Self, RadioError> {
        let mean = burst.mean_burst_length;
        if !(mean.is_finite() && mean >= 1.0) {
            return Err(RadioError::BurstTooShort { value: mean });
        }
        let bad_to_good = 1.0 / mean;
        let loss_in_good = probability("burst.loss_in_good", burst.loss_in_good)?;
        let loss_in_bad = probability("burst.loss_in_bad", burst.loss_in_bad)?;
        let good_to_bad = match burst.frequency {
            BurstFrequency::GoodToBadProbability(p) => probability("burst.good_to_bad", p)?,
            BurstFrequency::StationaryLossRate(rate) => {
                let rate = probability("burst.stationary_loss_rate", rate)?;
                // π_bad may be at most 1/(1 + r), where P(good → bad) reaches 1.
                let max_bad = 1.0 / (1.0 + bad_to_good);
                let max = loss_in_good + (loss_in_bad - loss_in_good) * max_bad;
                if loss_in_bad <= loss_in_good || rate < loss_in_good || rate > max {
                    return Err(RadioError::UnreachableLossRate {
                        rate,
                        min: loss_in_good,
                        max,
                    });
                }
                let bad = (rate - loss_in_good) / (loss_in_bad - loss_in_good);
                // π_bad = p / (p + r)  ⇔  p = r π_bad / (1 − π_bad); clamp rounding at the edge.
                (bad_to_good * bad / (1.0 - bad)).min(1.0)
            }
        };
        Ok(Self {
            good_to_bad,
            bad_to_good,
            loss_in_good,
            loss_in_bad,
        })
    }

    /// Long-run fraction of messages sent in the bad state, p / (p + r).
    pub fn stationary_bad(&self) -> f64 {
        self.good_to_bad / (self.good_to_bad + self.bad_to_good)
    }

    /// Long-run fraction of messages the channel loses.
    pub fn stationary_loss_rate(&self) -> f64 {
        let bad = self.stationary_bad();
        (1.0 - bad) * self.loss_in_good + bad * self.loss_in_bad
    }

    /// Mean stay in the bad state (messages).
    pub fn mean_burst_length(&self) -> f64 {
        1.0 / self.bad_to_good
    }

    /// X₋₁: the state before the sender's first message, drawn from the stationary law.
    #[inline]
    fn initial(&self, key: LinkKey, at: u64) -> bool {
        key.unit(at, Stream::ChannelStart) < self.stationary_bad()
    }

    /// One transition into the state of message `sequence` (`true` = bad).
    #[inline]
    fn step(&self, bad: bool, key: LinkKey, sequence: u64) -> bool {
        let u = key.unit(sequence, Stream::ChannelTransition);
        if bad {
            u >= self.bad_to_good
        } else {
            u < self.good_to_bad
        }
    }

    /// X_to from X_from (`from` < `to`): `to − from` transitions.
    #[inline]
    pub fn advance(&self, key: LinkKey, mut bad: bool, from: u64, to: u64) -> bool {
        for s in from + 1..=to {
            bad = self.step(bad, key, s);
        }
        bad
    }

    /// X₀ … X_to from the chain's start: `to + 1` transitions.
    fn replay_from_start(&self, key: LinkKey, to: u64) -> bool {
        let start = self.initial(key, 0);
        self.step_range(key, start, 0, to)
    }

    /// Transitions into `first..=last`, starting from `bad`.
    #[inline]
    fn step_range(&self, key: LinkKey, mut bad: bool, first: u64, last: u64) -> bool {
        for s in first..=last {
            bad = self.step(bad, key, s);
        }
        bad
    }

    /// X_sequence from nothing but the link key (coupling from the past; see the module docs).
    /// Returns the state (`true` = bad) and whether it is exact.
    pub fn state_at(&self, key: LinkKey, sequence: u64) -> (bool, bool) {
        let mut window = 1u64;
        while window <= MAX_COUPLING_WINDOW {
            if window > sequence {
                return (self.replay_from_start(key, sequence), true);
            }
            let first = sequence + 1 - window;
            let (mut good_run, mut bad_run) = (false, true);
            for s in first..=sequence {
                good_run = self.step(good_run, key, s);
                bad_run = self.step(bad_run, key, s);
                if good_run == bad_run {
                    return (self.advance(key, good_run, s, sequence), true);
                }
            }
            window *= 2;
        }
        let first = sequence + 1 - MAX_COUPLING_WINDOW;
        (
            self.step_range(key, self.initial(key, first), first, sequence),
            false,
        )
    }

    /// Whether message `sequence`, sent in state `bad`, is lost by the channel.
    #[inline]
    pub fn loses(&self, key: LinkKey, sequence: u64, bad: bool) -> bool {
        let p = if bad { self.loss_in_bad } else { self.loss_in_good };
        key.unit(sequence, Stream::ChannelLoss) < p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(mean: f64, rate: f64) -> GilbertElliott {
        GilbertElliott::from_burst(&BurstLoss::gilbert(mean, rate)).expect("valid burst")
    }

    #[test]
    fn stationary_rate_parametrisation_round_trips() {
        let ge = chain(8.0, 0.2);
        assert!((ge.bad_to_good - 0.125).abs() < 1e-15);
        assert!((ge.good_to_bad - 0.125 * 0.25).abs() < 1e-15);
        assert!((ge.stationary_loss_rate() - 0.2).abs() < 1e-12);
        assert!((ge.mean_burst_length() - 8.0).abs() < 1e-12);
        let elliott = BurstLoss {
            mean_burst_length: 4.0,
            frequency: BurstFrequency::StationaryLossRate(0.3),
            loss_in_good: 0.1,
            loss_in_bad: 0.9,
        };
        let ge = GilbertElliott::from_burst(&elliott).expect("valid");
        assert!((ge.stationary_loss_rate() - 0.3).abs() < 1e-12);
    }

    #[test]
    fn good_to_bad_parametrisation_is_taken_as_given() {
        let burst = BurstLoss {
            mean_burst_length: 5.0,
            frequency: BurstFrequency::GoodToBadProbability(0.05),
            loss_in_good: 0.0,
            loss_in_bad: 1.0,
        };
        let ge = GilbertElliott::from_burst(&burst).expect("valid");
        assert_eq!(ge.good_to_bad, 0.05);
        assert!((ge.stationary_bad() - 0.05 / 0.25).abs() < 1e-12);
    }

    #[test]
    fn impossible_parameters_are_typed_errors() {
        assert_eq!(
            GilbertElliott::from_burst(&BurstLoss::gilbert(0.5, 0.1)),
            Err(RadioError::BurstTooShort { value: 0.5 })
        );
        // Mean burst 1 ⇒ at most half the time bad.
        assert!(matches!(
            GilbertElliott::from_burst(&BurstLoss::gilbert(1.0, 0.6)),
            Err(RadioError::UnreachableLossRate { max, .. }) if (max - 0.5).abs() < 1e-12
        ));
        assert!(matches!(
            GilbertElliott::from_burst(&BurstLoss::gilbert(3.0, f64::NAN)),
            Err(RadioError::ProbabilityOutOfRange { .. })
        ));
    }

    #[test]
    fn coupling_from_the_past_equals_the_fully_replayed_chain() {
        let ge = chain(20.0, 0.3);
        let key = LinkKey::new(9, 3, 4);
        let mut bad = ge.replay_from_start(key, 0);
        for s in 1..20_000u64 {
            bad = ge.advance(key, bad, s - 1, s);
            if s % 97 == 0 || s < 40 {
                assert_eq!(ge.state_at(key, s), (bad, true), "sequence {s}");
            }
        }
    }
}
