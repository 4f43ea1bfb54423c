//! Manifests: the actors of a deployment, their configuration and hosts, loaded from TOML and checked.

use aibmi_amplifier::AmplifierConfig;
use aibmi_decoder::actor::DecoderConfig;
use aibmi_decoder::trainer_actor::TrainerConfig;
use aibmi_dsp::DspConfig;
use aibmi_proto::keys::{self, Topic};
use aibmi_recorder::RecorderConfig;
use aibmi_referee::RefereeConfig;
use aibmi_runtime::{RestartPolicy, ZenohConfig};
use anyhow::{Context, Result, bail};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One actor entry as written in the manifest.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActorEntry {
    /// `amplifier`, `dsp`, `recorder`, `decoder`, `clda`, `referee`, `viz`, `copilot`, `arm` or
    /// `vision`.
    pub kind: String,
    /// Host that runs it in a multi-host deployment (default: the only host).
    #[serde(default)]
    pub host: Option<String>,
    /// Make the actor panic at this sample index (fault-injection tests).
    #[serde(default)]
    pub fault_at_sample: Option<u64>,
    /// The actor's own configuration (its kind's keys; unknown keys are errors).
    #[serde(default)]
    pub config: Option<toml::Value>,
}

/// One host of a multi-host deployment.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct HostEntry {
    /// Its Zenoh peer.
    #[serde(default)]
    pub zenoh: ZenohConfig,
}

/// A manifest file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestFile {
    /// Session name: the key prefix `aibmi/<session>/`.
    pub session: String,
    /// Zenoh peer of a single-process run (`aibmi run`).
    #[serde(default)]
    pub zenoh: ZenohConfig,
    /// Restart policy of the supervisors.
    #[serde(default)]
    pub supervision: RestartPolicy,
    /// Actors by name.
    pub actors: BTreeMap<String, ActorEntry>,
    /// Hosts by name (multi-host deployments).
    #[serde(default)]
    pub hosts: BTreeMap<String, HostEntry>,
}

/// An actor with its typed configuration.
#[derive(Debug, Clone)]
pub enum ActorConfig {
    /// The amplifier.
    Amplifier(AmplifierConfig),
    /// The DSP.
    Dsp(DspConfig),
    /// The recorder.
    Recorder(RecorderConfig),
    /// The decoder (EEGNet + Kalman filter).
    Decoder(DecoderConfig),
    /// The CLDA trainer.
    Clda(TrainerConfig),
    /// The task referee.
    Referee(RefereeConfig),
    /// The rerun view.
    Viz(aibmi_viz::VizConfig),
    /// The cursor copilot.
    Copilot(aibmi_copilot::CopilotConfig),
    /// The robot arm driver.
    Arm(aibmi_arm::ArmConfig),
    /// The camera and vision detector.
    Vision(aibmi_vision::VisionConfig),
}

impl ActorConfig {
    /// Topics the actor of this kind subscribes to.
    pub fn inputs(&self) -> Vec<Topic> {
        match self {
            ActorConfig::Amplifier(a) => match a.source {
                aibmi_amplifier::SourceConfig::Sim {
                    follow_task: true, ..
                } => vec![keys::TASK_STATE],
                _ => vec![],
            },
            ActorConfig::Dsp(_) => vec![keys::EEG_INFO, keys::EEG_RAW, keys::EEG_END],
            ActorConfig::Recorder(_) => vec![],
            // it shows whatever of its topics the session has
            ActorConfig::Viz(_) => vec![],
            // parameters and task state are optional: without a trainer or referee it decodes open loop
            ActorConfig::Decoder(_) => vec![keys::DSP_INFO, keys::DSP_WINDOW],
            ActorConfig::Clda(_) => vec![keys::DECODER_OUTPUT, keys::TASK_STATE],
            ActorConfig::Referee(r) => match (&r.task, r.velocity_from) {
                (aibmi_referee::TaskConfig::OpenLoop(_), _) => vec![keys::EEG_RAW, keys::EEG_END],
                (t, _) if t.is_robot() => vec![
                    keys::DECODER_OUTPUT,
                    keys::ARM_STATUS,
                    keys::VISION_DETECTIONS,
                ],
                (_, aibmi_referee::VelocityFrom::Decoder) => vec![keys::DECODER_OUTPUT],
                (_, aibmi_referee::VelocityFrom::Copilot) => vec![keys::COPILOT_OUTPUT],
            },
            // the task state is optional (it marks trial starts): without it the LSTM never resets
            ActorConfig::Copilot(_) => vec![keys::DECODER_OUTPUT],
            ActorConfig::Arm(_) => vec![keys::ARM_COMMAND],
            // the table's truth only in simulation; a real camera needs none
            ActorConfig::Vision(_) => vec![keys::ARM_STATUS],
        }
    }

    /// Topics it publishes.
    pub fn outputs(&self) -> Vec<Topic> {
        match self {
            ActorConfig::Amplifier(_) => vec![keys::EEG_RAW, keys::EEG_INFO, keys::EEG_END],
            ActorConfig::Dsp(_) => vec![
                keys::DSP_INFO,
                keys::DSP_WINDOW,
                keys::DSP_ARTEFACTS,
                keys::DSP_GAP,
                keys::DSP_END,
            ],
            ActorConfig::Recorder(_) => vec![],
            ActorConfig::Decoder(_) => vec![keys::DECODER_OUTPUT],
            ActorConfig::Clda(_) => vec![keys::CLDA_PARAMS],
            ActorConfig::Referee(r) if r.task.is_robot() => {
                vec![keys::ARM_COMMAND, keys::TASK_STATE]
            }
            ActorConfig::Referee(_) => vec![keys::TASK_STATE],
            ActorConfig::Viz(_) => vec![],
            ActorConfig::Copilot(_) => vec![keys::COPILOT_OUTPUT],
            ActorConfig::Arm(_) => vec![keys::ARM_STATUS, keys::SIM_WORLD],
            ActorConfig::Vision(_) => vec![keys::VISION_DETECTIONS, keys::VISION_FRAME],
        }
    }
}

/// A checked manifest.
#[derive(Debug, Clone)]
pub struct Manifest {
    /// The file as written.
    pub file: ManifestFile,
    /// Typed actor configurations by name.
    pub actors: BTreeMap<String, ActorConfig>,
}

fn typed<T: serde::de::DeserializeOwned>(
    name: &str,
    value: Option<toml::Value>,
    default: Option<T>,
) -> Result<T> {
    match (value, default) {
        (Some(v), _) => v
            .try_into()
            .with_context(|| format!("actor {name}: config")),
        (None, Some(d)) => Ok(d),
        (None, None) => bail!("actor {name}: needs a [actors.{name}.config] table"),
    }
}

impl Manifest {
    /// Parses and checks a manifest: known kinds, their configs, hosts that exist, and every input topic
    /// published by some actor of the manifest.
    pub fn parse(text: &str) -> Result<Manifest> {
        let file: ManifestFile = toml::from_str(text).context("manifest")?;
        aibmi_proto::SessionKeys::new(&file.session).map_err(anyhow::Error::msg)?;
        let mut actors = BTreeMap::new();
        for (name, entry) in &file.actors {
            let config = match entry.kind.as_str() {
                "amplifier" => ActorConfig::Amplifier(typed(name, entry.config.clone(), None)?),
                "dsp" => ActorConfig::Dsp(typed(
                    name,
                    entry.config.clone(),
                    Some(DspConfig::default()),
                )?),
                "recorder" => ActorConfig::Recorder(typed(name, entry.config.clone(), None)?),
                "decoder" => ActorConfig::Decoder(typed(name, entry.config.clone(), None)?),
                "clda" => ActorConfig::Clda(typed(name, entry.config.clone(), None)?),
                "referee" => ActorConfig::Referee(typed(
                    name,
                    entry.config.clone(),
                    Some(RefereeConfig::default()),
                )?),
                "viz" => ActorConfig::Viz(typed(name, entry.config.clone(), None)?),
                "copilot" => ActorConfig::Copilot(typed(
                    name,
                    entry.config.clone(),
                    Some(aibmi_copilot::CopilotConfig::default()),
                )?),
                "arm" => ActorConfig::Arm(typed(
                    name,
                    entry.config.clone(),
                    Some(aibmi_arm::ArmConfig::default()),
                )?),
                "vision" => ActorConfig::Vision(typed(
                    name,
                    entry.config.clone(),
                    Some(aibmi_vision::VisionConfig::default()),
                )?),
                other => bail!(
                    "actor {name}: unknown kind {other:?} (amplifier, dsp, recorder, decoder, clda, referee, viz, copilot, arm, vision)"
                ),
            };
            if let Some(host) = &entry.host
                && !file.hosts.contains_key(host)
            {
                bail!("actor {name}: host {host:?} is not in [hosts]");
            }
            if let ActorConfig::Amplifier(a) = &config {
                for w in &a.wait_for {
                    if !file.actors.contains_key(w) {
                        bail!("actor {name}: waits for {w:?}, which is not in the manifest");
                    }
                }
            }
            actors.insert(name.clone(), config);
        }
        for (name, config) in &actors {
            for input in config.inputs() {
                if !actors.values().any(|a| a.outputs().contains(&input)) {
                    bail!(
                        "actor {name}: nothing in the manifest publishes its input {}",
                        input.suffix
                    );
                }
            }
        }
        Ok(Manifest { file, actors })
    }

    /// Reads and checks a manifest file.
    pub fn load(path: &Path) -> Result<Manifest> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Manifest::parse(&text).with_context(|| format!("in {}", path.display()))
    }

    /// The actors a host runs (all of them when `host` is `None`).
    pub fn actors_of(&self, host: Option<&str>) -> Result<Vec<String>> {
        if let Some(h) = host
            && !self.file.hosts.contains_key(h)
        {
            bail!(
                "host {h:?} is not in the manifest (hosts: {:?})",
                self.file.hosts.keys().collect::<Vec<_>>()
            );
        }
        Ok(self
            .file
            .actors
            .iter()
            .filter(|(_, e)| host.is_none() || e.host.as_deref() == host)
            .map(|(n, _)| n.clone())
            .collect())
    }

    /// Points the recorders' (and a saving viz's) relative paths into `out`.
    pub fn place_outputs(&mut self, out: &Path) {
        for config in self.actors.values_mut() {
            if let ActorConfig::Recorder(r) = config
                && r.path.is_relative()
            {
                r.path = out.join(&r.path);
            }
            if let ActorConfig::Viz(v) = config
                && let aibmi_viz::RerunTarget::Save { path } = &mut v.target
                && path.is_relative()
            {
                *path = out.join(&*path);
            }
        }
    }

    /// Overrides the simulated session's length.
    pub fn set_duration(&mut self, seconds: f64) {
        for config in self.actors.values_mut() {
            if let ActorConfig::Amplifier(AmplifierConfig {
                source: aibmi_amplifier::SourceConfig::Sim { duration_s, .. },
                ..
            }) = config
            {
                *duration_s = seconds;
            }
        }
    }

    /// Recorder output files.
    pub fn recordings(&self) -> Vec<PathBuf> {
        self.actors
            .values()
            .filter_map(|c| {
                if let ActorConfig::Recorder(r) = c {
                    Some(r.path.clone())
                } else {
                    None
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn root() -> PathBuf {
        // where cargo runs the test (a shared target directory may hold a binary built in another clone)
        std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
            || Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf(),
            PathBuf::from,
        )
    }

    #[test]
    fn shipped_manifests_parse() {
        for name in ["single.toml", "lab.toml"] {
            let m = Manifest::load(&root().join(name)).unwrap();
            assert!(m.actors.len() >= 3, "{name}");
        }
        let lab = Manifest::load(&root().join("lab.toml")).unwrap();
        assert_eq!(lab.actors_of(Some("amp-pc")).unwrap(), vec!["amplifier"]);
        assert_eq!(
            lab.actors_of(Some("decode-pc")).unwrap(),
            vec!["dsp", "recorder"]
        );
    }

    /// The commented default manifest states the defaults of the code, key for key.
    #[test]
    fn single_toml_shows_the_defaults_of_the_code() {
        let m = Manifest::load(&root().join("single.toml")).unwrap();
        let ActorConfig::Dsp(dsp) = &m.actors["dsp"] else {
            panic!("dsp is not a dsp")
        };
        assert_eq!(dsp, &DspConfig::default());
        assert_eq!(m.file.supervision, RestartPolicy::default());
        let ActorConfig::Recorder(r) = &m.actors["recorder"] else {
            panic!("recorder is not a recorder")
        };
        assert_eq!(r, &RecorderConfig::new(PathBuf::from("session.mcap")));
        let ActorConfig::Amplifier(a) = &m.actors["amplifier"] else {
            panic!("amplifier is not an amplifier")
        };
        let text = std::fs::read_to_string(root().join("single.toml")).unwrap();
        let defaults: AmplifierConfig =
            toml::from_str("source = { type = \"sim\" }\nwait_for = [\"dsp\", \"recorder\"]")
                .unwrap();
        assert_eq!(
            a, &defaults,
            "amplifier keys in single.toml differ from the defaults:\n{text}"
        );
        assert_eq!(m.file.zenoh, ZenohConfig::default());
    }

    #[test]
    fn invalid_manifests_are_rejected_with_a_reason() {
        let dir = root().join("manifests/invalid");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let err = Manifest::load(&path).expect_err(&format!("{} was accepted", path.display()));
            let text = format!("{err:#}");
            let first = std::fs::read_to_string(&path).unwrap();
            let expected = first
                .lines()
                .next()
                .unwrap()
                .trim_start_matches("# expect: ")
                .trim();
            assert!(
                text.contains(expected),
                "{}: {text:?} lacks {expected:?}",
                path.display()
            );
            n += 1;
        }
        assert!(n >= 4);
    }
}
