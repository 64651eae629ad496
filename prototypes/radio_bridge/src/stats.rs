//! What a subscriber measured: counts, gaps and one-way latency percentiles.

/// One received sample: its sequence number and one-way latency (ns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reception {
    /// The sender's sequence number.
    pub sequence: u64,
    /// Receive time − send stamp, both CLOCK_MONOTONIC (ns).
    pub latency_ns: u64,
    /// When it was received, CLOCK_MONOTONIC (ns).
    pub received_ns: u64,
}

/// The summary line's figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencySummary {
    /// Samples received.
    pub received: u64,
    /// Sequence numbers missing below the highest received (gaps, and before the first).
    pub lost: u64,
    /// Samples received after one with a higher sequence number.
    pub reordered: u64,
    /// Median one-way latency (µs).
    pub p50_us: f64,
    /// 99th percentile one-way latency (µs).
    pub p99_us: f64,
    /// Largest one-way latency (µs).
    pub max_us: f64,
    /// Samples per second between the first reception and the last.
    pub msgs_per_s: f64,
}

/// When the first and the last of a stream of events happened.
#[derive(Debug, Clone, Copy, Default)]
pub struct Span {
    first: Option<std::time::Instant>,
    last: Option<std::time::Instant>,
}

impl Span {
    /// Notes an event now.
    pub fn mark(&mut self) {
        let now = std::time::Instant::now();
        self.first.get_or_insert(now);
        self.last = Some(now);
    }

    /// Seconds from the first event to the last; 0 for fewer than two.
    pub fn seconds(&self) -> f64 {
        match (self.first, self.last) {
            (Some(first), Some(last)) => (last - first).as_secs_f64(),
            _ => 0.0,
        }
    }
}

/// The `q`-quantile (0..=1) of sorted values, nearest rank; 0 when empty.
pub fn quantile(sorted: &[u64], q: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Summarises the receptions, in the order they arrived.
pub fn summarise(receptions: &[Reception]) -> LatencySummary {
    let mut latencies: Vec<u64> = receptions.iter().map(|r| r.latency_ns).collect();
    latencies.sort_unstable();
    let mut sequences: Vec<u64> = receptions.iter().map(|r| r.sequence).collect();
    let reordered = sequences.windows(2).filter(|w| w[1] < w[0]).count() as u64;
    sequences.sort_unstable();
    sequences.dedup();
    let lost = sequences
        .last()
        .map_or(0, |&top| top + 1 - sequences.len() as u64);
    let first_ns = receptions.iter().map(|r| r.received_ns).min().unwrap_or(0);
    let last_ns = receptions.iter().map(|r| r.received_ns).max().unwrap_or(0);
    let msgs_per_s = if last_ns > first_ns {
        (receptions.len() - 1) as f64 / ((last_ns - first_ns) as f64 * 1e-9)
    } else {
        0.0
    };
    let us = |ns: u64| ns as f64 / 1e3;
    LatencySummary {
        received: receptions.len() as u64,
        lost,
        reordered,
        p50_us: us(quantile(&latencies, 0.50)),
        p99_us: us(quantile(&latencies, 0.99)),
        max_us: us(latencies.last().copied().unwrap_or(0)),
        msgs_per_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(sequence: u64, latency_ns: u64) -> Reception {
        Reception {
            sequence,
            latency_ns,
            received_ns: 1_000_000 * (sequence + 1),
        }
    }

    #[test]
    fn quantiles_are_nearest_rank() {
        let v: Vec<u64> = (1..=100).collect();
        assert_eq!(quantile(&v, 0.5), 50);
        assert_eq!(quantile(&v, 0.99), 99);
        assert_eq!(quantile(&v, 1.0), 100);
        assert_eq!(quantile(&[], 0.5), 0);
    }

    #[test]
    fn gaps_count_as_lost_and_the_rate_spans_first_to_last() {
        let r = [at(1, 2_000), at(2, 4_000), at(4, 6_000), at(3, 8_000)];
        let s = summarise(&r);
        assert_eq!((s.received, s.lost, s.reordered), (4, 1, 1));
        assert_eq!((s.p50_us, s.max_us), (4.0, 8.0));
        // Four receptions between 2 ms and 5 ms: three intervals in 3 ms.
        assert!((s.msgs_per_s - 1000.0).abs() < 1e-6, "{}", s.msgs_per_s);
    }
}
