//! One PPO minibatch: the clipped objective and the value loss over whole environment sequences of a
//! rollout, and its gradients, computed in parallel on `threads` slices of the minibatch (each slice a
//! fresh copy of the model's parameters, so each builds its own autodiff graph) and summed in a fixed
//! order, so the result does not depend on the thread timing.

use burn::optim::{GradientsAccumulator, GradientsParams};
use burn::prelude::*;

use super::net::{ActorCritic, OBS, States};

/// One rollout's data, time-major per environment: index `t * envs + e`.
#[derive(Debug)]
pub struct Rollout {
    /// Observations [n, OBS].
    pub obs: Vec<f32>,
    /// 0 where an episode starts.
    pub masks: Vec<f32>,
    /// Sampled actions [n, A].
    pub actions: Vec<f32>,
    /// Their log-probabilities under the rollout's policy.
    pub logp: Vec<f64>,
    /// GAE advantages.
    pub adv: Vec<f64>,
    /// Value targets.
    pub returns: Vec<f64>,
    /// A teacher's actions [n, A] for the same observations (empty without a teacher).
    pub teacher: Vec<f32>,
    /// Every environment's LSTM states at the rollout start ([envs, H] each: actor h, c, critic h, c).
    pub start_states: [Vec<f32>; 4],
    /// Environments and steps per environment.
    pub envs: usize,
    /// Steps per environment.
    pub t_len: usize,
}

/// The loss constants of a minibatch.
#[derive(Debug, Clone, Copy)]
pub struct LossConfig {
    /// The clip range.
    pub clip: f64,
    /// Weight of the value loss.
    pub vf_coef: f64,
    /// Weight of the entropy bonus.
    pub ent_coef: f64,
    /// Weight of the mean squared distance from the policy's mean action to the teacher's.
    pub teacher_coef: f64,
}

/// A [rows, cols] float tensor from row-major values.
pub(super) fn tensor2(v: Vec<f32>, shape: [usize; 2], device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(v, shape), device)
}

impl Rollout {
    /// The gradients of the minibatch of environment sequences `group` (advantages normalised over the
    /// whole group), on up to `threads` threads.
    pub fn grads(
        &self,
        model: &ActorCritic,
        group: &[usize],
        loss: LossConfig,
        threads: usize,
        device: &Device,
    ) -> GradientsParams {
        let m = (group.len() * self.t_len) as f64;
        let adv: Vec<f64> = (0..self.t_len)
            .flat_map(|t| group.iter().map(move |&e| self.adv[t * self.envs + e]))
            .collect();
        let mean = adv.iter().sum::<f64>() / m;
        let sd = (adv.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m).sqrt();
        let norm = (mean, sd + 1e-8);
        let slices: Vec<&[usize]> = group
            .chunks(group.len().div_ceil(threads.max(1)).max(1))
            .collect();
        if slices.len() == 1 {
            return self.slice_grads(model, group, norm, 1.0, loss, device);
        }
        let results: Vec<GradientsParams> = std::thread::scope(|s| {
            let handles: Vec<_> = slices
                .iter()
                .map(|slice| {
                    // a copy of the parameters: the same ids, but leaves of a graph of its own
                    let copy = model.valid().train();
                    let weight = slice.len() as f64 / group.len() as f64;
                    s.spawn(move || self.slice_grads(&copy, slice, norm, weight, loss, device))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("a minibatch thread panicked"))
                .collect()
        });
        let mut acc = GradientsAccumulator::<ActorCritic>::new();
        for g in results {
            acc.accumulate(model, g);
        }
        acc.grads()
    }

    /// The gradients of `weight` x the mean loss over the sequences `slice`.
    fn slice_grads(
        &self,
        model: &ActorCritic,
        slice: &[usize],
        (adv_mean, adv_sd): (f64, f64),
        weight: f64,
        loss: LossConfig,
        device: &Device,
    ) -> GradientsParams {
        let (envs, t_len, g) = (self.envs, self.t_len, slice.len());
        let h = self.start_states[0].len() / envs;
        let actions_n = self.actions.len() / (envs * t_len);
        let half_ln_2pi = 0.5 * (2.0 * std::f64::consts::PI).ln();
        let pick = |src: &[f32], width: usize| -> Vec<Tensor<2>> {
            (0..t_len)
                .map(|t| {
                    let v: Vec<f32> = slice
                        .iter()
                        .flat_map(|&e| {
                            let i = t * envs + e;
                            src[i * width..(i + 1) * width].iter().copied()
                        })
                        .collect();
                    tensor2(v, [g, width], device)
                })
                .collect()
        };
        let rows = |src: &[f64], f: &dyn Fn(f64) -> f64| -> Vec<f32> {
            (0..t_len)
                .flat_map(|t| slice.iter().map(move |&e| t * envs + e))
                .map(|i| f(src[i]) as f32)
                .collect()
        };
        let init = |k: usize| {
            let v: Vec<f32> = slice
                .iter()
                .flat_map(|&e| self.start_states[k][e * h..(e + 1) * h].iter().copied())
                .collect();
            tensor2(v, [g, h], device)
        };
        let states = States {
            ah: init(0),
            ac: init(1),
            ch: init(2),
            cc: init(3),
        };
        let m = t_len * g;
        let out = model.forward(&pick(&self.obs, OBS), &pick(&self.masks, 1), states);
        // [m, A] of per-step action rows (the sampled ones, the teacher's), in the rows' order
        let action_rows = |src: &[f32]| -> Tensor<2> {
            let v: Vec<f32> = (0..t_len)
                .flat_map(|t| slice.iter().map(move |&e| t * envs + e))
                .flat_map(|i| src[i * actions_n..(i + 1) * actions_n].iter().copied())
                .collect();
            tensor2(v, [m, actions_n], device)
        };
        let actions = action_rows(&self.actions);
        let log_std = model.log_std.val().unsqueeze::<2>();
        let z = (actions - out.mean.clone()) / log_std.clone().exp();
        let logp = (z.powi_scalar(2).mul_scalar(-0.5) - log_std.clone())
            .sum_dim(1)
            .sub_scalar(half_ln_2pi * actions_n as f64);
        let old = tensor2(rows(&self.logp, &|v| v), [m, 1], device);
        let adv = tensor2(
            rows(&self.adv, &|v| (v - adv_mean) / adv_sd),
            [m, 1],
            device,
        );
        let ratio = (logp - old).exp();
        let surrogate = (ratio.clone() * adv.clone())
            .min_pair(ratio.clamp(1.0 - loss.clip, 1.0 + loss.clip) * adv);
        let returns = tensor2(rows(&self.returns, &|v| v), [m, 1], device);
        let value_loss = (returns - out.value).powi_scalar(2).mean();
        let mut total = surrogate.mean().neg() + value_loss.mul_scalar(loss.vf_coef);
        if loss.ent_coef > 0.0 {
            total = total - log_std.sum().mul_scalar(loss.ent_coef);
        }
        if loss.teacher_coef > 0.0 && !self.teacher.is_empty() {
            let imitation = (out.mean - action_rows(&self.teacher))
                .powi_scalar(2)
                .mean();
            total = total + imitation.mul_scalar(loss.teacher_coef);
        }
        GradientsParams::from_grads(total.mul_scalar(weight).backward(), model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_rollout(rng: &mut impl Rng, envs: usize, t_len: usize, h: usize) -> Rollout {
        let n = envs * t_len;
        let mut f = |k: usize, s: f64| {
            (0..k)
                .map(|_| rng.gen_range(-s..s) as f32)
                .collect::<Vec<_>>()
        };
        let obs = f(n * OBS, 1.0);
        let actions = f(n * 9, 1.5);
        let logp = f(n, 1.0).iter().map(|v| f64::from(*v) - 8.0).collect();
        let adv = f(n, 1.0).iter().map(|v| f64::from(*v)).collect();
        let returns = f(n, 1.0).iter().map(|v| f64::from(*v)).collect();
        let start_states = [
            f(envs * h, 0.5),
            f(envs * h, 0.5),
            f(envs * h, 0.5),
            f(envs * h, 0.5),
        ];
        let masks = (0..n).map(|i| if i % 7 == 3 { 0.0 } else { 1.0 }).collect();
        Rollout {
            obs,
            masks,
            actions,
            logp,
            adv,
            returns,
            teacher: f(n * 9, 1.0),
            start_states,
            envs,
            t_len,
        }
    }

    #[test]
    fn gradients_on_two_threads_equal_those_on_one() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let device = Device::default().autodiff();
        let model = ActorCritic::init(&mut rng, 9, 8, &device);
        let ro = random_rollout(&mut rng, 6, 5, 8);
        let loss = LossConfig {
            clip: 0.2,
            vf_coef: 0.5,
            ent_coef: 0.01,
            teacher_coef: 0.5,
        };
        let group = [4, 0, 5, 2, 1];
        let one = ro.grads(&model, &group, loss, 1, &device);
        let two = ro.grads(&model, &group, loss, 2, &device);
        let three = ro.grads(&model, &group, loss, 3, &device);
        let flat = |g: &GradientsParams| {
            let mut v = Vec::new();
            for id in [
                model.actor_lstm.wx.id,
                model.actor_lstm.wh.id,
                model.critic_mlp.w3.id,
            ] {
                v.extend(
                    g.get::<2>(id)
                        .expect("a gradient")
                        .into_data()
                        .try_to_vec::<f32>()
                        .unwrap(),
                );
            }
            v.extend(
                g.get::<1>(model.log_std.id)
                    .expect("a gradient")
                    .into_data()
                    .try_to_vec::<f32>()
                    .unwrap(),
            );
            v
        };
        let (a, b, c) = (flat(&one), flat(&two), flat(&three));
        let scale = a.iter().fold(0f32, |m, x| m.max(x.abs()));
        assert!(scale > 1e-4, "the gradients are not all zero: {scale}");
        for (x, (y, z)) in a.iter().zip(b.iter().zip(&c)) {
            assert!(
                (x - y).abs() <= 1e-5 * scale && (x - z).abs() <= 1e-5 * scale,
                "{x} {y} {z}"
            );
        }
    }
}
