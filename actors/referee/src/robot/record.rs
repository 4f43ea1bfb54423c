//! What a robot trial leaves, and SPEC 7's robot metrics over a block: trial success, time to place,
//! the share of blocks on the correct cross at the end, and the counts of correct, out-of-order, error
//! and error-correction picks and places.

use crate::metrics::median;
use serde::{Deserialize, Serialize};

/// How a pick or a place was judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Counts {
    /// Picks of the cube the task asked for.
    pub correct_picks: u32,
    /// Places of that cube on its cross.
    pub correct_places: u32,
    /// Sequence task: picks of a cube before its turn.
    pub out_of_order_picks: u32,
    /// Picks over nothing, or of a cube the paired task did not prompt.
    pub error_picks: u32,
    /// Places anywhere but the right cross (or the cube's origin).
    pub error_places: u32,
    /// A wrongly picked cube put back where it was picked from.
    pub corrections: u32,
}

impl Counts {
    fn add(&mut self, o: &Counts) {
        self.correct_picks += o.correct_picks;
        self.correct_places += o.correct_places;
        self.out_of_order_picks += o.out_of_order_picks;
        self.error_picks += o.error_picks;
        self.error_places += o.error_places;
        self.corrections += o.corrections;
    }
}

/// One robot trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotTrial {
    /// Trial number in the block (0-based).
    pub trial: u32,
    /// `robot_paired` or `robot_sequence`.
    pub task: String,
    /// `none` (hover) or `vision`.
    pub copilot: String,
    /// The prompted (cube colour, cross colour) pairs, in order (colour names).
    pub prompts: Vec<(String, String)>,
    /// Raw sample index at the start.
    pub start_sample: u64,
    /// Raw sample index at the end.
    pub end_sample: u64,
    /// Every prompted cube ended on its cross.
    pub success: bool,
    /// Start to end (s), pick and place motions included.
    pub duration_s: f64,
    /// Moving time (s): what the budgets count (pick and place motions excluded).
    pub moving_s: f64,
    /// Start to the last correct place (s), if the trial succeeded.
    pub time_to_place_s: Option<f64>,
    /// Cubes prompted.
    pub blocks: u32,
    /// Prompted cubes on their cross at the end.
    pub blocks_correct: u32,
    /// How the picks and places went.
    pub counts: Counts,
    /// Why it ended: `placed`, `budget` or `declined`.
    pub ended: String,
}

/// SPEC 7's robot metrics over a set of trials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotMetrics {
    /// Trials.
    pub trials: usize,
    /// Successful trials (%).
    pub success_pct: f64,
    /// Prompted blocks on the correct cross at the end (%).
    pub blocks_correct_pct: f64,
    /// Median trial time (s).
    pub median_trial_time_s: f64,
    /// Median time to place, successful trials (s).
    pub median_time_to_place_s: Option<f64>,
    /// Summed counts.
    pub counts: Counts,
}

impl RobotMetrics {
    /// The metrics of `trials`.
    pub fn of<'a>(trials: impl IntoIterator<Item = &'a RobotTrial>) -> RobotMetrics {
        let trials: Vec<&RobotTrial> = trials.into_iter().collect();
        let n = trials.len();
        let mut counts = Counts::default();
        for t in &trials {
            counts.add(&t.counts);
        }
        let blocks: u32 = trials.iter().map(|t| t.blocks).sum();
        let correct: u32 = trials.iter().map(|t| t.blocks_correct).sum();
        let pct = |a: f64, b: f64| if b > 0.0 { 100.0 * a / b } else { 0.0 };
        let times: Vec<f64> = trials.iter().map(|t| t.duration_s).collect();
        let places: Vec<f64> = trials.iter().filter_map(|t| t.time_to_place_s).collect();
        RobotMetrics {
            trials: n,
            success_pct: pct(trials.iter().filter(|t| t.success).count() as f64, n as f64),
            blocks_correct_pct: pct(correct as f64, blocks as f64),
            median_trial_time_s: median(times).unwrap_or(0.0),
            median_time_to_place_s: median(places),
            counts,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(success: bool, duration_s: f64, blocks_correct: u32) -> RobotTrial {
        RobotTrial {
            trial: 0,
            task: "robot_sequence".into(),
            copilot: "vision".into(),
            prompts: Vec::new(),
            start_sample: 0,
            end_sample: 0,
            success,
            duration_s,
            moving_s: duration_s,
            time_to_place_s: success.then_some(duration_s),
            blocks: 4,
            blocks_correct,
            counts: Counts {
                correct_picks: blocks_correct,
                error_picks: 1,
                ..Counts::default()
            },
            ended: "placed".into(),
        }
    }

    #[test]
    fn metrics_count_blocks_and_take_medians() {
        let t = [
            trial(true, 100.0, 4),
            trial(false, 160.0, 2),
            trial(true, 120.0, 4),
        ];
        let m = RobotMetrics::of(&t);
        assert_eq!(m.trials, 3);
        assert!((m.success_pct - 200.0 / 3.0).abs() < 1e-9);
        assert!((m.blocks_correct_pct - 100.0 * 10.0 / 12.0).abs() < 1e-9);
        assert_eq!(m.median_trial_time_s, 120.0);
        assert_eq!(m.median_time_to_place_s, Some(110.0));
        assert_eq!((m.counts.correct_picks, m.counts.error_picks), (10, 3));
    }
}
