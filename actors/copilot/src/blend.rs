//! How the decoded and the copilot velocity combine into the velocity that moves the cursor (SPEC 8).
//! Both forms give a velocity in a.u./s, which the referee applies for one tick.

use crate::candidates::Vec2;
use serde::{Deserialize, Serialize};

/// The blend.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "snake_case", deny_unknown_fields)]
pub enum Blend {
    /// The paper: `v = alpha_kf v_KF + alpha_cp v_CP`.
    Alpha {
        /// Weight of the decoded velocity.
        kf: f64,
        /// Weight of the copilot velocity.
        cp: f64,
    },
    /// The authors' deployed task: per tick the cursor moves `kf_step` a.u. along the decoded direction
    /// plus `cp_step` x v_CP.
    PerTick {
        /// a.u. per tick along the unit decoded direction.
        kf_step: f64,
        /// Factor of v_CP per tick.
        cp_step: f64,
    },
}

impl Default for Blend {
    fn default() -> Self {
        Blend::Alpha { kf: 0.6, cp: 0.3 }
    }
}

impl Blend {
    /// The blended velocity (a.u./s) for a tick of `dt` seconds.
    pub fn apply(&self, decoded: Vec2, copilot: Vec2, dt: f64) -> Vec2 {
        match *self {
            Blend::Alpha { kf, cp } => [
                kf * decoded[0] + cp * copilot[0],
                kf * decoded[1] + cp * copilot[1],
            ],
            Blend::PerTick { kf_step, cp_step } => {
                let n = decoded[0].hypot(decoded[1]);
                let dir = if n > 1e-9 {
                    [decoded[0] / n, decoded[1] / n]
                } else {
                    [0.0, 0.0]
                };
                let dt = dt.max(1e-9);
                [
                    (kf_step * dir[0] + cp_step * copilot[0]) / dt,
                    (kf_step * dir[1] + cp_step * copilot[1]) / dt,
                ]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpha_blend_weighs_both() {
        let v = Blend::default().apply([1.0, -2.0], [0.5, 1.0], 0.05);
        assert!(
            (v[0] - 0.75).abs() < 1e-12 && (v[1] + 0.9).abs() < 1e-12,
            "{v:?}"
        );
    }

    #[test]
    fn per_tick_blend_uses_the_decoded_direction_only() {
        let b = Blend::PerTick {
            kf_step: 0.03,
            cp_step: 0.015,
        };
        let slow = b.apply([0.0, 0.1], [0.0, 0.0], 0.05);
        let fast = b.apply([0.0, 9.0], [0.0, 0.0], 0.05);
        assert_eq!(slow, fast);
        assert!((slow[1] - 0.6).abs() < 1e-12, "{slow:?}"); // 0.03 a.u. per 50 ms
        let v = b.apply([0.0, 0.0], [2.0, 0.0], 0.05);
        assert!((v[0] - 0.6).abs() < 1e-12 && v[1] == 0.0, "{v:?}");
    }
}
