//! The mob meter: corridor mouths found on planned references, and entry-order inversions,
//! push-aways, time lost and stop-and-go counted from scripted flights.

use config::scenario::{BuildingSpec, MapSpec};
use config::wire::{TelemetrySample, VehicleMode};
use config::{Map, ReferencePath};
use world::mob::{MobEvent, MobMeter, MobSettings, planned_entries};

/// Two 40 m × 15 m blocks along x from 30 to 70 m, `gap_m` apart across y = 50.
fn two_blocks(gap_m: f64) -> Map {
    let block = |name: &str, y: f64| BuildingSpec {
        name: name.into(),
        height_m: 10.0,
        footprint_m: None,
        center_m: Some([50.0, y]),
        size_m: Some([40.0, 15.0]),
    };
    let half = gap_m / 2.0 + 7.5;
    Map::from_spec(&MapSpec {
        min_m: [-20.0, 0.0, 0.0],
        max_m: [120.0, 100.0, 30.0],
        buildings: vec![block("south", 50.0 - half), block("north", 50.0 + half)],
    })
}

/// East along y = 50 at 4 m altitude and 2 m/s from x = `x0_m` at time 0, sampled every 0.1 s.
fn eastwards(x0_m: f64) -> ReferencePath {
    let n = 600;
    ReferencePath {
        start_time_s: 0.0,
        step_s: 0.1,
        positions_m: (0..n).map(|k| [x0_m + 0.2 * k as f64, 50.0, 4.0]).collect(),
        velocities_mps: vec![[2.0, 0.0, 0.0]; n],
    }
}

fn sample(id: u32, time_s: f64, x_m: f64, speed_mps: f64) -> TelemetrySample {
    TelemetrySample {
        tick: (time_s * 50.0).round() as u64,
        time_s,
        position_m: [x_m, 50.0, 4.0],
        velocity_mps: [speed_mps, 0.0, 0.0],
        attitude_rad: [0.0; 3],
        reference_m: [0.0; 3],
        id,
        mode: VehicleMode::Cruise as u32,
        safety: 0,
        reserved: 0,
    }
}

#[test]
fn a_five_metre_alley_has_one_mouth_and_a_twenty_metre_street_none() {
    let settings = MobSettings::default().corridor;
    let entries = planned_entries(&eastwards(0.0), 0.0, &two_blocks(5.0), &settings);
    assert_eq!(entries.len(), 1, "{entries:?}");
    let e = entries[0];
    assert!((e.at_m[0] - 30.0).abs() < 0.5 && e.at_m[1] == 50.0, "{e:?}");
    assert!((e.width_m - 5.0).abs() < 0.6, "{e:?}");
    assert!((e.time_s - 15.0).abs() < 0.3, "{e:?}");
    assert!(planned_entries(&eastwards(0.0), 0.0, &two_blocks(20.0), &settings).is_empty());
    assert!(
        planned_entries(&eastwards(0.0), 20.0, &two_blocks(5.0), &settings).is_empty(),
        "no entry after the time given"
    );
}

#[test]
fn the_follower_entering_first_is_an_inversion_and_the_leader_pushed_back_loses_time() {
    let map = two_blocks(5.0);
    let mut meter = MobMeter::new(2, MobSettings::default());
    // Vehicle 0's reference reaches the mouth (x = 30) at 15 s, vehicle 1's (4 m behind) at 17 s.
    meter.set_reference(0, &eastwards(0.0), 0.0, &map);
    meter.set_reference(1, &eastwards(-4.0), 0.0, &map);
    assert_eq!(meter.mouths().len(), 1, "both references enter the same mouth");
    let mut events = Vec::new();
    let mut tick = |meter: &mut MobMeter, t: f64, x0: f64, x1: f64| {
        meter.observe_tick(&[sample(0, t, x0, 2.0), sample(1, t, x1, 2.0)], |e| {
            events.push(e)
        });
    };
    // The leader gets within 4 m of the mouth, is pushed back to 7 m while its reference goes
    // in; the follower enters at 18 s; the leader only at 22 s.
    for (t, x0, x1) in [
        (10.0, 18.0, 14.0),
        (13.0, 26.0, 20.0),
        (15.0, 23.0, 25.0),
        (18.0, 23.0, 31.0),
        (22.0, 31.0, 40.0),
    ] {
        tick(&mut meter, t, x0, x1);
    }
    assert!(events.contains(&MobEvent::Pushed {
        vehicle: 0,
        mouth: 0,
        back_m: 3.0
    }));
    assert!(events.contains(&MobEvent::Inversion {
        vehicle: 1,
        overtaken: 0,
        mouth: 0
    }));
    let s = meter.summary();
    assert_eq!(
        (s.corridor_mouths, s.entries, s.inversions, s.pushed_away),
        (1, 2, 1, 1)
    );
    // Vehicle 0 approached (within 15 m) at 10 s and entered at 22 s: 12 s against its
    // reference's 7.5 s from 15 m out at 2 m/s.
    let lost = meter.vehicle(0).time_lost_s;
    assert!((lost - 4.5).abs() < 0.2, "{lost}");
    assert_eq!(meter.vehicle(1).overtook, 1);
    assert_eq!(meter.vehicle(1).pushed_away, 0);
}

#[test]
fn the_order_kept_is_no_inversion_and_a_lost_leader_is_not_waited_for() {
    let map = two_blocks(5.0);
    let mut meter = MobMeter::new(2, MobSettings::default());
    meter.set_reference(0, &eastwards(0.0), 0.0, &map);
    meter.set_reference(1, &eastwards(-4.0), 0.0, &map);
    let mut events = Vec::new();
    meter.observe_tick(&[sample(0, 15.0, 29.5, 2.0), sample(1, 15.0, 25.5, 2.0)], |e| {
        events.push(e)
    });
    meter.observe_tick(&[sample(1, 17.0, 29.5, 2.0)], |e| events.push(e));
    assert_eq!(meter.summary().inversions, 0, "{events:?}");

    let mut meter = MobMeter::new(2, MobSettings::default());
    meter.set_reference(0, &eastwards(0.0), 0.0, &map);
    meter.set_reference(1, &eastwards(-4.0), 0.0, &map);
    meter.mark_lost(0);
    meter.observe_tick(&[sample(1, 17.0, 31.0, 2.0)], |_| {});
    assert_eq!(
        meter.summary().inversions,
        0,
        "a lost vehicle is overtaken by no one"
    );
}

#[test]
fn a_leader_far_back_or_a_tie_of_the_plan_is_no_inversion() {
    let map = two_blocks(5.0);
    // The leader (reference at the mouth at 15 s) is still 25 m out, beyond the 15 m
    // approach radius, when the follower enters: it was not about to enter, so nobody mobbed it.
    let mut meter = MobMeter::new(2, MobSettings::default());
    meter.set_reference(0, &eastwards(0.0), 0.0, &map);
    meter.set_reference(1, &eastwards(-4.0), 0.0, &map);
    let mut events = Vec::new();
    for (t, x0, x1) in [(16.0, 2.0, 25.0), (18.0, 5.0, 31.0)] {
        meter.observe_tick(&[sample(0, t, x0, 2.0), sample(1, t, x1, 2.0)], |e| {
            events.push(e)
        });
    }
    assert_eq!(meter.summary().entries, 1, "{events:?}");
    assert_eq!(meter.summary().inversions, 0, "{events:?}");
    // The same pass with the leader within the approach radius is one.
    let mut meter = MobMeter::new(2, MobSettings::default());
    meter.set_reference(0, &eastwards(0.0), 0.0, &map);
    meter.set_reference(1, &eastwards(-4.0), 0.0, &map);
    for (t, x0, x1) in [(16.0, 20.0, 25.0), (18.0, 21.0, 31.0)] {
        meter.observe_tick(&[sample(0, t, x0, 2.0), sample(1, t, x1, 2.0)], |_| {});
    }
    assert_eq!(meter.summary().inversions, 1);
    // Two references planned into the mouth 0.1 s apart (one sample: the same route) are a
    // tie: whichever enters first inverts nothing.
    let mut meter = MobMeter::new(2, MobSettings::default());
    meter.set_reference(0, &eastwards(0.0), 0.0, &map);
    meter.set_reference(1, &eastwards(-0.2), 0.0, &map);
    for (t, x0, x1) in [(14.0, 26.0, 27.0), (16.0, 27.0, 31.0)] {
        meter.observe_tick(&[sample(0, t, x0, 2.0), sample(1, t, x1, 2.0)], |_| {});
    }
    assert_eq!((meter.summary().entries, meter.summary().inversions), (1, 0));
}

#[test]
fn stopping_before_arrival_is_stop_and_go_and_hovering_at_the_cell_is_not() {
    let mut meter = MobMeter::new(1, MobSettings::default());
    let mut count = 0;
    for (t, v) in [(1.0, 5.0), (2.0, 0.2), (3.0, 0.1), (4.0, 4.0), (5.0, 0.3)] {
        meter.observe_tick(&[sample(0, t, 0.0, v)], |e| {
            count += usize::from(matches!(e, MobEvent::StopAndGo { vehicle: 0 }))
        });
    }
    assert_eq!((count, meter.vehicle(0).stop_and_go), (2, 2));
    let mut arrived = sample(0, 7.0, 0.0, 0.0);
    meter.observe_tick(&[sample(0, 6.0, 0.0, 5.0)], |_| {});
    arrived.mode = VehicleMode::Arrived as u32;
    meter.observe_tick(&[arrived], |_| {});
    assert_eq!(
        meter.summary().stop_and_go,
        2,
        "stopping at the designated point is arriving"
    );
}

#[test]
fn a_vehicle_backing_off_steadily_is_pushed_once_and_again_only_after_turning_back() {
    let map = two_blocks(5.0);
    let mut meter = MobMeter::new(1, MobSettings::default());
    meter.set_reference(0, &eastwards(0.0), 0.0, &map);
    // Within 3 m of the mouth at 16 s (its reference is in), then 1 m further back every
    // second for 6 s: one push; back to 4 m, then out again to 7 m: a second one.
    let xs = [27.0, 26.0, 25.0, 24.0, 23.0, 22.0, 21.0, 24.0, 26.0, 23.0, 22.0];
    for (k, x) in xs.iter().enumerate() {
        meter.observe_tick(&[sample(0, 16.0 + k as f64, *x, 1.0)], |_| {});
    }
    assert_eq!(meter.vehicle(0).pushed_away, 2);
}
