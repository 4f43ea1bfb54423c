//! The robot tasks' state machine (SPEC 6). Each tick has two halves: [`RobotTask::command`] turns the
//! decoded velocity into the arm's command (and starts a pick or place when the trigger fires), then
//! [`RobotTask::observe`] takes the arm's status and what vision tracks after that command, judges what
//! happened, and returns the screen.
//!
//! - **Paired**: one prompted cube and cross per trial; 40 s of moving time to grasp, then 40 s to
//!   place; success is that cube on that cross. Sets of 8: 4 prompts with the copilot and the same 4 by
//!   hover, which half first by coin flip.
//! - **Sequence**: a random layout and a random order pairing each cube with a cross; 40 s of moving
//!   time per goal (each pick, each place); out-of-order picks are errors, put right by returning the
//!   cube to where it was picked; the trial ends when all 4 are placed or a goal's budget runs out.
//!
//! Moving time excludes pick and place motions. After each one a 5 s cooldown passes before the next.
//! The participant's goal is shown as the target: the prompted cube, then its cross, or the origin of a
//! cube picked by mistake.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use aibmi_proto::{
    ArmAction, ArmCommand, ArmStatus, COLOURS, Detections, Screen, Table, TaskState, task_kind,
};
use aibmi_table::Polygon;
use aibmi_table::layout::{HOME, Layout};

use super::config::{RobotCopilot, RobotTaskConfig};
use super::record::{Counts, RobotTrial};
use super::seen::Seen;
use super::trigger::{Hover, nearest_within};

/// aibmi_proto colour indices of the layout's cubes (green, blue, yellow, red) and crosses (yellow,
/// orange, pink, blue), in [`Layout`]'s order.
pub const CUBE_COLOURS: [u8; 4] = [0, 1, 2, 3];
/// See [`CUBE_COLOURS`].
pub const CROSS_COLOURS: [u8; 4] = [2, 4, 5, 1];

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Which robot task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotKind {
    /// Paired pick-and-place.
    Paired,
    /// Sequence pick-and-place.
    Sequence,
}

impl RobotKind {
    /// Its name in records (`robot_paired`, `robot_sequence`).
    pub fn name(self) -> &'static str {
        match self {
            RobotKind::Paired => "robot_paired",
            RobotKind::Sequence => "robot_sequence",
        }
    }

    fn task_kind(self) -> u8 {
        match self {
            RobotKind::Paired => task_kind::ROBOT_PAIRED,
            RobotKind::Sequence => task_kind::ROBOT_SEQUENCE,
        }
    }
}

/// One trial's plan.
#[derive(Debug, Clone, PartialEq)]
struct Plan {
    assist: RobotCopilot,
    layout: Layout,
    /// (cube colour, cross colour), in the order to place them.
    pairs: Vec<(u8, u8)>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    pick: bool,
    held_before: Option<u8>,
    origin: Option<[f64; 2]>,
    saw_busy: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Resetting { until_s: f64, sent: bool },
    Running,
    Done,
}

/// A robot task block.
#[derive(Debug)]
pub struct RobotTask {
    kind: RobotKind,
    cfg: RobotTaskConfig,
    tick_s: f64,
    rate_hz: f64,
    plans: Vec<Plan>,
    trial: usize,
    phase: Phase,
    next: usize,
    goal_moving_s: f64,
    moving_s: f64,
    cooldown_until_s: f64,
    pending: Option<Pending>,
    hover: Hover,
    hover_ready: Option<[f64; 2]>,
    /// Candidates the hand was over when the last action ended: not armed until it leaves them.
    disarmed: Vec<[f64; 2]>,
    /// When the hand staying over the disarmed candidates rearms them (s).
    rearm_at_s: f64,
    /// The cube lying on a cross that the hand is within reach of, and since when (s): such a cube
    /// is placed, so the copilot picks it only after a deliberate dwell of `rearm_s`.
    settled_dwell: Option<([f64; 2], f64)>,
    /// The goal (index into the plan's pairs) whose first grasp restarted the budget: grasping
    /// the same cube again after dropping it does not restart it again.
    grasped: Option<usize>,
    counts: Counts,
    start_sample: u64,
    last_place_s: Option<f64>,
    seen: Seen,
    arm: Option<ArmStatus>,
    records: Vec<RobotTrial>,
}

impl RobotTask {
    /// A block of `kind` with `cfg`, ticking every `tick_s` on a `rate_hz` clock; `seed` draws the
    /// prompts, the coin flips and the layouts.
    pub fn new(
        kind: RobotKind,
        cfg: &RobotTaskConfig,
        tick_s: f64,
        rate_hz: f64,
        seed: u64,
    ) -> RobotTask {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x0072_6f62_6f74);
        let plans = match kind {
            RobotKind::Paired => paired_plans(&mut rng, cfg),
            RobotKind::Sequence => sequence_plans(&mut rng, cfg),
        };
        RobotTask {
            kind,
            cfg: cfg.clone(),
            tick_s,
            rate_hz,
            plans,
            trial: 0,
            phase: Phase::Resetting {
                until_s: 0.0,
                sent: false,
            },
            next: 0,
            goal_moving_s: 0.0,
            moving_s: 0.0,
            cooldown_until_s: 0.0,
            pending: None,
            hover: Hover::new(cfg.hover_radius_m, cfg.hover_s, tick_s),
            hover_ready: None,
            disarmed: Vec::new(),
            rearm_at_s: 0.0,
            settled_dwell: None,
            grasped: None,
            counts: Counts::default(),
            start_sample: 0,
            last_place_s: None,
            seen: Seen::default(),
            arm: None,
            records: Vec::new(),
        }
    }

    /// Which task.
    pub fn kind(&self) -> RobotKind {
        self.kind
    }

    /// The block is over.
    pub fn done(&self) -> bool {
        self.phase == Phase::Done
    }

    /// Trials finished so far.
    pub fn records(&self) -> &[RobotTrial] {
        &self.records
    }

    /// Trials the block holds.
    pub fn planned(&self) -> usize {
        self.plans.len()
    }

    /// The screen before the first tick.
    pub fn initial(&self, end_sample: u64) -> TaskState {
        self.screen(end_sample, [HOME[0], HOME[1]], false)
    }

    /// The first half of a tick: the arm's command for the decoded `velocity`.
    pub fn command(&mut self, end_sample: u64, velocity: Screen) -> ArmCommand {
        let mut cmd = ArmCommand {
            end_sample,
            velocity: Table::default(),
            action: ArmAction::None,
            eligible: Vec::new(),
        };
        let now = end_sample as f64 / self.rate_hz;
        match self.phase {
            Phase::Done => {}
            Phase::Resetting { until_s, sent } => {
                if !sent {
                    let layout = &self.plans[self.trial].layout;
                    cmd.action = ArmAction::Reset {
                        home: HOME,
                        cubes: layout.cubes.iter().map(|&c| c.into()).collect(),
                        crosses: layout.crosses.iter().map(|&c| c.into()).collect(),
                    };
                    self.phase = Phase::Resetting {
                        until_s: until_s.max(now),
                        sent: true,
                    };
                }
            }
            Phase::Running => {
                let busy = self.pending.is_some() || self.arm.as_ref().is_some_and(|a| a.busy);
                let candidates = self.candidates();
                cmd.eligible = candidates.iter().map(|&c| c.into()).collect();
                if busy {
                    return cmd;
                }
                cmd.velocity = self.cfg.view.velocity(velocity);
                if now + 1e-9 < self.cooldown_until_s {
                    return cmd;
                }
                let ee = self.ee();
                let r = self.cfg.copilot_radius_m;
                // a candidate triggers when the hand enters its reach: not while it is still there
                // from the last action (a cube just picked is not put back at once) unless it dwells
                if now + 1e-9 >= self.rearm_at_s {
                    self.disarmed.clear();
                }
                self.disarmed.retain(|d| dist(*d, ee) <= r);
                let mut held_back = self.settled_not_ready(ee, now);
                held_back.extend_from_slice(&self.disarmed);
                let armed: Vec<[f64; 2]> = candidates
                    .iter()
                    .copied()
                    .filter(|c| !held_back.iter().any(|d| dist(*d, *c) < 1e-3))
                    .collect();
                let at = match self.plans[self.trial].assist {
                    RobotCopilot::Vision => nearest_within(ee, &armed, r),
                    RobotCopilot::None => self.hover_ready,
                };
                if let Some(at) = at {
                    let held = self.seen.held();
                    cmd.action = if held.is_none() {
                        ArmAction::Pick(at.into())
                    } else {
                        ArmAction::Place(at.into())
                    };
                    cmd.velocity = Table::default();
                    self.pending = Some(Pending {
                        pick: held.is_none(),
                        held_before: held,
                        origin: held
                            .and_then(|c| self.seen.cube(c))
                            .and_then(|o| o.origin.map(<[f64; 2]>::from)),
                        saw_busy: false,
                    });
                    self.hover.clear();
                    self.hover_ready = None;
                }
            }
        }
        cmd
    }

    /// The second half of a tick: the arm after the command and what vision tracks; the screen.
    pub fn observe(&mut self, arm: &ArmStatus, seen: &Detections) -> TaskState {
        self.seen = Seen::new(seen);
        self.arm = Some(arm.clone());
        let now = arm.end_sample as f64 / self.rate_hz;
        let mut trial_end = false;
        match self.phase {
            Phase::Resetting { until_s, sent } => {
                if sent && now + 1e-9 >= until_s && !arm.busy {
                    self.begin_trial(arm.end_sample);
                }
            }
            Phase::Running => {
                self.follow_action(arm, now);
                let idle = !arm.busy && self.pending.is_none();
                if idle {
                    self.goal_moving_s += self.tick_s;
                    self.moving_s += self.tick_s;
                    self.hover_ready = self.hover.push(self.ee());
                } else {
                    self.hover.clear();
                    self.hover_ready = None;
                }
                let placed = self.next >= self.plans[self.trial].pairs.len();
                if placed || self.goal_moving_s > self.cfg.budget_s + 1e-9 {
                    self.end_trial(arm.end_sample, if placed { "placed" } else { "budget" });
                    trial_end = true;
                }
            }
            Phase::Done => {}
        }
        self.screen(arm.end_sample, self.ee(), trial_end)
    }

    fn begin_trial(&mut self, start_sample: u64) {
        self.phase = Phase::Running;
        self.next = 0;
        self.goal_moving_s = 0.0;
        self.moving_s = 0.0;
        self.cooldown_until_s = 0.0;
        self.pending = None;
        self.hover.clear();
        self.hover_ready = None;
        self.disarmed.clear();
        self.settled_dwell = None;
        self.grasped = None;
        self.counts = Counts::default();
        self.start_sample = start_sample;
        self.last_place_s = None;
    }

    /// A pick or place in progress: refused, running, or just finished (then judged).
    fn follow_action(&mut self, arm: &ArmStatus, now: f64) {
        let Some(mut p) = self.pending else {
            return;
        };
        if !p.saw_busy && arm.refused.is_some() {
            tracing::warn!(reason = ?arm.refused, "the arm refused a pick or place");
            self.pending = None;
        } else if arm.busy {
            p.saw_busy = true;
            self.pending = Some(p);
        } else if p.saw_busy {
            self.judge(&p, now);
            self.pending = None;
            self.cooldown_until_s = now + self.cfg.cooldown_s;
            // whatever the hand is over now must be left before it triggers
            let ee = self.ee();
            self.disarmed = self
                .candidates()
                .into_iter()
                .filter(|c| dist(*c, ee) <= self.cfg.copilot_radius_m)
                .collect();
            self.rearm_at_s = self.cooldown_until_s + self.cfg.rearm_s;
        }
    }

    /// Scores a finished pick or place.
    fn judge(&mut self, p: &Pending, now: f64) {
        let (cube, cross) = self.plans[self.trial].pairs[self.next];
        if p.pick {
            match self.seen.held() {
                None => self.counts.error_picks += 1,
                Some(c) if c == cube => {
                    self.counts.correct_picks += 1;
                    // 40 s to grasp, then 40 s to place: the place budget starts once per goal
                    if self.grasped != Some(self.next) {
                        self.grasped = Some(self.next);
                        self.goal_moving_s = 0.0;
                    }
                }
                Some(_) => match self.kind {
                    RobotKind::Paired => self.counts.error_picks += 1,
                    RobotKind::Sequence => self.counts.out_of_order_picks += 1,
                },
            }
            return;
        }
        let Some(c) = p.held_before else {
            self.counts.error_places += 1;
            return;
        };
        if c == cube && self.seen.on_cross(c) == Some(cross) {
            self.counts.correct_places += 1;
            self.next += 1;
            self.goal_moving_s = 0.0;
            self.last_place_s = Some(now - self.start_sample as f64 / self.rate_hz);
            return;
        }
        let back = match (p.origin, self.seen.cube(c)) {
            (Some(o), Some(t)) => {
                (o[0] - t.position[0]).hypot(o[1] - t.position[1]) <= self.cfg.copilot_radius_m
            }
            _ => false,
        };
        if back && c != cube {
            self.counts.corrections += 1;
        } else {
            // the budget goes on: a cube put down anywhere but its cross is a grasp to do again
            self.counts.error_places += 1;
        }
    }

    fn end_trial(&mut self, end_sample: u64, ended: &str) {
        let plan = &self.plans[self.trial];
        let correct = plan
            .pairs
            .iter()
            .filter(|(cube, cross)| self.seen.on_cross(*cube) == Some(*cross))
            .count() as u32;
        let name = |i: u8| COLOURS[i as usize].to_owned();
        self.records.push(RobotTrial {
            trial: self.trial as u32,
            task: self.kind.name().into(),
            copilot: plan.assist.name().into(),
            prompts: plan
                .pairs
                .iter()
                .map(|&(a, b)| (name(a), name(b)))
                .collect(),
            start_sample: self.start_sample,
            end_sample,
            success: self.next >= plan.pairs.len(),
            duration_s: (end_sample - self.start_sample) as f64 / self.rate_hz,
            moving_s: self.moving_s,
            time_to_place_s: (self.next >= plan.pairs.len())
                .then_some(self.last_place_s)
                .flatten(),
            blocks: plan.pairs.len() as u32,
            blocks_correct: correct,
            counts: self.counts,
            ended: ended.into(),
        });
        self.trial += 1;
        let now = end_sample as f64 / self.rate_hz;
        self.phase = if self.trial < self.plans.len() {
            Phase::Resetting {
                until_s: now + self.cfg.rest_s,
                sent: false,
            }
        } else {
            Phase::Done
        };
    }

    fn ee(&self) -> [f64; 2] {
        self.arm
            .as_ref()
            .map_or([HOME[0], HOME[1]], |a| [a.position[0], a.position[1]])
    }

    /// The cubes lying on a cross (with an empty hand) that the hand has not yet dwelt within reach
    /// of for `rearm_s`; follows the dwell.
    fn settled_not_ready(&mut self, ee: [f64; 2], now: f64) -> Vec<[f64; 2]> {
        if self.seen.held().is_some() {
            self.settled_dwell = None;
            return Vec::new();
        }
        let settled: Vec<[f64; 2]> = self.seen.settled_cubes().map(|o| *o.position).collect();
        let r = self.cfg.copilot_radius_m;
        let near = nearest_within(ee, &settled, r);
        self.settled_dwell = match (near, self.settled_dwell) {
            (Some(p), Some((q, since))) if dist(p, q) < 1e-3 => Some((q, since)),
            (Some(p), _) => Some((p, now)),
            (None, _) => None,
        };
        let ready = |p: [f64; 2]| {
            self.settled_dwell.is_some_and(|(q, since)| {
                dist(p, q) < 1e-3 && now + 1e-9 >= since + self.cfg.rearm_s
            })
        };
        settled.into_iter().filter(|&p| !ready(p)).collect()
    }

    /// Where a pick or place may go now: free cubes with an empty hand; free crosses and the held
    /// cube's origin with a full one.
    fn candidates(&self) -> Vec<[f64; 2]> {
        match self.seen.held() {
            None => self.seen.free_cubes().map(|o| *o.position).collect(),
            Some(c) => {
                let mut v: Vec<[f64; 2]> = self.seen.free_crosses().map(|o| *o.position).collect();
                v.extend(
                    self.seen
                        .cube(c)
                        .and_then(|o| o.origin.map(<[f64; 2]>::from)),
                );
                v
            }
        }
    }

    /// Where the vision copilot would act if the hand came within its reach, other than the goal
    /// (table, m): the candidates, less the placed cubes (picked only after a dwell). Nothing by hover.
    fn to_avoid(&self) -> Vec<[f64; 2]> {
        if self.phase != Phase::Running || self.plans[self.trial].assist != RobotCopilot::Vision {
            return Vec::new();
        }
        let goal = self.goal();
        let settled: Vec<[f64; 2]> = match self.seen.held() {
            None => self.seen.settled_cubes().map(|o| *o.position).collect(),
            Some(_) => Vec::new(),
        };
        let same = |a: [f64; 2], b: [f64; 2]| dist(a, b) < 1e-3;
        self.candidates()
            .into_iter()
            .filter(|&c| !goal.is_some_and(|g| same(g, c)) && !settled.iter().any(|&s| same(s, c)))
            .collect()
    }

    /// The participant's goal (table, m): the prompted cube, then its cross; the origin of a cube
    /// picked by mistake.
    fn goal(&self) -> Option<[f64; 2]> {
        if self.phase != Phase::Running {
            return None;
        }
        let plan = &self.plans[self.trial];
        let (cube, cross) = *plan.pairs.get(self.next)?;
        let layout_of = |colours: &[u8; 4], spots: &[[f64; 2]], c: u8| {
            colours
                .iter()
                .position(|&x| x == c)
                .and_then(|i| spots.get(i).copied())
        };
        match self.seen.held() {
            Some(c) if c == cube => self
                .seen
                .cross(cross)
                .map(|o| *o.position)
                .or_else(|| layout_of(&CROSS_COLOURS, &plan.layout.crosses, cross)),
            Some(c) => self
                .seen
                .cube(c)
                .and_then(|o| o.origin.map(<[f64; 2]>::from)),
            None => self
                .seen
                .cube(cube)
                .map(|o| *o.position)
                .or_else(|| layout_of(&CUBE_COLOURS, &plan.layout.cubes, cube)),
        }
    }

    fn screen(&self, end_sample: u64, ee: [f64; 2], trial_end: bool) -> TaskState {
        let view = &self.cfg.view;
        TaskState {
            end_sample,
            task: self.kind.task_kind(),
            trial: self.trial as u32,
            cursor: view.screen(Table(ee)),
            target: self.goal().map(|g| view.screen(Table(g))),
            target_diameter: 2.0 * self.cfg.copilot_radius_m / view.m_per_au,
            avoid: self
                .to_avoid()
                .into_iter()
                .map(|p| view.screen(Table(p)))
                .collect(),
            prompted: None,
            rest: self.phase != Phase::Running,
            adapt: false,
            trial_end,
            sync: false,
            done: self.phase == Phase::Done,
        }
    }
}

/// Paired sets: 4 prompts (each cube with a different cross), with the copilot and by hover, which
/// half first by coin flip; all by hover without a copilot.
fn paired_plans(rng: &mut ChaCha8Rng, cfg: &RobotTaskConfig) -> Vec<Plan> {
    let mut plans = Vec::new();
    for _ in 0..cfg.sets {
        let mut crosses = CROSS_COLOURS;
        crosses.shuffle(rng);
        let mut pairs: Vec<(u8, u8)> = CUBE_COLOURS.iter().copied().zip(crosses).collect();
        pairs.shuffle(rng);
        let halves = match (cfg.copilot, rng.gen_bool(0.5)) {
            (RobotCopilot::None, _) => [RobotCopilot::None, RobotCopilot::None],
            (RobotCopilot::Vision, true) => [RobotCopilot::Vision, RobotCopilot::None],
            (RobotCopilot::Vision, false) => [RobotCopilot::None, RobotCopilot::Vision],
        };
        for assist in halves {
            for &p in &pairs {
                plans.push(Plan {
                    assist,
                    layout: Layout::paired(),
                    pairs: vec![p],
                });
            }
        }
    }
    plans
}

/// Sequence trials: a random layout, each cube paired with a random cross, in a random order.
fn sequence_plans(rng: &mut ChaCha8Rng, cfg: &RobotTaskConfig) -> Vec<Plan> {
    let ws = Polygon::spec();
    (0..cfg.sets)
        .map(|_| {
            let layout = Layout::random(rng, &ws, 4, cfg.margin_m, cfg.spacing_m);
            let mut crosses = CROSS_COLOURS;
            crosses.shuffle(rng);
            let mut pairs: Vec<(u8, u8)> = CUBE_COLOURS.iter().copied().zip(crosses).collect();
            pairs.shuffle(rng);
            Plan {
                assist: cfg.copilot,
                layout,
                pairs,
            }
        })
        .collect()
}
