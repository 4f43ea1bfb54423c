//! `aibmi bench latency [--lab LAB.toml]`: the closed loop's latency per tick and per stage, in real time,
//! in one process and on a lab's hosts in the same run, with the lab's p99 as a ratio of one process's.

use std::path::{Path, PathBuf};

use aibmi_study::lab::LabFile;
use aibmi_study::latency::{HOPS, Latency, Spread, bench};
use anyhow::Result;

/// Runs the benchmark and prints its table.
pub async fn run(
    lab: Option<&Path>,
    decoder: Option<&Path>,
    seconds: f64,
    out: Option<&Path>,
) -> Result<()> {
    let lab = lab.map(LabFile::load).transpose()?;
    let decoder = match decoder {
        Some(d) => d.to_path_buf(),
        None => super::repo_file("tests/fixtures/decoder/decoder.toml")?
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    };
    let out = out.map_or_else(
        || std::env::temp_dir().join(format!("aibmi-bench-latency-{}", std::process::id())),
        PathBuf::from,
    );
    let (single, on_lab) = bench(&decoder, seconds, &out, lab.as_ref()).await?;
    println!(
        "closed-loop latency, real time, {seconds} s of stream (decoder {}), ms on the amplifier's host's clock",
        decoder.display()
    );
    print_table(
        &single,
        on_lab.as_ref(),
        lab.as_ref().map(|l| l.lab.as_str()),
    );
    println!("recordings in {}", out.display());
    Ok(())
}

fn cell(s: &Spread) -> String {
    format!("{:.3} / {:.3} / {:.3}", s.p50, s.p99, s.max)
}

fn print_table(single: &Latency, on_lab: Option<&Latency>, lab: Option<&str>) {
    let lab_head = lab
        .map(|l| format!("lab {l} p50 / p99 / max"))
        .unwrap_or_default();
    println!(
        "{:<62} {:>28} {:>32} {:>10}",
        "stage",
        "one process p50 / p99 / max",
        lab_head,
        if lab.is_some() { "p99 ratio" } else { "" }
    );
    for (i, name) in HOPS.iter().enumerate() {
        let one = &single.hops[i];
        let (there, ratio) = match on_lab.and_then(|l| l.hops.get(i)) {
            Some(l) if one.p99 > 0.0 => (cell(l), format!("{:.2}x", l.p99 / one.p99)),
            Some(l) => (cell(l), "-".into()),
            None => (String::new(), String::new()),
        };
        println!("{name:<62} {:>28} {there:>32} {ratio:>10}", cell(one));
    }
    println!(
        "ticks timed: {} in one process{}",
        single.ticks,
        on_lab.map_or(String::new(), |l| format!(", {} on the lab", l.ticks))
    );
}
