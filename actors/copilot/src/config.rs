//! The copilot actor's configuration: which copilot, its goals, the field and the blend (SPEC 8's
//! choices, all here).

use std::path::PathBuf;

use aibmi_proto::Clock;
use serde::{Deserialize, Serialize};

use crate::assist::Assist;
use crate::bayes::{BayesConfig, BayesCopilot};
use crate::blend::Blend;
use crate::candidates::center_out;
use crate::charge::ChargeConfig;
use crate::copilot::{Copilot, CopilotError};
use crate::policy::OnnxPolicy;

/// Which copilot runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CopilotChoice {
    /// None: the decoded velocity moves the cursor unchanged.
    #[default]
    None,
    /// A recurrent policy from an ONNX file that meets the contract of [`crate::policy`].
    Onnx {
        /// The model file.
        path: PathBuf,
    },
    /// Bayesian goal inference ([`crate::bayes`]).
    Bayes(BayesConfig),
}

/// The copilot actor's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CopilotConfig {
    /// The copilot.
    pub copilot: CopilotChoice,
    /// Radius of the center-out candidates (a.u.): the 8 radial targets and the centre.
    pub radius: f64,
    /// The charge field.
    pub charge: ChargeConfig,
    /// The blend.
    pub blend: Blend,
    /// Closed-loop tick (s), when restated: the copilot ticks on the session clock, and a value that
    /// differs from it is refused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tick_s: Option<f64>,
    /// Lock-step: a decoder output is handled only once the referee answered the previous one, so each
    /// tick sees the trial boundaries exactly (simulation). Off for live sessions.
    pub lockstep: bool,
}

impl Default for CopilotConfig {
    fn default() -> Self {
        CopilotConfig {
            copilot: CopilotChoice::None,
            radius: 0.7,
            charge: ChargeConfig::default(),
            blend: Blend::default(),
            tick_s: None,
            lockstep: false,
        }
    }
}

impl CopilotConfig {
    /// The copilot itself (`None` for [`CopilotChoice::None`]).
    pub fn copilot(&self) -> Result<Option<Box<dyn Copilot>>, CopilotError> {
        Ok(match &self.copilot {
            CopilotChoice::None => None,
            CopilotChoice::Onnx { path } => {
                let name = path
                    .file_stem()
                    .map_or("onnx".into(), |s| s.to_string_lossy().to_string());
                Some(Box::new(OnnxPolicy::load(path, &name)?))
            }
            CopilotChoice::Bayes(cfg) => Some(Box::new(BayesCopilot::new(
                cfg.clone(),
                center_out(self.radius),
            ))),
        })
    }

    /// The whole tick path on `clock`'s tick: copilot, goals, field and blend.
    pub fn build(&self, clock: &Clock) -> Result<Assist, CopilotError> {
        Assist::new(
            self.copilot()?,
            center_out(self.radius),
            self.charge.clone(),
            self.blend.clone(),
            clock.tick_s(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configs_read_from_toml_with_defaults() {
        let c: CopilotConfig = toml_like(
            r#"{"copilot": {"kind": "bayes", "sigma": 0.4}, "blend": {"form": "per_tick", "kf_step": 0.03, "cp_step": 0.015}}"#,
        );
        assert_eq!(
            c.copilot,
            CopilotChoice::Bayes(BayesConfig {
                sigma: 0.4,
                ..BayesConfig::default()
            })
        );
        assert_eq!(c.radius, 0.7);
        assert_eq!(c.build(&Clock::default()).unwrap().name(), "bayes");
        let told: CopilotConfig = toml_like(
            r#"{"copilot": {"kind": "bayes", "prior": {"kind": "center_out_and_back", "weight": 40.0, "start_radius": 0.1}}}"#,
        );
        assert_eq!(
            told.copilot,
            CopilotChoice::Bayes(BayesConfig {
                prior: crate::bayes::Prior::center_out_and_back(),
                ..BayesConfig::default()
            })
        );
        let missing: CopilotConfig =
            toml_like(r#"{"copilot": {"kind": "onnx", "path": "/nonexistent.onnx"}}"#);
        let e = missing.build(&Clock::default()).unwrap_err().to_string();
        assert!(e.contains("/nonexistent.onnx"), "{e}");
    }

    fn toml_like(json: &str) -> CopilotConfig {
        serde_json::from_str(json).unwrap()
    }
}
