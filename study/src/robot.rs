//! `aibmi session --task robot-paired|robot-sequence`: day 1's decoder training (open loop,
//! decorrelated block, EEGNet + KF), its center-out blocks with CLDA and evaluation blocks, then the
//! robot block with the day's adapted decoder: the simulated participant steers the simulated arm through the same EEG -> decoder
//! path, the rendered camera and the detector track the table, and the referee scores SPEC 7's robot
//! metrics. A paired block with the vision copilot holds hover trials too (the same prompts); its two
//! halves are reported side by side.

use std::path::PathBuf;

use crate::error::{Result, StudyError};
use aibmi_referee::TaskConfig;
use aibmi_referee::robot::{RobotCopilot, RobotMetrics, RobotTaskConfig, RobotTrial};
use serde::Serialize;

use crate::block::{BlockSpec, run_block};
use crate::report::{SessionBlock, TrainingRecord};
use crate::session::Runner;

/// Which robot task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotTaskKind {
    /// Paired pick-and-place.
    Paired,
    /// Sequence pick-and-place.
    Sequence,
}

/// One robot block (or one copilot's half of a paired block) in `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RobotBlock {
    /// File-name stem of the block's recording and trials.
    pub name: String,
    /// `robot_paired` or `robot_sequence`.
    pub task: String,
    /// `none` (hover) or `vision`.
    pub copilot: String,
    /// SPEC 7's robot figures.
    #[serde(flatten)]
    pub metrics: RobotMetrics,
}

/// The robot session's `metrics.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RobotSessionMetrics {
    /// Schema version of this file.
    pub schema: u32,
    /// Participant profile.
    pub profile: String,
    /// Seed.
    pub seed: u64,
    /// The cursor blocks before the robot (decoder training and adaptation).
    pub blocks: Vec<SessionBlock>,
    /// Trainings between blocks.
    pub training: Vec<TrainingRecord>,
    /// The robot blocks.
    pub robot_blocks: Vec<RobotBlock>,
    /// Why the session stopped before its end (a lab host lost, for one); absent when it ran through.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<String>,
}

/// Runs day 1's decoder blocks (unless `decoder` is given) and then the robot block; returns the
/// metrics.
pub(crate) async fn robot_day(
    r: &mut Runner,
    kind: RobotTaskKind,
    task: RobotTaskConfig,
    decoder: Option<PathBuf>,
) -> Result<(Vec<RobotBlock>, PathBuf)> {
    let blocks = r.plan.adaptation_blocks;
    let adapted = match decoder {
        Some(dir) => {
            if !dir.join("decoder.toml").is_file() {
                return Err(StudyError::Options(format!(
                    "{} is not a decoder directory (no decoder.toml)",
                    dir.display()
                )));
            }
            dir
        }
        None => {
            let trained = r.day1_decoder().await?;
            r.center_out_day(1, 3, blocks, true, "day1", trained)
                .await?
        }
    };
    let robot_block = 3 + blocks as u32 + r.plan.difficulty.diameters.len() as u32;
    let (task_name, task_config) = match kind {
        RobotTaskKind::Paired => ("robot_paired", TaskConfig::RobotPaired(task.clone())),
        RobotTaskKind::Sequence => ("robot_sequence", TaskConfig::RobotSequence(task.clone())),
    };
    let name = format!("d1-b{robot_block:02}-{task_name}");
    let name = name.as_str();
    let spec = BlockSpec {
        name: name.into(),
        day: 1,
        block: robot_block,
        task: task_config,
        adapt: false,
        decoder: Some(adapted),
        save_decoder: None,
        copilot: None,
    };
    r.bar
        .set_message(format!("{name} (copilot {})", task.copilot.name()));
    let result = run_block(&mut r.place, &r.ctx, &spec)
        .await
        .map_err(|e| StudyError::within(format!("block {name}"), e))?;
    if let Some(aibmi_viz::RerunTarget::Save { path }) = &r.ctx.rerun {
        aibmi_viz::rrd::append(&crate::block::block_rrd(&r.ctx, &spec), path, false)
            .map_err(|e| StudyError::within(format!("the view of block {name}"), e))?;
    }
    r.bar.inc(1);
    r.simulated_closed_loop_s += result.simulated_s;
    r.closed_loop_wall_s += result.wall_s;
    let modes: &[RobotCopilot] = match (kind, task.copilot) {
        (RobotTaskKind::Paired, RobotCopilot::Vision) => {
            &[RobotCopilot::Vision, RobotCopilot::None]
        }
        (_, a) => std::slice::from_ref(match a {
            RobotCopilot::Vision => &RobotCopilot::Vision,
            RobotCopilot::None => &RobotCopilot::None,
        }),
    };
    let blocks = modes
        .iter()
        .map(|m| RobotBlock {
            name: name.into(),
            task: task_name.into(),
            copilot: m.name().into(),
            metrics: RobotMetrics::of(
                result
                    .robot
                    .iter()
                    .filter(|t: &&RobotTrial| t.copilot == m.name()),
            ),
        })
        .collect();
    Ok((blocks, result.recording))
}

/// The robot blocks as a table, the copilots side by side.
pub fn print_robot(blocks: &[RobotBlock]) {
    println!(
        "\n{:<16} {:>7} {:>6} {:>9} {:>15} {:>12} {:>14}  picks/places: correct, out-of-order, error, corrections",
        "robot task",
        "copilot",
        "trials",
        "success",
        "blocks correct",
        "median time",
        "time to place"
    );
    for b in blocks {
        let m = &b.metrics;
        let c = &m.counts;
        println!(
            "{:<16} {:>7} {:>6} {:>8.1}% {:>14.1}% {:>10.1} s {:>14}  {}/{}, {}, {}/{}, {}",
            b.task,
            b.copilot,
            m.trials,
            m.success_pct,
            m.blocks_correct_pct,
            m.median_trial_time_s,
            m.median_time_to_place_s
                .map_or("-".into(), |t| format!("{t:.1} s")),
            c.correct_picks,
            c.correct_places,
            c.out_of_order_picks,
            c.error_picks,
            c.error_places,
            c.corrections
        );
    }
}
