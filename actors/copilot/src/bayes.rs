//! A copilot that needs no training: Bayesian goal inference over the candidate goals.
//!
//! The likelihood is the surrogate user's (SPEC 8): toward goal `g` the user means `u_g = v_ref x unit(g -
//! p)` (ramping to zero within `near` of the goal, where a user holds still), seen through isotropic
//! Gaussian noise of `sigma` per axis. So one tick's evidence for `g` is `(v . u_g - |u_g|^2 / 2) / sigma^2`
//! (the terms common to all goals dropped), bounded below by `max_evidence` under the best goal (a lapse:
//! one wild tick, such as a direction switch, cannot rule a goal out). The log-posterior forgets at
//! `memory` per tick, so that it follows a user who changes their mind. The actions are `2 P(g) - 1`, so
//! the charges of the field are the posterior.
//!
//! The prior is uniform unless the copilot is told the task's order ([`Prior::CenterOutAndBack`]): then a
//! trial that starts on the centre goes to one of the other candidates, and any other trial goes back to
//! the centre. That is what a policy trained on center-out-and-back learns from where its trials start.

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
    /// What the copilot knows before a trial's first decoded velocity.
    pub prior: Prior,
}

/// The prior over the candidates at a trial's start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Prior {
    /// Every candidate alike.
    #[default]
    Uniform,
    /// Center-out-and-back (SPEC 6): a trial starting within `start_radius` of the centre (the
    /// candidate nearest the origin) goes to another candidate, any other trial to the centre; the rule
    /// weighs `weight` nats for the goals it names against the others. It does not forget.
    CenterOutAndBack {
        /// Log-odds the rule gives its goals (nats).
        weight: f64,
        /// A trial starting this close to the centre is an outward one (a.u.).
        start_radius: f64,
    },
}

impl Prior {
    /// The task-order prior with its default weight and start radius. The weight, 40 nats, is the most
    /// evidence the default inference can hold against a goal (2 nats a tick kept at 0.95: 2 / 0.05),
    /// so the rule is never overridden, as center-out-and-back never breaks it; tuned on a participant
    /// the acceptance figures do not use (README). The start radius, 0.1 a.u., is a 2.3 cm target's: a
    /// centre trial that timed out restarts the cursor at the centre.
    pub fn center_out_and_back() -> Prior {
        Prior::CenterOutAndBack {
            weight: 40.0,
            start_radius: 0.1,
        }
    }

    /// The log-prior over `goals` for a trial starting at `start`.
    pub fn log_prior(&self, goals: &[Vec2], start: Vec2) -> Vec<f64> {
        match *self {
            Prior::Uniform => vec![0.0; goals.len()],
            Prior::CenterOutAndBack {
                weight,
                start_radius,
            } => {
                let Some(centre) = (0..goals.len()).min_by(|&a, &b| {
                    goals[a][0]
                        .hypot(goals[a][1])
                        .total_cmp(&goals[b][0].hypot(goals[b][1]))
                }) else {
                    return Vec::new();
                };
                let g = goals[centre];
                let outward = (start[0] - g[0]).hypot(start[1] - g[1]) <= start_radius;
                (0..goals.len())
                    .map(|i| {
                        if (i == centre) != outward {
                            weight
                        } else {
                            0.0
                        }
                    })
                    .collect()
            }
        }
    }
}

impl Default for BayesConfig {
    fn default() -> Self {
        BayesConfig {
            v_ref: 0.5,
            sigma: 0.25,
            near: 0.1,
            memory: 0.95,
            max_evidence: 2.0,
            prior: Prior::Uniform,
        }
    }
}

/// The Bayesian copilot.
#[derive(Debug, Clone)]
pub struct BayesCopilot {
    cfg: BayesConfig,
    goals: Vec<Vec2>,
    log_post: Vec<f64>,
    /// The trial's prior, set from its first observation (none before it).
    log_prior: Option<Vec<f64>>,
}

impl BayesCopilot {
    /// Inference over `goals` with `cfg`.
    pub fn new(cfg: BayesConfig, goals: Vec<Vec2>) -> BayesCopilot {
        let n = goals.len();
        BayesCopilot {
            cfg,
            goals,
            log_post: vec![0.0; n],
            log_prior: None,
        }
    }

    /// The posterior over the goals.
    pub fn posterior(&self) -> Vec<f64> {
        let log: Vec<f64> = match &self.log_prior {
            Some(prior) => self
                .log_post
                .iter()
                .zip(prior)
                .map(|(l, p)| l + p)
                .collect(),
            None => self.log_post.clone(),
        };
        let max = log.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = log.iter().map(|l| (l - max).exp()).collect();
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
        self.log_prior = None;
    }

    fn act(&mut self, obs: Observation) -> Result<Vec<f64>, CopilotError> {
        if !obs.cursor.iter().chain(&obs.decoded).all(|v| v.is_finite()) {
            return Err(CopilotError::Output(format!(
                "non-finite observation {obs:?}"
            )));
        }
        if self.log_prior.is_none() {
            self.log_prior = Some(self.cfg.prior.log_prior(&self.goals, obs.cursor));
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
    fn told_the_task_order_a_trial_from_the_centre_goes_out_and_any_other_comes_back() {
        let goals = center_out(0.7);
        let centre = goals
            .iter()
            .position(|g| g[0] == 0.0 && g[1] == 0.0)
            .unwrap();
        let cfg = BayesConfig {
            prior: Prior::center_out_and_back(),
            ..BayesConfig::default()
        };
        let mut b = BayesCopilot::new(cfg, goals.clone());
        let still = |cursor| Observation {
            cursor,
            decoded: [0.0, 0.0],
        };
        // from anywhere but the centre (a radial trial that timed out) the goal is the centre
        b.act(still([0.3, -0.4])).unwrap();
        let post = b.posterior();
        assert_eq!(argmax(&post), centre, "{post:?}");
        assert!(post[centre] > 0.9, "{post:?}");
        // from the centre: an outward trial. Holding still there favours the centre by at most 2
        // nats a tick, the rule weighs 40 against it
        b.reset();
        b.act(still([0.03, -0.02])).unwrap();
        let post = b.posterior();
        let radial = post[(centre + 1) % 9];
        assert!(post[centre] < radial * 1e-6, "{post:?}");
        // the prior comes from the trial's first tick only: later ones elsewhere do not make it a
        // trial back to the centre
        b.act(still([0.3, -0.4])).unwrap();
        assert!(b.posterior()[centre] < 0.05, "{:?}", b.posterior());
        // the uniform prior (the default) knows nothing of where a trial starts
        let mut u = BayesCopilot::new(BayesConfig::default(), goals.clone());
        u.act(still([0.3, -0.4])).unwrap();
        assert!(u.posterior()[centre] < 0.2, "{:?}", u.posterior());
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
