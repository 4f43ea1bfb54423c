//! The robot tasks in process, without Zenoh: the referee's rules, the simulated Panda behind its
//! driver, the rendered camera, the detector and the tracker, stepped together the way the actors
//! step them in a session, with a scripted participant who steers straight at the shown goal.

use aibmi_arm::actor::{apply, world};
use aibmi_arm::layout::Layout;
use aibmi_arm::sim::{SimConfig, SimPanda};
use aibmi_arm::{ArmDriver, EnvelopeConfig, Polygon};
use aibmi_proto::{ArmAction, Detections, TaskState};
use aibmi_referee::robot::{RobotCopilot, RobotKind, RobotTask, RobotTaskConfig, RobotTrial};
use aibmi_vision::actor::{boxes, scene_of, tracked};
use aibmi_vision::{
    CalibrationConfig, CameraModel, ColourShapeConfig, ColourShapeDetector, Detector, Hand,
    RenderConfig, SimCamera, TrackConfig, Tracker,
};
use rand::SeedableRng;

/// The participant's velocity (a.u./s): toward the goal at `speed`, still inside half its radius.
pub fn steer(s: &TaskState, speed: f64) -> [f64; 2] {
    let Some(t) = s.target else {
        return [0.0, 0.0];
    };
    let d = [t[0] - s.cursor[0], t[1] - s.cursor[1]];
    let n = d[0].hypot(d[1]);
    if n < 0.25 * s.target_diameter {
        return [0.0, 0.0];
    }
    [d[0] / n * speed, d[1] / n * speed]
}

/// Runs a block of `kind` to its end; returns its trials.
pub fn run_block(kind: RobotKind, cfg: &RobotTaskConfig, seed: u64, speed: f64) -> Vec<RobotTrial> {
    run_block_with(kind, cfg, seed, &mut |s: &TaskState, _| steer(s, speed))
}

/// Runs a block of `kind` to its end with `pilot` giving each tick's velocity; returns its trials.
pub fn run_block_with(
    kind: RobotKind,
    cfg: &RobotTaskConfig,
    seed: u64,
    pilot: &mut dyn FnMut(&TaskState, u64) -> [f64; 2],
) -> Vec<RobotTrial> {
    let mut task = RobotTask::new(kind, cfg, 0.05, 1000.0, seed);
    let layout = Layout::paired();
    let mut crosses = layout.crosses.clone();
    let mut arm = ArmDriver::new(
        EnvelopeConfig::default(),
        SimPanda::new(SimConfig::default(), layout.cubes),
    );
    let camera = SimCamera::new(CameraModel::nominal(), RenderConfig::default());
    let calib = CalibrationConfig::for_camera(&CameraModel::nominal());
    let workspace = Polygon::spec();
    let mut detector = ColourShapeDetector::new(ColourShapeConfig::default());
    let mut tracker = Tracker::new(TrackConfig::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut h = None;
    let mut state = task.initial(950);
    for k in 1..60_000u64 {
        let end = 950 + 50 * k;
        let cmd = task.command(end, pilot(&state, k).into());
        if let ArmAction::Reset { crosses: c, .. } = &cmd.action {
            crosses = c.iter().map(|&c| c.into()).collect();
        }
        let status = apply(&mut arm, &cmd, end as f64 / 1000.0, 0.05).unwrap();
        let w = world(arm.backend(), &crosses, end);
        let mut fresh = None;
        if k % 3 == 0 {
            let image = camera.frame(&scene_of(&w), &mut rng).unwrap();
            let hom = *h.get_or_insert_with(|| calib.solve(Some(&image)).unwrap());
            fresh = Some(detector.detect(&image, &hom, &workspace).unwrap());
        }
        tracker.update(
            Hand {
                position: [status.position[0], status.position[1]],
                holding: status.holding,
            },
            fresh.as_deref(),
        );
        let dets = Detections {
            end_sample: end,
            fresh: fresh.is_some(),
            detector: detector.name().into(),
            objects: tracked(&tracker),
            boxes: fresh.as_deref().map(boxes).unwrap_or_default(),
            detect_ms: 0.0,
        };
        state = task.observe(&status, &dets);
        if task.done() {
            break;
        }
    }
    assert!(task.done(), "the block did not end");
    task.records().to_vec()
}

#[test]
fn a_steady_participant_completes_paired_trials_with_the_copilot_and_by_hover() {
    let cfg = RobotTaskConfig::default();
    let trials = run_block(RobotKind::Paired, &cfg, 3, 0.3);
    assert_eq!(trials.len(), 8);
    for t in &trials {
        println!(
            "{} {} {:?} success {} {:.1} s {:?}",
            t.trial, t.copilot, t.prompts, t.success, t.duration_s, t.counts
        );
    }
    let ok = |a: RobotCopilot| {
        trials
            .iter()
            .filter(|t| t.copilot == a.name() && t.success)
            .count()
    };
    assert_eq!(ok(RobotCopilot::Vision), 4);
    assert_eq!(ok(RobotCopilot::None), 4);
    for t in &trials {
        assert_eq!(
            (t.counts.correct_picks, t.counts.correct_places),
            (1, 1),
            "{t:?}"
        );
        assert_eq!(t.blocks_correct, 1);
    }
}

#[test]
fn a_steady_participant_places_every_sequence_with_the_copilot() {
    let cfg = RobotTaskConfig {
        sets: 2,
        ..RobotTaskConfig::default()
    };
    let trials = run_block(RobotKind::Sequence, &cfg, 5, 0.3);
    assert_eq!(trials.len(), 2);
    for t in &trials {
        println!(
            "{} {:?} success {} {:.1} s {:?}",
            t.trial, t.prompts, t.success, t.duration_s, t.counts
        );
        assert!(t.success, "{t:?}");
        assert_eq!(t.blocks_correct, 4);
        assert_eq!(t.counts.correct_places, 4);
        assert!(t.time_to_place_s.is_some_and(|s| s <= t.duration_s));
    }
}

#[test]
fn a_noisy_participant_ends_every_paired_trial() {
    use rand::Rng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut noise = [0.0f64; 2];
    let mut pilot = |s: &TaskState, _k: u64| {
        let v = steer(s, 0.25);
        // slowly wandering error, as a decoder's
        for n in &mut noise {
            *n = 0.9 * *n + rng.gen_range(-0.12..0.12);
        }
        [v[0] + noise[0], v[1] + noise[1]]
    };
    let cfg = RobotTaskConfig::default();
    let trials = run_block_with(RobotKind::Paired, &cfg, 4, &mut pilot);
    assert_eq!(trials.len(), 8);
    for t in &trials {
        println!(
            "{} {} {:?} success {} {:.1} s moving {:.1} {:?} {}",
            t.trial, t.copilot, t.prompts, t.success, t.duration_s, t.moving_s, t.counts, t.ended
        );
        // a cube dropped and grasped again does not restart the place budget: 40 s + 40 s at most
        assert!(t.moving_s <= 2.0 * cfg.budget_s + 0.1, "{t:?}");
        assert_eq!(t.ended, if t.success { "placed" } else { "budget" });
    }
    let ok = |a: RobotCopilot| {
        trials
            .iter()
            .filter(|t| t.copilot == a.name() && t.success)
            .count()
    };
    assert_eq!(
        ok(RobotCopilot::Vision),
        4,
        "the copilot forgives a wandering hand"
    );
    // hovering still is hard with it: stray picks and drops, and slower trials
    let errors = |a: RobotCopilot| -> u32 {
        trials
            .iter()
            .filter(|t| t.copilot == a.name())
            .map(|t| t.counts.error_picks + t.counts.error_places)
            .sum()
    };
    let time = |a: RobotCopilot| -> f64 {
        trials
            .iter()
            .filter(|t| t.copilot == a.name())
            .map(|t| t.duration_s)
            .sum()
    };
    assert_eq!(errors(RobotCopilot::Vision), 0);
    assert!(
        errors(RobotCopilot::None) >= 4,
        "{} hover errors",
        errors(RobotCopilot::None)
    );
    assert!(
        time(RobotCopilot::None) > 1.5 * time(RobotCopilot::Vision),
        "hover {:.1} s vs vision {:.1} s",
        time(RobotCopilot::None),
        time(RobotCopilot::Vision)
    );
}

/// A sequence trial whose participant, after the first place and once 9 cm away from it, goes back
/// over the placed cube and stays on it for `hold_ticks` before going on; its first trial.
fn revisit_the_placed_cube(hold_ticks: u32) -> RobotTrial {
    let cfg = RobotTaskConfig {
        sets: 1,
        ..RobotTaskConfig::default()
    };
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let (mut prev, mut changes) = (None::<[f64; 2]>, 0);
    let (mut placed_at, mut away, mut held) = (None::<[f64; 2]>, false, 0);
    let mut pilot = |s: &TaskState, _k: u64| {
        let Some(t) = s.target.map(<[f64; 2]>::from) else {
            return [0.0, 0.0];
        };
        if prev.is_some_and(|p| dist(p, t) > 0.1) {
            changes += 1;
            if changes == 2 {
                // the goal moved from the first cross to the next cube: the cube lies on that cross
                placed_at = prev;
            }
        }
        prev = Some(t);
        match placed_at {
            Some(p) if held < hold_ticks => {
                away |= dist(*s.cursor, p) > 0.25;
                if !away {
                    return steer(s, 0.3);
                }
                if dist(*s.cursor, p) < 0.05 {
                    held += 1;
                }
                steer(
                    &TaskState {
                        target: Some(p.into()),
                        ..s.clone()
                    },
                    0.3,
                )
            }
            _ => steer(s, 0.3),
        }
    };
    run_block_with(RobotKind::Sequence, &cfg, 5, &mut pilot).remove(0)
}

#[test]
fn the_copilot_does_not_pick_a_placed_cube_the_hand_passes_but_one_it_dwells_on() {
    let passing = revisit_the_placed_cube(20);
    println!("passing: {passing:?}");
    assert_eq!(passing.counts.out_of_order_picks, 0, "{passing:?}");
    assert!(passing.success, "{passing:?}");
    let dwelling = revisit_the_placed_cube(200);
    println!("dwelling: {dwelling:?}");
    assert!(
        dwelling.counts.out_of_order_picks >= 1,
        "a 10 s dwell picks it: {dwelling:?}"
    );
}

/// [`steer`], keeping `clearance` copilot radii from the screen's places to avoid, as the simulated
/// participant does.
fn steer_clear(s: &TaskState, speed: f64, clearance: f64) -> [f64; 2] {
    let Some(t) = s.target else {
        return [0.0, 0.0];
    };
    let r = s.target_diameter / 2.0;
    let avoid: Vec<[f64; 2]> = s.avoid.iter().map(|&a| a.into()).collect();
    let aim = aibmi_amplifier::sim::steer::aim(*s.cursor, *t, &avoid, clearance * r);
    if aim == *t {
        return steer(s, speed);
    }
    let d = [aim[0] - s.cursor[0], aim[1] - s.cursor[1]];
    let n = d[0].hypot(d[1]).max(1e-9);
    [d[0] / n * speed, d[1] / n * speed]
}

/// Out-of-order picks, error places and corrections of a sequence block whose participant wanders
/// as a decoder does and keeps `clearance` radii from what the screen says to avoid.
fn sequence_slips(clearance: f64) -> (u32, u32, Vec<RobotTrial>) {
    use rand::Rng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut noise = [0.0f64; 2];
    let mut shown = 0u32;
    let mut pilot = |s: &TaskState, _k: u64| {
        shown += s.avoid.len() as u32;
        let v = steer_clear(s, 0.2, clearance);
        for n in &mut noise {
            *n = 0.9 * *n + rng.gen_range(-0.08..0.08);
        }
        [v[0] + noise[0], v[1] + noise[1]]
    };
    let cfg = RobotTaskConfig {
        sets: 4,
        ..RobotTaskConfig::default()
    };
    let trials = run_block_with(RobotKind::Sequence, &cfg, 5, &mut pilot);
    let slips = trials
        .iter()
        .map(|t| t.counts.out_of_order_picks + t.counts.error_places + t.counts.corrections)
        .sum();
    (slips, shown, trials)
}

#[test]
fn a_participant_steering_clear_of_what_the_screen_shows_slips_less() {
    let (straight, shown, straight_trials) = sequence_slips(0.0);
    for t in &straight_trials {
        println!(
            "straight {} {:.1} s {:?} {}",
            t.blocks_correct, t.moving_s, t.counts, t.ended
        );
    }
    assert!(shown > 0, "the screen shows the places to avoid");
    let (clear, _, trials) = sequence_slips(2.0);
    for t in &trials {
        println!(
            "clear {} {:.1} s {:?} {}",
            t.blocks_correct, t.moving_s, t.counts, t.ended
        );
    }
    println!("slips: straight {straight}, steering clear {clear}");
    // every cube placed is seen on its cross at the end (a corner of a cube under the gripper once
    // moved a hidden cross's track: 3 of 8 trials ended with 3 blocks correct of 4 placed)
    for t in trials.iter().chain(&straight_trials) {
        assert_eq!(
            t.blocks_correct,
            t.counts.correct_places.min(t.blocks),
            "{t:?}"
        );
    }
    assert!(
        straight >= 3,
        "the straight way passes other objects: {straight}"
    );
    assert!(
        2 * clear <= straight,
        "steering clear halves the slips: {clear} vs {straight}"
    );
}
