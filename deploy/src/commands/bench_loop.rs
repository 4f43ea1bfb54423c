//! `aibmi bench loop`: closed-loop center-out blocks in lock-step (simulated participant -> DSP ->
//! decoder -> referee, CLDA trainer and recorder included), in simulated seconds per wall second.

use std::path::Path;

use aibmi_amplifier::Speed;
use aibmi_referee::config::{CenterOutConfig, TaskConfig};
use aibmi_runtime::{ZenohConfig, open_session};
use anyhow::Result;

use aibmi_viz::RerunTarget;

use aibmi_study::block::{BlockSpec, Place, SessionContext, block_rrd, run_block};

/// Runs `blocks` center-out blocks of `radial_trials` with `decoder` and prints the rate of each; with
/// `view`, runs them again with the rerun view saved to a `.rrd` and prints the cost as a ratio.
pub async fn run(
    decoder: &Path,
    profile: &str,
    seed: u64,
    radial_trials: usize,
    blocks: u32,
    adapt: bool,
    view: bool,
) -> Result<()> {
    let out = tempfile_dir()?;
    let mut place = Place::Local(
        open_session(&ZenohConfig::default())
            .await
            .map_err(anyhow::Error::msg)?,
    );
    let mut ctx = SessionContext {
        profile: profile.to_string(),
        seed,
        speed: Speed::Fast,
        out: out.clone(),
        clda: Default::default(),
        rerun: None,
        dsp: Default::default(),
        arm: Default::default(),
        vision: Default::default(),
        clock: Default::default(),
    };
    let mut rates = Vec::new();
    for with_view in [false, true].into_iter().take(if view { 2 } else { 1 }) {
        if with_view {
            ctx.rerun = Some(RerunTarget::Save {
                path: out.join("view.rrd"),
            });
        }
        let (mut sim, mut wall) = (0.0, 0.0);
        for b in 1..=blocks {
            let spec = BlockSpec {
                name: format!("bench-b{b:02}{}", if with_view { "-view" } else { "" }),
                day: 1,
                block: b,
                task: TaskConfig::CenterOut(CenterOutConfig {
                    radial_trials,
                    ..Default::default()
                }),
                adapt,
                decoder: Some(decoder.to_path_buf()),
                save_decoder: adapt.then(|| out.join(format!("decoder-b{b:02}-{with_view}"))),
                copilot: None,
            };
            let r = run_block(&mut place, &ctx, &spec).await?;
            let size = if with_view {
                let rrd = block_rrd(&ctx, &spec);
                let bytes = std::fs::metadata(&rrd).map_or(0, |m| m.len());
                std::fs::remove_file(&rrd).ok();
                format!(", view {:.1} MB", bytes as f64 / 1e6)
            } else {
                String::new()
            };
            println!(
                "block {b}{}: {:.0} s simulated in {:.2} s: {:.0}x real time ({} trials{size})",
                if with_view { " with the view" } else { "" },
                r.simulated_s,
                r.wall_s,
                r.simulated_s / r.wall_s.max(1e-9),
                r.records.len()
            );
            sim += r.simulated_s;
            wall += r.wall_s;
        }
        let rate = sim / wall.max(1e-9);
        println!(
            "closed loop (amplifier + DSP + decoder + referee{} + recorder{}, lock-step): {sim:.0} s simulated in {wall:.2} s = {rate:.0}x real time (target 100x: {:.2}x of it)",
            if adapt { " + CLDA" } else { "" },
            if with_view { " + rerun view" } else { "" },
            rate / 100.0
        );
        rates.push(rate);
    }
    if let [without, with] = rates[..] {
        println!(
            "the rerun view costs {:.0} % of the rate ({with:.0}x / {without:.0}x = {:.2})",
            100.0 * (1.0 - with / without),
            with / without
        );
    }
    if let Place::Local(session) = place {
        session
            .close()
            .await
            .map_err(|e| anyhow::anyhow!("closing zenoh: {e}"))?;
    }
    std::fs::remove_dir_all(&out).ok();
    Ok(())
}

fn tempfile_dir() -> Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("aibmi-bench-loop-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
