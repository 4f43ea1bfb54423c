//! Configuration of the Kalman filter and its adaptation (SPEC sections 4 and 5), every default SPEC's.

use serde::{Deserialize, Serialize};

/// Where the velocity process noise `w` comes from (SPEC 4: the paper and the authors' code differ).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ProcessNoise {
    /// The authors' code: w = 1.
    #[default]
    One,
    /// The paper: w = the CNN's training MSE averaged over its outputs.
    TrainingMse,
}

/// How a direction to the target snaps to one action (SPEC 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SnapRule {
    /// The authors' code: within 22.5 degrees of right, left, up or down.
    #[default]
    Angle,
    /// The paper's text: L1-normalised components against cos 22.5 / sin 22.5 (a narrower cone).
    L1Components,
}

/// The Kalman filter's constants (SPEC section 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KfConfig {
    /// Tick length (s).
    pub dt: f64,
    /// Position gain g: p += g dt (v+ - v-).
    pub gain: f64,
    /// Velocity decay per second; the per-tick diagonal is `velocity_decay_per_s ^ dt`.
    pub velocity_decay_per_s: f64,
    /// Source of the velocity process noise.
    pub process_noise: ProcessNoise,
    /// Upper bound of the velocity part's L1 norm after each update.
    pub max_l1: f64,
    /// Riccati iterations used to reach the seed filter's steady-state gain.
    pub seed_riccati_iterations: usize,
}

impl Default for KfConfig {
    fn default() -> Self {
        KfConfig {
            dt: 0.05,
            gain: 0.5,
            velocity_decay_per_s: 0.825f64.powi(5),
            process_noise: ProcessNoise::One,
            max_l1: 1.0,
            seed_riccati_iterations: 2000,
        }
    }
}

/// Online adaptation constants (SPEC section 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CldaConfig {
    /// Half-life of the sufficient statistics (s); `None` means infinite (lambda = 1), written `inf` in
    /// TOML.
    #[serde(with = "infinite_is_none")]
    pub half_life_s: Option<f64>,
    /// Statistics start this long into each trial (s).
    pub adapt_after_s: f64,
    /// |d|_1 at which the intended speed saturates (a.u.).
    pub eta_distance: f64,
    /// Split an oblique intention into two weighted one-hot samples (the default) or keep one scaled sample.
    pub split: bool,
    /// The snap-to-axis rule.
    pub snap: SnapRule,
    /// Snap half-angle (degrees).
    pub snap_deg: f64,
}

impl Default for CldaConfig {
    fn default() -> Self {
        CldaConfig {
            half_life_s: Some(2000.0),
            adapt_after_s: 1.0,
            eta_distance: 0.2,
            split: true,
            snap: SnapRule::Angle,
            snap_deg: 22.5,
        }
    }
}

/// An optional duration whose absence means "forever": `None` is written as `inf` and read back from it,
/// so that a configuration survives a trip through a file.
mod infinite_is_none {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(v.unwrap_or(f64::INFINITY))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        let v = f64::deserialize(d)?;
        Ok((!v.is_infinite()).then_some(v))
    }
}

impl CldaConfig {
    /// The forgetting factor per tick of `dt` seconds: exp(ln 0.5 / (half_life / dt)), 1 if infinite.
    pub fn lambda(&self, dt: f64) -> f64 {
        match self.half_life_s {
            Some(h) if h.is_finite() && h > 0.0 => (0.5f64.ln() / (h / dt)).exp(),
            _ => 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_infinite_half_life_survives_a_file() {
        for half_life_s in [None, Some(2000.0)] {
            let c = CldaConfig {
                half_life_s,
                ..CldaConfig::default()
            };
            let text = toml::to_string(&c).unwrap();
            assert_eq!(toml::from_str::<CldaConfig>(&text).unwrap(), c, "{text}");
        }
        let c: CldaConfig = toml::from_str("half_life_s = inf").unwrap();
        assert_eq!(c.lambda(0.05), 1.0);
    }
}
