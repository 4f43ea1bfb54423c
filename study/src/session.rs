//! A simulated study day (or several), in lock-step, faster than real time (`aibmi session`).
//!
//! Day 1: open loop -> train the seed EEGNet + KF -> decorrelated block (adapting) -> train EEGNet + KF
//! on it -> center-out blocks with CLDA, targets shrinking by SPEC's rule -> one evaluation block per
//! target size. Later days start from the day before's decoder (plug-and-play), in two arms: `clda`
//! keeps adapting, `fixed` never adapts again. Writes `metrics.json` in the output directory.

use std::path::{Path, PathBuf};

use crate::error::{Result, StudyError};
use aibmi_amplifier::Speed;
use aibmi_learn::train_decoder::train_decoder;
use aibmi_proto::Clock;
use aibmi_proto::files;
use aibmi_referee::config::{CenterOutConfig, TaskConfig};
use aibmi_referee::{BlockMetrics, TrialRecord};
use aibmi_runtime::RuntimeError;
use aibmi_runtime::{ZenohConfig, open_session};
use indicatif::{ProgressBar, ProgressStyle};

use crate::block::{BlockResult, BlockSpec, Place, SessionContext, block_rrd, run_block};
use crate::coordinator::Coordinator;
use crate::job::{TrainedSummary, training_options};
use crate::lab::LabFile;
use crate::plan::SessionPlan;
use crate::report::{self, SessionBlock, SessionMetrics, TrainingRecord};
use crate::robot::{self, RobotTaskKind};
use aibmi_viz::RerunTarget;

/// What the study day ends with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DayTask {
    /// Center-out blocks with CLDA and evaluation blocks (the study's cursor days).
    CenterOut,
    /// After day 1's decoder blocks, a robot task.
    Robot(RobotTaskKind),
}

/// One session's settings: what `aibmi session` takes on its command line.
#[derive(Debug, Clone)]
pub struct SessionOptions {
    /// The day's task.
    pub task: DayTask,
    /// Robot task: skip day 1's decoder blocks and steer the arm with this decoder directory.
    pub decoder: Option<PathBuf>,
    /// Simulated participant profile: healthy, low-snr, or a profile file.
    pub profile: String,
    /// Seed: the same seed gives the same metrics, byte for byte.
    pub seed: u64,
    /// Study days (from day 2 on, a `clda` and a `fixed` arm side by side).
    pub days: u32,
    /// Lock-step as fast as possible, or paced in real time.
    pub speed: Speed,
    /// Output directory; it must not hold an earlier session. `None`: `out/session`, or the first of
    /// `out/session-2`, `-3`, ... that does not.
    pub out: Option<PathBuf>,
    /// The plan: every block's settings.
    pub plan: SessionPlan,
    /// Where the live view goes, if anywhere.
    pub rerun: Option<RerunTarget>,
    /// Run each block's actors on this lab's hosts (through their agents); `None`: all in this process.
    pub lab: Option<LabFile>,
}

/// The session in progress.
pub(crate) struct Runner {
    pub(crate) place: Place,
    pub(crate) ctx: SessionContext,
    pub(crate) plan: SessionPlan,
    pub(crate) blocks: Vec<SessionBlock>,
    pub(crate) training: Vec<TrainingRecord>,
    pub(crate) bar: ProgressBar,
    pub(crate) simulated_closed_loop_s: f64,
    pub(crate) closed_loop_wall_s: f64,
}

impl Runner {
    pub(crate) fn new(
        mut place: Place,
        ctx: SessionContext,
        plan: SessionPlan,
        bar: ProgressBar,
    ) -> Runner {
        if let Place::Lab(c) = &place {
            // the hosts' states on a line of their own under the steps
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} step {pos}/{len} [{bar:30}] {elapsed} {msg}\n  hosts: {prefix}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.set_prefix(c.host_line());
        }
        if let Place::Lab(c) = &mut place {
            c.show_on(bar.clone());
        }
        Runner {
            place,
            ctx,
            plan,
            blocks: Vec::new(),
            training: Vec::new(),
            bar,
            simulated_closed_loop_s: 0.0,
            closed_loop_wall_s: 0.0,
        }
    }

    /// Closes the Zenoh session, or the coordinator's (and removes the inputs it staged).
    pub(crate) async fn close(self) -> Result<()> {
        match self.place {
            Place::Local(session) => session
                .close()
                .await
                .map_err(|e| RuntimeError::Zenoh(format!("closing the session: {e}")).into()),
            Place::Lab(c) => {
                let _ = std::fs::remove_dir_all(self.ctx.out.join(LAB_INPUTS));
                c.close(&self.ctx.out).await
            }
        }
    }

    pub(crate) fn decoder_dir(&self, name: &str) -> PathBuf {
        self.ctx.out.join("decoders").join(name)
    }

    pub(crate) async fn block(
        &mut self,
        spec: BlockSpec,
        arm: &str,
        evaluation: bool,
    ) -> Result<BlockResult> {
        self.bar.set_message(format!("{} ({arm})", spec.name));
        let result = run_block(&mut self.place, &self.ctx, &spec)
            .await
            .map_err(|e| StudyError::within(format!("block {}", spec.name), e))?;
        if let Some(RerunTarget::Save { path }) = &self.ctx.rerun {
            aibmi_viz::rrd::append(&block_rrd(&self.ctx, &spec), path, self.blocks.is_empty())
                .map_err(|e| StudyError::within(format!("the view of block {}", spec.name), e))?;
        }
        let mut m = BlockMetrics::from_records(
            spec.task.name(),
            &result.records,
            self.ctx.clock.raw_rate_hz,
        );
        m.index = self.blocks.len();
        m.day = spec.day;
        m.adapt = spec.adapt;
        if !matches!(spec.task, TaskConfig::OpenLoop(_)) {
            self.simulated_closed_loop_s += result.simulated_s;
            self.closed_loop_wall_s += result.wall_s;
        }
        self.bar.suspend(|| eprintln!(
            "{:<26} {:>5} {:>4} trials  success {:>5.1} %  median time {}  ({:.0} s simulated in {:.1} s)",
            spec.name,
            arm,
            m.trials,
            m.success_pct,
            m.median_trial_time_s.map_or("-".into(), |t| format!("{t:.2} s")),
            result.simulated_s,
            result.wall_s
        ));
        self.blocks.push(SessionBlock {
            name: spec.name.clone(),
            arm: arm.to_string(),
            evaluation,
            metrics: m,
        });
        self.bar.inc(1);
        Ok(result)
    }

    pub(crate) async fn train(
        &mut self,
        data: &Path,
        block: &str,
        out: PathBuf,
    ) -> Result<PathBuf> {
        self.bar
            .set_message(format!("training EEGNet + KF on {block}"));
        let summary = match &mut self.place {
            Place::Local(_) => {
                let opts = training_options(
                    vec![data.display().to_string()],
                    out.clone(),
                    self.plan.dsp.clone(),
                    self.plan.max_epochs,
                );
                let summary = self
                    .bar
                    .suspend(|| tokio::task::block_in_place(|| train_decoder(&opts)))
                    .map_err(|e| StudyError::within(format!("training on {block}"), e))?;
                TrainedSummary::of(&summary)
            }
            Place::Lab(c) => c
                .train(
                    data,
                    &out,
                    &self.ctx.out,
                    &self.plan.dsp,
                    self.plan.max_epochs,
                )
                .await
                .map_err(|e| StudyError::within(format!("training on {block}"), e))?,
        };
        self.bar.suspend(|| eprintln!(
            "trained on {block}: {} windows, chosen fold {} validation accuracy {:.1} % ({:.0} s)",
            summary.windows,
            summary.chosen_fold,
            100.0 * summary.val_accuracy(),
            summary.training_seconds
        ));
        self.training.push(TrainingRecord {
            data: block.to_string(),
            // relative to the output directory, so two runs of a seed write the same bytes
            decoder: out
                .strip_prefix(&self.ctx.out)
                .unwrap_or(&out)
                .display()
                .to_string(),
            windows: summary.windows,
            val_accuracy: summary.val_accuracy(),
        });
        self.bar.inc(1);
        Ok(out)
    }

    /// Day 1's decoder training: the open-loop block, the seed EEGNet + KF on it, the decorrelated block
    /// (adapting), and EEGNet + KF trained on that; returns the decorrelated-trained decoder.
    pub(crate) async fn day1_decoder(&mut self) -> Result<PathBuf> {
        let open = self
            .block(
                BlockSpec {
                    name: "d1-b01-open_loop".into(),
                    day: 1,
                    block: 1,
                    task: TaskConfig::OpenLoop(self.plan.open_loop.clone()),
                    adapt: false,
                    decoder: None,
                    save_decoder: None,
                    copilot: None,
                },
                "day1",
                false,
            )
            .await?;
        let seed_decoder = self
            .train(
                &open.recording,
                "d1-b01-open_loop",
                self.decoder_dir("d1-seed"),
            )
            .await?;
        let decorrelated = self
            .block(
                BlockSpec {
                    name: "d1-b02-decorrelated".into(),
                    day: 1,
                    block: 2,
                    task: TaskConfig::Decorrelated(self.plan.decorrelated.clone()),
                    adapt: true,
                    decoder: Some(seed_decoder),
                    save_decoder: Some(self.decoder_dir("d1-b02-decorrelated")),
                    copilot: None,
                },
                "day1",
                false,
            )
            .await?;
        self.train(
            &decorrelated.recording,
            "d1-b02-decorrelated",
            self.decoder_dir("d1-decorrelated-trained"),
        )
        .await
    }

    pub(crate) fn center_out(&self, radial_trials: usize, diameter: f64) -> TaskConfig {
        TaskConfig::CenterOut(CenterOutConfig {
            radial_trials,
            diameter,
            ..self.plan.center_out.clone()
        })
    }

    /// Center-out blocks with CLDA (if `adapt`) from `decoder`, then the evaluation blocks; returns the
    /// decoder the day ends with.
    pub(crate) async fn center_out_day(
        &mut self,
        day: u32,
        first_block: u32,
        adaptation_blocks: usize,
        adapt: bool,
        arm: &str,
        mut decoder: PathBuf,
    ) -> Result<PathBuf> {
        let rule = self.plan.difficulty.clone();
        let mut level = 0;
        let mut b = first_block;
        for _ in 0..adaptation_blocks {
            let name = format!("d{day}-b{b:02}-center_out-{arm}");
            let save = adapt.then(|| self.decoder_dir(&name));
            let spec = BlockSpec {
                name,
                day,
                block: b,
                task: self.center_out(self.plan.center_out.radial_trials, rule.diameter(level)),
                adapt,
                decoder: Some(decoder.clone()),
                save_decoder: save.clone(),
                copilot: None,
            };
            self.block(spec, arm, false).await?;
            level = rule.next_level(level, &self.blocks.last().expect("just run").metrics);
            if let Some(s) = save {
                decoder = s;
            }
            b += 1;
        }
        for (i, &d) in rule.diameters.iter().enumerate() {
            let spec = BlockSpec {
                name: format!("d{day}-b{b:02}-evaluation{}-{arm}", i + 1),
                day,
                block: b,
                task: self.center_out(self.plan.evaluation_radial_trials, d),
                adapt: false,
                decoder: Some(decoder.clone()),
                save_decoder: None,
                copilot: None,
            };
            self.block(spec, arm, true).await?;
            b += 1;
        }
        Ok(decoder)
    }
}

/// Creates `dir` and its parents.
fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| files::FileError::new(dir, &e).into())
}

/// Writes `value` as pretty JSON and a newline to `path`.
pub(crate) fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| StudyError::Format(format!("{} as JSON: {e}", path.display())))?;
    Ok(files::write(path, text + "\n")?)
}

/// Refuses an output directory that holds an earlier session's results or recordings (`metrics.json`,
/// a `dayN/` directory with files in it), before anything is written: a new session would
/// truncate the earlier trial files and fail on its recordings half-way.
fn refuse_used_out(out: &std::path::Path) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(out) else {
        return Ok(()); // not there yet
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let used = name == "metrics.json"
            || (name.starts_with("day")
                && std::fs::read_dir(entry.path()).is_ok_and(|mut d| d.next().is_some()));
        if used {
            return Err(StudyError::Options(format!(
                "{} already holds a session ({name}); give a new --out (nothing of it is overwritten)",
                out.display()
            )));
        }
    }
    Ok(())
}

/// The default output directory under `root`: `session`, or the first of `session-2`, `session-3`,
/// ... that holds no earlier session.
fn free_out_dir(root: &Path) -> PathBuf {
    (1..)
        .map(|k| match k {
            1 => root.join("session"),
            k => root.join(format!("session-{k}")),
        })
        .find(|dir| refuse_used_out(dir).is_ok())
        .expect("a free output directory")
}

/// A session that stopped before its end: says where the finished blocks' figures are, closes the
/// place it ran on, and gives back why it stopped.
async fn stopped_half_way(r: Runner, metrics: &Path, e: StudyError) -> StudyError {
    eprintln!(
        "the session stopped; the {} finished blocks are in {}",
        r.blocks.len(),
        metrics.display()
    );
    let _ = r.close().await;
    e
}

/// Runs the session of `opts` to its end: every block, the trainings between them, `metrics.json` and
/// the printed tables.
pub async fn run(opts: &SessionOptions) -> Result<()> {
    if opts.task == DayTask::CenterOut && opts.decoder.is_some() {
        return Err(StudyError::Options(
            "--decoder is for the robot tasks (--task robot-paired | robot-sequence)".into(),
        ));
    }
    let plan = opts.plan.clone();
    let clock = Clock::default();
    // refused here, before the day starts, rather than by the first closed-loop block's manifest
    clock.check_tick_ms("the plan's dsp.stride_ms", plan.dsp.stride_ms)?;
    let out = match &opts.out {
        Some(dir) => {
            refuse_used_out(dir)?;
            dir.clone()
        }
        None => free_out_dir(Path::new("out")),
    };
    eprintln!("output: {}", out.display());
    create_dir(&out)?;
    let plan_text = toml::to_string_pretty(&plan)
        .map_err(|e| StudyError::Format(format!("the plan as TOML: {e}")))?;
    files::write(&out.join("plan.toml"), plan_text)?;
    aibmi_amplifier::sim::Profile::resolve(&opts.profile)?;
    let rerun = opts.rerun.clone();
    let evals = plan.difficulty.diameters.len() as u64;
    let per_later_day = plan.later_adaptation_blocks as u64 + evals;
    let steps = 4
        + plan.adaptation_blocks as u64
        + evals
        + 2 * u64::from(opts.days.saturating_sub(1)) * per_later_day;
    let bar = ProgressBar::new(steps);
    bar.set_style(
        ProgressStyle::with_template("{spinner} step {pos}/{len} [{bar:30}] {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let started = std::time::Instant::now();
    let ctx = SessionContext {
        rerun: rerun.clone(),
        clock,
        ..SessionContext::of_plan(&plan, &opts.profile, opts.seed, opts.speed, &out)
    };
    let place = match &opts.lab {
        None => Place::Local(open_session(&ZenohConfig::default()).await?),
        Some(lab) => {
            let hosts = session_hosts(lab, opts);
            let c = Coordinator::connect(lab, &hosts, out.join(LAB_INPUTS)).await?;
            eprintln!("lab {}: hosts {}", lab.lab, c.host_line());
            Place::Lab(Box::new(c))
        }
    };
    let mut r = Runner::new(place, ctx, plan.clone(), bar);
    if let DayTask::Robot(kind) = opts.task {
        r.bar.set_length(match opts.decoder {
            Some(_) => 1,
            None => 5 + plan.adaptation_blocks as u64 + evals,
        });
        let outcome =
            robot::robot_day(&mut r, kind, plan.robot.clone(), opts.decoder.clone()).await;
        r.bar.finish_and_clear();
        let robot_blocks = outcome.as_ref().map(|(b, _)| b.clone()).unwrap_or_default();
        let metrics = robot::RobotSessionMetrics {
            schema: 1,
            profile: opts.profile.clone(),
            seed: opts.seed,
            blocks: r.blocks.clone(),
            training: r.training.clone(),
            robot_blocks: robot_blocks.clone(),
            stopped: outcome.as_ref().err().map(ToString::to_string),
        };
        let path = out.join("metrics.json");
        write_json(&path, &metrics)?;
        report::print_blocks(&r.blocks);
        robot::print_robot(&robot_blocks);
        if let Err(e) = outcome {
            return Err(stopped_half_way(r, &path, e).await);
        }
        println!(
            "\nsession finished in {:.0} s; metrics: {}",
            started.elapsed().as_secs_f64(),
            path.display()
        );
        return r.close().await;
    }
    let outcome = cursor_days(&mut r, &plan, opts.days).await;
    r.bar.finish_and_clear();
    // a session that stopped half-way still writes the figures of the blocks it finished
    let day_summary = report::summarise_days(&r.blocks, opts.days);
    let metrics = SessionMetrics {
        schema: 1,
        profile: opts.profile.clone(),
        seed: opts.seed,
        days: opts.days,
        blocks: r.blocks.clone(),
        training: r.training.clone(),
        day_summary: day_summary.clone(),
        stopped: outcome.as_ref().err().map(ToString::to_string),
    };
    let path = out.join("metrics.json");
    write_json(&path, &metrics)?;
    report::print_blocks(&r.blocks);
    report::print_days(&day_summary);
    if let Err(e) = outcome {
        return Err(stopped_half_way(r, &path, e).await);
    }
    let wall = started.elapsed().as_secs_f64();
    println!(
        "\nsession finished in {wall:.0} s; closed-loop blocks: {:.0} s simulated in {:.1} s ({:.0}x real time)",
        r.simulated_closed_loop_s,
        r.closed_loop_wall_s,
        r.simulated_closed_loop_s / r.closed_loop_wall_s.max(1e-9)
    );
    println!("metrics: {}", path.display());
    if let Some(RerunTarget::Save { path }) = &rerun {
        println!(
            "view: {} (open with `rerun {}`)",
            path.display(),
            path.display()
        );
    }
    r.close().await
}

/// Where a lab session stages the inputs its agents fetch, inside its output folder (removed when the
/// session ends).
const LAB_INPUTS: &str = ".lab-inputs";

/// The hosts a session on `lab` needs: those of the kinds its blocks run, and the training host.
fn session_hosts(lab: &LabFile, opts: &SessionOptions) -> std::collections::BTreeSet<String> {
    let mut kinds = vec![
        "amplifier",
        "dsp",
        "decoder",
        "clda",
        "referee",
        "recorder",
        crate::lab::TRAINING,
    ];
    if matches!(opts.task, DayTask::Robot(_)) {
        kinds.extend(["arm", "vision"]);
    }
    if opts.rerun.is_some() {
        kinds.push("viz");
    }
    kinds
        .into_iter()
        .map(|k| lab.host_of(k).to_owned())
        .collect()
}

/// Day 1 and the later days of both arms.
async fn cursor_days(r: &mut Runner, plan: &SessionPlan, days: u32) -> Result<()> {
    let closed_loop = r.day1_decoder().await?;
    let day1 = r
        .center_out_day(1, 3, plan.adaptation_blocks, true, "day1", closed_loop)
        .await?;
    // later days, both arms from day 1's decoder
    for (arm, adapt) in [("clda", true), ("fixed", false)] {
        let mut decoder = day1.clone();
        for day in 2..=days {
            decoder = r
                .center_out_day(day, 1, plan.later_adaptation_blocks, adapt, arm, decoder)
                .await?;
        }
    }
    Ok(())
}

/// One evaluation block: its figures and its trials.
pub type EvaluatedBlock = (BlockMetrics, Vec<TrialRecord>);

/// The blocks of `aibmi eval copilot --user sim-eeg`: the simulated participant's day-1 decoder (open loop,
/// decorrelated block, EEGNet + KF, one center-out block with CLDA at the largest targets; reused from
/// `out` when it is there), then one center-out block per copilot, the decoder fixed, with
/// the same targets and the same participant noise for every copilot (`task`: the block, its size, hold
/// and trials); returns each block's metrics and trials.
pub async fn copilot_blocks(
    profile: &str,
    seed: u64,
    out: &Path,
    copilots: &[(String, aibmi_copilot::CopilotConfig)],
    task: &CenterOutConfig,
) -> Result<Vec<EvaluatedBlock>> {
    aibmi_amplifier::sim::Profile::resolve(profile)?;
    let plan = SessionPlan::default();
    create_dir(out)?;
    let place = Place::Local(open_session(&ZenohConfig::default()).await?);
    let bar = ProgressBar::new(5 + copilots.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} step {pos}/{len} [{bar:30}] {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let ctx = SessionContext::of_plan(&plan, profile, seed, Speed::Fast, out);
    let mut r = Runner::new(place, ctx, plan.clone(), bar);
    let adapted = r.decoder_dir("d1-b03-center_out-day1");
    if adapted.join("decoder.toml").is_file() {
        r.bar
            .suspend(|| eprintln!("reusing the decoder in {}", adapted.display()));
        r.bar.inc(5);
    } else {
        let trained = r.day1_decoder().await?;
        r.block(
            BlockSpec {
                name: "d1-b03-center_out-day1".into(),
                day: 1,
                block: 3,
                task: r.center_out(plan.center_out.radial_trials, plan.difficulty.diameter(0)),
                adapt: true,
                decoder: Some(trained),
                save_decoder: Some(adapted.clone()),
                copilot: None,
            },
            "day1",
            false,
        )
        .await?;
    }
    // each evaluation run records into names of its own: recordings are never overwritten, and a
    // second run on the same decoder must not fail on the first run's files
    let run = (1..)
        .find(|k| {
            !out.join("day1")
                .join(format!("d1-eval{k}-copilot1.mcap"))
                .exists()
        })
        .expect("a free run number");
    let mut metrics = Vec::new();
    for (i, (label, config)) in copilots.iter().enumerate() {
        let spec = BlockSpec {
            name: format!("d1-eval{run}-copilot{}", i + 1),
            day: 1,
            // the same block number for every copilot: the same targets and participant noise
            block: 20,
            task: TaskConfig::CenterOut(task.clone()),
            adapt: false,
            decoder: Some(adapted.clone()),
            save_decoder: None,
            copilot: Some(config.clone()),
        };
        let result = r.block(spec, label, true).await?;
        let mut m = r.blocks.last().expect("just run").metrics.clone();
        m.copilot = label.clone();
        metrics.push((m, result.records));
    }
    r.bar.finish_and_clear();
    r.close().await?;
    Ok(metrics)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_output_directory_is_the_first_free_one() {
        let root = tempfile::tempdir().unwrap();
        assert_eq!(free_out_dir(root.path()), root.path().join("session"));
        // a directory with only a plan (a session that failed before its first block) is reused
        std::fs::create_dir_all(root.path().join("session")).unwrap();
        std::fs::write(root.path().join("session/plan.toml"), "").unwrap();
        assert_eq!(free_out_dir(root.path()), root.path().join("session"));
        std::fs::write(root.path().join("session/metrics.json"), "{}").unwrap();
        std::fs::create_dir_all(root.path().join("session-2/day1")).unwrap();
        std::fs::write(root.path().join("session-2/day1/x.mcap"), "").unwrap();
        assert_eq!(free_out_dir(root.path()), root.path().join("session-3"));
    }
}
