//! The receiver-side radio model against its specification: loss rates, delays, burst lengths,
//! and decisions that depend on (seed, sender, receiver, sequence) only.

use agent::radio::counter_hash::mix64;
use agent::radio::{
    Admission, BurstFrequency, BurstLoss, ImpairedInbox, MAX_REPLAY, MAX_SENDERS, RadioImpairments,
    RadioModel,
};

const TICK_MS: u32 = 20;

fn model(impairments: RadioImpairments, seed: u64, receiver: u32) -> RadioModel {
    RadioModel::new(impairments, seed, receiver, TICK_MS).expect("valid impairments")
}

fn lossy(p: f64) -> RadioImpairments {
    RadioImpairments {
        loss_probability: p,
        ..RadioImpairments::PERFECT
    }
}

fn bursty(burst: BurstLoss, p: f64) -> RadioImpairments {
    RadioImpairments {
        loss_probability: p,
        burst: Some(burst),
        ..RadioImpairments::PERFECT
    }
}

/// A mixed impairment that exercises every decision at once.
fn everything() -> RadioImpairments {
    RadioImpairments {
        latency_ms: 40,
        jitter_ms: 60,
        loss_probability: 0.1,
        burst: Some(BurstLoss::gilbert(6.0, 0.15)),
    }
}

/// Fisher–Yates with the crate's own mixer.
fn shuffle<T>(v: &mut [T], seed: u64) {
    let mut h = seed;
    for i in (1..v.len()).rev() {
        h = mix64(h.wrapping_add(0x9E37_79B9_7F4A_7C15));
        v.swap(i, (h % (i as u64 + 1)) as usize);
    }
}

/// Lengths of the runs of consecutive losses in `lost`.
fn loss_runs(lost: &[bool]) -> Vec<u64> {
    let mut runs = Vec::new();
    let mut run = 0;
    for &l in lost {
        if l {
            run += 1;
        } else if run > 0 {
            runs.push(run);
            run = 0;
        }
    }
    runs
}

#[test]
fn loss_one_admits_nothing() {
    let mut m = model(lossy(1.0), 3, 0);
    for sender in 1..16 {
        for seq in 0..2_000 {
            assert_eq!(m.admit(sender, seq, seq), Admission::Lost);
        }
    }
    let c = m.counters();
    assert_eq!((c.admitted, c.lost_independent, c.lost_burst), (0, 15 * 2_000, 0));
}

#[test]
fn no_loss_no_latency_delivers_everything_at_the_send_tick() {
    let mut m = model(RadioImpairments::PERFECT, 3, 0);
    for sender in 1..16 {
        for seq in 0..2_000 {
            let send_tick = 5 + 2 * seq;
            assert_eq!(
                m.admit(sender, seq, send_tick),
                Admission::DeliverAt { tick: send_tick }
            );
        }
    }
    let c = m.counters();
    assert_eq!((c.admitted, c.delayed, c.lost_independent), (15 * 2_000, 0, 0));
}

#[test]
fn latency_120_ms_makes_every_received_state_exactly_120_ms_old() {
    let imp = RadioImpairments {
        latency_ms: 120,
        ..RadioImpairments::PERFECT
    };
    // Items are (sender, sequence); each sender broadcasts every 2 ticks, sequence = send tick / 2.
    let mut inbox: ImpairedInbox<(u32, u64), 128> = ImpairedInbox::new(imp, 11, 0, TICK_MS).expect("valid");
    let mut received = 0;
    for now in 0..2_000u64 {
        if now.is_multiple_of(2) {
            for sender in 1..16 {
                inbox.offer((sender, now / 2), now).expect("room");
            }
        }
        while let Some((_, seq)) = inbox.pop_due(now) {
            let age_ms = (now - 2 * seq) * u64::from(TICK_MS);
            assert_eq!(age_ms, 120);
            received += 1;
        }
    }
    // All but the last 120 ms of broadcasts (3 per sender) arrived.
    assert_eq!(received, 15 * (1_000 - 3));
    let c = inbox.counters();
    assert_eq!((c.delayed, c.delivered, c.overflowed), (15 * 1_000, 15 * 997, 0));
}

#[test]
fn jitter_keeps_the_delay_within_latency_plus_jitter_and_takes_every_value() {
    let imp = RadioImpairments {
        latency_ms: 40,
        jitter_ms: 100,
        ..RadioImpairments::PERFECT
    };
    let mut m = model(imp, 5, 2);
    let (l, j) = (2, 5);
    assert_eq!((m.latency_ticks(), m.jitter_ticks()), (l, j));
    let mut hits = [0u32; 6];
    let n = 60_000;
    for seq in 0..n {
        let Admission::DeliverAt { tick } = m.admit((seq % 15) as u32, seq, 1_000 + seq) else {
            panic!("nothing is lost without loss");
        };
        let delay = tick - (1_000 + seq);
        assert!((l..=l + j).contains(&delay), "delay {delay}");
        hits[(delay - l) as usize] += 1;
    }
    // Uniform over the six values: each within 5 % of n/6.
    for h in hits {
        assert!((f64::from(h) / (n as f64 / 6.0) - 1.0).abs() < 0.05, "{hits:?}");
    }
}

#[test]
fn independent_loss_0_3_over_100k_messages_is_0_3_within_0_01() {
    let mut m = model(lossy(0.3), 17, 4);
    let n = 100_000u64;
    let lost = (0..n)
        .filter(|&i| m.admit((i % 16) as u32, i / 16, 0) == Admission::Lost)
        .count();
    let rate = lost as f64 / n as f64;
    assert!((rate - 0.3).abs() < 0.01, "rate {rate}");
    assert_eq!(m.counters().lost_independent, lost as u64);
}

#[test]
fn gilbert_burst_has_the_configured_mean_length_and_stationary_loss_rate() {
    let (mean, rate) = (8.0, 0.2);
    let mut m = model(bursty(BurstLoss::gilbert(mean, rate), 0.0), 23, 0);
    // Four links of 50 000 messages each.
    let mut runs = Vec::new();
    let mut lost_total = 0;
    for sender in 1..=4 {
        let lost: Vec<bool> = (0..50_000)
            .map(|s| m.admit(sender, s, s) == Admission::Lost)
            .collect();
        lost_total += lost.iter().filter(|&&l| l).count();
        runs.extend(loss_runs(&lost));
    }
    let mean_run = runs.iter().sum::<u64>() as f64 / runs.len() as f64;
    assert!(
        (mean_run / mean - 1.0).abs() < 0.05,
        "mean burst {mean_run} over {} bursts",
        runs.len()
    );
    let loss = lost_total as f64 / 200_000.0;
    assert!((loss / rate - 1.0).abs() < 0.05, "stationary loss {loss}");
    assert_eq!(m.counters().lost_burst, lost_total as u64);
}

#[test]
fn gilbert_burst_given_by_good_to_bad_probability_has_its_mean_length_and_rate() {
    let burst = BurstLoss {
        mean_burst_length: 3.0,
        frequency: BurstFrequency::GoodToBadProbability(0.02),
        loss_in_good: 0.0,
        loss_in_bad: 1.0,
    };
    let mut m = model(bursty(burst, 0.0), 29, 1);
    let lost: Vec<bool> = (0..200_000)
        .map(|s| m.admit(9, s, s) == Admission::Lost)
        .collect();
    let runs = loss_runs(&lost);
    let mean_run = runs.iter().sum::<u64>() as f64 / runs.len() as f64;
    assert!((mean_run / 3.0 - 1.0).abs() < 0.05, "mean burst {mean_run}");
    let expected = 0.02 / (0.02 + 1.0 / 3.0);
    let loss = lost.iter().filter(|&&l| l).count() as f64 / 200_000.0;
    assert!(
        (loss / expected - 1.0).abs() < 0.05,
        "loss {loss}, expected {expected}"
    );
}

#[test]
fn elliott_channel_with_partial_state_losses_reaches_its_stationary_rate() {
    let burst = BurstLoss {
        mean_burst_length: 10.0,
        frequency: BurstFrequency::StationaryLossRate(0.25),
        loss_in_good: 0.05,
        loss_in_bad: 0.8,
    };
    let mut m = model(bursty(burst, 0.0), 31, 2);
    let n = 200_000u64;
    let lost = (0..n).filter(|&s| m.admit(5, s, s) == Admission::Lost).count();
    let loss = lost as f64 / n as f64;
    assert!((loss / 0.25 - 1.0).abs() < 0.05, "loss {loss}");
}

/// The decision for every (sender, sequence) in `calls`, indexed [sender][sequence].
fn decisions(imp: RadioImpairments, seed: u64, calls: &[(u32, u64)]) -> Vec<Vec<Admission>> {
    let mut m = model(imp, seed, 0);
    let mut out = vec![vec![Admission::Lost; 3_000]; 16];
    for &(sender, seq) in calls {
        out[sender as usize][seq as usize] = m.admit(sender, seq, seq);
    }
    out
}

fn all_calls() -> Vec<(u32, u64)> {
    (0..3_000u64)
        .flat_map(|seq| (1..16u32).map(move |sender| (sender, seq)))
        .collect()
}

#[test]
fn decisions_do_not_depend_on_the_interleaving_of_links() {
    let in_order = decisions(everything(), 41, &all_calls());
    // Same per-link order, links interleaved at random: a stable sort of a shuffle by sequence.
    let mut interleaved = all_calls();
    shuffle(&mut interleaved, 1);
    interleaved.sort_by_key(|&(_, seq)| seq);
    let mut by_link = all_calls();
    by_link.sort_by_key(|&(sender, _)| std::cmp::Reverse(sender));
    assert_eq!(decisions(everything(), 41, &interleaved), in_order);
    assert_eq!(decisions(everything(), 41, &by_link), in_order);
}

#[test]
fn decisions_do_not_depend_on_call_order_even_out_of_sequence() {
    let in_order = decisions(everything(), 43, &all_calls());
    let mut scrambled = all_calls();
    shuffle(&mut scrambled, 2);
    assert_eq!(decisions(everything(), 43, &scrambled), in_order);
}

#[test]
fn skipping_sequence_numbers_gives_the_same_later_decisions_as_hearing_them_all() {
    let imp = everything();
    let n = 1_000_001u64;
    let mut all = model(imp, 47, 3);
    let heard_all: Vec<Admission> = (0..n).map(|s| all.admit(6, s, s)).collect();
    // Every 7th, then a gap longer than the replay limit, then a first contact far out.
    let mut sparse = model(imp, 47, 3);
    let mut check = |s: u64| assert_eq!(sparse.admit(6, s, s), heard_all[s as usize], "sequence {s}");
    (0..20_000).step_by(7).for_each(&mut check);
    check(20_000 + MAX_REPLAY + 500);
    (30_000..31_000).for_each(&mut check);
    let mut late = model(imp, 47, 3);
    assert_eq!(late.admit(6, n - 1, n - 1), heard_all[(n - 1) as usize]);
    for s in n - 200..n {
        assert_eq!(late.admit(6, s, s), heard_all[s as usize], "sequence {s}");
    }
    assert_eq!(
        all.counters().inexact_channel + late.counters().inexact_channel,
        0
    );
}

#[test]
fn different_seeds_and_different_receivers_give_different_loss_patterns() {
    let pattern = |seed: u64, receiver: u32| -> Vec<bool> {
        let mut m = model(bursty(BurstLoss::gilbert(4.0, 0.2), 0.1), seed, receiver);
        (0..2_000).map(|s| m.admit(1, s, s) == Admission::Lost).collect()
    };
    let base = pattern(1, 0);
    let differ = |other: &[bool]| base.iter().zip(other).filter(|(a, b)| a != b).count();
    // Independent patterns at ~28 % loss disagree on ~40 % of messages.
    assert!(
        differ(&pattern(2, 0)) > 500,
        "seeds 1 and 2 differ on {}",
        differ(&pattern(2, 0))
    );
    assert!(
        differ(&pattern(1, 5)) > 500,
        "receivers 0 and 5 differ on {}",
        differ(&pattern(1, 5))
    );
    assert_eq!(differ(&pattern(1, 0)), 0);
}

#[test]
fn sender_ids_beyond_the_table_are_counted_and_as_deterministic_as_the_rest() {
    let big = MAX_SENDERS as u32 + 7;
    let mut a = model(everything(), 53, 0);
    let mut b = model(everything(), 53, 0);
    let forward: Vec<Admission> = (0..500).map(|s| a.admit(big, s, s)).collect();
    let backward: Vec<Admission> = (0..500).rev().map(|s| b.admit(big, s, s)).collect();
    assert!(forward.iter().eq(backward.iter().rev()));
    assert_eq!(a.counters().uncached_senders, 500);
}

#[test]
fn an_inbox_delivers_in_order_and_counts_what_overflows() {
    let imp = RadioImpairments {
        latency_ms: 200,
        ..RadioImpairments::PERFECT
    };
    let mut inbox: ImpairedInbox<(u32, u64), 8> = ImpairedInbox::new(imp, 1, 0, TICK_MS).expect("valid");
    for sender in (0..12).rev() {
        let result = inbox.offer((sender, 0), 0);
        assert_eq!(result.is_err(), sender < 4, "sender {sender}");
    }
    assert_eq!(inbox.pop_due(9), None);
    let out: Vec<u32> = std::iter::from_fn(|| inbox.pop_due(10)).map(|m| m.0).collect();
    assert_eq!(out, [4, 5, 6, 7, 8, 9, 10, 11]);
    let c = inbox.counters();
    assert_eq!((c.admitted, c.delivered, c.overflowed), (12, 8, 4));
}
