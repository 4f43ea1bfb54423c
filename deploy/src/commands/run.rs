//! `aibmi run` and `aibmi node`: start a manifest's actors (all, or one host's) and wait until they finish.

use aibmi_amplifier::SourceConfig;
use aibmi_proto::SessionKeys;
use aibmi_runtime::{open_session, run_nodes};
use aibmi_study::{ActorConfig, Manifest};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;

/// Simulated samples the run will stream, if known (for the progress bar).
fn expected_samples(manifest: &Manifest, names: &[String]) -> Option<u64> {
    names.iter().find_map(|n| match manifest.actors.get(n) {
        Some(ActorConfig::Amplifier(a)) => match &a.source {
            // a participant who follows the task streams until the referee's block ends, not for its
            // duration (a cap)
            SourceConfig::Sim {
                follow_task: false,
                duration_s,
                ..
            } => Some((duration_s * manifest.file.clock.raw_rate_hz) as u64),
            _ => None,
        },
        _ => None,
    })
}

/// Shows streaming progress from the stream info the amplifier re-publishes every second.
async fn progress(
    session: &aibmi_runtime::Session,
    keys: &SessionKeys,
    total: u64,
) -> Result<impl Sized> {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} simulated {pos}/{len} samples [{bar:30}] {percent}% {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (guard, rx) =
        aibmi_runtime::subscribe_raw(session, &keys.topic(&aibmi_proto::keys::EEG_INFO))
            .await
            .map_err(anyhow::Error::msg)?;
    let task = tokio::spawn(async move {
        while let Ok((_, bytes)) = rx.recv_async().await {
            if let Ok(h) = aibmi_proto::decode_header(&bytes) {
                bar.set_position(h.sample_index);
            }
        }
        bar.finish_and_clear();
    });
    Ok((guard, task))
}

/// The first Ctrl-C (SIGINT) asks the whole session, on every host, to stop: sources end their streams,
/// everything downstream finishes and the recordings are closed properly. A second one exits at once.
async fn stop_on_ctrl_c(session: aibmi_runtime::Session, keys: SessionKeys) {
    if tokio::signal::ctrl_c().await.is_err() {
        return;
    }
    eprintln!("stopping the session (Ctrl-C again to quit at once)");
    let header = aibmi_proto::Header::new(aibmi_proto::Kind::EndOfStream, 0);
    let stop = aibmi_proto::EndOfStream {
        end_sample: 0,
        source: "operator".into(),
    };
    match aibmi_proto::encode(&header, &stop) {
        Ok(bytes) => {
            if let Err(e) = aibmi_runtime::publish_raw(
                &session,
                &keys.topic(&aibmi_proto::keys::CONTROL_STOP),
                bytes,
            )
            .await
            {
                eprintln!("could not ask the session to stop: {e}");
            }
        }
        Err(e) => eprintln!("could not ask the session to stop: {e}"),
    }
    if tokio::signal::ctrl_c().await.is_ok() {
        eprintln!("quitting without waiting for the actors");
        std::process::exit(130);
    }
}

/// Runs the actors of `host` (or all of them) until they finish; prints a summary of each recording.
pub async fn run(
    manifest_path: &Path,
    host: Option<&str>,
    out: &Path,
    duration_s: Option<f64>,
) -> Result<()> {
    let mut manifest = Manifest::load(manifest_path)?;
    manifest.place_outputs(out);
    if let Some(d) = duration_s {
        manifest.set_duration(d);
    }
    let names = manifest.actors_of(host)?;
    if names.is_empty() {
        bail!("no actor runs on host {host:?}");
    }
    let zenoh = match host {
        Some(h) => manifest.file.hosts[h].zenoh.clone(),
        None => manifest.file.zenoh.clone(),
    };
    let keys = SessionKeys::new(&manifest.file.session).map_err(anyhow::Error::msg)?;
    let session = open_session(&zenoh).await.map_err(anyhow::Error::msg)?;
    let specs = manifest.specs(&names);
    let _progress = match expected_samples(&manifest, &names) {
        Some(total) => Some(progress(&session, &keys, total).await?),
        None => None,
    };
    let started = std::time::Instant::now();
    tracing::info!(session = %keys.session(), actors = ?names, "starting");
    let stopper = tokio::spawn(stop_on_ctrl_c(session.clone(), keys.clone()));
    let report = run_nodes(
        &session,
        &keys,
        manifest.file.clock,
        specs,
        manifest.file.supervision.clone(),
    )
    .await
    .map_err(anyhow::Error::msg)?;
    stopper.abort();
    let wall = started.elapsed().as_secs_f64();
    drop(_progress);
    session
        .close()
        .await
        .map_err(|e| anyhow::anyhow!("closing zenoh: {e}"))?;
    println!(
        "run finished in {wall:.1} s; restarts: {:?}",
        report.restarts
    );
    for path in manifest.recordings() {
        if host.is_some()
            && !names
                .iter()
                .any(|n| matches!(&manifest.actors[n], ActorConfig::Recorder(r) if r.path == path))
        {
            continue;
        }
        if path.exists() {
            let ins = aibmi_recorder::inspect(&path)
                .with_context(|| format!("inspecting {}", path.display()))?;
            println!("\nrecording {}:\n{ins}", path.display());
            let secs = ins.raw.samples_per_channel as f64 / ins.raw.rate_hz.max(1.0);
            println!(
                "simulated {secs:.1} s in {wall:.1} s of wall time: {:.0}x real time",
                secs / wall.max(1e-9)
            );
        }
    }
    if let Some(actor) = report.gave_up {
        bail!("actor {actor} failed too often; the run was stopped");
    }
    Ok(())
}
