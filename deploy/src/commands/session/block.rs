//! Runs one block of a session: the actors of a closed (or open) loop on the session's Zenoh peer,
//! lock-stepped, until the referee's block is over; returns its trial records.

use std::path::{Path, PathBuf};

use aibmi_amplifier::{AmplifierConfig, SourceConfig, Speed};
use aibmi_arm::ArmConfig;
use aibmi_decoder::CldaConfig;
use aibmi_decoder::actor::DecoderConfig;
use aibmi_decoder::trainer_actor::TrainerConfig;
use aibmi_dsp::DspConfig;
use aibmi_proto::SessionKeys;
use aibmi_recorder::RecorderConfig;
use aibmi_referee::robot::RobotTrial;
use aibmi_referee::{RefereeConfig, TaskConfig, TrialRecord, VelocityFrom};
use aibmi_runtime::{NodeSpec, RestartPolicy, Session, run_nodes};
use aibmi_vision::source::CameraConfig;
use aibmi_vision::{CameraModel, RenderConfig, VisionConfig};
use aibmi_viz::{RerunTarget, VizConfig};
use anyhow::{Context, Result, bail};

use crate::manifest::ActorConfig;

/// Longest simulated block (s): a cap, the referee ends a block long before.
const MAX_BLOCK_S: f64 = 4.0 * 3600.0;

/// What every block of a session shares.
#[derive(Debug, Clone)]
pub struct SessionContext {
    /// Participant profile.
    pub profile: String,
    /// Session seed.
    pub seed: u64,
    /// Fast (lock-step) or real-time pacing.
    pub speed: Speed,
    /// Output directory.
    pub out: PathBuf,
    /// Adaptation constants.
    pub clda: CldaConfig,
    /// Where the live view goes, if anywhere (a saved view is written per block, then joined).
    pub rerun: Option<RerunTarget>,
}

/// The `.rrd` a block's view is saved to before it is appended to the session's file.
pub fn block_rrd(ctx: &SessionContext, spec: &BlockSpec) -> PathBuf {
    ctx.out
        .join(format!("day{}", spec.day))
        .join(format!("{}.rrd", spec.name))
}

/// One block to run.
#[derive(Debug, Clone)]
pub struct BlockSpec {
    /// File-name stem and Zenoh session suffix (`d1-b03-center_out`).
    pub name: String,
    /// Study day (1-based).
    pub day: u32,
    /// Block number in the day (1-based).
    pub block: u32,
    /// The task.
    pub task: TaskConfig,
    /// The CLDA trainer adapts the decoder.
    pub adapt: bool,
    /// Decoder directory to run (closed loop).
    pub decoder: Option<PathBuf>,
    /// Where an adapting block saves the adapted decoder.
    pub save_decoder: Option<PathBuf>,
    /// A copilot between the decoder and the referee (closed loop).
    pub copilot: Option<aibmi_copilot::CopilotConfig>,
}

/// What a block left.
#[derive(Debug, Clone)]
pub struct BlockResult {
    /// Its trials (cursor tasks).
    pub records: Vec<TrialRecord>,
    /// Its trials (robot tasks).
    pub robot: Vec<RobotTrial>,
    /// Its recording.
    pub recording: PathBuf,
    /// Wall time (s).
    pub wall_s: f64,
    /// Simulated time (s) from the last trial's end.
    pub simulated_s: f64,
}

fn read_records<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).with_context(|| format!("a trial in {}", path.display())))
        .collect()
}

/// The actors of `spec` by name.
pub fn block_actors(ctx: &SessionContext, spec: &BlockSpec) -> Result<Vec<(String, ActorConfig)>> {
    let dir = ctx.out.join(format!("day{}", spec.day));
    let open_loop = matches!(spec.task, TaskConfig::OpenLoop(_));
    let mut actors: Vec<(String, ActorConfig)> = Vec::new();
    let referee = RefereeConfig {
        task: spec.task.clone(),
        seed: ctx
            .seed
            .wrapping_mul(1_000_003)
            .wrapping_add(u64::from(spec.day) * 100 + u64::from(spec.block)),
        adapt: spec.adapt,
        trials_path: Some(dir.join(format!("{}.trials.jsonl", spec.name))),
        wait_for: vec!["amplifier".into()],
        velocity_from: if spec.copilot.is_some() && !open_loop {
            VelocityFrom::Copilot
        } else {
            VelocityFrom::Decoder
        },
        ..RefereeConfig::default()
    };
    actors.push(("referee".into(), ActorConfig::Referee(referee)));
    actors.push((
        "recorder".into(),
        ActorConfig::Recorder(RecorderConfig {
            path: dir.join(format!("{}.mcap", spec.name)),
            flush_ms: 500,
            end_topics: if open_loop {
                vec!["eeg/end".into()]
            } else {
                vec!["eeg/end".into(), "dsp/end".into()]
            },
            end_grace_s: 10.0,
            // recomputed from the raw EEG when needed (aibmi analyze): half the bytes; camera
            // previews are for the live view only
            skip_topics: vec!["dsp/window".into(), "vision/frame".into()],
        }),
    ));
    if !open_loop {
        let Some(decoder) = spec.decoder.clone() else {
            bail!("block {}: a closed-loop block needs a decoder", spec.name);
        };
        actors.push(("dsp".into(), ActorConfig::Dsp(DspConfig::default())));
        actors.push((
            "decoder".into(),
            ActorConfig::Decoder(DecoderConfig {
                decoder_dir: decoder.clone(),
                lockstep: true,
            }),
        ));
        if let Some(copilot) = &spec.copilot {
            actors.push((
                "copilot".into(),
                ActorConfig::Copilot(aibmi_copilot::CopilotConfig {
                    lockstep: true,
                    ..copilot.clone()
                }),
            ));
        }
        if spec.task.is_robot() {
            actors.push(("arm".into(), ActorConfig::Arm(ArmConfig::default())));
            let camera = CameraConfig::Sim {
                render: RenderConfig::default(),
                model: CameraModel::nominal(),
                seed: ctx.seed.wrapping_add(u64::from(spec.block)),
            };
            actors.push((
                "vision".into(),
                ActorConfig::Vision(VisionConfig {
                    camera,
                    ..VisionConfig::default()
                }),
            ));
        }
        if spec.adapt {
            actors.push((
                "clda".into(),
                ActorConfig::Clda(TrainerConfig {
                    decoder_dir: decoder,
                    save_dir: spec.save_decoder.clone(),
                    clda: ctx.clda.clone(),
                }),
            ));
        }
    }
    if let Some(target) = &ctx.rerun {
        let target = match target {
            RerunTarget::Save { .. } => RerunTarget::Save {
                path: block_rrd(ctx, spec),
            },
            live => live.clone(),
        };
        actors.push((
            "viz".into(),
            ActorConfig::Viz(VizConfig {
                recording: Some(format!("s{}-{}", ctx.seed, spec.name)),
                end_topics: if open_loop {
                    vec!["eeg/end".into()]
                } else {
                    vec!["eeg/end".into(), "dsp/end".into()]
                },
                ..VizConfig::new(target)
            }),
        ));
    }
    // the referee waits for the amplifier instead (the participant needs its first screen), and a
    // mutual wait would hold both at the end
    let wait_for = actors
        .iter()
        .map(|(n, _)| n.clone())
        .filter(|n| n != "referee")
        .collect();
    actors.push((
        "amplifier".into(),
        ActorConfig::Amplifier(AmplifierConfig {
            source: SourceConfig::Sim {
                profile: ctx.profile.clone(),
                seed: ctx.seed,
                day: spec.day - 1,
                line_hz: 60.0,
                duration_s: MAX_BLOCK_S,
                follow_task: true,
                block: spec.block,
            },
            chunk_ms: 50.0,
            speed: ctx.speed,
            wait_for,
        }),
    ));
    Ok(actors)
}

/// Runs `spec` to its end on `session`.
pub async fn run_block(
    session: &Session,
    ctx: &SessionContext,
    spec: &BlockSpec,
) -> Result<BlockResult> {
    let actors = block_actors(ctx, spec)?;
    let keys =
        SessionKeys::new(&format!("s{}-{}", ctx.seed, spec.name)).map_err(anyhow::Error::msg)?;
    let specs: Vec<NodeSpec> = actors
        .iter()
        .map(|(n, c)| crate::commands::run::spec(n, c, None))
        .collect();
    let started = std::time::Instant::now();
    let report = run_nodes(session, &keys, specs, RestartPolicy::default())
        .await
        .map_err(anyhow::Error::msg)?;
    if let Some(actor) = report.gave_up {
        bail!("block {}: actor {actor} failed too often", spec.name);
    }
    let wall_s = started.elapsed().as_secs_f64();
    let trials_path = actors
        .iter()
        .find_map(|(_, c)| match c {
            ActorConfig::Referee(r) => r.trials_path.clone(),
            _ => None,
        })
        .expect("the referee writes its trials");
    // a restarted referee ran the block over in a file of its own: the newest holds the whole block
    let trials_path = aibmi_runtime::newest_part(&trials_path);
    let recording = actors
        .iter()
        .find_map(|(_, c)| match c {
            ActorConfig::Recorder(r) => Some(r.path.clone()),
            _ => None,
        })
        .expect("a recorder");
    let (records, robot): (Vec<TrialRecord>, Vec<RobotTrial>) = if spec.task.is_robot() {
        (Vec::new(), read_records(&trials_path)?)
    } else {
        (read_records(&trials_path)?, Vec::new())
    };
    let span = |a: Option<(u64, u64)>, b: Option<(u64, u64)>| {
        a.zip(b)
            .map_or(0.0, |((s, _), (_, e))| (e - s) as f64 / 1000.0)
    };
    let simulated_s = if spec.task.is_robot() {
        span(
            robot.first().map(|r| (r.start_sample, r.end_sample)),
            robot.last().map(|r| (r.start_sample, r.end_sample)),
        )
    } else {
        span(
            records.first().map(|r| (r.start_sample, r.end_sample)),
            records.last().map(|r| (r.start_sample, r.end_sample)),
        )
    };
    Ok(BlockResult {
        records,
        robot,
        recording,
        wall_s,
        simulated_s,
    })
}
