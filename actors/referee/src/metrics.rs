//! SPEC section 7's figures from trial records: per trial, per set of 8 radial trials and per block.
//! Center-out statistics use radial trials only; block rates are averaged over its sets of 8.

use crate::config::CM_PER_AU;
use crate::geometry::distance;
use crate::trial::{TrialKind, TrialRecord};
use serde::{Deserialize, Serialize};

/// Trials per set.
pub const SET: usize = 8;

/// Resolution of the distance-to-target curve (s).
pub const CURVE_STEP_S: f64 = 0.25;

/// One set of 8 radial trials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetMetrics {
    /// Radial trials in the set (8, fewer for a block's last partial set).
    pub trials: usize,
    /// Acquired radial targets (%).
    pub success_pct: f64,
    /// Acquired radial targets per minute of task, centre trials included (nothing excluded).
    pub hit_rate_per_min: f64,
    /// Median time of the acquired radial trials (s).
    pub median_trial_time_s: Option<f64>,
}

/// One block's figures (`metrics.json` holds a list of these; README documents the schema).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockMetrics {
    /// Position in the session (0-based, across days).
    pub index: usize,
    /// `open_loop`, `decorrelated` or `center_out`.
    pub task: String,
    /// Study day (1-based).
    pub day: u32,
    /// The copilot that helped (`none`).
    pub copilot: String,
    /// The CLDA trainer adapted the decoder during the block.
    pub adapt: bool,
    /// Target diameter (a.u.; the decorrelated box width; 0 in open loop).
    pub target_diameter: f64,
    /// The same in centimetres on the study's monitor.
    pub target_diameter_cm: f64,
    /// Trials the statistics use (radial trials in center-out, every trial otherwise).
    pub trials: usize,
    /// Acquired radial targets (%), mean over sets of 8 (completed trials elsewhere).
    pub success_pct: f64,
    /// Acquired radial targets per minute of task, mean over sets of 8.
    pub hit_rate_per_min: f64,
    /// Median trial time of the acquired radial trials (s).
    pub median_trial_time_s: Option<f64>,
    /// Median time to first touch of the radial trials that touched their target (s).
    pub median_first_touch_s: Option<f64>,
    /// Median dial-in time of the acquired radial trials (s).
    pub median_dial_in_s: Option<f64>,
    /// Mean path efficiency of the acquired radial trials (%): straight line / travelled x 100.
    pub path_efficiency_pct: Option<f64>,
    /// Mean Fitts information transfer rate of the acquired radial trials (bits/s).
    pub fitts_itr_bps: Option<f64>,
    /// Minutes of task in the block.
    pub task_minutes: f64,
    /// Decorrelated: mean fraction of the centre-box segment covered at the trial ends (%).
    pub decorrelated_progress_pct: Option<f64>,
    /// Mean distance from cursor to target over time across radial trials, every `CURVE_STEP_S` s
    /// from the trial start (a trial counts until it ends).
    pub distance_curve: Vec<f64>,
    /// Per set of 8 radial trials.
    pub sets: Vec<SetMetrics>,
}

/// The median of `v` (none when empty).
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Path efficiency of one trial (%).
pub fn path_efficiency_pct(r: &TrialRecord) -> Option<f64> {
    let target = r.target?;
    let straight = distance(r.start_cursor, target);
    (r.path_length > 1e-12).then(|| 100.0 * straight / r.path_length)
}

/// Fitts ITR of one acquired trial (bits/s): log2((D + S) / S) / trial time.
pub fn fitts_itr_bps(r: &TrialRecord) -> Option<f64> {
    let target = r.target?;
    if !r.success || r.duration_s <= 0.0 || r.diameter <= 0.0 {
        return None;
    }
    let d = distance(r.start_cursor, target);
    Some(((d + r.diameter) / r.diameter).log2() / r.duration_s)
}

fn seconds(samples: u64, raw_rate_hz: f64) -> f64 {
    samples as f64 / raw_rate_hz
}

impl BlockMetrics {
    /// A block with no trials.
    pub fn empty(task: &str) -> BlockMetrics {
        BlockMetrics {
            index: 0,
            task: task.to_string(),
            day: 1,
            copilot: "none".into(),
            adapt: false,
            target_diameter: 0.0,
            target_diameter_cm: 0.0,
            trials: 0,
            success_pct: 0.0,
            hit_rate_per_min: 0.0,
            median_trial_time_s: None,
            median_first_touch_s: None,
            median_dial_in_s: None,
            path_efficiency_pct: None,
            fitts_itr_bps: None,
            task_minutes: 0.0,
            decorrelated_progress_pct: None,
            distance_curve: Vec::new(),
            sets: Vec::new(),
        }
    }

    /// The figures of a block's `records` (`raw_rate_hz` converts sample indices to time).
    pub fn from_records(task: &str, records: &[TrialRecord], raw_rate_hz: f64) -> BlockMetrics {
        BlockMetrics::from_blocks(task, &[records], raw_rate_hz)
    }

    /// The figures of several blocks of the same task taken as one (for instance one block per
    /// participant): each block's radial trials form their own sets of 8, the rates are the mean over
    /// all the sets, the medians and means are over all the trials, the task minutes add up.
    pub fn from_blocks(task: &str, blocks: &[&[TrialRecord]], raw_rate_hz: f64) -> BlockMetrics {
        let mut m = BlockMetrics::empty(task);
        let Some(first_record) = blocks.iter().find_map(|b| b.first()) else {
            return m;
        };
        m.task_minutes = blocks
            .iter()
            .map(|b| {
                let first = b.first().map_or(0, |r| r.start_sample);
                let last = b.last().map_or(0, |r| r.end_sample);
                seconds(last.saturating_sub(first), raw_rate_hz) / 60.0
            })
            .sum();
        m.target_diameter = first_record.diameter;
        m.target_diameter_cm = (m.target_diameter * CM_PER_AU * 10.0).round() / 10.0;
        let radial: Vec<Vec<&TrialRecord>> = blocks
            .iter()
            .map(|b| b.iter().filter(|r| r.kind == TrialKind::Radial).collect())
            .collect();
        let all: Vec<&TrialRecord> = blocks.iter().flat_map(|b| b.iter()).collect();
        if radial.iter().all(Vec::is_empty) {
            m.trials = all.len();
            m.success_pct =
                100.0 * all.iter().filter(|r| r.success).count() as f64 / all.len() as f64;
            let progress: Vec<f64> = all.iter().filter_map(|r| r.progress).collect();
            m.decorrelated_progress_pct = mean(&progress).map(|p| 100.0 * p);
            return m;
        }
        for block in &radial {
            for set in block.chunks(SET) {
                m.sets.push(set_metrics(set, raw_rate_hz));
            }
        }
        let radial: Vec<&TrialRecord> = radial.into_iter().flatten().collect();
        m.trials = radial.len();
        m.success_pct =
            mean(&m.sets.iter().map(|s| s.success_pct).collect::<Vec<_>>()).unwrap_or(0.0);
        m.hit_rate_per_min = mean(
            &m.sets
                .iter()
                .map(|s| s.hit_rate_per_min)
                .collect::<Vec<_>>(),
        )
        .unwrap_or(0.0);
        let acquired: Vec<&TrialRecord> = radial.iter().copied().filter(|r| r.success).collect();
        m.median_trial_time_s = median(acquired.iter().map(|r| r.duration_s).collect());
        m.median_first_touch_s = median(radial.iter().filter_map(|r| r.first_touch_s).collect());
        m.median_dial_in_s = median(acquired.iter().filter_map(|r| r.dial_in_s()).collect());
        m.path_efficiency_pct = mean(
            &acquired
                .iter()
                .filter_map(|r| path_efficiency_pct(r))
                .collect::<Vec<_>>(),
        );
        m.fitts_itr_bps = mean(
            &acquired
                .iter()
                .filter_map(|r| fitts_itr_bps(r))
                .collect::<Vec<_>>(),
        );
        m.distance_curve = distance_curve(radial.into_iter());
        m
    }
}

/// The figures of one set of radial trials, in the order they ran (the task time between the first
/// trial's start and the last one's end includes the centre trials in between).
fn set_metrics(set: &[&TrialRecord], raw_rate_hz: f64) -> SetMetrics {
    let hits = set.iter().filter(|r| r.success).count();
    let minutes = seconds(
        set[set.len() - 1].end_sample - set[0].start_sample,
        raw_rate_hz,
    ) / 60.0;
    SetMetrics {
        trials: set.len(),
        success_pct: 100.0 * hits as f64 / set.len() as f64,
        hit_rate_per_min: if minutes > 0.0 {
            hits as f64 / minutes
        } else {
            0.0
        },
        median_trial_time_s: median(
            set.iter()
                .filter(|r| r.success)
                .map(|r| r.duration_s)
                .collect(),
        ),
    }
}

/// Mean distance to target every [`CURVE_STEP_S`] over the trials still running at that time.
fn distance_curve<'a>(trials: impl Iterator<Item = &'a TrialRecord>) -> Vec<f64> {
    let mut sum: Vec<f64> = Vec::new();
    let mut count: Vec<usize> = Vec::new();
    for r in trials {
        if r.distance.is_empty() {
            continue;
        }
        let dt = r.duration_s / r.distance.len() as f64;
        let stride = (CURVE_STEP_S / dt).round().max(1.0) as usize;
        for (k, d) in r.distance.iter().step_by(stride).enumerate() {
            if sum.len() <= k {
                sum.push(0.0);
                count.push(0);
            }
            sum[k] += f64::from(*d);
            count[k] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, c)| (s / *c as f64 * 1e4).round() / 1e4)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn radial(start: u64, success: bool, duration_s: f64, first_touch: Option<f64>) -> TrialRecord {
        let mut r = TrialRecord::open(0, TrialKind::Radial, start, [0.0, 0.0]);
        r.target = Some([0.7, 0.0]);
        r.diameter = 0.6;
        r.success = success;
        r.duration_s = duration_s;
        r.end_sample = start + (duration_s * 1000.0) as u64;
        r.first_touch_s = first_touch;
        r.acquire_start_s = first_touch.map(|f| if success { duration_s - 0.5 } else { f });
        r.path_length = 1.0;
        r.distance = vec![0.7; (duration_s / 0.05) as usize];
        r
    }

    #[test]
    fn block_figures_follow_spec_7() {
        // 8 radial trials of which 6 acquired, each followed by a 2 s centre trial
        let mut records = Vec::new();
        let mut t = 0;
        for i in 0..8 {
            let ok = i < 6;
            let r = radial(t, ok, if ok { 4.0 } else { 24.0 }, Some(2.0));
            t = r.end_sample;
            records.push(r);
            let mut c = TrialRecord::open(0, TrialKind::Centre, t, [0.7, 0.0]);
            c.target = Some([0.0, 0.0]);
            c.success = true;
            c.duration_s = 2.0;
            c.end_sample = t + 2000;
            if i < 7 {
                t = c.end_sample;
                records.push(c);
            }
        }
        let m = BlockMetrics::from_records("center_out", &records, 1000.0);
        assert_eq!(m.trials, 8);
        assert_eq!(m.sets.len(), 1);
        assert!((m.success_pct - 75.0).abs() < 1e-9);
        // task time: 6 x 4 + 2 x 24 + 7 x 2 = 86 s; 6 hits
        assert!(
            (m.hit_rate_per_min - 6.0 / (86.0 / 60.0)).abs() < 1e-9,
            "{}",
            m.hit_rate_per_min
        );
        assert_eq!(m.median_trial_time_s, Some(4.0));
        assert_eq!(m.median_first_touch_s, Some(2.0));
        // dial-in: acquisition started at 3.5 s, first touch 2 s
        assert_eq!(m.median_dial_in_s, Some(1.5));
        assert!((m.path_efficiency_pct.unwrap() - 70.0).abs() < 1e-9);
        let itr = (1.3f64 / 0.6).log2() / 4.0;
        assert!((m.fitts_itr_bps.unwrap() - itr).abs() < 1e-12);
        assert!((m.target_diameter_cm - 7.0).abs() < 1e-9);
        assert!((m.distance_curve[0] - 0.7).abs() < 1e-4);
    }

    /// A block of radial trials from sample 0 (as every participant's block starts), `ok` saying
    /// which are acquired (in 4 s; a miss runs out its 24 s), each followed by a 2 s centre trial.
    fn block(ok: &[bool]) -> Vec<TrialRecord> {
        let mut records = Vec::new();
        let mut t = 0;
        for &hit in ok {
            let r = radial(t, hit, if hit { 4.0 } else { 24.0 }, Some(2.0));
            t = r.end_sample + 2000;
            records.push(r);
            let mut c = TrialRecord::open(0, TrialKind::Centre, t - 2000, [0.7, 0.0]);
            c.target = Some([0.0, 0.0]);
            c.success = true;
            c.duration_s = 2.0;
            c.end_sample = t;
            records.push(c);
        }
        records
    }

    #[test]
    fn blocks_pooled_keep_their_own_sets_and_add_their_minutes() {
        let a = block(&[true; 8]);
        let b = block(&[true, true, false, false, false, false, false, false]);
        let m = BlockMetrics::from_blocks("center_out", &[&a, &b], 1000.0);
        assert_eq!(m.trials, 16);
        assert_eq!(m.sets.len(), 2);
        assert!((m.success_pct - 62.5).abs() < 1e-9, "{}", m.success_pct);
        // a set runs from its first radial trial's start to its last one's end (the last centre
        // trial is the block's): a: 8 hits in 8 x 6 - 2 s; b: 2 hits in 2 x 6 + 6 x 26 - 2 s
        let (ra, rb) = (8.0 / (46.0 / 60.0), 2.0 / (166.0 / 60.0));
        assert!((m.hit_rate_per_min - (ra + rb) / 2.0).abs() < 1e-9);
        assert!((m.task_minutes - (48.0 + 168.0) / 60.0).abs() < 1e-9);
        assert_eq!(m.median_trial_time_s, Some(4.0));
        // one block alone gives what from_records gives
        assert_eq!(
            BlockMetrics::from_blocks("center_out", &[&b], 1000.0),
            BlockMetrics::from_records("center_out", &b, 1000.0)
        );
        // a set never spans two blocks: 4 + 4 trials are two sets of 4, not one of 8
        let (c, d) = (block(&[true; 4]), block(&[false; 4]));
        let m = BlockMetrics::from_blocks("center_out", &[&c, &d], 1000.0);
        assert_eq!(m.sets.iter().map(|s| s.trials).collect::<Vec<_>>(), [4, 4]);
        assert!((m.success_pct - 50.0).abs() < 1e-9);
        assert!(
            BlockMetrics::from_blocks("center_out", &[&[], &[]], 1000.0)
                .sets
                .is_empty()
        );
    }

    #[test]
    fn medians() {
        assert_eq!(median(vec![]), None);
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
    }
}
