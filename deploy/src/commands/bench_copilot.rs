//! `aibmi bench copilot`: one copilot tick (inference, charges, field, blend) on one thread, for each
//! copilot given, against the 0.1 ms budget of issue 5.

use std::time::Instant;

use aibmi_copilot::Observation;
use anyhow::Result;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::bench_decoder::percentile;
use super::eval_copilot::CopilotArg;

/// The per-tick budget (ms).
const BUDGET_MS: f64 = 0.1;

/// Runs the benchmark for `copilots`, `ticks` ticks each (a reset every 100 ticks, as trials do).
pub fn copilot(copilots: &[CopilotArg], ticks: usize) -> Result<()> {
    println!("copilot tick (inference + charges + field + blend), {ticks} ticks on one thread:");
    for c in copilots {
        let config = aibmi_copilot::CopilotConfig {
            copilot: c.choice()?,
            ..aibmi_copilot::CopilotConfig::default()
        };
        let mut assist = config
            .build(&aibmi_proto::Clock::default())
            .map_err(anyhow::Error::msg)?;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let obs: Vec<Observation> = (0..256)
            .map(|_| Observation {
                cursor: [rng.gen_range(-0.8..0.8), rng.gen_range(-0.8..0.8)],
                decoded: [rng.gen_range(-0.6..0.6), rng.gen_range(-0.6..0.6)],
            })
            .collect();
        let mut times = Vec::with_capacity(ticks);
        for i in 0..ticks + 200 {
            if i % 100 == 0 {
                assist.reset();
            }
            let started = Instant::now();
            std::hint::black_box(
                assist
                    .step(obs[i % obs.len()])
                    .map_err(anyhow::Error::msg)?,
            );
            let dt = started.elapsed().as_secs_f64() * 1e3;
            if i >= 200 {
                times.push(dt);
            }
        }
        times.sort_by(f64::total_cmp);
        let (p50, p99) = (percentile(&times, 0.5), percentile(&times, 0.99));
        println!(
            "  {:<28} p50 {p50:.4} ms  p99 {p99:.4} ms  budget {BUDGET_MS} ms at p50: {:.1}x headroom",
            c.label(),
            BUDGET_MS / p50.max(1e-9)
        );
    }
    Ok(())
}
