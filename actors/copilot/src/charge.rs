//! The charge field (SPEC 8): a policy's actions become charges on the candidate goals, and the charges
//! pull the cursor. `c_i = (a_i + 1) / 2`, optionally `softmax(c / T)` (the authors' code), then
//! `F_i = K q c_i / (|t_i - p|^2 + eps)` and `v_CP = sum_i F_i (t_i - p)`.

use crate::candidates::Vec2;
use serde::{Deserialize, Serialize};

/// The field's constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChargeConfig {
    /// K.
    pub k: f64,
    /// q.
    pub q: f64,
    /// eps in the denominator (a.u.^2).
    pub eps: f64,
    /// Softmax temperature applied to the charges (`None`: the raw charges, as the paper's text).
    pub softmax_temperature: Option<f64>,
}

impl Default for ChargeConfig {
    fn default() -> Self {
        ChargeConfig {
            k: 1.0,
            q: 1.0,
            eps: 0.01,
            softmax_temperature: Some(0.2),
        }
    }
}

impl ChargeConfig {
    /// The charges of `actions` (each clamped to [-1, 1]; a non-finite action counts as -1, no pull).
    pub fn charges(&self, actions: &[f64]) -> Vec<f64> {
        let c: Vec<f64> = actions
            .iter()
            .map(|a| {
                let a = if a.is_finite() {
                    a.clamp(-1.0, 1.0)
                } else {
                    -1.0
                };
                (a + 1.0) / 2.0
            })
            .collect();
        match self.softmax_temperature {
            Some(t) if t > 0.0 && !c.is_empty() => {
                let max = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let e: Vec<f64> = c.iter().map(|v| ((v - max) / t).exp()).collect();
                let sum: f64 = e.iter().sum();
                e.iter().map(|v| v / sum).collect()
            }
            _ => c,
        }
    }

    /// The copilot velocity `v_CP` at `cursor` from `charges` on `goals` (a.u./s).
    pub fn velocity(&self, charges: &[f64], goals: &[Vec2], cursor: Vec2) -> Vec2 {
        let mut v = [0.0, 0.0];
        for (c, g) in charges.iter().zip(goals) {
            let d = [g[0] - cursor[0], g[1] - cursor[1]];
            let f = self.k * self.q * c / (d[0] * d[0] + d[1] * d[1] + self.eps);
            v[0] += f * d[0];
            v[1] += f * d[1];
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::candidates::center_out;

    #[test]
    fn raw_charges_follow_the_actions() {
        let cfg = ChargeConfig {
            softmax_temperature: None,
            ..ChargeConfig::default()
        };
        assert_eq!(
            cfg.charges(&[-1.0, 0.0, 1.0, 7.0, f64::NAN]),
            vec![0.0, 0.5, 1.0, 1.0, 0.0]
        );
    }

    #[test]
    fn softmax_charges_sum_to_one_and_sharpen() {
        let c = ChargeConfig::default().charges(&[1.0, 0.0, -1.0]);
        assert!((c.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // (1 - 0.5) / 0.2 = 2.5 in the exponent between the first two
        assert!((c[0] / c[1] - 2.5f64.exp()).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn one_charged_goal_pulls_straight_at_it_with_the_field_s_strength() {
        let cfg = ChargeConfig {
            softmax_temperature: None,
            ..ChargeConfig::default()
        };
        let goals = center_out(0.8);
        let mut actions = vec![-1.0; 9];
        actions[8] = 1.0; // (0.8, 0)
        let v = cfg.velocity(&cfg.charges(&actions), &goals, [0.2, 0.0]);
        // F = 1 / (0.36 + 0.01), times d = 0.6
        assert!(
            (v[0] - 0.6 / 0.37).abs() < 1e-12 && v[1].abs() < 1e-12,
            "{v:?}"
        );
    }

    #[test]
    fn equal_charges_cancel_at_the_centre() {
        let cfg = ChargeConfig::default();
        let goals = center_out(0.8);
        let v = cfg.velocity(&cfg.charges(&[0.3; 9]), &goals, [0.0, 0.0]);
        assert!(v[0].abs() < 1e-12 && v[1].abs() < 1e-12, "{v:?}");
    }
}
