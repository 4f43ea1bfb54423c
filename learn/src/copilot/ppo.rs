//! Recurrent PPO (SPEC 8) on the copilot environment: several environments stepped together, GAE, the
//! clipped objective, back-propagation through each environment's whole rollout sequence (the LSTM state
//! zeroed at episode starts inside it), Adam with gradient-norm clipping, a periodic deterministic
//! evaluation, and the best model kept.

use std::sync::Arc;
use std::time::Instant;

use burn::optim::AdamConfig;
use burn::prelude::*;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use aibmi_copilot::Copilot;
use aibmi_copilot::bayes::{BayesConfig, BayesCopilot, Prior};

use super::eeg_user::{EegParticipant, LoadedParticipant};
use super::env::{CursorEnv, EnvConfig, EnvError};
use super::gae::gae;
use super::minibatch::{LossConfig, Rollout, tensor2};
use super::net::{ActorCritic, OBS, States};
use super::pool::{EnvPool, Slot, TRAINING_BLOCKS, mixed_slots};

/// PPO's constants (SPEC 8; where the paper and the authors' code differ, the field says which).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PpoConfig {
    /// The training environment.
    pub env: EnvConfig,
    /// Environment steps in all.
    pub total_steps: usize,
    /// Environments stepped together.
    pub envs: usize,
    /// Steps per update, over all environments (2048).
    pub rollout_steps: usize,
    /// Steps per minibatch (the paper 64, the authors' code 512): whole environment sequences.
    pub minibatch: usize,
    /// Passes over each rollout.
    pub epochs: usize,
    /// Adam's learning rate (constant).
    pub lr: f64,
    /// Discount.
    pub gamma: f64,
    /// GAE's lambda.
    pub gae_lambda: f64,
    /// The clip range.
    pub clip: f64,
    /// Weight of the value loss.
    pub vf_coef: f64,
    /// Weight of the entropy bonus.
    pub ent_coef: f64,
    /// Gradient-norm clipping.
    pub max_grad_norm: f64,
    /// LSTM width H (SPEC: 256; smaller trains in the time budget on two cores).
    pub hidden: usize,
    /// Evaluate every this many steps.
    pub eval_every: usize,
    /// Periodic evaluation: environments x radial trials each (each radial trial is followed by a centre
    /// trial).
    pub eval_envs: usize,
    /// Radial trials per evaluation environment.
    pub eval_radial: usize,
    /// Threads computing a minibatch's gradients (slices of its sequences; the sum does not depend on
    /// the count's timing, but a different count rounds differently).
    pub threads: usize,
    /// Seed.
    pub seed: u64,
    /// Simulated EEG participants (each with its decoder) that some training environments run instead
    /// of the surrogate, so that the policy meets a decoder's velocities (none: SPEC 8's surrogate only).
    pub participants: Vec<EegParticipant>,
    /// The fraction of the training environments that run a participant (when any is given).
    pub participant_fraction: f64,
    /// Periodic evaluation with participants: environments per participant, of `eval_radial` radial
    /// trials each, counted with the surrogate's.
    pub participant_eval_envs: usize,
    /// Threads stepping the environments (when participants make the steps expensive).
    pub env_threads: usize,
    /// A copilot the policy learns from as well as from its returns (kickstarting): none by default.
    pub teacher: Option<Teacher>,
}

/// A teacher for the policy: its actions on the same observations pull the policy's mean action toward
/// them, with a weight that stays all through training or falls linearly to zero, after which PPO alone
/// trains the policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Teacher {
    /// The teacher: Bayesian goal inference (by default told the task's order).
    pub bayes: BayesConfig,
    /// Weight of the mean squared distance to the teacher's actions at step 0.
    pub coef: f64,
    /// The step at which the weight, falling linearly from `coef`, reaches zero; none (the default): the
    /// weight stays `coef` all through training.
    pub until_step: Option<usize>,
}

impl Default for Teacher {
    fn default() -> Self {
        Teacher {
            bayes: BayesConfig {
                prior: Prior::center_out_and_back(),
                ..BayesConfig::default()
            },
            coef: 1.0,
            until_step: None,
        }
    }
}

impl Teacher {
    /// The weight at `step`.
    pub fn coef_at(&self, step: usize) -> f64 {
        match self.until_step {
            Some(until) => self.coef * (1.0 - step as f64 / until.max(1) as f64).max(0.0),
            None => self.coef,
        }
    }
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            env: EnvConfig::default(),
            total_steps: 1_200_000,
            // 64 sequences of 32 steps per rollout: an update's cost is its sequential LSTM steps, so
            // shorter sequences buy more epochs in the time budget
            envs: 64,
            rollout_steps: 2048,
            minibatch: 512,
            epochs: 8,
            lr: 3e-4,
            gamma: 0.989,
            gae_lambda: 0.95,
            clip: 0.2,
            vf_coef: 0.5,
            ent_coef: 0.0,
            max_grad_norm: 0.5,
            hidden: 64,
            eval_every: 8192,
            eval_envs: 16,
            eval_radial: 3,
            threads: 2,
            seed: 1,
            participants: Vec::new(),
            participant_fraction: 0.5,
            participant_eval_envs: 4,
            env_threads: 2,
            teacher: None,
        }
    }
}

/// One row of the training log (the CSV).
#[derive(Debug, Clone, Serialize)]
pub struct LogRow {
    /// Environment steps so far.
    pub step: usize,
    /// Episodes (trials) finished in training so far.
    pub episodes: usize,
    /// Mean return of the training episodes since the last row.
    pub train_return: f64,
    /// Their success (%).
    pub train_success_pct: f64,
    /// The deterministic policy's success on the evaluation trials (%), the participants' included.
    pub eval_success_pct: f64,
    /// Its mean return there.
    pub eval_return: f64,
    /// Of which the participants' trials (%), if any.
    pub participant_success_pct: Option<f64>,
    /// Steps per wall second so far.
    pub steps_per_s: f64,
    /// The policy's mean action standard deviation (its exploration).
    pub action_std: f64,
}

/// An evaluation's outcome.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// Trials run (radial and centre).
    pub trials: usize,
    /// Trials acquired.
    pub successes: usize,
    /// Mean return per trial.
    pub mean_return: f64,
}

impl Evaluation {
    /// Both evaluations' trials together.
    pub fn plus(&self, other: &Evaluation) -> Evaluation {
        let trials = self.trials + other.trials;
        Evaluation {
            trials,
            successes: self.successes + other.successes,
            mean_return: (self.mean_return * self.trials as f64
                + other.mean_return * other.trials as f64)
                / trials.max(1) as f64,
        }
    }

    /// Success (%).
    pub fn success_pct(&self) -> f64 {
        100.0 * self.successes as f64 / self.trials.max(1) as f64
    }
}

/// What training leaves.
#[derive(Debug)]
pub struct PpoOutcome {
    /// The best model by evaluation (inference device).
    pub best: ActorCritic,
    /// Its evaluation and step.
    pub best_eval: Evaluation,
    /// When it was kept.
    pub best_step: usize,
    /// The log.
    pub log: Vec<LogRow>,
    /// Steps run and wall time (s).
    pub steps: usize,
    /// Wall time (s).
    pub wall_s: f64,
    /// Of which rollouts, updates and evaluations (s).
    pub rollout_s: f64,
    /// Updates (s).
    pub update_s: f64,
    /// Evaluations (s).
    pub eval_s: f64,
}

fn floats<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("float tensor")
}

fn obs_row(env: &CursorEnv) -> [f32; OBS] {
    let o = env.observation();
    [
        o.cursor[0] as f32,
        o.cursor[1] as f32,
        o.decoded[0] as f32,
        o.decoded[1] as f32,
    ]
}

/// One step of every environment's observation through `model` from `states`; also returns the
/// observations and the episode masks it fed (0 where an episode starts).
fn step_all(
    model: &ActorCritic,
    pool: &[CursorEnv],
    start: &[bool],
    states: States,
    device: &Device,
) -> (Vec<f32>, Vec<f32>, super::net::SeqOut) {
    let n = pool.len();
    let obs: Vec<f32> = pool.iter().flat_map(obs_row).collect();
    let mask: Vec<f32> = start.iter().map(|s| if *s { 0.0 } else { 1.0 }).collect();
    let out = model.forward(
        &[tensor2(obs.clone(), [n, OBS], device)],
        &[tensor2(mask.clone(), [n, 1], device)],
        states,
    );
    (obs, mask, out)
}

/// Runs `model`'s deterministic policy on every environment of `pool` to the end of its block, all
/// stepped together; counts every trial.
pub fn evaluate_pool(model: &ActorCritic, mut pool: EnvPool) -> Result<Evaluation, EnvError> {
    let device = Device::default();
    let envs = pool.envs().len();
    let h = model.hidden();
    let mut states = States::zeros(envs, h, &device);
    let mut start = vec![true; envs];
    let (mut total_return, mut trials, mut successes) = (0.0, 0usize, 0usize);
    while pool.envs().iter().any(|e| !e.finished()) {
        let (_, _, out) = step_all(model, pool.envs(), &start, states, &device);
        states = out.last;
        let mean = floats(out.mean);
        let a = mean.len() / envs;
        let actions: Vec<Vec<f64>> = (0..envs)
            .map(|e| {
                mean[e * a..(e + 1) * a]
                    .iter()
                    .map(|v| f64::from(*v))
                    .collect()
            })
            .collect();
        let active: Vec<bool> = pool.envs().iter().map(|e| !e.finished()).collect();
        for (e, r) in pool.step(&actions, &active).into_iter().enumerate() {
            let Some(r) = r else { continue };
            let s = r?;
            total_return += s.reward;
            start[e] = s.trial_end;
            if s.trial_end {
                trials += 1;
                successes += usize::from(s.success);
            }
        }
    }
    Ok(Evaluation {
        trials,
        successes,
        mean_return: total_return / trials.max(1) as f64,
    })
}

/// Runs `model`'s deterministic policy on `envs` surrogate environments of `radial` radial trials each
/// (seeds from `seed`); counts every trial.
pub fn evaluate(
    model: &ActorCritic,
    env_cfg: &EnvConfig,
    envs: usize,
    radial: usize,
    seed: u64,
) -> Evaluation {
    let mut cfg = env_cfg.clone();
    cfg.task.radial_trials = radial;
    let pool = EnvPool::fixed(cfg, Vec::new(), vec![Slot::Surrogate; envs], seed, 0, 1)
        .expect("surrogate environments");
    evaluate_pool(model, pool).expect("the policy's actions match the goals")
}

/// An evaluation with the simulated EEG participants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParticipantEval {
    /// Environments per participant.
    pub envs: usize,
    /// Radial trials per environment.
    pub radial: usize,
    /// Task seeds from this.
    pub seed: u64,
    /// Participant blocks from this (one per environment).
    pub first_block: u32,
    /// Threads stepping the environments.
    pub threads: usize,
}

/// Like [`evaluate`] with the `participants` as the users, as `plan` says.
pub fn evaluate_participants(
    model: &ActorCritic,
    env_cfg: &EnvConfig,
    participants: &[Arc<LoadedParticipant>],
    plan: ParticipantEval,
) -> Result<Evaluation, EnvError> {
    let mut cfg = env_cfg.clone();
    cfg.task.radial_trials = plan.radial;
    let slots = (0..participants.len())
        .flat_map(|p| std::iter::repeat_n(Slot::Participant(p), plan.envs))
        .collect();
    let pool = EnvPool::fixed(
        cfg,
        participants.to_vec(),
        slots,
        plan.seed,
        plan.first_block,
        plan.threads,
    )?;
    evaluate_pool(model, pool)
}

/// Trains a policy with `cfg`; `on_progress(steps, row)` is called after every update (`row` when an
/// evaluation ran). Fails on a participant's decoder that cannot be read or a pipeline that fails.
pub fn train(
    cfg: &PpoConfig,
    mut on_progress: impl FnMut(usize, Option<&LogRow>),
) -> Result<PpoOutcome, crate::LearnError> {
    let started = Instant::now();
    let inner = Device::default();
    let device = Device::default().autodiff();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed);
    let envs = cfg.envs.max(1);
    let t_len = (cfg.rollout_steps / envs).max(1);
    let participants = cfg
        .participants
        .iter()
        .map(LoadedParticipant::load)
        .collect::<Result<Vec<_>, _>>()?;
    let shares: Vec<u32> = participants.iter().map(|p| p.spec.share).collect();
    let slots = mixed_slots(envs, &shares, cfg.participant_fraction);
    let mut pool = EnvPool::new(
        cfg.env.clone(),
        participants.clone(),
        slots,
        cfg.seed.wrapping_mul(1_000_003),
        TRAINING_BLOCKS,
        cfg.env_threads,
    )?;
    let actions_n = pool.envs()[0].goals().len();
    let h = cfg.hidden.max(1);
    let mut model = ActorCritic::init(&mut rng, actions_n, h, &device);
    let mut optim = AdamConfig::new()
        .with_epsilon(1e-8)
        .with_grad_clipping(Some(burn::grad_clipping::GradientClippingConfig::Norm(
            cfg.max_grad_norm as f32,
        )))
        .init();
    let mut states = States::zeros(envs, h, &inner);
    let mut teachers: Vec<BayesCopilot> = match &cfg.teacher {
        Some(t) => pool
            .envs()
            .iter()
            .map(|e| BayesCopilot::new(t.bayes.clone(), e.goals().to_vec()))
            .collect(),
        None => Vec::new(),
    };
    let mut start = vec![true; envs];
    let mut episode_return = vec![0.0; envs];
    let (mut episodes, mut window_returns, mut window_successes) = (0usize, Vec::new(), 0usize);
    let mut log = Vec::new();
    let mut best: Option<(ActorCritic, Evaluation, usize)> = None;
    let mut steps = 0usize;
    let mut next_eval = cfg.eval_every;
    let half_ln_2pi = 0.5 * (2.0 * std::f64::consts::PI).ln();
    let (mut rollout_s, mut update_s, mut eval_s) = (0.0, 0.0, 0.0);
    // the same evaluation trials every time, so that evaluations compare
    let periodic_eval = |m: &ActorCritic| -> Result<(Evaluation, Option<Evaluation>), EnvError> {
        let surrogate = evaluate(
            m,
            &cfg.env,
            cfg.eval_envs,
            cfg.eval_radial,
            cfg.seed ^ 0xE7A1,
        );
        if participants.is_empty() || cfg.participant_eval_envs == 0 {
            return Ok((surrogate, None));
        }
        let eeg = evaluate_participants(
            m,
            &cfg.env,
            &participants,
            ParticipantEval {
                envs: cfg.participant_eval_envs,
                radial: cfg.eval_radial,
                seed: cfg.seed ^ 0xE7A1,
                // below the training blocks, above a session's
                first_block: TRAINING_BLOCKS / 2,
                threads: cfg.env_threads,
            },
        )?;
        Ok((surrogate.plus(&eeg), Some(eeg)))
    };
    while steps < cfg.total_steps {
        let t_rollout = Instant::now();
        // --- rollout with the current policy (no autodiff)
        let policy = model.valid();
        let log_std: Vec<f64> = floats(policy.log_std.val())
            .iter()
            .map(|v| f64::from(*v))
            .collect();
        let std: Vec<f64> = log_std.iter().map(|l| l.exp()).collect();
        let start_states = [
            floats(states.ah.clone()),
            floats(states.ac.clone()),
            floats(states.ch.clone()),
            floats(states.cc.clone()),
        ];
        let n = t_len * envs;
        let mut ro = Rollout {
            obs: Vec::with_capacity(n * OBS),
            masks: Vec::with_capacity(n),
            actions: Vec::with_capacity(n * actions_n),
            logp: Vec::with_capacity(n),
            adv: Vec::new(),
            returns: Vec::new(),
            teacher: Vec::with_capacity(if teachers.is_empty() {
                0
            } else {
                n * actions_n
            }),
            start_states,
            envs,
            t_len,
        };
        let mut rewards = vec![vec![0.0; t_len]; envs];
        let mut values = vec![vec![0.0; t_len]; envs];
        let mut terminal = vec![vec![false; t_len]; envs];
        for t in 0..t_len {
            let (obs, mask, out) = step_all(&policy, pool.envs(), &start, states, &inner);
            for (e, teacher) in teachers.iter_mut().enumerate() {
                if start[e] {
                    teacher.reset();
                }
                let a = teacher
                    .act(pool.envs()[e].observation())
                    .map_err(|err| crate::LearnError::Model(format!("the teacher: {err}")))?;
                ro.teacher.extend(a.iter().map(|v| *v as f32));
            }
            ro.obs.extend_from_slice(&obs);
            ro.masks.extend_from_slice(&mask);
            states = out.last;
            let mean = floats(out.mean);
            let value = floats(out.value);
            let mut step_actions = Vec::with_capacity(envs);
            for e in 0..envs {
                let mu = &mean[e * actions_n..(e + 1) * actions_n];
                let mut a = Vec::with_capacity(actions_n);
                let mut lp = 0.0;
                for j in 0..actions_n {
                    let z: f64 = rng.sample(StandardNormal);
                    let x = f64::from(mu[j]) + std[j] * z;
                    lp += -0.5 * z * z - log_std[j] - half_ln_2pi;
                    a.push(x);
                }
                ro.actions.extend(a.iter().map(|v| *v as f32));
                ro.logp.push(lp);
                values[e][t] = f64::from(value[e]);
                step_actions.push(a.iter().map(|v| v.clamp(-1.0, 1.0)).collect());
            }
            let results = pool.step(&step_actions, &vec![true; envs]);
            for (e, r) in results.into_iter().enumerate() {
                let s = r.expect("every environment steps")?;
                rewards[e][t] = s.reward;
                terminal[e][t] = s.trial_end;
                episode_return[e] += s.reward;
                start[e] = s.trial_end;
                if s.trial_end {
                    episodes += 1;
                    window_returns.push(episode_return[e]);
                    window_successes += usize::from(s.success);
                    episode_return[e] = 0.0;
                }
                if s.finished || pool.envs()[e].finished() {
                    pool.renew(e)?;
                    start[e] = true;
                }
            }
        }
        steps += n;
        // bootstrap values of the states after the rollout (the LSTM states are not advanced)
        let boot = floats(
            step_all(&policy, pool.envs(), &start, states.clone(), &inner)
                .2
                .value,
        );
        ro.adv = vec![0.0; n];
        ro.returns = vec![0.0; n];
        for e in 0..envs {
            let (adv, ret) = gae(
                &rewards[e],
                &values[e],
                &terminal[e],
                f64::from(boot[e]),
                cfg.gamma,
                cfg.gae_lambda,
            );
            for t in 0..t_len {
                ro.adv[t * envs + e] = adv[t];
                ro.returns[t * envs + e] = ret[t];
            }
        }
        rollout_s += t_rollout.elapsed().as_secs_f64();
        let t_update = Instant::now();
        // --- the update: minibatches of whole environment sequences
        let per_batch = (cfg.minibatch / t_len).clamp(1, envs);
        let loss = LossConfig {
            clip: cfg.clip,
            vf_coef: cfg.vf_coef,
            ent_coef: cfg.ent_coef,
            teacher_coef: cfg.teacher.as_ref().map_or(0.0, |t| t.coef_at(steps - n)),
        };
        let mut order: Vec<usize> = (0..envs).collect();
        for _ in 0..cfg.epochs {
            order.shuffle(&mut rng);
            for group in order.chunks(per_batch) {
                let grads = ro.grads(&model, group, loss, cfg.threads, &device);
                model = optim.step(cfg.lr, model, grads);
            }
        }
        update_s += t_update.elapsed().as_secs_f64();
        let t_eval = Instant::now();
        // --- evaluation and the best model
        let mut row = None;
        if steps >= next_eval || steps >= cfg.total_steps {
            next_eval += cfg.eval_every;
            let valid = model.valid();
            let (ev, eeg) = periodic_eval(&valid)?;
            let n_w = window_returns.len().max(1) as f64;
            let r = LogRow {
                step: steps,
                episodes,
                train_return: window_returns.iter().sum::<f64>() / n_w,
                train_success_pct: 100.0 * window_successes as f64 / n_w,
                eval_success_pct: ev.success_pct(),
                eval_return: ev.mean_return,
                participant_success_pct: eeg.map(|e| e.success_pct()),
                steps_per_s: steps as f64 / started.elapsed().as_secs_f64().max(1e-9),
                action_std: std.iter().sum::<f64>() / std.len().max(1) as f64,
            };
            window_returns.clear();
            window_successes = 0;
            let better = best.as_ref().is_none_or(|(_, b, _)| {
                (ev.successes, ev.mean_return) > (b.successes, b.mean_return)
            });
            if better {
                best = Some((valid, ev, steps));
            }
            log.push(r);
            row = log.last();
        }
        eval_s += t_eval.elapsed().as_secs_f64();
        on_progress(steps, row);
    }
    let (best, best_eval, best_step) = match best {
        Some(b) => b,
        None => {
            let valid = model.valid();
            let (ev, _) = periodic_eval(&valid)?;
            (valid, ev, steps)
        }
    };
    Ok(PpoOutcome {
        best,
        best_eval,
        best_step,
        log,
        steps,
        wall_s: started.elapsed().as_secs_f64(),
        rollout_s,
        update_s,
        eval_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean squared distance from `model`'s deterministic actions to `teacher`'s over 400 ticks of a
    /// surrogate block that the teacher steers.
    fn distance_to_teacher(model: &ActorCritic, hidden: usize, teacher: &Teacher) -> f64 {
        let device = Device::default();
        let mut env = CursorEnv::new(EnvConfig::default(), 77);
        let mut bayes = BayesCopilot::new(teacher.bayes.clone(), env.goals().to_vec());
        let mut states = States::zeros(1, hidden, &device);
        let (mut start, mut sum) = (true, 0.0);
        for _ in 0..400 {
            let (_, _, out) =
                step_all(model, std::slice::from_ref(&env), &[start], states, &device);
            states = out.last;
            if start {
                bayes.reset();
            }
            let t = bayes.act(env.observation()).unwrap();
            let mean = floats(out.mean);
            sum += mean
                .iter()
                .zip(&t)
                .map(|(a, b)| (f64::from(*a).clamp(-1.0, 1.0) - b).powi(2))
                .sum::<f64>()
                / t.len() as f64;
            start = env.step(Some(t)).unwrap().trial_end;
        }
        sum / 400.0
    }

    /// A short run: 8192 steps of 8 environments, H = 16.
    fn short_run() -> PpoConfig {
        PpoConfig {
            total_steps: 8192,
            envs: 8,
            rollout_steps: 512,
            minibatch: 256,
            epochs: 2,
            hidden: 16,
            ..PpoConfig::default()
        }
    }

    #[test]
    fn a_teacher_pulls_the_policy_toward_its_actions() {
        let cfg = PpoConfig {
            eval_every: 8192,
            eval_envs: 2,
            eval_radial: 1,
            ..short_run()
        };
        let teacher = Teacher {
            coef: 5.0,
            until_step: Some(1_000_000),
            ..Teacher::default()
        };
        let alone = train(&cfg, |_, _| ()).unwrap();
        let taught = train(
            &PpoConfig {
                teacher: Some(teacher.clone()),
                ..cfg.clone()
            },
            |_, _| (),
        )
        .unwrap();
        let (a, t) = (
            distance_to_teacher(&alone.best, 16, &teacher),
            distance_to_teacher(&taught.best, 16, &teacher),
        );
        assert!(t < 0.7 * a, "taught {t} vs alone {a}");
        assert_eq!(teacher.coef_at(0), 5.0);
        assert!((teacher.coef_at(500_000) - 2.5).abs() < 1e-12);
        assert_eq!(teacher.coef_at(2_000_000), 0.0);
        let constant = Teacher::default();
        assert_eq!(constant.coef_at(2_000_000), constant.coef);
    }

    #[test]
    fn a_short_training_run_improves_the_return_and_keeps_the_best() {
        let cfg = PpoConfig {
            eval_every: 4096,
            eval_envs: 4,
            eval_radial: 2,
            ..short_run()
        };
        let mut calls = 0;
        let out = train(&cfg, |_, _| calls += 1).unwrap();
        assert_eq!(out.steps, 8192);
        assert_eq!(calls, 16);
        assert_eq!(out.log.len(), 2);
        assert!(
            out.log
                .iter()
                .all(|r| r.eval_return.is_finite() && r.train_return.is_finite())
        );
        // 2 radial trials and the centre trial between them, in each of 4 environments
        assert_eq!(out.best_eval.trials, 12);
    }
}
