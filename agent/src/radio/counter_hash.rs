//! The counter-based generator behind every random decision of the radio model.
//!
//! There is no generator *state*: a decision's random bits are a hash of the run seed, the
//! sender id, the receiver id, the sender's sequence number and a stream tag naming the decision
//! (loss, jitter, channel transition, ...). The hash is the SplitMix64 finaliser (Steele, Lea &
//! Flood 2014, "Fast splittable pseudorandom number generators"; constants of Stafford's
//! variant 13), applied once per absorbed word. Each absorption is a bijection of the running
//! value for a fixed word, so distinct inputs collide no more often than random 64-bit values.

/// Golden-ratio increment of SplitMix64, added before every absorbed word.
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// Domain tag so that radio draws never coincide with another user of the same mixer.
const RADIO_DOMAIN: u64 = 0x7261_6469_6f5f_7631; // "radio_v1"

/// Which decision a draw feeds; each is an independent stream for the same message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Independent (Bernoulli) loss.
    IndependentLoss = 1,
    /// Jitter in ticks.
    Jitter = 2,
    /// Gilbert–Elliott transition into the state of this sequence number.
    ChannelTransition = 3,
    /// Loss given the Gilbert–Elliott state of this sequence number.
    ChannelLoss = 4,
    /// Gilbert–Elliott initial state, drawn from the stationary distribution.
    ChannelStart = 5,
}

/// SplitMix64 finaliser: a bijection on `u64` with full avalanche.
#[inline]
pub const fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Absorbs one word into the running hash `h`.
#[inline]
const fn absorb(h: u64, word: u64) -> u64 {
    mix64(h.wrapping_add(GOLDEN_GAMMA) ^ mix64(word.wrapping_add(GOLDEN_GAMMA)))
}

/// The hash of (seed, sender, receiver): computed once per link, then drawn from per message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkKey(u64);

impl LinkKey {
    /// The key of the link from `sender` to `receiver` in the run seeded by `seed`.
    pub const fn new(seed: u64, sender: u32, receiver: u32) -> Self {
        let h = absorb(RADIO_DOMAIN, seed);
        let h = absorb(h, sender as u64);
        Self(absorb(h, receiver as u64))
    }

    /// 64 random bits for decision `stream` of message `sequence` on this link.
    #[inline]
    pub const fn bits(self, sequence: u64, stream: Stream) -> u64 {
        absorb(absorb(self.0, sequence), stream as u64)
    }

    /// A uniform draw in [0, 1) for decision `stream` of message `sequence`.
    #[inline]
    pub fn unit(self, sequence: u64, stream: Stream) -> f64 {
        unit_f64(self.bits(sequence, stream))
    }
}

/// The top 53 bits of `bits` as a uniform `f64` in [0, 1); `unit_f64(b) < p` is true with
/// probability exactly `p` for `p` a multiple of 2⁻⁵³, so p = 0 never and p = 1 always fires.
#[inline]
pub fn unit_f64(bits: u64) -> f64 {
    (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform integer in [0, n] from `bits` (Lemire's multiply-shift; bias below n / 2⁶⁴).
#[inline]
pub fn uniform_inclusive(bits: u64, n: u64) -> u64 {
    let span = u128::from(n) + 1;
    ((u128::from(bits) * span) >> 64) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_input_word_changes_the_bits() {
        let base = LinkKey::new(1, 2, 3).bits(4, Stream::Jitter);
        assert_ne!(base, LinkKey::new(0, 2, 3).bits(4, Stream::Jitter));
        assert_ne!(base, LinkKey::new(1, 3, 3).bits(4, Stream::Jitter));
        assert_ne!(base, LinkKey::new(1, 2, 4).bits(4, Stream::Jitter));
        assert_ne!(base, LinkKey::new(1, 2, 3).bits(5, Stream::Jitter));
        assert_ne!(base, LinkKey::new(1, 2, 3).bits(4, Stream::IndependentLoss));
        // Swapping sender and receiver is a different link.
        assert_ne!(LinkKey::new(1, 2, 3), LinkKey::new(1, 3, 2));
    }

    #[test]
    fn unit_draws_are_uniform_to_a_tenth_of_a_percent() {
        let key = LinkKey::new(42, 0, 1);
        let n = 200_000u64;
        let mut bins = [0u32; 10];
        let mut sum = 0.0;
        for s in 0..n {
            let u = key.unit(s, Stream::IndependentLoss);
            assert!((0.0..1.0).contains(&u));
            sum += u;
            bins[(u * 10.0) as usize] += 1;
        }
        assert!((sum / n as f64 - 0.5).abs() < 0.002, "mean {}", sum / n as f64);
        for b in bins {
            assert!((f64::from(b) / n as f64 - 0.1).abs() < 0.003, "bins {bins:?}");
        }
    }

    #[test]
    fn uniform_inclusive_hits_both_ends_and_nothing_beyond() {
        let key = LinkKey::new(7, 1, 2);
        let mut seen = [0u32; 4];
        for s in 0..10_000 {
            let v = uniform_inclusive(key.bits(s, Stream::Jitter), 3);
            seen[v as usize] += 1;
        }
        assert!(seen.iter().all(|&c| (2300..2700).contains(&c)), "{seen:?}");
        assert_eq!(uniform_inclusive(u64::MAX, 0), 0);
        assert_eq!(uniform_inclusive(u64::MAX, 5), 5);
    }
}
