//! `aibmi bench latency`: the closed loop in real time, the simulated participant's stream through the
//! DSP, the decoder and the referee, timed per tick from a recording kept on the amplifier's host. Every
//! time is that host's clock: a chunk's publication (its header, stamped by the amplifier) and the
//! arrivals of its window, its decoder output and its screen (the recorder's receive times). No two
//! hosts' clocks are ever compared.

use std::collections::BTreeMap;
use std::path::Path;

use aibmi_proto::AnyMessage;

use aibmi_runtime::{ZenohConfig, open_session};

use crate::block::run_in_process;
use crate::coordinator::run_on_lab;
use crate::error::{Result, StudyError};
use crate::lab::LabFile;
use crate::manifest::Manifest;

/// Where the block keeps its recording, relative to its output folder.
pub const RECORDING: &str = "latency.mcap";

/// The benchmark's block: a center-out task in real time on `decoder`, for `seconds` of stream, with a
/// recorder that the lab places on the amplifier's host.
pub fn manifest(session: &str, decoder: &Path, seconds: f64) -> String {
    format!(
        "session = \"{session}\"\n\
         [actors.referee]\nkind = \"referee\"\n\
         config = {{ task = {{ kind = \"center_out\", radial_trials = 1000 }}, seed = 1, trials_path = \"latency.trials.jsonl\", wait_for = [\"amplifier\"] }}\n\
         [actors.recorder]\nkind = \"recorder\"\n\
         config = {{ path = \"{RECORDING}\", end_topics = [\"eeg/end\", \"dsp/end\"] }}\n\
         [actors.dsp]\nkind = \"dsp\"\n\
         [actors.decoder]\nkind = \"decoder\"\n\
         config = {{ decoder_dir = \"{}\", lockstep = true }}\n\
         [actors.amplifier]\nkind = \"amplifier\"\n\
         config = {{ source = {{ type = \"sim\", seed = 1, duration_s = {seconds}, follow_task = true }}, speed = \"realtime\", wait_for = [\"recorder\", \"dsp\", \"decoder\"] }}\n",
        decoder.display()
    )
}

/// One tick's times on the amplifier's host, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Tick {
    chunk_out: Option<u64>,
    window_in: Option<u64>,
    output_in: Option<u64>,
    screen_in: Option<u64>,
}

/// The stages of the loop, each the time between two events of a tick on the amplifier's host.
pub const HOPS: [&str; 4] = [
    "DSP: chunk published -> its window arrives",
    "decoder: window -> its output arrives",
    "referee: output -> its screen arrives",
    "total: chunk published -> the screen of its velocity arrives",
];

/// p50, p99 and max of one hop, ms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (ms); `None` when there are none.
    pub fn of(mut values: Vec<f64>) -> Option<Spread> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let at =
            |q: f64| values[((q * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1];
        Some(Spread {
            p50: at(0.5),
            p99: at(0.99),
            max: values[values.len() - 1],
        })
    }
}

/// The loop's latency in one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Latency {
    /// Ticks with all four events recorded.
    pub ticks: usize,
    /// Per hop of [`HOPS`], in order.
    pub hops: Vec<Spread>,
}

/// Times every tick of the recording at `path` (made on the amplifier's host).
pub fn measure(path: &Path) -> Result<Latency> {
    let mut ticks: BTreeMap<u64, Tick> = BTreeMap::new();
    let tails = aibmi_recorder::read_recording(path, |m| match &m.message.body {
        AnyMessage::RawChunk(c) => {
            let t = ticks.entry(c.end_sample()).or_default();
            t.chunk_out.get_or_insert(m.message.header.wall_time_ns);
        }
        AnyMessage::EegWindow(w) => {
            ticks
                .entry(w.end_sample)
                .or_default()
                .window_in
                .get_or_insert(m.log_time_ns);
        }
        AnyMessage::DecoderOutput(o) => {
            ticks
                .entry(o.end_sample)
                .or_default()
                .output_in
                .get_or_insert(m.log_time_ns);
        }
        AnyMessage::TaskState(s) => {
            ticks
                .entry(s.end_sample)
                .or_default()
                .screen_in
                .get_or_insert(m.log_time_ns);
        }
        _ => {}
    })
    .map_err(|e| StudyError::Format(format!("{}: {e}", path.display())))?;
    if !tails.is_empty() {
        return Err(StudyError::Format(format!(
            "{}: an unfinished recording ({})",
            path.display(),
            tails.join("; ")
        )));
    }
    let complete: Vec<[u64; 4]> = ticks
        .values()
        .filter_map(|t| Some([t.chunk_out?, t.window_in?, t.output_in?, t.screen_in?]))
        .collect();
    let ms = |a: u64, b: u64| b.saturating_sub(a) as f64 / 1e6;
    let hop = |f: &dyn Fn(&[u64; 4]) -> f64| complete.iter().map(f).collect::<Vec<f64>>();
    let hops = [
        hop(&|t| ms(t[0], t[1])),
        hop(&|t| ms(t[1], t[2])),
        hop(&|t| ms(t[2], t[3])),
        hop(&|t| ms(t[0], t[3])),
    ];
    if complete.is_empty() {
        return Err(StudyError::Block(format!(
            "{}: no tick has its chunk, window, output and screen (a run too short for one window?)",
            path.display()
        )));
    }
    Ok(Latency {
        ticks: complete.len(),
        hops: hops.into_iter().filter_map(Spread::of).collect(),
    })
}

/// Writes the benchmark's manifest for `session` into `dir`.
fn write(dir: &Path, session: &str, decoder: &Path, seconds: f64) -> Result<std::path::PathBuf> {
    let path = dir.join(format!("{session}.manifest.toml"));
    aibmi_proto::files::write(&path, manifest(session, decoder, seconds).as_bytes())?;
    Ok(path)
}

/// Runs the block for `seconds` of stream in this process, then on each of `labs` in turn (its recorder
/// on the amplifier's host, wherever the lab places recorders); returns the latency in one process and
/// on each lab. The block's files go under `out` (`one-process/`, `lab-<name>/`).
pub async fn bench(
    decoder: &Path,
    seconds: f64,
    out: &Path,
    labs: &[LabFile],
) -> Result<(Latency, Vec<Latency>)> {
    std::fs::create_dir_all(out).map_err(|e| aibmi_proto::FileError::new(out, &e))?;
    let decoder =
        std::path::absolute(decoder).map_err(|e| aibmi_proto::FileError::new(decoder, &e))?;
    let here = out.join("one-process");
    let mut m = Manifest::load(&write(out, "latency-one-process", &decoder, seconds)?)?;
    m.place_outputs(&here);
    eprintln!("{seconds} s of the loop in real time, in this process");
    let session = open_session(&ZenohConfig::default()).await?;
    let ran = run_in_process(&session, &m, "the latency block").await;
    let _ = session.close().await;
    ran?;
    let single = measure(&here.join(RECORDING))?;
    let mut on_labs = Vec::new();
    for lab in labs {
        let mut lab = lab.clone();
        let amp = lab.host_of("amplifier").to_owned();
        eprintln!(
            "{seconds} s of the loop in real time, on lab {} (the recorder on {amp}{})",
            lab.lab,
            if lab.security.is_some() {
                ", mutual TLS"
            } else {
                ""
            }
        );
        lab.place.insert("recorder".into(), amp);
        let there = out.join(format!("lab-{}", lab.lab));
        let session = format!("latency-{}", lab.lab);
        run_on_lab(&lab, &write(out, &session, &decoder, seconds)?, &there).await?;
        on_labs.push(measure(&there.join(RECORDING))?);
    }
    Ok((single, on_labs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spread_is_read_off_the_sorted_values() {
        let v: Vec<f64> = (1..=200).rev().map(f64::from).collect();
        let s = Spread::of(v).unwrap();
        assert_eq!((s.p50, s.p99, s.max), (100.0, 198.0, 200.0));
        assert_eq!(Spread::of(vec![3.0]).unwrap().p99, 3.0);
        assert_eq!(Spread::of(Vec::new()), None);
    }

    #[test]
    fn the_manifest_is_a_real_time_closed_loop_the_loader_takes() {
        let m = crate::manifest::Manifest::parse(&manifest("l", Path::new("d"), 5.0)).unwrap();
        match &m.actors["amplifier"] {
            crate::ActorConfig::Amplifier(a) => {
                assert_eq!(a.speed, aibmi_amplifier::Speed::Realtime);
            }
            other => panic!("{other:?}"),
        }
    }
}
