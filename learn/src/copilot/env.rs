//! The copilot's training and evaluation environment (SPEC 8): center-out-and-back over the 8 targets,
//! run by the referee's own center-out rules ([`aibmi_referee::center_out::CenterOut`], no second copy),
//! with the surrogate user standing in for the decoder, and the copilot's actions going through the same
//! charge field and blend as in a session ([`aibmi_copilot::from_actions`]).
//!
//! A tick: the user, seeing the cursor and the target, produces the "decoded" velocity; the copilot sees
//! `(cursor, decoded)` and acts; the blend moves the cursor. The reward is `k (d_{t-1} - d_t)`, d the
//! distance to the true target, with `k = 1 / radius` by default so a trial's return lies in [-1, 1].
//! An episode is one trial (radial or centre); the copilot's state resets at each trial start.
//!
//! The user is the surrogate, or a simulated EEG participant with its decoder ([`super::eeg_user`]):
//! then the "decoded" velocity is the decoder's, as in a session block, and the clock is the
//! participant's sample counter (the first tick ends with its first window).

use aibmi_copilot::candidates::{Vec2, center_out};
use aibmi_copilot::charge::ChargeConfig;
use aibmi_copilot::{Blend, CopilotError, Observation, from_actions};
use aibmi_proto::Clock;
use aibmi_referee::center_out::CenterOut;
use aibmi_referee::task::{Adaptation, Task, Tick};
use aibmi_referee::{CenterOutConfig, TrialRecord};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use super::eeg_user::{EegUser, EegUserError, LoadedParticipant};
use super::surrogate::{SurrogateConfig, SurrogateUser};

/// The environment's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// The center-out block (radius, target size, hold, timeout, trials per block). A partial
    /// `[env.task]` table changes only the keys it names; the others keep this environment's defaults
    /// (the 2 s hold, 0.2 a.u. targets), not the referee's session defaults.
    #[serde(deserialize_with = "task_over_training_defaults")]
    pub task: CenterOutConfig,
    /// The surrogate user.
    pub user: SurrogateConfig,
    /// The charge field.
    pub charge: ChargeConfig,
    /// The blend.
    pub blend: Blend,
    /// The clock the environment ticks on (a session's: `[env.clock]` as a manifest's `[clock]`).
    pub clock: Clock,
    /// Reward per a.u. of distance gained (`None`: 1 / radius).
    pub reward_per_au: Option<f64>,
    /// Added to the reward of a tick that acquires the target. SPEC 8's reward has none (0): the
    /// distance reward alone barely tells a held target from one hovered at the edge until the timeout.
    pub success_bonus: f64,
}

impl Default for EnvConfig {
    /// SPEC 8's training environment on SPEC 6's center-out as the referee runs it in a session: radius
    /// 0.7 (SPEC 8 allows 0.7-0.8), 0.2 a.u. (2.3 cm) targets, SPEC 6's 24 s trial limit, and the hold
    /// raised to 2 s. The authors' environment had radius 0.8 and a 10 s limit (`[env.task] radius =
    /// 0.8, timeout_s = 10.0`): a policy trained here then meets trials up to 24 s long in sessions, which
    /// one trained on 10 s trials never saw.
    fn default() -> Self {
        EnvConfig {
            task: CenterOutConfig {
                radial_trials: 64,
                radius: 0.7,
                diameter: 0.2,
                hold_s: 2.0,
                timeout_s: 24.0,
                bound: 1.0,
            },
            user: SurrogateConfig::default(),
            charge: ChargeConfig::default(),
            blend: Blend::default(),
            clock: Clock::default(),
            reward_per_au: None,
            success_bonus: 0.0,
        }
    }
}

/// `[env.task]` over [`EnvConfig::default`]'s task.
fn task_over_training_defaults<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<CenterOutConfig, D::Error> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Partial {
        radial_trials: Option<usize>,
        radius: Option<f64>,
        diameter: Option<f64>,
        hold_s: Option<f64>,
        timeout_s: Option<f64>,
        bound: Option<f64>,
    }
    let p = Partial::deserialize(d)?;
    let base = EnvConfig::default().task;
    Ok(CenterOutConfig {
        radial_trials: p.radial_trials.unwrap_or(base.radial_trials),
        radius: p.radius.unwrap_or(base.radius),
        diameter: p.diameter.unwrap_or(base.diameter),
        hold_s: p.hold_s.unwrap_or(base.hold_s),
        timeout_s: p.timeout_s.unwrap_or(base.timeout_s),
        bound: p.bound.unwrap_or(base.bound),
    })
}

/// What one step left.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvStep {
    /// The reward of this tick.
    pub reward: f64,
    /// The tick ended a trial (the episode).
    pub trial_end: bool,
    /// That trial was acquired.
    pub success: bool,
    /// The block is over: no more steps (start a new environment).
    pub finished: bool,
}

/// Why a step failed.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The copilot's actions did not fit the goals.
    #[error(transparent)]
    Copilot(#[from] CopilotError),
    /// The participant's pipeline failed.
    #[error(transparent)]
    User(#[from] EegUserError),
}

/// Who produces the decoded velocity.
enum User {
    /// SPEC 8's surrogate.
    Surrogate(SurrogateUser),
    /// A simulated EEG participant and its decoder.
    Eeg(Box<EegUser>),
}

/// One environment: a center-out block with the surrogate user or a simulated EEG participant.
pub struct CursorEnv {
    cfg: EnvConfig,
    goals: Vec<Vec2>,
    task: CenterOut,
    user: User,
    rng: rand_pcg::Pcg64Mcg,
    tick_samples: u64,
    sample: u64,
    cursor: Vec2,
    target: Option<Vec2>,
    decoded: Vec2,
    k: f64,
}

impl std::fmt::Debug for CursorEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CursorEnv")
            .field("sample", &self.sample)
            .field("cursor", &self.cursor)
            .field("target", &self.target)
            .finish()
    }
}

impl CursorEnv {
    /// A block of `cfg`, reproducible from `seed` (target order and the user's noise).
    pub fn new(cfg: EnvConfig, seed: u64) -> CursorEnv {
        let user = User::Surrogate(SurrogateUser::new(cfg.user.clone(), cfg.clock.tick_s()));
        let mut env = CursorEnv::with_user(cfg, seed, user, 0);
        if let User::Surrogate(u) = &mut env.user {
            u.reset(&mut env.rng);
        }
        env.decide().expect("the surrogate always decides");
        env
    }

    /// A block of `cfg` with block `block` of participant `p` as the user: the task's targets from
    /// `seed`, the participant's noise and choices from `block`.
    pub fn with_participant(
        cfg: EnvConfig,
        seed: u64,
        p: &LoadedParticipant,
        block: u32,
    ) -> Result<CursorEnv, EegUserError> {
        // the longest the block can last, and a margin for the first window
        let duration_s = 2.0 * cfg.task.radial_trials as f64 * cfg.task.timeout_s + 60.0;
        let eeg = EegUser::new(p, block, duration_s)?;
        let tick_samples = cfg.clock.tick_samples;
        if eeg.tick_samples() != tick_samples {
            return Err(EegUserError::Pipeline(format!(
                "the decoder's DSP makes a window every {} samples, the environment ticks every {tick_samples}",
                eeg.tick_samples()
            )));
        }
        // the referee's first screen, stamped a tick before the first window (as in a session)
        let warmup = aibmi_referee::RefereeConfig::default().warmup_samples;
        let first_sample = warmup.saturating_sub(tick_samples);
        let mut env = CursorEnv::with_user(cfg, seed, User::Eeg(Box::new(eeg)), first_sample);
        let first = env.task.initial(first_sample);
        if let User::Eeg(u) = &mut env.user {
            u.observe(&first);
        }
        env.decide()?;
        Ok(env)
    }

    fn with_user(cfg: EnvConfig, seed: u64, user: User, first_sample: u64) -> CursorEnv {
        let tick_samples = cfg.clock.tick_samples;
        let adaptation = Adaptation {
            enabled: false,
            after_s: 1.0,
        };
        let task = CenterOut::new(
            &cfg.task,
            adaptation,
            cfg.clock.tick_s(),
            tick_samples,
            seed,
        );
        let first = task.initial(first_sample);
        let k = cfg.reward_per_au.unwrap_or(1.0 / cfg.task.radius.max(1e-9));
        CursorEnv {
            goals: center_out(cfg.task.radius),
            user,
            rng: rand_pcg::Pcg64Mcg::seed_from_u64(seed ^ 0x5EED_C0DE),
            tick_samples,
            sample: first_sample,
            cursor: *first.cursor,
            target: first.target.map(<[f64; 2]>::from),
            decoded: [0.0, 0.0],
            k,
            task,
            cfg,
        }
    }

    /// The next tick's decoded velocity (and, with a participant, the tick's end: its window's).
    fn decide(&mut self) -> Result<(), EegUserError> {
        let Some(t) = self.target else {
            self.decoded = [0.0, 0.0];
            return Ok(());
        };
        match &mut self.user {
            User::Surrogate(u) => self.decoded = u.step(&mut self.rng, self.cursor, t),
            User::Eeg(u) => {
                let (end, v) = u.decode(self.cursor)?;
                // the step adds one tick to reach the window's end
                self.sample = end - self.tick_samples;
                self.decoded = v;
            }
        }
        Ok(())
    }

    /// The candidate goals, in action order.
    pub fn goals(&self) -> &[Vec2] {
        &self.goals
    }

    /// What the copilot sees before this tick's action.
    pub fn observation(&self) -> Observation {
        Observation {
            cursor: self.cursor,
            decoded: self.decoded,
        }
    }

    /// The target on the screen (what the user aims at; a copilot never sees it).
    pub fn target(&self) -> Option<Vec2> {
        self.target
    }

    /// The block is over.
    pub fn finished(&self) -> bool {
        self.task.done()
    }

    /// The trials finished so far (the referee's records: SPEC 7's metrics come from them).
    pub fn records(&self) -> &[TrialRecord] {
        self.task.records()
    }

    /// One tick with the copilot's `actions` (one per goal), or without a copilot (`None`: the decoded
    /// velocity moves the cursor).
    pub fn step(&mut self, actions: Option<Vec<f64>>) -> Result<EnvStep, EnvError> {
        let Some(target) = self.target else {
            return Ok(EnvStep {
                reward: 0.0,
                trial_end: false,
                success: false,
                finished: true,
            });
        };
        let obs = self.observation();
        let velocity = match actions {
            Some(a) => {
                from_actions(
                    a,
                    &self.goals,
                    &self.cfg.charge,
                    &self.cfg.blend,
                    obs,
                    self.cfg.clock.tick_s(),
                )?
                .velocity
            }
            None => obs.decoded,
        };
        let d_before = dist(self.cursor, target);
        self.sample += self.tick_samples;
        let trials_before = self.task.records().len();
        let state = self.task.step(Tick {
            end_sample: self.sample,
            velocity: Some(velocity),
        });
        // the distance to the target this tick aimed at, before a trial end reset or moved on
        let moved = self
            .task
            .records()
            .get(trials_before)
            .and_then(|r| r.distance.last().copied())
            .map_or_else(|| dist(*state.cursor, target), f64::from);
        let success = state.trial_end && self.task.records().last().is_some_and(|r| r.success);
        let bonus = if success { self.cfg.success_bonus } else { 0.0 };
        let reward = self.k * (d_before - moved) + bonus;
        self.cursor = *state.cursor;
        self.target = state.target.map(<[f64; 2]>::from);
        match &mut self.user {
            User::Surrogate(u) if state.trial_end => u.reset(&mut self.rng),
            User::Surrogate(_) => {}
            User::Eeg(u) => u.observe(&state),
        }
        self.decide()?;
        Ok(EnvStep {
            reward,
            trial_end: state.trial_end,
            success,
            finished: state.done,
        })
    }
}

fn dist(a: Vec2, b: Vec2) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_copilot::Copilot;
    use aibmi_copilot::bayes::{BayesConfig, BayesCopilot};

    /// Runs a whole block; returns (radial successes, radial trials, return of the first trial).
    fn run(env: &mut CursorEnv, mut copilot: Option<&mut dyn Copilot>) -> (usize, usize, f64) {
        let (mut first_return, mut first_done) = (0.0, false);
        if let Some(c) = copilot.as_deref_mut() {
            c.reset();
        }
        while !env.finished() {
            let actions = copilot
                .as_deref_mut()
                .map(|c| c.act(env.observation()).unwrap());
            let s = env.step(actions).unwrap();
            if !first_done {
                first_return += s.reward;
            }
            if s.trial_end {
                first_done = true;
                if let Some(c) = copilot.as_deref_mut() {
                    c.reset();
                }
            }
        }
        let radial: Vec<_> = env
            .records()
            .iter()
            .filter(|r| r.target_index.is_some())
            .collect();
        (
            radial.iter().filter(|r| r.success).count(),
            radial.len(),
            first_return,
        )
    }

    fn cfg(trials: usize) -> EnvConfig {
        let mut c = EnvConfig::default();
        c.task.radial_trials = trials;
        c
    }

    #[test]
    fn the_surrogate_alone_rarely_holds_a_small_target_for_two_seconds_and_bayes_helps() {
        let (alone, n, ret) = run(&mut CursorEnv::new(cfg(16), 1), None);
        assert_eq!(n, 16);
        assert!(ret.abs() <= 1.0 + 1e-9, "return {ret}");
        let mut env = CursorEnv::new(cfg(16), 1);
        let goals = env.goals().to_vec();
        let mut bayes = BayesCopilot::new(BayesConfig::default(), goals);
        let (helped, _, _) = run(&mut env, Some(&mut bayes));
        assert!(alone <= 4, "alone {alone}/16");
        assert!(helped >= alone + 4, "bayes {helped}/16 vs alone {alone}/16");
    }

    #[test]
    fn a_partial_task_table_keeps_the_training_defaults() {
        let c: EnvConfig = toml::from_str("[task]\nradius = 0.7\ntimeout_s = 24.0\n").unwrap();
        assert_eq!(c.task.radius, 0.7);
        assert_eq!(c.task.timeout_s, 24.0);
        let c: EnvConfig = toml::from_str("[task]\nradius = 0.8\ntimeout_s = 10.0\n").unwrap();
        assert_eq!((c.task.radius, c.task.timeout_s), (0.8, 10.0));
        assert_eq!(c.task.hold_s, 2.0);
        assert_eq!(c.task.diameter, 0.2);
        assert_eq!(c.task.radial_trials, 64);
        assert!(toml::from_str::<EnvConfig>("[task]\nhold = 1.0\n").is_err());
        assert_eq!(
            toml::from_str::<EnvConfig>("").unwrap(),
            EnvConfig::default()
        );
    }

    #[test]
    fn a_seed_replays_and_the_return_of_a_straight_run_is_one() {
        let a = run(&mut CursorEnv::new(cfg(8), 5), None);
        let b = run(&mut CursorEnv::new(cfg(8), 5), None);
        assert_eq!(a, b);
        // a copilot that charges only the true target of the first trial drives straight there
        let mut env = CursorEnv::new(cfg(8), 5);
        let target = env.target.unwrap();
        let idx = aibmi_copilot::candidates::nearest(env.goals(), target).unwrap();
        let mut total = 0.0;
        loop {
            let mut a = vec![-1.0; 9];
            a[idx] = 1.0;
            let s = env.step(Some(a)).unwrap();
            total += s.reward;
            if s.trial_end {
                assert!(s.success);
                break;
            }
        }
        // from the centre to within the target and held there: about the whole radius gained
        assert!(total > 0.85 && total <= 1.0 + 1e-9, "return {total}");
    }
}
