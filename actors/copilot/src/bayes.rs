//! A copilot that needs no training: Bayesian goal inference over the candidate goals.
//!
//! The likelihood is the surrogate user's (SPEC 8): toward goal `g` the user means `u_g = v_ref x unit(g -
//! p)` (ramping to zero within `near` of the goal, where a user holds still), seen through isotropic
//! Gaussian noise of `sigma` per axis. So one tick's evidence for `g` is `(v . u_g - |u_g|^2 / 2) / sigma^2`
//! (the terms common to all goals dropped), bounded below by `max_evidence` under the best goal (a lapse:
//! one wild tick, such as a direction switch, cannot rule a goal out). The log-posterior forgets at
//! `memory` per tick, so that it follows a user who changes their mind. The actions are `2 P(g) - 1`, so
//! the charges of the field are the posterior.

use crate::candidates::Vec2;
use crate::copilot::{Copilot, CopilotError, Observation};
use serde::{Deserialize, Serialize};

/// The inference's constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BayesConfig {
    /// Speed the user means toward the goal (a.u./s).
    pub v_ref: f64,
    /// Noise of the decoded velocity per axis (a.u./s).
    pub sigma: f64,
    /// Within this distance of a goal the user means to hold still (a.u.).
    pub near: f64,
    /// Fraction of the log-posterior kept from one tick to the next.
    pub memory: f64,
    /// Largest evidence against a goal in one tick, relative to the best goal (nats).
    pub max_evidence: f64,
}

impl Default for BayesConfig {
    fn default() -> Self {
        BayesConfig {
            v_ref: 0.5,
            sigma: 0.25,
            near: 0.1,
            memory: 0.95,
            max_evidence: 2.0,
        }
    }
}

/// The Bayesian copilot.
#[derive(Debug, Clone)]
pub struct BayesCopilot {
    cfg: BayesConfig,
    goals: Vec<Vec2>,
    log_post: Vec<f64>,
}

impl BayesCopilot {
    /// Inference over `goals` with `cfg`.
    pub fn new(cfg: BayesConfig, goals: Vec<Vec2>) -> BayesCopilot {
        let n = goals.len();
        BayesCopilot {
            cfg,
            goals,
            log_post: vec![0.0; n],
        }
    }

    /// The posterior over the goals.
    pub fn posterior(&self) -> Vec<f64> {
        let max = self
            .log_post
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = self.log_post.iter().map(|l| (l - max).exp()).collect();
        let sum: f64 = e.iter().sum();
        e.iter().map(|v| v / sum).collect()
    }

    fn evidence(&self, obs: Observation) -> Vec<f64> {
        let c = &self.cfg;
        let s2 = (c.sigma * c.sigma).max(1e-12);
        let v = obs.decoded;
        let raw: Vec<f64> = self
            .goals
            .iter()
            .map(|g| {
                let d = [g[0] - obs.cursor[0], g[1] - obs.cursor[1]];
                let dist = d[0].hypot(d[1]);
                let speed = c.v_ref * (dist / c.near.max(1e-9)).min(1.0);
                let u = if dist > 1e-12 {
                    [speed * d[0] / dist, speed * d[1] / dist]
                } else {
                    [0.0, 0.0]
                };
                (v[0] * u[0] + v[1] * u[1] - 0.5 * (u[0] * u[0] + u[1] * u[1])) / s2
            })
            .collect();
        let best = raw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        raw.iter()
            .map(|e| (e - best).max(-c.max_evidence))
            .collect()
    }
}

impl Copilot for BayesCopilot {
    fn name(&self) -> String {
        "bayes".into()
    }

    fn n_actions(&self) -> usize {
        self.goals.len()
    }

    fn reset(&mut self) {
        self.log_post.iter_mut().for_each(|l| *l = 0.0);
    }

    fn act(&mut self, obs: Observation) -> Result<Vec<f64>, CopilotError> {
        if !obs.cursor.iter().chain(&obs.decoded).all(|v| v.is_finite()) {
            return Err(CopilotError::Output(format!(
                "non-finite observation {obs:?}"
            )));
        }
        let ev = self.evidence(obs);
        for (l, e) in self.log_post.iter_mut().zip(ev) {
            *l = self.cfg.memory * *l + e;
        }
        Ok(self.posterior().iter().map(|p| 2.0 * p - 1.0).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::candidates::center_out;

    fn argmax(v: &[f64]) -> usize {
        (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap()
    }

    #[test]
    fn moving_toward_a_goal_makes_it_the_most_probable_and_reset_forgets() {
        let goals = center_out(0.8);
        let mut b = BayesCopilot::new(BayesConfig::default(), goals.clone());
        let target = goals[7]; // (s, s)
        let mut p = [0.0, 0.0];
        for _ in 0..10 {
            let d = [target[0] - p[0], target[1] - p[1]];
            let n = d[0].hypot(d[1]);
            let v = [0.5 * d[0] / n, 0.5 * d[1] / n];
            let a = b
                .act(Observation {
                    cursor: p,
                    decoded: v,
                })
                .unwrap();
            assert!(a.iter().all(|x| (-1.0..=1.0).contains(x)));
            p = [p[0] + 0.025 * v[0], p[1] + 0.025 * v[1]];
        }
        let post = b.posterior();
        assert_eq!(argmax(&post), 7, "{post:?}");
        assert!(post[7] > 0.5, "{post:?}");
        b.reset();
        assert!(b.posterior().iter().all(|p| (p - 1.0 / 9.0).abs() < 1e-12));
    }

    #[test]
    fn holding_still_favours_the_goal_under_the_cursor() {
        let goals = center_out(0.8);
        let mut b = BayesCopilot::new(BayesConfig::default(), goals.clone());
        for _ in 0..10 {
            b.act(Observation {
                cursor: goals[5],
                decoded: [0.0, 0.0],
            })
            .unwrap();
        }
        assert_eq!(argmax(&b.posterior()), 5);
    }

    #[test]
    fn one_wild_tick_cannot_rule_out_the_goal() {
        let goals = center_out(0.8);
        let mut b = BayesCopilot::new(BayesConfig::default(), goals.clone());
        // a fast tick straight away from goal 8 (0.8, 0)
        b.act(Observation {
            cursor: [0.0, 0.0],
            decoded: [-5.0, 0.0],
        })
        .unwrap();
        let post = b.posterior();
        assert!(post[8] / post[0] >= (-2.0f64).exp() - 1e-12, "{post:?}");
        assert!(
            b.act(Observation {
                cursor: [f64::NAN, 0.0],
                decoded: [0.0; 2]
            })
            .is_err()
        );
    }
}
