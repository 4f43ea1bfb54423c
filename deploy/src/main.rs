//! `aibmi`: parses the command line, loads the manifest, starts the runtime. Nothing more.

mod commands;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// AI-BMI: EEG brain-machine interface with AI copilots.
#[derive(Parser, Debug)]
#[command(name = "aibmi", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run every actor of a manifest in this process, or with `--lab` on the lab's host agents (each
    /// actor on the host the lab places its kind on).
    Run {
        /// The manifest.
        #[arg(long, default_value = "deploy/single.toml")]
        manifest: PathBuf,
        /// Output directory for recordings (with `--lab`, what the agents wrote is copied here).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Override the simulated session's length, seconds.
        #[arg(long)]
        duration_s: Option<f64>,
        /// Run on the host agents of this lab file (`deploy/lab/*.toml`).
        #[arg(long)]
        lab: Option<PathBuf>,
    },
    /// A host's agent: joins the lab's network with the host's endpoints and runs what a coordinator
    /// gives it, until stopped (a service unit keeps it running: deploy/aibmi-agent.service).
    Agent {
        /// The lab file.
        #[arg(long)]
        lab: PathBuf,
        /// This host's name (a key of the lab's [hosts]).
        #[arg(long)]
        host: String,
        /// Its work folder: the inputs it receives and the files its actors write.
        #[arg(long, default_value = "agent")]
        work: PathBuf,
    },
    /// A simulated study day (or days) in lock-step: open loop, decoder training, decorrelated block,
    /// center-out blocks with CLDA and evaluation blocks; prints and writes metrics.json.
    Session(commands::session::SessionArgs),
    /// A simulated robot session in real time with random faults injected into its actors and onto its
    /// topics; checks recovery, loss, the arm's envelope and the recording as it runs.
    Chaos(commands::chaos::ChaosArgs),
    /// Run one host's share of a multi-host manifest.
    Node {
        /// The manifest.
        #[arg(long)]
        manifest: PathBuf,
        /// The host (a key of [hosts]).
        #[arg(long)]
        host: String,
        /// Output directory for recordings.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Override the simulated session's length, seconds.
        #[arg(long)]
        duration_s: Option<f64>,
    },
    /// Run the DSP chain offline over an EDF+/BDF+ file and write the signal after a stage as .npy.
    Dsp {
        /// Input EDF+/BDF+ file.
        #[arg(long = "in")]
        input: PathBuf,
        /// Output .npy (float64, channels x samples).
        #[arg(long)]
        out: PathBuf,
        /// Last stage to run.
        #[arg(long, value_enum, default_value = "resample")]
        until: commands::dsp::Stage,
        /// Drop EOG, trigger and the configured eye/mastoid channels first (the decoder's input).
        #[arg(long)]
        decoding_channels: bool,
        /// DSP config (TOML with the keys of [actors.dsp.config]); SPEC defaults otherwise.
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Recordings.
    Record {
        #[command(subcommand)]
        command: RecordCommand,
    },
    /// Export a recording's raw EEG.
    Export {
        #[command(subcommand)]
        command: ExportCommand,
    },
    /// The camera and the vision detector.
    Vision {
        #[command(subcommand)]
        command: VisionCommand,
    },
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        command: BenchCommand,
    },
    /// Lab Streaming Layer tools.
    Lsl {
        #[command(subcommand)]
        command: LslCommand,
    },
    /// A lab's set-up: its certificates.
    Lab {
        #[command(subcommand)]
        command: LabCommand,
    },
    /// Train models.
    Train {
        #[command(subcommand)]
        command: TrainCommand,
    },
    /// Evaluate models on labelled data.
    Eval {
        #[command(subcommand)]
        command: EvalCommand,
    },
    /// Analyses of a session.
    Analyze {
        #[command(subcommand)]
        command: AnalyzeCommand,
    },
    /// The Kalman filter offline.
    Kf {
        #[command(subcommand)]
        command: KfCommand,
    },
    /// The rerun view.
    Viz {
        #[command(subcommand)]
        command: VizCommand,
    },
    /// The actor kinds a manifest may name, with what each does (the README's table).
    Kinds {
        /// As JSON: each kind's name and summary.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand, Debug)]
enum VizCommand {
    /// What a .rrd holds: its recordings and the rows of each entity.
    Inspect {
        /// The file.
        file: PathBuf,
    },
}

#[derive(Subcommand, Debug)]
enum TrainCommand {
    /// Train EEGNet (k-fold) and write a decoder directory (ONNX model, seed Kalman filter, manifest).
    Eegnet(commands::train::EegnetArgs),
    /// Recurrent PPO for the cursor copilot on the surrogate-user environment; exports ONNX.
    Copilot(commands::train_copilot::TrainCopilotArgs),
}

#[derive(Subcommand, Debug)]
enum EvalCommand {
    /// Window- and trial-level accuracy and confusion of a decoder on labelled data.
    Decoder {
        /// The decoder directory.
        #[arg(long)]
        decoder: PathBuf,
        /// EDF files, .mcap recordings or sim:PROFILE[:SEED[:MINUTES]].
        #[arg(long, num_args = 1.., required = true)]
        data: Vec<String>,
        /// Label map (TOML) for EDF annotations; the built-in EEGMMIDB map otherwise.
        #[arg(long)]
        labels: Option<PathBuf>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Center-out 8 with each copilot, SPEC 7's figures side by side.
    Copilot(commands::eval_copilot::EvalCopilotOptions),
}

#[derive(Subcommand, Debug)]
enum AnalyzeCommand {
    /// Is the target's location decodable from the CNN hidden state (the eye-artefact check)? For the
    /// session's decorrelated-trained decoder and for one trained on its center-out data.
    Decodability {
        /// An `aibmi session --out` directory.
        #[arg(long)]
        session: PathBuf,
        /// Cap on training epochs per fold for the center-out decoder.
        #[arg(long, default_value_t = 500)]
        max_epochs: usize,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand, Debug)]
enum KfCommand {
    /// Decode recorded arrays tick by tick with the actors' KF/CLDA code.
    Run(commands::kf::KfRunArgs),
}

#[derive(Subcommand, Debug)]
enum RecordCommand {
    /// Print topics, message counts, time span and completeness of a recording.
    Inspect {
        /// The MCAP file.
        file: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand, Debug)]
enum ExportCommand {
    /// Write the raw EEG as EDF+ (or BDF+ with --bdf).
    Edf {
        /// The MCAP recording.
        recording: PathBuf,
        /// The EDF file to write.
        out: PathBuf,
        /// 24-bit BDF+ instead of 16-bit EDF+.
        #[arg(long)]
        bdf: bool,
    },
}

#[derive(Subcommand, Debug)]
enum VisionCommand {
    /// The cubes and crosses in an image, in table coordinates (calibrated from its four markers).
    Detect {
        /// The image (PNG, JPEG; 1280 x 800 BGR as the camera gives).
        #[arg(long)]
        image: PathBuf,
        /// The calibration file (four marked table points, TOML).
        #[arg(long)]
        calib: PathBuf,
        /// The detector's settings (TOML, as the vision actor's `detector` table: `kind =
        /// "colour_shape"`, or `kind = "onnx"` with `path`, `input_size` and `labels`); default the
        /// colour-and-shape detector.
        #[arg(long)]
        detector: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// A rendered view of the simulated table, its calibration file, and the truth as JSON.
    Render {
        /// The image to write (PNG).
        #[arg(long)]
        out: PathBuf,
        /// The calibration file to write.
        #[arg(long)]
        calib_out: PathBuf,
        /// Seed (lighting, noise, the camera's mounting, a random layout).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// A random layout (the sequence task's) instead of the paired one.
        #[arg(long)]
        random: bool,
    },
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// The DSP chain on 64 channels at 1 kHz, one core, beside scipy on the same data.
    Dsp {
        /// Seconds of signal.
        #[arg(long, default_value_t = 120.0)]
        seconds: f64,
        /// Skip the scipy reference.
        #[arg(long)]
        no_scipy: bool,
    },
    /// Decoder tick (window -> EEGNet -> Kalman filter -> velocity) latency on one core.
    Decoder {
        /// A decoder directory (default: a freshly initialised 58-channel EEGNet).
        #[arg(long)]
        decoder: Option<PathBuf>,
        /// Ticks to time.
        #[arg(long, default_value_t = 5000)]
        ticks: usize,
    },
    /// One copilot tick (inference + charge field + blend) on one thread, per copilot.
    Copilot {
        /// none, ppo, bayes or FILE.onnx; several allowed.
        #[arg(long = "copilot", default_values = ["ppo", "bayes"])]
        copilots: Vec<commands::eval_copilot::CopilotArg>,
        /// Ticks to time.
        #[arg(long, default_value_t = 20000)]
        ticks: usize,
    },
    /// The vision detector on random rendered scenes: objects found, position error, time per frame.
    Vision {
        /// Scenes.
        #[arg(long, default_value_t = 200)]
        scenes: usize,
        /// Seed of the first scene.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// The closed loop's latency per stage in real time (p50, p99, max), in one process and, with
    /// `--lab`, on the lab's hosts in the same run.
    Latency {
        /// A lab file: also run the loop on its hosts' agents (the recorder on the amplifier's host).
        /// Repeat it to run each in turn (a lab without and with TLS: the second's cost is printed).
        #[arg(long)]
        lab: Vec<PathBuf>,
        /// The decoder directory (default: tests/fixtures/decoder).
        #[arg(long)]
        decoder: Option<PathBuf>,
        /// Seconds of stream per run.
        #[arg(long, default_value_t = 30.0)]
        seconds: f64,
        /// Where the runs' files go (default: a temporary folder).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Closed-loop center-out blocks in lock-step, in simulated seconds per wall second.
    Loop {
        /// The decoder directory.
        #[arg(long, default_value = "tests/fixtures/decoder")]
        decoder: PathBuf,
        /// Participant profile.
        #[arg(long, default_value = "healthy")]
        profile: String,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Radial trials per block.
        #[arg(long, default_value_t = 16)]
        radial_trials: usize,
        /// Blocks.
        #[arg(long, default_value_t = 2)]
        blocks: u32,
        /// Without the CLDA trainer.
        #[arg(long)]
        no_adapt: bool,
        /// Run the blocks again with the rerun view saved to a .rrd, and print its cost as a ratio.
        #[arg(long)]
        view: bool,
    },
    /// 5-fold EEGNet training on simulated open-loop data (1000 Hz, 58 decoding channels).
    Train {
        /// Minutes of simulated open-loop task.
        #[arg(long, default_value_t = 20.0)]
        minutes: f64,
        /// Participant profile.
        #[arg(long, default_value = "healthy")]
        profile: String,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output decoder directory (default: a temporary one).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

#[derive(Subcommand, Debug)]
enum LabCommand {
    /// Make the lab's CA and a certificate per host (CN = the host's name, SANs = its addresses), for
    /// mutual TLS between the hosts (the lab file's `[security]`).
    Certs {
        /// The lab file.
        #[arg(long)]
        lab: PathBuf,
        /// The certificate folder (`ca.pem`, `ca.key`, `HOST.pem`, `HOST.key`).
        #[arg(long)]
        out: PathBuf,
        /// Replace this host's certificate only, under the CA already in `--out`.
        #[arg(long)]
        renew: Option<String>,
    },
    /// Print the access control a secured lab gives a host (Zenoh's `access_control`, JSON), for review.
    Acl {
        /// The lab file.
        #[arg(long)]
        lab: PathBuf,
        /// The host.
        #[arg(long)]
        host: String,
    },
}

#[derive(Subcommand, Debug)]
enum LslCommand {
    /// Resolve a stream, pull frames and print what arrived.
    Pull {
        /// Stream name.
        #[arg(long)]
        name: String,
        /// Frames to pull.
        #[arg(long, default_value_t = 1000)]
        frames: usize,
        /// liblsl path (default: $AIBMI_LIBLSL or the loader's search path).
        #[arg(long)]
        library: Option<PathBuf>,
        /// Seconds to wait for the stream and for the frames.
        #[arg(long, default_value_t = 10.0)]
        timeout_s: f64,
    },
}

/// `aibmi kinds`: the table of actor kinds, or the kinds as JSON.
fn print_kinds(json: bool) -> anyhow::Result<()> {
    if json {
        let text = serde_json::to_string_pretty(&aibmi_study::kinds::json())?;
        println!("{text}");
    } else {
        print!("{}", aibmi_study::kinds::markdown_table());
    }
    Ok(())
}

#[tokio::main(flavor = "multi_thread", worker_threads = 4)]
async fn main() -> std::process::ExitCode {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new("info,zenoh=warn,zenoh_transport=warn")
    });
    // the log's filter is the fmt layer's alone, so that the refusal counter still sees Zenoh's
    // access-control decisions (trace level) without printing them
    use tracing_subscriber::prelude::*;
    tracing_subscriber::registry()
        .with(
            tracing_subscriber::fmt::layer()
                .with_writer(std::io::stderr)
                .with_filter(filter),
        )
        .with(aibmi_runtime::refusals::layer())
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            manifest,
            out,
            duration_s: _,
            lab: Some(lab),
        } => commands::lab::run(&lab, &manifest, &out).await,
        Command::Run {
            manifest,
            out,
            duration_s,
            lab: None,
        } => commands::run::run(&manifest, None, &out, duration_s).await,
        Command::Agent { lab, host, work } => commands::lab::agent(&lab, &host, &work).await,
        Command::Lab {
            command: LabCommand::Certs { lab, out, renew },
        } => commands::lab::certs(&lab, &out, renew.as_deref()),
        Command::Lab {
            command: LabCommand::Acl { lab, host },
        } => commands::lab::acl(&lab, &host),
        Command::Kinds { json } => print_kinds(json),
        Command::Node {
            manifest,
            host,
            out,
            duration_s,
        } => commands::run::run(&manifest, Some(&host), &out, duration_s).await,
        Command::Dsp {
            input,
            out,
            until,
            decoding_channels,
            config,
        } => commands::dsp::run(&input, &out, until, decoding_channels, config.as_deref()),
        Command::Record {
            command: RecordCommand::Inspect { file, json },
        } => commands::record::inspect(&file, json),
        Command::Export {
            command:
                ExportCommand::Edf {
                    recording,
                    out,
                    bdf,
                },
        } => commands::record::export_edf(&recording, &out, bdf),
        Command::Session(args) => commands::session::run(&args).await,
        Command::Chaos(args) => commands::chaos::run(&args).await,
        Command::Viz {
            command: VizCommand::Inspect { file },
        } => commands::viz::inspect(&file),
        Command::Analyze {
            command:
                AnalyzeCommand::Decodability {
                    session,
                    max_epochs,
                    json,
                },
        } => commands::analyze::decodability(&session, max_epochs, json),
        Command::Bench {
            command:
                BenchCommand::Loop {
                    decoder,
                    profile,
                    seed,
                    radial_trials,
                    blocks,
                    no_adapt,
                    view,
                },
        } => {
            commands::bench_loop::run(
                &decoder,
                &profile,
                seed,
                radial_trials,
                blocks,
                !no_adapt,
                view,
            )
            .await
        }
        Command::Bench {
            command:
                BenchCommand::Latency {
                    lab,
                    decoder,
                    seconds,
                    out,
                },
        } => commands::bench_latency::run(&lab, decoder.as_deref(), seconds, out.as_deref()).await,
        Command::Bench {
            command: BenchCommand::Dsp { seconds, no_scipy },
        } => commands::bench::dsp(seconds, !no_scipy),
        Command::Bench {
            command: BenchCommand::Vision { scenes, seed },
        } => commands::vision::bench(scenes, seed),
        Command::Vision {
            command:
                VisionCommand::Detect {
                    image,
                    calib,
                    detector,
                    json,
                },
        } => commands::vision::detect(&image, &calib, detector.as_deref(), json),
        Command::Vision {
            command:
                VisionCommand::Render {
                    out,
                    calib_out,
                    seed,
                    random,
                },
        } => commands::vision::render(&out, &calib_out, seed, random),
        Command::Bench {
            command: BenchCommand::Decoder { decoder, ticks },
        } => commands::bench_decoder::decoder(decoder.as_deref(), ticks),
        Command::Bench {
            command: BenchCommand::Copilot { copilots, ticks },
        } => commands::bench_copilot::copilot(&copilots, ticks),
        Command::Bench {
            command:
                BenchCommand::Train {
                    minutes,
                    profile,
                    seed,
                    out,
                },
        } => commands::bench_decoder::train(minutes, &profile, seed, out.as_deref()),
        Command::Train {
            command: TrainCommand::Eegnet(args),
        } => commands::train::eegnet(&args),
        Command::Train {
            command: TrainCommand::Copilot(args),
        } => commands::train_copilot::run(&args),
        Command::Eval {
            command:
                EvalCommand::Decoder {
                    decoder,
                    data,
                    labels,
                    json,
                },
        } => commands::eval::decoder(&decoder, &data, labels.as_deref(), json),
        Command::Eval {
            command: EvalCommand::Copilot(opts),
        } => commands::eval_copilot::run(&opts).await,
        Command::Kf {
            command: KfCommand::Run(args),
        } => commands::kf::run(&args),
        Command::Lsl {
            command:
                LslCommand::Pull {
                    name,
                    frames,
                    library,
                    timeout_s,
                },
        } => commands::lsl::pull(&name, frames, library.as_deref(), timeout_s),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
