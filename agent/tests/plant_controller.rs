//! The helicopter plant closed by the cascaded tracking controller, without the replanner.

use agent::plant::HelicopterState;
use agent::{
    ControllerGains, HelicopterParams, HelicopterPlant, Plant, TrackingController, TrackingSetpoint,
};
use nalgebra::Vector3;

const DT_S: f64 = 0.02;

fn controller() -> TrackingController {
    TrackingController::new(ControllerGains::default(), HelicopterParams::default())
}

/// Flies `plant` for `duration_s` tracking `setpoint(t)`; returns the largest position error
/// after `settle_s` and the final state.
fn fly(
    plant: &mut HelicopterPlant,
    duration_s: f64,
    settle_s: f64,
    setpoint: impl Fn(f64) -> TrackingSetpoint,
) -> f64 {
    let c = controller();
    let mut worst: f64 = 0.0;
    let ticks = (duration_s / DT_S).round() as usize;
    for k in 0..ticks {
        let t = k as f64 * DT_S;
        let sp = setpoint(t);
        let cmd = c.command(plant, &sp);
        plant.step(DT_S, &cmd);
        let t1 = t + DT_S;
        let err = (plant.position_m() - setpoint(t1).position_m).norm();
        assert!(err.is_finite(), "state diverged at t = {t1}");
        if t1 >= settle_s {
            worst = worst.max(err);
        }
    }
    worst
}

fn hover_at(p: Vector3<f64>) -> impl Fn(f64) -> TrackingSetpoint {
    move |_| TrackingSetpoint {
        position_m: p,
        ..TrackingSetpoint::default()
    }
}

#[test]
fn hover_holds_position_within_0_1_m_for_30_s_under_rate_gusts() {
    let p = Vector3::new(10.0, 20.0, 4.0);
    let mut plant = HelicopterPlant::new(HelicopterParams::default(), p, Vector3::zeros(), 0.0);
    let c = controller();
    let mut worst: f64 = 0.0;
    for k in 0..1500 {
        if k % 50 == 25 {
            // A gust every second: ±0.1 rad/s on roll and pitch rate, alternating, and a 0.2 m/s
            // sideways velocity kick.
            let sign = if (k / 50) % 2 == 0 { 1.0 } else { -1.0 };
            let st = *plant.state();
            plant.set_state(HelicopterState {
                body_rates_radps: st.body_rates_radps + Vector3::new(0.1, -0.1, 0.05) * sign,
                body_velocity_mps: st.body_velocity_mps + Vector3::new(0.0, 0.2, 0.0) * sign,
                ..st
            });
        }
        let cmd = c.command(&plant, &hover_at(p)(0.0));
        plant.step(DT_S, &cmd);
        worst = worst.max((plant.position_m() - p).norm());
    }
    println!("hover: worst position error {worst:.4} m over 30 s with a gust every second");
    assert!(worst < 0.1, "hover error {worst} m");
}

#[test]
fn cruise_at_10_mps_tracks_a_straight_reference_within_0_5_m() {
    let start = Vector3::new(0.0, 0.0, 4.0);
    let v = Vector3::new(10.0 * 0.6, 10.0 * 0.8, 0.0);
    let mut plant = HelicopterPlant::new(HelicopterParams::default(), start, v, 0.0);
    let worst = fly(&mut plant, 30.0, 0.0, |t| TrackingSetpoint {
        position_m: start + v * t,
        velocity_mps: v,
        ..TrackingSetpoint::default()
    });
    println!("cruise: worst position error {worst:.4} m over 30 s at 10 m/s");
    assert!(worst < 0.5, "cruise error {worst} m");
}

#[test]
fn stable_from_random_initial_attitudes_within_20_deg() {
    // xorshift64*, seeded: deterministic "random" attitudes.
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        (seed.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let limit = 20f64.to_radians();
    let p = Vector3::new(0.0, 0.0, 10.0);
    let mut worst_final: f64 = 0.0;
    let mut worst_tilt: f64 = 0.0;
    for _ in 0..40 {
        let att = Vector3::new(next() * limit, next() * limit, next() * limit);
        let rates = Vector3::new(next(), next(), next()) * 0.5;
        let mut plant = HelicopterPlant::new(HelicopterParams::default(), p, Vector3::zeros(), 0.0);
        plant.set_state(HelicopterState {
            attitude_rad: att,
            body_rates_radps: rates,
            ..*plant.state()
        });
        let worst = fly(&mut plant, 15.0, 10.0, hover_at(p));
        let a = plant.attitude_rad();
        worst_final = worst_final.max(worst);
        worst_tilt = worst_tilt.max(a.x.abs().max(a.y.abs()).max(a.z.abs()));
    }
    println!(
        "random attitudes: worst position error after 10 s {worst_final:.4} m, worst final angle {:.3} deg",
        worst_tilt.to_degrees()
    );
    assert!(worst_final < 0.1, "not settled: {worst_final} m");
    assert!(worst_tilt < 1f64.to_radians());
}

#[test]
fn point_mass_plant_tracks_the_10_mps_cruise_within_0_5_m() {
    let start = Vector3::new(0.0, 0.0, 4.0);
    let v = Vector3::new(10.0, 0.0, 0.0);
    let mut plant = agent::PointMassPlant::new(start, v);
    let c = controller();
    let mut worst: f64 = 0.0;
    for k in 0..1500 {
        let t = k as f64 * DT_S;
        let sp = TrackingSetpoint {
            position_m: start + v * t,
            velocity_mps: v,
            ..TrackingSetpoint::default()
        };
        let cmd = c.command(&plant, &sp);
        plant.step(DT_S, &cmd);
        worst = worst.max((plant.position_m() - (start + v * (t + DT_S))).norm());
    }
    println!("point mass cruise: worst position error {worst:.4} m");
    assert!(worst < 0.5);
}
