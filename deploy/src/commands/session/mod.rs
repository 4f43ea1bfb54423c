//! `aibmi session`: a simulated study day (or several), in lock-step, faster than real time.
//!
//! Day 1: open loop -> train the seed EEGNet + KF -> decorrelated block (adapting) -> train EEGNet + KF
//! on it -> center-out blocks with CLDA, targets shrinking by SPEC's rule -> one evaluation block per
//! target size. Later days start from the day before's decoder (plug-and-play), in two arms: `clda`
//! keeps adapting, `fixed` never adapts again. Writes `metrics.json` in the output directory.

pub mod block;
pub mod plan;
pub mod report;
pub mod robot;

use std::path::{Path, PathBuf};

use aibmi_amplifier::Speed;
use aibmi_learn::train_decoder::{TrainOptions, train_decoder};
use aibmi_referee::config::{CenterOutConfig, TaskConfig};
use aibmi_referee::{BlockMetrics, TrialRecord};
use aibmi_runtime::{Session, ZenohConfig, open_session};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

use aibmi_viz::RerunTarget;
use block::{BlockResult, BlockSpec, SessionContext, block_rrd, run_block};
use plan::SessionPlan;
use report::{SessionBlock, SessionMetrics, TrainingRecord};

/// Pacing of the simulated participant.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum SpeedArg {
    /// Lock-step, as fast as the CPU allows.
    Fast,
    /// Paced by the wall clock (what a person would see).
    Realtime,
}

/// What the session's day ends with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TaskArg {
    /// Center-out blocks with CLDA and evaluation blocks (the study's cursor days).
    CenterOut,
    /// After the decoder blocks, the robot arm's paired pick-and-place.
    RobotPaired,
    /// After the decoder blocks, the robot arm's sequence pick-and-place.
    RobotSequence,
}

/// The robot block's copilot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CopilotArg {
    /// Hover only.
    None,
    /// The vision copilot (paired: half the trials, the other half by hover).
    Vision,
}

/// `aibmi session` options.
#[derive(clap::Args, Debug)]
pub struct SessionArgs {
    /// The day's task: center-out (cursor days), or a robot task after day 1's decoder blocks.
    #[arg(long, value_enum, default_value = "center-out")]
    pub task: TaskArg,
    /// The robot task's copilot.
    #[arg(long, value_enum, default_value = "vision")]
    pub copilot: CopilotArg,
    /// Robot task: sets of 8 paired trials, or sequence trials.
    #[arg(long)]
    pub robot_sets: Option<usize>,
    /// Robot task: skip day 1's decoder blocks and steer the arm with this decoder directory (a
    /// previous session's `decoders/d1-b05-center_out-day1`, or any `aibmi train eegnet` output).
    #[arg(long)]
    pub decoder: Option<PathBuf>,
    /// Simulated participant profile: healthy, low-snr, or a profile file FILE.toml (`base = "low-snr"`
    /// and the fields to override)
    #[arg(long, default_value = "healthy")]
    pub profile: String,
    /// Seed: the same seed gives the same metrics, byte for byte (at most 2^63 - 1, as a manifest holds).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(..=i64::MAX as u64))]
    pub seed: u64,
    /// Study days (from day 2 on, a `clda` and a `fixed` arm side by side).
    #[arg(long, default_value_t = 1)]
    pub days: u32,
    /// Lock-step as fast as possible, or paced in real time.
    #[arg(long, value_enum, default_value = "fast")]
    pub speed: SpeedArg,
    /// Output directory (recordings, decoders, trial files, metrics.json); it must not hold an earlier
    /// session. Default: `out/session`, or the first of `out/session-2`, `-3`, ... that does not.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Session plan (TOML with the keys of `SessionPlan`); SPEC's lengths otherwise.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// Shorter blocks: open-loop trials.
    #[arg(long)]
    pub open_loop_trials: Option<usize>,
    /// Shorter blocks: decorrelated trials.
    #[arg(long)]
    pub decorrelated_trials: Option<usize>,
    /// Shorter blocks: radial trials per center-out block with CLDA.
    #[arg(long)]
    pub radial_trials: Option<usize>,
    /// Shorter blocks: radial trials per evaluation block.
    #[arg(long)]
    pub evaluation_trials: Option<usize>,
    /// Center-out blocks with CLDA on day 1.
    #[arg(long)]
    pub adaptation_blocks: Option<usize>,
    /// Cap on training epochs per fold.
    #[arg(long)]
    pub max_epochs: Option<usize>,
    /// Live view in rerun 0.36.3: `spawn` (start a viewer), `connect [URL]` (a running one) or
    /// `save FILE.rrd` (every block, one recording each, in one file).
    #[arg(long, num_args = 1..=2, value_names = ["MODE", "URL|FILE"])]
    pub rerun: Vec<String>,
}

impl SessionArgs {
    fn plan(&self) -> Result<SessionPlan> {
        let mut plan: SessionPlan = super::read_toml(self.plan.as_deref())?;
        if let Some(n) = self.open_loop_trials {
            plan.open_loop.trials = n;
        }
        if let Some(n) = self.decorrelated_trials {
            plan.decorrelated.trials = n;
        }
        if let Some(n) = self.radial_trials {
            plan.center_out.radial_trials = n;
        }
        if let Some(n) = self.evaluation_trials {
            plan.evaluation_radial_trials = n;
        }
        if let Some(n) = self.adaptation_blocks {
            plan.adaptation_blocks = n;
        }
        if let Some(n) = self.max_epochs {
            plan.max_epochs = n;
        }
        if let Some(n) = self.robot_sets {
            plan.robot.sets = n;
        }
        // refused here, before the day starts, rather than by the first closed-loop block's manifest
        aibmi_proto::Clock::default()
            .check_tick_ms("the plan's dsp.stride_ms", plan.dsp.stride_ms)
            .map_err(anyhow::Error::msg)?;
        plan.robot.copilot = match self.copilot {
            CopilotArg::None => aibmi_referee::robot::Assist::None,
            CopilotArg::Vision => aibmi_referee::robot::Assist::Vision,
        };
        Ok(plan)
    }
}

/// The session in progress.
struct Runner<'a> {
    session: &'a Session,
    ctx: SessionContext,
    plan: SessionPlan,
    blocks: Vec<SessionBlock>,
    training: Vec<TrainingRecord>,
    bar: ProgressBar,
    simulated_closed_loop_s: f64,
    closed_loop_wall_s: f64,
}

impl<'a> Runner<'a> {
    fn new(
        session: &'a Session,
        ctx: SessionContext,
        plan: SessionPlan,
        bar: ProgressBar,
    ) -> Runner<'a> {
        Runner {
            session,
            ctx,
            plan,
            blocks: Vec::new(),
            training: Vec::new(),
            bar,
            simulated_closed_loop_s: 0.0,
            closed_loop_wall_s: 0.0,
        }
    }

    fn decoder_dir(&self, name: &str) -> PathBuf {
        self.ctx.out.join("decoders").join(name)
    }

    async fn block(&mut self, spec: BlockSpec, arm: &str, evaluation: bool) -> Result<BlockResult> {
        self.bar.set_message(format!("{} ({arm})", spec.name));
        let result = run_block(self.session, &self.ctx, &spec)
            .await
            .with_context(|| format!("block {}", spec.name))?;
        if let Some(RerunTarget::Save { path }) = &self.ctx.rerun {
            aibmi_viz::rrd::append(&block_rrd(&self.ctx, &spec), path, self.blocks.is_empty())
                .with_context(|| format!("the view of block {}", spec.name))?;
        }
        let mut m = BlockMetrics::from_records(spec.task.name(), &result.records, 1000.0);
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

    async fn train(&mut self, data: &Path, block: &str, out: PathBuf) -> Result<PathBuf> {
        self.bar
            .set_message(format!("training EEGNet + KF on {block}"));
        let opts = TrainOptions {
            // the windows the decoder will see online
            dsp: self.plan.dsp.clone(),
            ..TrainOptions::defaults(
                vec![data.display().to_string()],
                out.clone(),
                self.plan.max_epochs,
                false,
            )
        };
        let summary = self
            .bar
            .suspend(|| tokio::task::block_in_place(|| train_decoder(&opts)))
            .with_context(|| format!("training on {block}"))?;
        let chosen = &summary.folds[summary.chosen_fold - 1];
        self.bar.suspend(|| eprintln!(
            "trained on {block}: {} windows, chosen fold {} validation accuracy {:.1} % ({:.0} s)",
            summary.windows,
            summary.chosen_fold,
            100.0 * chosen.val_accuracy,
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
            val_accuracy: chosen.val_accuracy,
        });
        self.bar.inc(1);
        Ok(out)
    }

    /// Day 1's decoder training: the open-loop block, the seed EEGNet + KF on it, the decorrelated block
    /// (adapting), and EEGNet + KF trained on that; returns the decorrelated-trained decoder.
    async fn day1_decoder(&mut self) -> Result<PathBuf> {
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

    fn center_out(&self, radial_trials: usize, diameter: f64) -> TaskConfig {
        TaskConfig::CenterOut(CenterOutConfig {
            radial_trials,
            diameter,
            ..self.plan.center_out.clone()
        })
    }

    /// Center-out blocks with CLDA (if `adapt`) from `decoder`, then the evaluation blocks; returns the
    /// decoder the day ends with.
    async fn center_out_day(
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
            anyhow::bail!(
                "{} already holds a session ({name}); give a new --out (nothing of it is overwritten)",
                out.display()
            );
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

/// Runs the session of `args`.
pub async fn run(args: &SessionArgs) -> Result<()> {
    if matches!(args.task, TaskArg::CenterOut) && args.decoder.is_some() {
        anyhow::bail!("--decoder is for the robot tasks (--task robot-paired | robot-sequence)");
    }
    let plan = args.plan()?;
    let out = match &args.out {
        Some(dir) => {
            refuse_used_out(dir)?;
            dir.clone()
        }
        None => free_out_dir(Path::new("out")),
    };
    eprintln!("output: {}", out.display());
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("plan.toml"), toml::to_string_pretty(&plan)?)
        .context("writing plan.toml")?;
    aibmi_amplifier::sim::Profile::resolve(&args.profile).map_err(anyhow::Error::msg)?;
    let rerun = (!args.rerun.is_empty())
        .then(|| RerunTarget::from_words(&args.rerun))
        .transpose()?;
    let session = open_session(&ZenohConfig::default())
        .await
        .map_err(anyhow::Error::msg)?;
    let evals = plan.difficulty.diameters.len() as u64;
    let per_later_day = plan.later_adaptation_blocks as u64 + evals;
    let steps = 4
        + plan.adaptation_blocks as u64
        + evals
        + 2 * u64::from(args.days.saturating_sub(1)) * per_later_day;
    let bar = ProgressBar::new(steps);
    bar.set_style(
        ProgressStyle::with_template("{spinner} step {pos}/{len} [{bar:30}] {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let started = std::time::Instant::now();
    let ctx = SessionContext {
        profile: args.profile.clone(),
        seed: args.seed,
        speed: match args.speed {
            SpeedArg::Fast => Speed::Fast,
            SpeedArg::Realtime => Speed::Realtime,
        },
        out: out.clone(),
        clda: plan.clda.clone(),
        rerun: rerun.clone(),
        dsp: plan.dsp.clone(),
        arm: plan.arm.clone(),
        vision: plan.vision.clone(),
    };
    let mut r = Runner::new(&session, ctx, plan.clone(), bar);
    let robot_kind = match args.task {
        TaskArg::CenterOut => None,
        TaskArg::RobotPaired => Some(robot::RobotTaskKind::Paired),
        TaskArg::RobotSequence => Some(robot::RobotTaskKind::Sequence),
    };
    if let Some(kind) = robot_kind {
        r.bar.set_length(match args.decoder {
            Some(_) => 1,
            None => 5 + plan.adaptation_blocks as u64 + evals,
        });
        let (robot_blocks, _) =
            robot::robot_day(&mut r, kind, plan.robot.clone(), args.decoder.clone()).await?;
        r.bar.finish_and_clear();
        let metrics = robot::RobotSessionMetrics {
            schema: 1,
            profile: args.profile.clone(),
            seed: args.seed,
            blocks: r.blocks.clone(),
            training: r.training.clone(),
            robot_blocks: robot_blocks.clone(),
        };
        let path = out.join("metrics.json");
        std::fs::write(&path, serde_json::to_string_pretty(&metrics)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
        report::print_blocks(&r.blocks);
        robot::print_robot(&robot_blocks);
        println!(
            "\nsession finished in {:.0} s; metrics: {}",
            started.elapsed().as_secs_f64(),
            path.display()
        );
        session
            .close()
            .await
            .map_err(|e| anyhow::anyhow!("closing zenoh: {e}"))?;
        return Ok(());
    }
    let closed_loop = r.day1_decoder().await?;
    let day1 = r
        .center_out_day(1, 3, plan.adaptation_blocks, true, "day1", closed_loop)
        .await?;
    // later days, both arms from day 1's decoder
    for (arm, adapt) in [("clda", true), ("fixed", false)] {
        let mut decoder = day1.clone();
        for day in 2..=args.days {
            decoder = r
                .center_out_day(day, 1, plan.later_adaptation_blocks, adapt, arm, decoder)
                .await?;
        }
    }
    r.bar.finish_and_clear();
    let day_summary = report::summarise_days(&r.blocks, args.days);
    let metrics = SessionMetrics {
        schema: 1,
        profile: args.profile.clone(),
        seed: args.seed,
        days: args.days,
        blocks: r.blocks.clone(),
        training: r.training.clone(),
        day_summary: day_summary.clone(),
    };
    let path = out.join("metrics.json");
    std::fs::write(&path, serde_json::to_string_pretty(&metrics)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    report::print_blocks(&r.blocks);
    report::print_days(&day_summary);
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
    session
        .close()
        .await
        .map_err(|e| anyhow::anyhow!("closing zenoh: {e}"))?;
    Ok(())
}

/// One evaluation block: its figures and its trials.
pub type EvaluatedBlock = (BlockMetrics, Vec<TrialRecord>);

/// `aibmi eval copilot --user sim-eeg`: the simulated participant's day-1 decoder (open loop,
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
    aibmi_amplifier::sim::Profile::resolve(profile).map_err(anyhow::Error::msg)?;
    let plan = SessionPlan::default();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let session = open_session(&ZenohConfig::default())
        .await
        .map_err(anyhow::Error::msg)?;
    let bar = ProgressBar::new(5 + copilots.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} step {pos}/{len} [{bar:30}] {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let ctx = SessionContext {
        profile: profile.to_owned(),
        seed,
        speed: Speed::Fast,
        out: out.to_path_buf(),
        clda: plan.clda.clone(),
        rerun: None,
        dsp: plan.dsp.clone(),
        arm: plan.arm.clone(),
        vision: plan.vision.clone(),
    };
    let mut r = Runner::new(&session, ctx, plan.clone(), bar);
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
    session
        .close()
        .await
        .map_err(|e| anyhow::anyhow!("closing the Zenoh session: {e}"))?;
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
