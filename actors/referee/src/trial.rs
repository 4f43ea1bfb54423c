//! What happened in one trial, as the metrics need it.

use crate::geometry::Vec2;
use serde::{Deserialize, Serialize};

/// The kind of a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrialKind {
    /// An open-loop prompt.
    Prompt,
    /// A decorrelated trial (target not selectable).
    Decorrelated,
    /// A center-out radial target (the trials the statistics use).
    Radial,
    /// The centre target that follows each radial one.
    Centre,
}

/// One trial's record (times in seconds from the trial's start).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Trial number in the block (0-based).
    pub trial: u32,
    /// What kind of trial.
    pub kind: TrialKind,
    /// Raw sample index at the start.
    pub start_sample: u64,
    /// Raw sample index at the end.
    pub end_sample: u64,
    /// Target index (0..8 for the eight angles, every 45 deg from the right), if the trial had one.
    pub target_index: Option<u8>,
    /// Target centre (a.u.).
    pub target: Option<Vec2>,
    /// Target diameter or box width (a.u.).
    pub diameter: f64,
    /// Prompted action (CNN output index), for prompted trials.
    pub prompted: Option<u8>,
    /// Acquired (center-out) or completed (other tasks).
    pub success: bool,
    /// Trial time: start to completion or timeout (s).
    pub duration_s: f64,
    /// First time the cursor's centre entered the target (s).
    pub first_touch_s: Option<f64>,
    /// Start of the acquisition that succeeded (s).
    pub acquire_start_s: Option<f64>,
    /// Cursor at the start (a.u.).
    pub start_cursor: Vec2,
    /// Distance travelled by the cursor (a.u.).
    pub path_length: f64,
    /// Distance from the cursor to the target centre at the end of each tick (a.u.).
    pub distance: Vec<f32>,
    /// Decorrelated trials: how far along the centre-target segment the cursor ended (-: never, 0..1).
    pub progress: Option<f64>,
}

impl TrialRecord {
    /// A record opened at `start_sample`.
    pub fn open(trial: u32, kind: TrialKind, start_sample: u64, start_cursor: Vec2) -> TrialRecord {
        TrialRecord {
            trial,
            kind,
            start_sample,
            end_sample: start_sample,
            target_index: None,
            target: None,
            diameter: 0.0,
            prompted: None,
            success: false,
            duration_s: 0.0,
            first_touch_s: None,
            acquire_start_s: None,
            start_cursor,
            path_length: 0.0,
            distance: Vec::new(),
            progress: None,
        }
    }

    /// Dial-in time (SPEC 7): last acquisition start minus first touch (0 when the first touch was held).
    pub fn dial_in_s(&self) -> Option<f64> {
        match (self.first_touch_s, self.acquire_start_s) {
            (Some(f), Some(a)) if self.success => Some((a - f).max(0.0)),
            _ => None,
        }
    }
}
