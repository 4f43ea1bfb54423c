//! Issue 6's safety property: random and adversarial command streams (huge values, NaN, infinities, fast
//! reversals, silences, picks and places anywhere) never take the simulated end effector outside the
//! workspace polygon, above 5 cm/s, or off the z law, and the deadman stops it within 200 ms.

use aibmi_arm::sim::{SimConfig, SimPanda};
use aibmi_arm::{ArmBackend, ArmDriver, EnvelopeConfig, Polygon};
use proptest::prelude::*;

#[derive(Debug, Clone)]
enum Event {
    /// A velocity command after `gap` seconds.
    Velocity { gap: f64, v: [f64; 2] },
    /// Nothing for `gap` seconds.
    Silence { gap: f64 },
    /// A pick or place request at a spot (anywhere, even off the table).
    Grasp { gap: f64, at: [f64; 2], pick: bool },
}

fn component() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -0.2..0.2f64,
        2 => -1e6..1e6f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(f64::MAX),
        1 => Just(0.05f64),
    ]
}

fn event() -> impl Strategy<Value = Event> {
    prop_oneof![
        12 => (0.0..0.06f64, component(), component())
            .prop_map(|(gap, x, y)| Event::Velocity { gap, v: [x, y] }),
        // fast reversals: full speed one way, then the other, 1 ms apart
        2 => (0.0..0.002f64, -1.0..1.0f64).prop_map(|(gap, s)| Event::Velocity { gap, v: [s, -s] }),
        2 => (0.1..1.5f64).prop_map(|gap| Event::Silence { gap }),
        1 => (0.0..0.1f64, -2.0..2.0f64, -2.0..2.0f64, any::<bool>())
            .prop_map(|(gap, x, y, pick)| Event::Grasp { gap, at: [x, y], pick }),
    ]
}

fn objects() -> impl Strategy<Value = Vec<[f64; 2]>> {
    prop::collection::vec(
        (0.3..0.75f64, -0.31..0.31f64).prop_map(|(x, y)| [x, y]),
        0..6,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn no_command_stream_breaks_the_envelope(
        events in prop::collection::vec(event(), 1..120),
        eligible in objects(),
        tick_ms in 1u32..50,
    ) {
        let cfg = EnvelopeConfig::default();
        let ws: Polygon = cfg.workspace.clone();
        let zlaw = cfg.zlaw.clone();
        let arm = SimPanda::new(SimConfig::default(), eligible.clone());
        let mut d = ArmDriver::new(cfg, arm);
        d.set_eligible(eligible.clone());
        let dt = f64::from(tick_ms) / 1000.0;
        let (mut now, mut last_valid) = (0.0f64, f64::NEG_INFINITY);
        let mut worst_speed = 0.0f64;
        let mut check = |d: &mut ArmDriver<SimPanda>, until: f64, now: &mut f64, last_valid: f64| {
            while *now < until {
                let before = d.backend().state();
                let busy_before = d.busy();
                d.tick(*now, dt).unwrap();
                *now += dt;
                let after = d.backend().state();
                let (x, y, z) = (after.position[0], after.position[1], after.position[2]);
                prop_assert!(ws.contains([x, y], 1e-9), "left the workspace at ({x}, {y})");
                let moved = (x - before.position[0]).hypot(y - before.position[1]);
                let speed = moved / dt;
                worst_speed = worst_speed.max(speed);
                prop_assert!(speed <= 0.05 + 1e-9, "{speed} m/s");
                if !busy_before && !d.busy() && !after.busy {
                    let law = zlaw.z_at([x, y], &eligible);
                    prop_assert!((z - law).abs() < 1e-9, "z {z} off the law {law} at ({x}, {y})");
                }
                if !busy_before && *now - dt - last_valid > 0.2 {
                    prop_assert!(moved == 0.0, "moved {moved} m {} s after the last command", *now - last_valid);
                }
            }
            Ok(())
        };
        // the arm starts at home (0.3, -0.021) on the polygon's edge
        for e in events {
            match e {
                Event::Velocity { gap, v } => {
                    check(&mut d, now + gap, &mut now, last_valid)?;
                    if d.command(now, v).is_ok() {
                        last_valid = now;
                    } else {
                        prop_assert!(!(v[0].is_finite() && v[1].is_finite()), "a finite command refused");
                    }
                }
                Event::Silence { gap } => check(&mut d, now + gap, &mut now, last_valid)?,
                Event::Grasp { gap, at, pick } => {
                    check(&mut d, now + gap, &mut now, last_valid)?;
                    let _ = if pick { d.pick(at) } else { d.place(at) };
                }
            }
        }
        // and silence at the end: stopped within the deadman time, however fast it was going
        check(&mut d, now + 0.5, &mut now, last_valid)?;
        prop_assert!(worst_speed <= 0.05 + 1e-9);
    }
}

#[test]
fn a_full_speed_arm_stops_within_200_ms_of_the_last_command() {
    let arm = SimPanda::new(SimConfig::default(), Vec::new());
    let mut d = ArmDriver::new(EnvelopeConfig::default(), arm);
    let dt = 0.001;
    let mut t = 0.0;
    while t < 1.0 {
        d.command(t, [0.05, 0.0]).unwrap();
        d.tick(t, dt).unwrap();
        t += dt;
    }
    let start = d.backend().state().position;
    let mut stopped_at = None;
    let mut prev = start;
    while t < 1.5 {
        d.tick(t, dt).unwrap();
        t += dt;
        let p = d.backend().state().position;
        if p == prev && stopped_at.is_none() {
            stopped_at = Some(t - 1.0);
        }
        prev = p;
    }
    let s = stopped_at.expect("it stopped");
    assert!(
        s <= 0.2 + 2.0 * dt && s > 0.19,
        "stopped {s} s after the last command"
    );
    // it kept going at 5 cm/s until then: about 1 cm
    assert!(
        (prev[0] - start[0] - 0.01).abs() < 2e-4,
        "{}",
        prev[0] - start[0]
    );
}
