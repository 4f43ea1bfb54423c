//! The z law (SPEC 6): the end effector's height follows the distance to the closest eligible block or
//! cross, `z = z0 + span * min(gain (d - reach), 1)`, so it descends only where there is something to
//! pick or a place to put it, and flies high elsewhere.

use serde::{Deserialize, Serialize};

use crate::Vec2;

/// The law's constants (SPEC 6: z0 = -0.03 m, span 0.11 m, gain 5 /m, reach 0.0254 m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZLaw {
    /// Height at `d = reach` (m).
    pub z0: f64,
    /// Rise from there to the travel height (m).
    pub span: f64,
    /// Rise per metre of distance beyond `reach` (1/m, as a fraction of `span`).
    pub gain: f64,
    /// The distance where the height is `z0` (m).
    pub reach: f64,
}

impl Default for ZLaw {
    fn default() -> Self {
        ZLaw {
            z0: -0.03,
            span: 0.11,
            gain: 5.0,
            reach: 0.0254,
        }
    }
}

impl ZLaw {
    /// The height at distance `d` (m) from the closest eligible object.
    pub fn z_at_distance(&self, d: f64) -> f64 {
        let d = if d.is_finite() {
            d.max(0.0)
        } else {
            f64::INFINITY
        };
        self.z0 + self.span * (self.gain * (d - self.reach)).min(1.0)
    }

    /// The travel height (no object near).
    pub fn z_max(&self) -> f64 {
        self.z0 + self.span
    }

    /// The lowest height the law gives (on top of an object).
    pub fn z_min(&self) -> f64 {
        self.z_at_distance(0.0)
    }

    /// The height at `p` given the eligible objects' positions (none: the travel height).
    pub fn z_at(&self, p: Vec2, objects: &[Vec2]) -> f64 {
        let d = objects
            .iter()
            .map(|o| (o[0] - p[0]).hypot(o[1] - p[1]))
            .fold(f64::INFINITY, f64::min);
        self.z_at_distance(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_law_descends_near_objects_and_is_bounded() {
        let z = ZLaw::default();
        assert!((z.z_at_distance(0.0254) + 0.03).abs() < 1e-12);
        assert!((z.z_at_distance(0.2254) - 0.08).abs() < 1e-12);
        assert!((z.z_at_distance(5.0) - 0.08).abs() < 1e-12);
        assert!((z.z_min() - (-0.03 - 0.11 * 5.0 * 0.0254)).abs() < 1e-12);
        assert_eq!(z.z_at([0.5, 0.0], &[]), z.z_max());
        assert_eq!(z.z_at_distance(f64::NAN), z.z_max());
        let near = z.z_at([0.5, 0.0], &[[0.9, 0.0], [0.55, 0.0]]);
        assert!((near - z.z_at_distance(0.05)).abs() < 1e-12);
    }
}
