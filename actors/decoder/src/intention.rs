//! The intended state for adaptation (SPEC section 5): ReFIT-like, from cursor and target, for four
//! discrete actions.

use nalgebra::DVector;

use crate::config::{CldaConfig, SnapRule};
use crate::state::{Action, CONSTANT, DOWN, LEFT, RIGHT, STATE_DIM, UP};

/// One weighted sample of intended state for the sufficient statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct IntentSample {
    /// The state x (positions 0, constant 1).
    pub state: DVector<f64>,
    /// Its weight.
    pub weight: f64,
}

fn sample(velocity: [(usize, f64); 2], weight: f64) -> IntentSample {
    let mut state = DVector::zeros(STATE_DIM);
    state[CONSTANT] = 1.0;
    for (i, v) in velocity {
        state[i] += v;
    }
    IntentSample { state, weight }
}

/// The decorrelated task's intention: the prompted action's one-hot, whatever the target.
pub fn prompted(action: Action) -> Vec<IntentSample> {
    vec![sample([(action.state_index(), 1.0), (CONSTANT, 0.0)], 1.0)]
}

/// The intention from cursor `c` to target `t`: snapped to one action within the snap cone, otherwise the
/// rectified unit-L1 direction, times eta = min(|d|_1 / eta_distance, 1); split into two weighted one-hot
/// samples when two entries are non-zero and `split` is on.
pub fn toward_target(c: [f64; 2], t: [f64; 2], cfg: &CldaConfig) -> Vec<IntentSample> {
    let d = [t[0] - c[0], t[1] - c[1]];
    let l1 = d[0].abs() + d[1].abs();
    if l1 == 0.0 || !l1.is_finite() {
        return vec![sample([(CONSTANT, 0.0), (CONSTANT, 0.0)], 1.0)];
    }
    let eta = (l1 / cfg.eta_distance).min(1.0);
    let u = [d[0] / l1, d[1] / l1];
    let half = cfg.snap_deg.to_radians();
    let (horizontal, vertical) = match cfg.snap {
        SnapRule::Angle => {
            let tan = half.tan();
            (
                d[1].abs() <= tan * d[0].abs(),
                d[0].abs() <= tan * d[1].abs(),
            )
        }
        SnapRule::L1Components => (
            u[0].abs() >= half.cos() && u[1].abs() <= half.sin(),
            u[1].abs() >= half.cos() && u[0].abs() <= half.sin(),
        ),
    };
    let x_index = if u[0] >= 0.0 { RIGHT } else { LEFT };
    let y_index = if u[1] >= 0.0 { UP } else { DOWN };
    if horizontal {
        return vec![sample([(x_index, eta), (CONSTANT, 0.0)], 1.0)];
    }
    if vertical {
        return vec![sample([(y_index, eta), (CONSTANT, 0.0)], 1.0)];
    }
    let (wx, wy) = (eta * u[0].abs(), eta * u[1].abs());
    if cfg.split && wx > 0.0 && wy > 0.0 {
        vec![
            sample([(x_index, 1.0), (CONSTANT, 0.0)], wx),
            sample([(y_index, 1.0), (CONSTANT, 0.0)], wy),
        ]
    } else {
        vec![sample([(x_index, wx), (y_index, wy)], 1.0)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_example_splits_into_point_three_right_and_point_seven_up() {
        let cfg = CldaConfig::default();
        let s = toward_target([0.0, 0.0], [0.15, 0.35], &cfg);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].state.as_slice(), &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        assert!((s[0].weight - 0.3).abs() < 1e-12, "{}", s[0].weight);
        assert_eq!(s[1].state.as_slice(), &[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0]);
        assert!((s[1].weight - 0.7).abs() < 1e-12, "{}", s[1].weight);
        let joint = toward_target(
            [0.0, 0.0],
            [0.15, 0.35],
            &CldaConfig {
                split: false,
                ..cfg
            },
        );
        assert_eq!(joint.len(), 1);
        assert!((joint[0].state[RIGHT] - 0.3).abs() < 1e-12);
        assert!((joint[0].state[UP] - 0.7).abs() < 1e-12);
        assert_eq!(joint[0].weight, 1.0);
    }

    #[test]
    fn near_axis_snaps_and_close_targets_slow_down() {
        let cfg = CldaConfig::default();
        // 20 degrees below the left axis, 0.1 away in L1: snaps to left with eta 0.5.
        let a = 200f64.to_radians();
        let r = 0.1 / (a.cos().abs() + a.sin().abs());
        let s = toward_target([0.3, 0.3], [0.3 + r * a.cos(), 0.3 + r * a.sin()], &cfg);
        assert_eq!(s.len(), 1);
        assert!((s[0].state[LEFT] - 0.5).abs() < 1e-12);
        assert_eq!(s[0].state[DOWN], 0.0);
        // The paper's rule does not snap at 20 degrees.
        let paper = CldaConfig {
            snap: SnapRule::L1Components,
            ..cfg.clone()
        };
        let s = toward_target([0.3, 0.3], [0.3 + r * a.cos(), 0.3 + r * a.sin()], &paper);
        assert_eq!(s.len(), 2);
        // On target: only the constant.
        let s = toward_target([0.1, 0.1], [0.1, 0.1], &cfg);
        assert_eq!(s[0].state.as_slice(), &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    }
}
