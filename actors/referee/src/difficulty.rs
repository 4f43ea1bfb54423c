//! The target-size rule between center-out blocks (SPEC 6): 7 -> 4.7 -> 3.5 -> 2.9 cm when the
//! participant exceeds 10 targets per minute at over 90 % success.

use crate::metrics::BlockMetrics;
use serde::{Deserialize, Serialize};

/// When and to what the targets shrink.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DifficultyRule {
    /// Target diameters from easiest to hardest (a.u.; 0.6 a.u. = 7 cm).
    pub diameters: Vec<f64>,
    /// Hit rate to exceed (acquired radial targets per minute).
    pub min_hit_rate_per_min: f64,
    /// Success to exceed (%).
    pub min_success_pct: f64,
}

impl Default for DifficultyRule {
    fn default() -> Self {
        DifficultyRule {
            diameters: vec![0.6, 0.4, 0.3, 0.25],
            min_hit_rate_per_min: 10.0,
            min_success_pct: 90.0,
        }
    }
}

impl DifficultyRule {
    /// The level after a block at `level` with `metrics`: one step harder when both thresholds are
    /// exceeded, never past the last.
    pub fn next_level(&self, level: usize, metrics: &BlockMetrics) -> usize {
        let passed = metrics.hit_rate_per_min > self.min_hit_rate_per_min
            && metrics.success_pct > self.min_success_pct;
        if passed {
            (level + 1).min(self.diameters.len().saturating_sub(1))
        } else {
            level
        }
    }

    /// Diameter of `level` (a.u.), clamped to the hardest.
    pub fn diameter(&self, level: usize) -> f64 {
        self.diameters[level.min(self.diameters.len() - 1)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_shrink_only_past_both_thresholds() {
        let rule = DifficultyRule::default();
        let mut m = BlockMetrics::empty("center_out");
        m.hit_rate_per_min = 12.0;
        m.success_pct = 95.0;
        assert_eq!(rule.next_level(0, &m), 1);
        assert_eq!(rule.next_level(3, &m), 3, "never past 2.9 cm");
        m.success_pct = 90.0;
        assert_eq!(rule.next_level(1, &m), 1, "over 90 %, not at it");
        m.success_pct = 100.0;
        m.hit_rate_per_min = 9.9;
        assert_eq!(rule.next_level(1, &m), 1);
        assert!((rule.diameter(1) * crate::config::CM_PER_AU - 4.67).abs() < 0.01);
    }
}
