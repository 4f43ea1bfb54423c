//! `aibmi session`: the command line of a simulated study day; the day itself is
//! [`aibmi_study::session`].

use std::path::PathBuf;

use aibmi_amplifier::Speed;
use aibmi_referee::robot::RobotCopilot;
use aibmi_study::robot::RobotTaskKind;
use aibmi_study::{DayTask, SessionOptions, SessionPlan};
use aibmi_viz::RerunTarget;
use anyhow::Result;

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
pub enum RobotCopilotArg {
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
    pub copilot: RobotCopilotArg,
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
    /// Run each block's actors on this lab's hosts, through their agents (`deploy/lab/*.toml`; start
    /// `aibmi agent --lab LAB.toml --host NAME` on each first). Default: every actor in this process.
    #[arg(long, value_name = "LAB.toml")]
    pub lab: Option<PathBuf>,
}

impl SessionArgs {
    /// The plan file with this command line's overrides.
    fn plan(&self) -> Result<SessionPlan> {
        let mut plan = SessionPlan::load(self.plan.as_deref())?;
        let overrides = [
            (self.open_loop_trials, &mut plan.open_loop.trials),
            (self.decorrelated_trials, &mut plan.decorrelated.trials),
            (self.radial_trials, &mut plan.center_out.radial_trials),
            (self.evaluation_trials, &mut plan.evaluation_radial_trials),
            (self.adaptation_blocks, &mut plan.adaptation_blocks),
            (self.max_epochs, &mut plan.max_epochs),
            (self.robot_sets, &mut plan.robot.sets),
        ];
        for (given, key) in overrides {
            if let Some(n) = given {
                *key = n;
            }
        }
        plan.robot.copilot = match self.copilot {
            RobotCopilotArg::None => RobotCopilot::None,
            RobotCopilotArg::Vision => RobotCopilot::Vision,
        };
        Ok(plan)
    }

    /// The session these options ask for.
    pub fn options(&self) -> Result<SessionOptions> {
        Ok(SessionOptions {
            task: match self.task {
                TaskArg::CenterOut => DayTask::CenterOut,
                TaskArg::RobotPaired => DayTask::Robot(RobotTaskKind::Paired),
                TaskArg::RobotSequence => DayTask::Robot(RobotTaskKind::Sequence),
            },
            decoder: self.decoder.clone(),
            profile: self.profile.clone(),
            seed: self.seed,
            days: self.days,
            speed: match self.speed {
                SpeedArg::Fast => Speed::Fast,
                SpeedArg::Realtime => Speed::Realtime,
            },
            out: self.out.clone(),
            plan: self.plan()?,
            rerun: (!self.rerun.is_empty())
                .then(|| RerunTarget::from_words(&self.rerun))
                .transpose()?,
            lab: self
                .lab
                .as_deref()
                .map(aibmi_study::lab::LabFile::load)
                .transpose()?,
        })
    }
}

/// Runs the session of `args`.
pub async fn run(args: &SessionArgs) -> Result<()> {
    Ok(aibmi_study::session::run(&args.options()?).await?)
}
