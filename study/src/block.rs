//! Runs one block of a session: the actors of a closed (or open) loop on the session's Zenoh peer,
//! lock-stepped, until the referee's block is over; returns its trial records.

use std::path::{Path, PathBuf};

use crate::error::{Result, StudyError};
use aibmi_amplifier::{AmplifierConfig, SourceConfig, Speed};
use aibmi_arm::ArmConfig;
use aibmi_decoder::CldaConfig;
use aibmi_decoder::actor::DecoderConfig;
use aibmi_decoder::trainer_actor::TrainerConfig;
use aibmi_dsp::DspConfig;
use aibmi_proto::keys::{
    CONTROL_RESUME, DSP_END, DSP_WINDOW, EEG_END, STATUS_ACTORS, VISION_FRAME,
};
use aibmi_proto::{Clock, SessionKeys};
use aibmi_recorder::RecorderConfig;
use aibmi_referee::robot::RobotTrial;
use aibmi_referee::{RefereeConfig, TaskConfig, TrialRecord, VelocityFrom};
use aibmi_runtime::{RestartPolicy, Session, run_nodes};
use aibmi_vision::VisionConfig;
use aibmi_vision::source::CameraConfig;
use aibmi_viz::{RerunTarget, VizConfig};

use crate::coordinator::Coordinator;
use crate::manifest::{ActorConfig, Manifest, ManifestFile};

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
    /// The DSP of the closed-loop blocks (its mains frequency is the simulated participant's; its window
    /// stride, one tick, is the amplifier's chunk).
    pub dsp: DspConfig,
    /// The robot blocks' arm driver.
    pub arm: ArmConfig,
    /// The robot blocks' camera and detector.
    pub vision: VisionConfig,
    /// The clock every block runs on.
    pub clock: Clock,
}

impl SessionContext {
    /// The context of a session of `plan` for `profile` and `seed`, paced at `speed`, its files in
    /// `out`, on the default clock and without a live view.
    pub fn of_plan(
        plan: &crate::plan::SessionPlan,
        profile: &str,
        seed: u64,
        speed: Speed,
        out: &Path,
    ) -> SessionContext {
        SessionContext {
            profile: profile.to_owned(),
            seed,
            speed,
            out: out.to_path_buf(),
            clda: plan.clda.clone(),
            rerun: None,
            dsp: plan.dsp.clone(),
            arm: plan.arm.clone(),
            vision: plan.vision.clone(),
            clock: Clock::default(),
        }
    }
}

/// The folder of a block's files, relative to the session's output directory.
fn day_dir(spec: &BlockSpec) -> PathBuf {
    PathBuf::from(format!("day{}", spec.day))
}

/// The `.rrd` a block's view is saved to before it is appended to the session's file.
pub fn block_rrd(ctx: &SessionContext, spec: &BlockSpec) -> PathBuf {
    ctx.out
        .join(day_dir(spec))
        .join(format!("{}.rrd", spec.name))
}

/// The manifest a block runs from: `DIR/dayD/NAME.manifest.toml`. `aibmi run --manifest` runs it again
/// alone (its outputs relative to `--out`, its inputs where the session had them).
pub fn block_manifest(ctx: &SessionContext, spec: &BlockSpec) -> PathBuf {
    ctx.out
        .join(day_dir(spec))
        .join(format!("{}.manifest.toml", spec.name))
}

/// An input path as the block's manifest holds it: absolute, so that the block runs again from any
/// working directory.
fn input_path(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).map_err(|e| aibmi_proto::FileError::new(path, &e).into())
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

/// The trials of a trial file (JSON lines, [`aibmi_referee`]'s records); an error names the file and
/// the line.
pub fn read_trials<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    let text = aibmi_proto::files::read_text(path)?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(n, l)| {
            serde_json::from_str(l).map_err(|e| {
                StudyError::Format(format!(
                    "{} line {}: a trial record: {e}",
                    path.display(),
                    n + 1
                ))
            })
        })
        .collect()
}

/// A seed derived from the session's, kept to the 63 bits a TOML integer holds (unchanged for every
/// seed the derivation does not carry past 2^63).
fn manifest_seed(seed: u64) -> u64 {
    seed & i64::MAX as u64
}

/// The actors of `spec` by name. Output paths are relative to the session's output directory, inputs
/// absolute.
pub fn block_actors(ctx: &SessionContext, spec: &BlockSpec) -> Result<Vec<(String, ActorConfig)>> {
    if ctx.seed > i64::MAX as u64 {
        return Err(StudyError::Options(format!(
            "seed {} is above {}, the largest a block's manifest holds",
            ctx.seed,
            i64::MAX
        )));
    }
    let dir = day_dir(spec);
    let open_loop = matches!(spec.task, TaskConfig::OpenLoop(_));
    // the open loop has no DSP: the raw stream's end is the block's
    let end_topics: Vec<String> = if open_loop {
        vec![EEG_END.suffix.into()]
    } else {
        vec![EEG_END.suffix.into(), DSP_END.suffix.into()]
    };
    let mut actors: Vec<(String, ActorConfig)> = Vec::new();
    let referee = RefereeConfig {
        task: spec.task.clone(),
        seed: manifest_seed(
            ctx.seed
                .wrapping_mul(1_000_003)
                .wrapping_add(u64::from(spec.day) * 100 + u64::from(spec.block)),
        ),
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
            end_topics: end_topics.clone(),
            // recomputed from the raw EEG when needed (aibmi analyze): half the bytes; camera
            // previews are for the live view only
            skip_topics: vec![DSP_WINDOW.suffix.into(), VISION_FRAME.suffix.into()],
            ..RecorderConfig::new(dir.join(format!("{}.mcap", spec.name)))
        }),
    ));
    if !open_loop {
        let Some(decoder) = &spec.decoder else {
            return Err(StudyError::Options(format!(
                "block {}: a closed-loop block needs a decoder",
                spec.name
            )));
        };
        let decoder = input_path(decoder)?;
        actors.push(("dsp".into(), ActorConfig::Dsp(ctx.dsp.clone())));
        actors.push((
            "decoder".into(),
            ActorConfig::Decoder(DecoderConfig {
                decoder_dir: decoder.clone(),
                lockstep: true,
            }),
        ));
        if let Some(copilot) = &spec.copilot {
            let mut copilot = aibmi_copilot::CopilotConfig {
                lockstep: true,
                ..copilot.clone()
            };
            if let aibmi_copilot::CopilotChoice::Onnx { path } = &mut copilot.copilot {
                *path = input_path(path)?;
            }
            actors.push(("copilot".into(), ActorConfig::Copilot(copilot)));
        }
        if spec.task.is_robot() {
            actors.push(("arm".into(), ActorConfig::Arm(ctx.arm.clone())));
            let mut vision = ctx.vision.clone();
            if let CameraConfig::Sim { seed, .. } = &mut vision.camera {
                *seed = manifest_seed(ctx.seed.wrapping_add(u64::from(spec.block)));
            }
            if let Some(c) = &mut vision.calibration {
                *c = input_path(c)?;
            }
            if let aibmi_vision::DetectorConfig::Onnx(d) = &mut vision.detector {
                d.path = input_path(&d.path)?;
            }
            actors.push(("vision".into(), ActorConfig::Vision(vision)));
        }
        if spec.adapt {
            actors.push((
                "clda".into(),
                ActorConfig::Clda(TrainerConfig {
                    decoder_dir: decoder,
                    // an output: relative to the session's directory when inside it
                    save_dir: spec
                        .save_decoder
                        .as_ref()
                        .map(|d| match d.strip_prefix(&ctx.out) {
                            Ok(inside) => Ok(inside.to_path_buf()),
                            Err(_) => input_path(d),
                        })
                        .transpose()?,
                    clda: ctx.clda.clone(),
                }),
            ));
        }
    }
    if let Some(target) = &ctx.rerun {
        let target = match target {
            RerunTarget::Save { .. } => RerunTarget::Save {
                path: dir.join(format!("{}.rrd", spec.name)),
            },
            live => live.clone(),
        };
        actors.push((
            "viz".into(),
            ActorConfig::Viz(VizConfig {
                recording: Some(format!("s{}-{}", ctx.seed, spec.name)),
                end_topics,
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
                profile: if ctx.profile.ends_with(".toml") {
                    input_path(Path::new(&ctx.profile))?.display().to_string()
                } else {
                    ctx.profile.clone()
                },
                seed: ctx.seed,
                day: spec.day - 1,
                line_hz: ctx.dsp.line_hz,
                duration_s: MAX_BLOCK_S,
                follow_task: true,
                block: spec.block,
            },
            chunk_ms: None,
            speed: ctx.speed,
            wait_for,
        }),
    ));
    Ok(actors)
}

/// Writes `spec`'s manifest and loads it back through the manifest loader (kinds, configurations, links),
/// with its outputs placed in the session's directory.
pub fn block_manifest_loaded(ctx: &SessionContext, spec: &BlockSpec) -> Result<Manifest> {
    let actors = block_actors(ctx, spec)?;
    let path = block_manifest(ctx, spec);
    ManifestFile::of(&format!("s{}-{}", ctx.seed, spec.name), ctx.clock, &actors)?.write(&path)?;
    let mut manifest = Manifest::load(&path)?;
    // what the file says must be what the session meant to run, or a re-run would differ
    for (name, config) in &actors {
        if format!("{config:?}") != format!("{:?}", manifest.actors[name]) {
            return Err(StudyError::Manifest(format!(
                "{}: actor {name} does not read back as written",
                path.display()
            )));
        }
    }
    manifest.place_outputs(&ctx.out);
    Ok(manifest)
}

/// Where the recorder of `manifest` writes, if it has one.
pub(crate) fn recording_of(manifest: &Manifest) -> Option<PathBuf> {
    manifest.actors.values().find_map(|c| match c {
        ActorConfig::Recorder(r) => Some(r.path.clone()),
        _ => None,
    })
}

/// Where a session's blocks run.
pub enum Place {
    /// Every actor in this process, on this Zenoh session.
    Local(Session),
    /// Each actor on the host its lab places its kind on, through the hosts' agents.
    Lab(Box<Coordinator>),
}

/// Runs every actor of `manifest` in this process on `session` until they finish; fails naming `what`
/// (`block NAME`) when an actor failed too often.
pub async fn run_in_process(session: &Session, manifest: &Manifest, what: &str) -> Result<()> {
    let keys = SessionKeys::new(&manifest.file.session)?;
    let names: Vec<String> = manifest.actors.keys().cloned().collect();
    let specs = manifest.specs(&names);
    let clock = manifest.file.clock;
    let _resumes = resume_after_restarts(session, &keys, manifest).await?;
    let report = run_nodes(session, &keys, clock, specs, RestartPolicy::default()).await?;
    match report.gave_up {
        Some(actor) => Err(StudyError::Block(format!(
            "{what}: actor {actor} failed too often"
        ))),
        None => Ok(()),
    }
}

/// Watches the supervisor's restarts and lets the loop go on past a restarted actor that starts on an
/// empty window (a DSP): a `control/resume` with the stream it needs, as a lab's coordinator sends for a
/// lost host's share. Without it a closed loop would wait for screens that need that very stream. The
/// watch ends when the returned guard is dropped.
async fn resume_after_restarts(
    session: &Session,
    keys: &SessionKeys,
    manifest: &Manifest,
) -> Result<aibmi_runtime::AbortOnDrop> {
    let (sub, events) = aibmi_runtime::subscribe_raw(session, &keys.topic(&STATUS_ACTORS)).await?;
    let ahead: std::collections::HashMap<String, u64> = manifest
        .actors
        .keys()
        .map(|n| (n.clone(), crate::resume::after_restart_samples(manifest, n)))
        .filter(|(_, a)| *a > 0)
        .collect();
    let (session, key) = (session.clone(), keys.topic(&CONTROL_RESUME));
    let task = tokio::spawn(async move {
        let _sub = sub;
        while let Ok((_, bytes)) = events.recv_async().await {
            let Ok(m) = aibmi_proto::decode_any(&bytes) else {
                continue;
            };
            let aibmi_proto::AnyMessage::ActorEvent(e) = &m.body else {
                continue;
            };
            let (aibmi_proto::ActorEventKind::Restarted { .. }, Some(&ahead_samples)) =
                (&e.event, ahead.get(&e.actor))
            else {
                continue;
            };
            tracing::warn!(actor = %e.actor, ahead_samples, "restarted on an empty window: the loop resumes past it");
            let resume = aibmi_proto::Resume {
                host: format!("this process ({} restarted)", e.actor),
                ahead_samples,
            };
            if let Ok(bytes) = aibmi_proto::encode(
                &aibmi_proto::Header::new(aibmi_proto::Kind::Resume, 0),
                &resume,
            ) && let Err(err) = aibmi_runtime::publish_raw(&session, &key, bytes).await
            {
                tracing::error!("cannot resume the loop after {} restarted: {err}", e.actor);
            }
        }
    });
    Ok(aibmi_runtime::AbortOnDrop(task))
}

/// Runs `spec` to its end from its manifest, in this process or on the lab's hosts.
pub async fn run_block(
    place: &mut Place,
    ctx: &SessionContext,
    spec: &BlockSpec,
) -> Result<BlockResult> {
    let manifest = block_manifest_loaded(ctx, spec)?;
    let started = std::time::Instant::now();
    let clock = manifest.file.clock;
    match place {
        Place::Local(session) => {
            run_in_process(session, &manifest, &format!("block {}", spec.name)).await?;
        }
        Place::Lab(coordinator) => {
            coordinator
                .run_manifest(&block_manifest(ctx, spec), &ctx.out)
                .await?;
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let trials_path = manifest
        .actors
        .values()
        .find_map(|c| match c {
            ActorConfig::Referee(r) => r.trials_path.clone(),
            _ => None,
        })
        .expect("the referee writes its trials");
    // a restarted referee ran the block over in a file of its own: the newest holds the whole block
    let trials_path = aibmi_runtime::newest_part(&trials_path);
    let recording = recording_of(&manifest).expect("a recorder");
    let (records, robot): (Vec<TrialRecord>, Vec<RobotTrial>) = if spec.task.is_robot() {
        (Vec::new(), read_trials(&trials_path)?)
    } else {
        (read_trials(&trials_path)?, Vec::new())
    };
    let span = |a: Option<(u64, u64)>, b: Option<(u64, u64)>| {
        a.zip(b)
            .map_or(0.0, |((s, _), (_, e))| (e - s) as f64 / clock.raw_rate_hz)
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
