//! How late a wall-clock agent starts its steps: a fixed histogram, so that measuring the loop
//! allocates nothing and costs a few nanoseconds per step.

use std::time::Duration;

/// Width of one bin (µs).
const BIN_US: u64 = 50;

/// Bins; the last one holds everything from `(BINS - 1) × BIN_US` on.
const BINS: usize = 2001;

/// Steps between two recomputations of the reported 99th percentile: a quantile scans every
/// bin, too much for every 20 ms step; a second's staleness is not.
const P99_EVERY: u64 = 50;

/// Lateness of each step start against its schedule.
#[derive(Debug, Clone)]
pub struct LatenessHistogram {
    bins: Box<[u32; BINS]>,
    count: u64,
    max_us: u64,
    p99_us: u64,
}

impl Default for LatenessHistogram {
    fn default() -> LatenessHistogram {
        LatenessHistogram {
            bins: Box::new([0; BINS]),
            count: 0,
            max_us: 0,
            p99_us: 0,
        }
    }
}

impl LatenessHistogram {
    /// Records one step that started `late` after its scheduled time.
    pub fn record(&mut self, late: Duration) {
        let us = late.as_micros().min(u128::from(u64::MAX)) as u64;
        let bin = ((us / BIN_US) as usize).min(BINS - 1);
        self.bins[bin] += 1;
        self.count += 1;
        self.max_us = self.max_us.max(us);
        if self.count == 1 || self.count.is_multiple_of(P99_EVERY) {
            self.p99_us = self.quantile_us(0.99);
        }
    }

    /// The 99th percentile as of the last recomputation (at most [`P99_EVERY`] − 1 steps old).
    pub fn recent_p99_us(&self) -> u64 {
        self.p99_us
    }

    /// The `q` quantile (0..=1) in µs, as the upper edge of its bin; 0 before any step.
    pub fn quantile_us(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((self.count as f64 * q).ceil() as u64).clamp(1, self.count);
        let mut seen = 0;
        for (k, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= rank {
                return if k == BINS - 1 {
                    self.max_us
                } else {
                    ((k as u64 + 1) * BIN_US).min(self.max_us.max(1))
                };
            }
        }
        self.max_us
    }

    /// The latest start (µs).
    pub fn max_us(&self) -> u64 {
        self.max_us
    }

    /// Steps recorded.
    pub fn count(&self) -> u64 {
        self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_come_from_the_recorded_steps() {
        let mut h = LatenessHistogram::default();
        assert_eq!(h.quantile_us(0.99), 0);
        for _ in 0..98 {
            h.record(Duration::from_micros(20));
        }
        h.record(Duration::from_micros(1_230));
        h.record(Duration::from_millis(400));
        assert_eq!(h.count(), 100);
        assert_eq!(h.quantile_us(0.5), 50, "the upper edge of the 0–50 µs bin");
        assert_eq!(h.quantile_us(0.99), 1_250);
        assert_eq!(h.quantile_us(1.0), 400_000, "beyond the last bin: the maximum");
        assert_eq!(h.max_us(), 400_000);
        // 100 steps: recomputed at the 50th (all 20 µs) and at the 100th.
        assert_eq!(h.recent_p99_us(), 1_250);
    }
}
