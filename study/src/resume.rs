//! What survives a lab host's restart mid-block: which shares of a block can start again on a host that
//! came back, what they start from (the decoder and the CLDA statistics the trainer saved at its last
//! sync, the arm's state file), and how far the simulated participant runs ahead so the restarted
//! actors get their first window. Plain logic on a manifest; the coordinator and the agent act on it.

use std::path::PathBuf;

use crate::manifest::{ActorConfig, Manifest};

/// Closed-loop ticks of margin in [`ahead_samples`], beyond one DSP window.
const MARGIN_TICKS: u64 = 4;

/// Why the share of `names` cannot restart mid-block (the state that does not survive its process), or
/// `None` when it can: DSP, decoder, CLDA trainer, copilot, vision, the arm (from the state file its
/// agent gives it, [`keep_arm_state`]) and a live view restart from what is on disk and what the others
/// still hold.
pub fn not_resumable(manifest: &Manifest, names: &[String]) -> Option<String> {
    names.iter().find_map(|name| {
        let what = match manifest.actors.get(name)? {
            ActorConfig::Amplifier(_) => "the amplifier's place in its stream",
            ActorConfig::Referee(_) => "the referee's block",
            ActorConfig::Recorder(_) => "the open recording",
            ActorConfig::Viz(v) if matches!(v.target, aibmi_viz::RerunTarget::Save { .. }) => {
                "the view's open file"
            }
            _ => return None,
        };
        Some(format!("{what} ({name}) does not survive a restart"))
    })
}

/// Raw samples the amplifier may run ahead of the last screen when the share of `names` resumes: one
/// DSP window and a few ticks for a restarted DSP (its first window needs that much stream), a few
/// ticks for a restarted decoder, trainer or copilot (the windows they lost), and none for a share
/// that takes no stream (an arm and its camera: the referee sends the tick's command again).
pub fn ahead_samples(manifest: &Manifest, names: &[String]) -> u64 {
    let clock = manifest.file.clock;
    let share = || names.iter().filter_map(|n| manifest.actors.get(n));
    let window_ms = share().find_map(|c| match c {
        ActorConfig::Dsp(d) => Some(d.window_ms),
        _ => None,
    });
    let streamed = share().any(|c| {
        matches!(
            c,
            ActorConfig::Dsp(_)
                | ActorConfig::Decoder(_)
                | ActorConfig::Clda(_)
                | ActorConfig::Copilot(_)
        )
    });
    let window = (window_ms.unwrap_or(0.0) * clock.raw_rate_hz / 1000.0).ceil() as u64;
    if streamed {
        window + MARGIN_TICKS * clock.tick_samples
    } else {
        0
    }
}

/// Raw samples the amplifier may run ahead of the last screen when actor `name` of `manifest` was
/// restarted by its supervisor in the same process. Its queued input survived, so only a DSP, which
/// starts again on an empty window, needs stream the loop cannot give it: one window and a few ticks.
/// Everything else is 0.
pub fn after_restart_samples(manifest: &Manifest, name: &str) -> u64 {
    match manifest.actors.get(name) {
        Some(ActorConfig::Dsp(_)) => ahead_samples(manifest, &[name.to_owned()]),
        _ => 0,
    }
}

/// Gives every arm of `manifest` without one a state file, `SESSION.NAME.arm-state.json` (an output:
/// placed in the agent's run folder), so that a share started again mid-block goes on where its arm
/// stood.
pub fn keep_arm_state(manifest: &mut Manifest) {
    let session = manifest.file.session.clone();
    for (name, config) in manifest.actors.iter_mut() {
        if let ActorConfig::Arm(a) = config
            && a.state_path.is_none()
        {
            a.state_path = Some(PathBuf::from(format!("{session}.{name}.arm-state.json")));
        }
    }
}

/// For a share restarted mid-block: every CLDA trainer whose adapted decoder was saved (at its last
/// sync) starts from it, and so does every decoder that started from the same directory as that
/// trainer. Returns the actors changed. Paths are as placed on this host.
pub fn start_from_saved(manifest: &mut Manifest) -> Vec<String> {
    let saved: Vec<(PathBuf, PathBuf)> = manifest
        .actors
        .values()
        .filter_map(|c| match c {
            ActorConfig::Clda(t) => t
                .save_dir
                .clone()
                .filter(|d| d.join("decoder.toml").is_file())
                .map(|d| (t.decoder_dir.clone(), d)),
            _ => None,
        })
        .collect();
    let mut changed = Vec::new();
    for (name, config) in manifest.actors.iter_mut() {
        let dir = match config {
            ActorConfig::Clda(t) => &mut t.decoder_dir,
            ActorConfig::Decoder(d) => &mut d.decoder_dir,
            _ => continue,
        };
        if let Some((_, to)) = saved.iter().find(|(from, _)| from == dir) {
            tracing::warn!(actor = %name, from = %dir.display(), to = %to.display(), "restarting from the decoder saved at the last sync");
            *dir = to.clone();
            changed.push(name.clone());
        }
    }
    changed
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest(save_dir: &str) -> Manifest {
        Manifest::parse(&format!(
            r#"
session = "s"
[hosts.a]
[hosts.b]
[actors.amp]
kind = "amplifier"
host = "a"
[actors.amp.config.source]
type = "sim"
follow_task = true
[actors.dsp]
kind = "dsp"
host = "b"
[actors.decoder]
kind = "decoder"
host = "b"
[actors.decoder.config]
decoder_dir = "start"
lockstep = true
[actors.clda]
kind = "clda"
host = "b"
[actors.clda.config]
decoder_dir = "start"
save_dir = "{save_dir}"
[actors.referee]
kind = "referee"
host = "a"
"#
        ))
        .unwrap()
    }

    #[test]
    fn only_a_share_without_the_stream_the_block_or_the_recording_resumes() {
        let m = manifest("adapted");
        let b = m.actors_of(Some("b")).unwrap();
        assert_eq!(not_resumable(&m, &b), None, "{b:?}");
        let a = m.actors_of(Some("a")).unwrap();
        let why = not_resumable(&m, &a).unwrap();
        assert!(why.contains("amplifier") && why.contains("(amp)"), "{why}");
    }

    #[test]
    fn the_run_ahead_is_one_window_and_four_ticks_for_a_dsp_and_none_without_a_stream() {
        let m = manifest("adapted");
        let names = |n: &[&str]| n.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        // 1000 ms window at 1000 Hz, 50-sample ticks
        assert_eq!(
            ahead_samples(&m, &names(&["dsp", "decoder"])),
            1000 + 4 * 50
        );
        assert_eq!(ahead_samples(&m, &names(&["decoder"])), 4 * 50);
        assert_eq!(ahead_samples(&m, &names(&["referee"])), 0);
        assert_eq!(after_restart_samples(&m, "dsp"), 1000 + 4 * 50);
        assert_eq!(after_restart_samples(&m, "decoder"), 0);
        assert_eq!(after_restart_samples(&m, "nobody"), 0);
    }

    #[test]
    fn every_arm_gets_a_state_file_of_its_session_and_name_and_keeps_its_own() {
        let mut m = manifest("adapted");
        let own = aibmi_arm::ArmConfig {
            state_path: Some(PathBuf::from("/var/lab/left.json")),
            ..aibmi_arm::ArmConfig::default()
        };
        m.actors.insert(
            "arm".into(),
            ActorConfig::Arm(aibmi_arm::ArmConfig::default()),
        );
        m.actors.insert("left".into(), ActorConfig::Arm(own));
        keep_arm_state(&mut m);
        let path = |n: &str| match &m.actors[n] {
            ActorConfig::Arm(a) => a.state_path.clone().unwrap(),
            _ => unreachable!(),
        };
        assert_eq!(path("arm"), PathBuf::from("s.arm.arm-state.json"));
        assert_eq!(path("left"), PathBuf::from("/var/lab/left.json"));
        assert_eq!(not_resumable(&m, &["arm".into(), "left".into()]), None);
    }

    #[test]
    fn decoder_and_trainer_start_from_the_saved_decoder_only_when_one_was_saved() {
        let tmp = tempfile::tempdir().unwrap();
        let saved = tmp.path().join("adapted");
        let mut m = manifest(&saved.display().to_string());
        assert!(start_from_saved(&mut m).is_empty(), "nothing saved yet");
        std::fs::create_dir_all(&saved).unwrap();
        std::fs::write(saved.join("decoder.toml"), "").unwrap();
        assert_eq!(start_from_saved(&mut m), ["clda", "decoder"]);
        for name in ["clda", "decoder"] {
            let dir = match &m.actors[name] {
                ActorConfig::Clda(t) => &t.decoder_dir,
                ActorConfig::Decoder(d) => &d.decoder_dir,
                _ => unreachable!(),
            };
            assert_eq!(dir, &saved, "{name}");
        }
    }
}
