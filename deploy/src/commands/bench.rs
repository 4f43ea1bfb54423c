//! `aibmi bench dsp`: the streaming DSP chain on 64 channels at 1 kHz, on one core, beside scipy on the
//! same data in the same run.

use aibmi_amplifier::sim::{Profile, SimParticipant};
use aibmi_dsp::{Chain, DspConfig};
use aibmi_proto::ChannelKind;
use anyhow::{Context, Result, bail};
use npyz::WriterBuilder;
use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

/// The scipy reference script, in the repository.
fn scipy_script() -> PathBuf {
    super::repo_file("scripts/dsp_scipy.py")
        .unwrap_or_else(|_| PathBuf::from("scripts/dsp_scipy.py"))
}

/// Runs the benchmark and prints the figures.
pub fn dsp(seconds: f64, with_scipy: bool) -> Result<()> {
    let rate = 1000.0;
    let frames = (seconds * rate) as usize;
    let mut sim = SimParticipant::new(Profile::healthy(), 42, 0, 60.0);
    let mut raw = Vec::with_capacity(frames * 65);
    let started = Instant::now();
    sim.generate(frames, &mut raw);
    let generated = started.elapsed().as_secs_f64();
    println!(
        "simulated participant (65 channels at 1000 Hz, one core): {seconds:.0} s generated in {generated:.3} s = {:.0}x real time",
        seconds / generated
    );
    // 64 channels: the 63 scalp electrodes and the EOG (the trigger is dropped).
    let channels: Vec<_> = sim
        .info()
        .channels
        .iter()
        .filter(|c| c.kind != ChannelKind::Trigger)
        .cloned()
        .collect();
    let c = channels.len();
    let all = sim.info().channels.len();
    let data: Vec<f32> = raw
        .chunks_exact(all)
        .flat_map(|f| f[..c].iter().copied())
        .collect();

    // five passes over the same data, each with a fresh chain; the median is the figure
    let chunk = 50;
    let mut times = Vec::new();
    let mut windows = 0usize;
    for _ in 0..5 {
        let mut chain = Chain::new(&DspConfig::default(), &channels, rate, false)?;
        let started = Instant::now();
        windows = 0;
        for (k, part) in data.chunks(chunk * c).enumerate() {
            windows += chain.push((k * chunk) as u64, part)?.windows.len();
        }
        times.push(started.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let ours = times[2];
    println!(
        "aibmi DSP chain, {c} channels at {rate} Hz, {seconds} s of signal in {chunk}-sample chunks, one core, 5 runs:"
    );
    println!(
        "  filters + Laplacian + normalisation + resampling + {windows} windows: median {ours:.3} s = {:.0}x real time (best {:.0}x, worst {:.0}x)",
        seconds / ours,
        seconds / times[0],
        seconds / times[4]
    );
    if !with_scipy {
        return Ok(());
    }
    let dir = std::env::temp_dir().join(format!("aibmi-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let npy = dir.join("bench.npy");
    let mut w = npyz::WriteOptions::<f64>::new()
        .default_dtype()
        .shape(&[c as u64, frames as u64])
        .writer(std::io::BufWriter::new(std::fs::File::create(&npy)?))
        .begin_nd()?;
    for ch in 0..c {
        w.extend((0..frames).map(|t| data[t * c + ch] as f64))?;
    }
    w.finish()?;
    let output = Command::new("python3")
        .arg(scipy_script())
        .args(["bench", "--in"])
        .arg(&npy)
        .args(["--fs", "1000"])
        .env("OMP_NUM_THREADS", "1")
        .env("OPENBLAS_NUM_THREADS", "1")
        .output()
        .context("running python3 (install numpy and scipy: scripts/setup.sh)")?;
    let _ = std::fs::remove_dir_all(&dir);
    if !output.status.success() {
        bail!(
            "scipy reference failed: {}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let v: serde_json::Value = serde_json::from_slice(&output.stdout).context("scipy output")?;
    let theirs = v["seconds"].as_f64().unwrap_or(f64::NAN);
    println!(
        "scipy {} (sosfilt of the same sections + resample_poly, whole array at once, one thread): {theirs:.3} s = {:.0}x real time",
        v["scipy"].as_str().unwrap_or("?"),
        seconds / theirs
    );
    println!(
        "ratio: aibmi streaming chain is {:.2}x scipy's time",
        ours / theirs
    );
    Ok(())
}
