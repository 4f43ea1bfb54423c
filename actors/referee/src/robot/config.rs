//! The robot tasks' settings (SPEC 6).

use serde::{Deserialize, Serialize};

use super::view::ViewConfig;

/// What starts a pick or place.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RobotCopilot {
    /// Hover: stay within 6 cm of the running average position for 4 s.
    None,
    /// The vision copilot: enter 2.54 cm of a detected object.
    #[default]
    Vision,
}

impl RobotCopilot {
    /// Its name in records and metrics (`none`, `vision`).
    pub fn name(self) -> &'static str {
        match self {
            RobotCopilot::None => "none",
            RobotCopilot::Vision => "vision",
        }
    }
}

/// A robot task block's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotTaskConfig {
    /// Paired task: sets of 8 trials (4 with the copilot, the same 4 prompts by hover, order by coin
    /// flip; all hover when `copilot = "none"`). Sequence task: trials (each a sequence of 4 blocks).
    pub sets: usize,
    /// The copilot of this block.
    pub copilot: RobotCopilot,
    /// Moving time to reach each goal (s): to grasp, then to place (SPEC 6: 40 s).
    pub budget_s: f64,
    /// No new pick or place for this long after one ended (s).
    pub cooldown_s: f64,
    /// Hover: the radius around the running average (m).
    pub hover_radius_m: f64,
    /// Hover: how long to stay within it (s).
    pub hover_s: f64,
    /// Vision copilot: how close to an object triggers (m).
    pub copilot_radius_m: f64,
    /// Vision copilot: a pick or place triggers on *entering* an object's reach, so the object the
    /// hand is over when an action ends (a cube's origin just after its pick) waits until the hand
    /// leaves it, or until the hand has stayed over it this long after the cooldown (s): a
    /// deliberate dwell, as when putting a wrongly picked cube straight back. A cube lying on a
    /// cross (placed) is picked after the same dwell, not on a hand passing over it.
    pub rearm_s: f64,
    /// Rest between trials while the table is reset (s).
    pub rest_s: f64,
    /// Sequence task: random layouts keep objects this far apart (m) and this far inside the edge.
    pub spacing_m: f64,
    /// Sequence task layouts: distance to the workspace edge (m).
    pub margin_m: f64,
    /// The operator's view.
    pub view: ViewConfig,
}

impl Default for RobotTaskConfig {
    fn default() -> Self {
        RobotTaskConfig {
            sets: 1,
            copilot: RobotCopilot::Vision,
            budget_s: 40.0,
            cooldown_s: 5.0,
            hover_radius_m: 0.06,
            hover_s: 4.0,
            copilot_radius_m: 0.0254,
            rearm_s: 4.0,
            rest_s: 1.0,
            spacing_m: 0.06,
            margin_m: 0.03,
            view: ViewConfig::default(),
        }
    }
}
