//! `aibmi bench loop`: closed-loop center-out blocks in lock-step (simulated participant -> DSP ->
//! decoder -> referee, CLDA trainer and recorder included), in simulated seconds per wall second.

use std::path::Path;

use aibmi_amplifier::Speed;
use aibmi_referee::config::{CenterOutConfig, TaskConfig};
use aibmi_runtime::{ZenohConfig, open_session};
use anyhow::Result;

use super::session::block::{BlockSpec, SessionContext, run_block};

/// Runs `blocks` center-out blocks of `radial_trials` with `decoder` and prints the rate of each.
pub async fn run(
    decoder: &Path,
    profile: &str,
    seed: u64,
    radial_trials: usize,
    blocks: u32,
    adapt: bool,
) -> Result<()> {
    let out = tempfile_dir()?;
    let session = open_session(&ZenohConfig::default())
        .await
        .map_err(anyhow::Error::msg)?;
    let ctx = SessionContext {
        profile: profile.to_string(),
        seed,
        speed: Speed::Fast,
        out: out.clone(),
        clda: Default::default(),
    };
    let (mut sim, mut wall) = (0.0, 0.0);
    for b in 1..=blocks {
        let spec = BlockSpec {
            name: format!("bench-b{b:02}"),
            day: 1,
            block: b,
            task: TaskConfig::CenterOut(CenterOutConfig {
                radial_trials,
                ..Default::default()
            }),
            adapt,
            decoder: Some(decoder.to_path_buf()),
            save_decoder: adapt.then(|| out.join(format!("decoder-b{b:02}"))),
        };
        let r = run_block(&session, &ctx, &spec).await?;
        println!(
            "block {b}: {:.0} s simulated in {:.2} s: {:.0}x real time ({} trials)",
            r.simulated_s,
            r.wall_s,
            r.simulated_s / r.wall_s.max(1e-9),
            r.records.len()
        );
        sim += r.simulated_s;
        wall += r.wall_s;
    }
    println!(
        "closed loop (amplifier + DSP + decoder + referee{} + recorder, lock-step): {sim:.0} s simulated in {wall:.2} s = {:.0}x real time (target 100x: {:.2}x of it)",
        if adapt { " + CLDA" } else { "" },
        sim / wall.max(1e-9),
        sim / wall.max(1e-9) / 100.0
    );
    session
        .close()
        .await
        .map_err(|e| anyhow::anyhow!("closing zenoh: {e}"))?;
    std::fs::remove_dir_all(&out).ok();
    Ok(())
}

fn tempfile_dir() -> Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("aibmi-bench-loop-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
