//! The session's `metrics.json` and printed tables. Everything here follows from the seed: wall times are
//! printed, never written, so the same seed gives the same bytes.

use aibmi_referee::BlockMetrics;
use serde::Serialize;

/// One block in `metrics.json`: SPEC 7's figures plus where it sits in the session.
#[derive(Debug, Clone, Serialize)]
pub struct SessionBlock {
    /// File-name stem of the block's recording and trials.
    pub name: String,
    /// `day1` for the shared first day, else `clda` (adapting every day) or `fixed` (adaptation off
    /// after day 1).
    pub arm: String,
    /// Evaluation block (fixed decoder, one per target size).
    pub evaluation: bool,
    /// The figures.
    #[serde(flatten)]
    pub metrics: BlockMetrics,
}

/// A training run between blocks.
#[derive(Debug, Clone, Serialize)]
pub struct TrainingRecord {
    /// The block whose data was used.
    pub data: String,
    /// The decoder directory written (relative to the output directory).
    pub decoder: String,
    /// Training windows.
    pub windows: usize,
    /// Validation accuracy of the chosen fold.
    pub val_accuracy: f64,
}

/// One day's center-out figures in one arm.
#[derive(Debug, Clone, Serialize)]
pub struct DaySummary {
    /// Study day.
    pub day: u32,
    /// `clda` or `fixed` (day 1 is shared and listed under both).
    pub arm: String,
    /// Acquired radial targets over all the day's center-out trials, every size (%).
    pub center_out_success_pct: f64,
    /// Acquired radial targets over the day's 7 cm trials (its blocks with CLDA or without, and the 7 cm
    /// evaluation block): the figure that compares days at one difficulty (%).
    pub success_7cm_pct: Option<f64>,
    /// Radial trials at 7 cm that day.
    pub trials_7cm: usize,
    /// Median trial time over the day's acquired radial trials, mean of the blocks' medians (s).
    pub median_trial_time_s: Option<f64>,
}

/// Acquired radial targets and radial trials of a block (from its sets).
fn hits_and_trials(b: &SessionBlock) -> (f64, usize) {
    b.metrics.sets.iter().fold((0.0, 0), |(h, n), s| {
        (h + s.success_pct * s.trials as f64 / 100.0, n + s.trials)
    })
}

fn pooled_pct<'a>(blocks: impl Iterator<Item = &'a SessionBlock>) -> (Option<f64>, usize) {
    let (hits, trials) = blocks
        .map(hits_and_trials)
        .fold((0.0, 0), |(h, n), (bh, bn)| (h + bh, n + bn));
    ((trials > 0).then(|| 100.0 * hits / trials as f64), trials)
}

/// The whole `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SessionMetrics {
    /// Schema version of this file.
    pub schema: u32,
    /// Participant profile.
    pub profile: String,
    /// Seed.
    pub seed: u64,
    /// Days simulated.
    pub days: u32,
    /// Blocks in session order.
    pub blocks: Vec<SessionBlock>,
    /// Trainings between blocks.
    pub training: Vec<TrainingRecord>,
    /// Per day and arm.
    pub day_summary: Vec<DaySummary>,
    /// Why the session stopped before its end (a lab's host lost for good); absent when it ran through.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stopped: Option<String>,
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

/// The per-day summaries of the center-out blocks.
pub fn summarise_days(blocks: &[SessionBlock], days: u32) -> Vec<DaySummary> {
    let mut out = Vec::new();
    for arm in ["clda", "fixed"] {
        for day in 1..=days {
            let of_day: Vec<&SessionBlock> = blocks
                .iter()
                .filter(|b| {
                    b.metrics.day == day
                        && b.metrics.task == "center_out"
                        && (b.arm == arm || b.arm == "day1")
                })
                .collect();
            if of_day.is_empty() {
                continue;
            }
            let medians: Vec<f64> = of_day
                .iter()
                .filter_map(|b| b.metrics.median_trial_time_s)
                .collect();
            let (all, _) = pooled_pct(of_day.iter().copied());
            let (at7, trials_7cm) = pooled_pct(
                of_day
                    .iter()
                    .copied()
                    .filter(|b| (b.metrics.target_diameter_cm - 7.0).abs() < 0.05),
            );
            out.push(DaySummary {
                day,
                arm: arm.into(),
                center_out_success_pct: all.unwrap_or(0.0),
                success_7cm_pct: at7,
                trials_7cm,
                median_trial_time_s: (!medians.is_empty())
                    .then(|| medians.iter().sum::<f64>() / medians.len() as f64),
            });
        }
    }
    out
}

/// Prints the block table.
pub fn print_blocks(blocks: &[SessionBlock]) {
    println!(
        "\n{:<26} {:>5} {:>3} {:>5} {:>6} {:>7} {:>8} {:>8} {:>7} {:>7} {:>8} {:>6}",
        "block",
        "arm",
        "day",
        "adapt",
        "cm",
        "trials",
        "success",
        "hits/min",
        "time s",
        "touch s",
        "dial-in",
        "path %"
    );
    for b in blocks {
        let m = &b.metrics;
        println!(
            "{:<26} {:>5} {:>3} {:>5} {:>6.1} {:>7} {:>7.1}% {:>8.2} {:>7} {:>7} {:>8} {:>6}",
            b.name,
            if b.arm == "day1" { "-" } else { &b.arm },
            m.day,
            if m.adapt { "yes" } else { "no" },
            m.target_diameter_cm,
            m.trials,
            m.success_pct,
            m.hit_rate_per_min,
            opt(m.median_trial_time_s, 2),
            opt(m.median_first_touch_s, 2),
            opt(m.median_dial_in_s, 2),
            opt(m.path_efficiency_pct, 0),
        );
    }
}

/// Prints the day-by-day comparison of the two arms.
pub fn print_days(days: &[DaySummary]) {
    let find = |day: u32, arm: &str| days.iter().find(|d| d.day == day && d.arm == arm);
    let last = days.iter().map(|d| d.day).max().unwrap_or(0);
    if last < 2 {
        return;
    }
    println!(
        "\ncenter-out success by day: all the day's radial trials (its 7 cm radial trials in brackets)"
    );
    println!("{:>4} {:>20} {:>20}", "day", "with CLDA", "adaptation off");
    for day in 1..=last {
        let cell = |d: Option<&DaySummary>| {
            d.map_or("-".to_string(), |d| {
                format!(
                    "{:.1}% ({} %)",
                    d.center_out_success_pct,
                    opt(d.success_7cm_pct, 1)
                )
            })
        };
        println!(
            "{day:>4} {:>20} {:>20}",
            cell(find(day, "clda")),
            cell(find(day, "fixed"))
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_referee::SetMetrics;

    fn block(day: u32, arm: &str, cm: f64, sets: &[(usize, f64)]) -> SessionBlock {
        let mut m = BlockMetrics::empty("center_out");
        m.day = day;
        m.target_diameter_cm = cm;
        m.sets = sets
            .iter()
            .map(|&(trials, success_pct)| SetMetrics {
                trials,
                success_pct,
                hit_rate_per_min: 0.0,
                median_trial_time_s: None,
            })
            .collect();
        m.success_pct = sets.iter().map(|s| s.1).sum::<f64>() / sets.len() as f64;
        SessionBlock {
            name: format!("d{day}"),
            arm: arm.into(),
            evaluation: false,
            metrics: m,
        }
    }

    #[test]
    fn days_pool_their_trials_and_the_7cm_figure_keeps_to_one_size() {
        let blocks = vec![
            block(1, "day1", 7.0, &[(8, 100.0), (8, 75.0)]),
            block(1, "day1", 2.9, &[(8, 50.0)]),
            block(2, "clda", 7.0, &[(8, 87.5), (4, 50.0)]),
            block(2, "fixed", 7.0, &[(8, 25.0)]),
        ];
        let days = summarise_days(&blocks, 2);
        let find = |day, arm: &str| days.iter().find(|d| d.day == day && d.arm == arm).unwrap();
        // day 1: 14 of 16 at 7 cm, 18 of 24 overall, shared by both arms
        assert!((find(1, "clda").success_7cm_pct.unwrap() - 87.5).abs() < 1e-9);
        assert!((find(1, "fixed").center_out_success_pct - 75.0).abs() < 1e-9);
        assert_eq!(find(1, "clda").trials_7cm, 16);
        // a partial set weighs by its trials: 9 of 12
        assert!((find(2, "clda").success_7cm_pct.unwrap() - 75.0).abs() < 1e-9);
        assert!((find(2, "fixed").success_7cm_pct.unwrap() - 25.0).abs() < 1e-9);
    }
}
