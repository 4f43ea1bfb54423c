//! `aibmi bench latency [--lab LAB.toml ...]`: the closed loop's latency per tick and per stage, in real
//! time, in one process and on each lab's hosts in the same run, with each lab's p99 as a ratio of one
//! process's; with two labs (the same hosts without and with TLS, say), the second's p99 as a ratio of
//! the first's too.

use std::path::{Path, PathBuf};

use aibmi_study::lab::LabFile;
use aibmi_study::latency::{HOPS, Latency, Spread, bench};
use anyhow::Result;

/// Runs the benchmark and prints its table.
pub async fn run(
    labs: &[PathBuf],
    decoder: Option<&Path>,
    seconds: f64,
    out: Option<&Path>,
) -> Result<()> {
    let labs = labs
        .iter()
        .map(|l| LabFile::load(l))
        .collect::<Result<Vec<_>, _>>()?;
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
    let (single, on_labs) = bench(&decoder, seconds, &out, &labs).await?;
    println!(
        "closed-loop latency, real time, {seconds} s of stream (decoder {}), ms on the amplifier's host's clock",
        decoder.display()
    );
    let named: Vec<(String, Latency)> = labs
        .iter()
        .zip(on_labs)
        .map(|(l, m)| {
            let tls = if l.security.is_some() { " (TLS)" } else { "" };
            (format!("lab {}{tls}", l.lab), m)
        })
        .collect();
    print_table(&single, &named);
    println!("recordings in {}", out.display());
    Ok(())
}

fn cell(s: &Spread) -> String {
    format!("{:.3} / {:.3} / {:.3}", s.p50, s.p99, s.max)
}

fn print_table(single: &Latency, labs: &[(String, Latency)]) {
    let mut head = format!("{:<62} {:>28}", "stage", "one process p50 / p99 / max");
    for (name, _) in labs {
        head.push_str(&format!(
            " {:>32} {:>10}",
            format!("{name} p50 / p99 / max"),
            "p99 ratio"
        ));
    }
    println!("{head}");
    for (i, stage) in HOPS.iter().enumerate() {
        let one = &single.hops[i];
        let mut row = format!("{stage:<62} {:>28}", cell(one));
        for (_, lab) in labs {
            let l = &lab.hops[i];
            let ratio = if one.p99 > 0.0 {
                format!("{:.2}x", l.p99 / one.p99)
            } else {
                "-".into()
            };
            row.push_str(&format!(" {:>32} {ratio:>10}", cell(l)));
        }
        println!("{row}");
    }
    let mut ticks = format!("ticks timed: {} in one process", single.ticks);
    for (name, lab) in labs {
        ticks.push_str(&format!(", {} on {name}", lab.ticks));
    }
    println!("{ticks}");
    // the second lab beside the first: the cost of what differs (TLS on the same hosts)
    if let [(a, first), (b, second), ..] = labs {
        let total = HOPS.len() - 1;
        let (x, y) = (first.hops[total].p99, second.hops[total].p99);
        if x > 0.0 {
            println!("total p99 on {b} / on {a}: {:.2}x", y / x);
        }
    }
}
