//! Manifests: the actors of a deployment, their configuration and hosts, loaded from TOML and checked.

use crate::error::{Result, StudyError};
use aibmi_amplifier::AmplifierConfig;
#[cfg(test)]
use aibmi_dsp::DspConfig;
use aibmi_proto::files;
#[cfg(test)]
use aibmi_recorder::RecorderConfig;
use aibmi_runtime::{RestartPolicy, ZenohConfig};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One actor entry as written in the manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActorEntry {
    /// One of [`crate::kinds::KINDS`].
    pub kind: String,
    /// Host that runs it in a multi-host deployment (default: the only host).
    #[serde(default)]
    pub host: Option<String>,
    /// Make the actor panic at this sample index (fault-injection tests).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault_at_sample: Option<u64>,
    /// Make the actor freeze at this sample index: alive, handling nothing more (stall rehearsals).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hang_at_sample: Option<u64>,
    /// The actor's own configuration (its kind's keys; unknown keys are errors).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config: Option<toml::Value>,
}

/// One host of a multi-host deployment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct HostEntry {
    /// Its Zenoh peer.
    #[serde(default)]
    pub zenoh: ZenohConfig,
}

/// A manifest file.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
    /// The session clock: the raw sample rate and the closed-loop tick. Every actor setting that restates
    /// them must agree.
    #[serde(default)]
    pub clock: aibmi_proto::Clock,
    /// Actors by name.
    pub actors: BTreeMap<String, ActorEntry>,
    /// Hosts by name (multi-host deployments).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub hosts: BTreeMap<String, HostEntry>,
    /// `control/fault` may make an actor fail (fault-injection tests). Off by default: such a message
    /// is then refused and counted, so that no peer can crash an actor (the arm) from the network.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub fault_injection: bool,
}

impl ManifestFile {
    /// A single-process manifest of `actors` (defaults for Zenoh, supervision and hosts).
    pub fn of(
        session: &str,
        clock: aibmi_proto::Clock,
        actors: &[(String, ActorConfig)],
    ) -> Result<ManifestFile> {
        let mut entries = BTreeMap::new();
        for (name, config) in actors {
            let entry = ActorEntry {
                kind: config.kind().to_owned(),
                host: None,
                fault_at_sample: None,
                hang_at_sample: None,
                config: Some(
                    config
                        .to_toml()
                        .map_err(|e| StudyError::within(format!("actor {name}"), e))?,
                ),
            };
            if entries.insert(name.clone(), entry).is_some() {
                return Err(StudyError::Manifest(format!("two actors named {name}")));
            }
        }
        Ok(ManifestFile {
            session: session.to_owned(),
            zenoh: ZenohConfig::default(),
            supervision: RestartPolicy::default(),
            clock,
            actors: entries,
            hosts: BTreeMap::new(),
            fault_injection: false,
        })
    }

    /// Writes the manifest as TOML to `path` (its folder is made if needed).
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = toml::to_string(self)
            .map_err(|e| StudyError::Format(format!("the manifest as TOML: {e}")))?;
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| files::FileError::new(dir, &e))?;
        }
        Ok(files::write(path, text)?)
    }
}

pub use crate::kinds::ActorConfig;

/// A checked manifest.
#[derive(Debug, Clone)]
pub struct Manifest {
    /// The file as written.
    pub file: ManifestFile,
    /// Typed actor configurations by name.
    pub actors: BTreeMap<String, ActorConfig>,
}

impl Manifest {
    /// Parses and checks a manifest: known kinds, their configs, hosts that exist, and every input topic
    /// published by some actor of the manifest.
    pub fn parse(text: &str) -> Result<Manifest> {
        let file: ManifestFile =
            toml::from_str(text).map_err(|e| StudyError::Format(format!("manifest: {e}")))?;
        aibmi_proto::SessionKeys::new(&file.session)?;
        let mut actors = BTreeMap::new();
        for (name, entry) in &file.actors {
            let config = ActorConfig::parse(name, &entry.kind, entry.config.clone())?;
            config
                .check_clock(&file.clock)
                .map_err(|e| StudyError::within(format!("actor {name}"), e))?;
            if let Some(host) = &entry.host
                && !file.hosts.contains_key(host)
            {
                return Err(StudyError::Manifest(format!(
                    "actor {name}: host {host:?} is not in [hosts]"
                )));
            }
            if let ActorConfig::Amplifier(a) = &config {
                for w in &a.wait_for {
                    if !file.actors.contains_key(w) {
                        return Err(StudyError::Manifest(format!(
                            "actor {name}: waits for {w:?}, which is not in the manifest"
                        )));
                    }
                }
            }
            // a secured lab's access control lets a host take and put only its kinds' `any_ports`
            if let Some(outside) =
                crate::kinds::any_ports(config.kind()).and_then(|any| config.ports().outside(&any))
            {
                return Err(StudyError::Manifest(format!(
                    "actor {name} ({}): so configured it {outside}, which its kind does not declare \
                     among the topics it may ever take or publish (ActorKind::any_ports)",
                    config.kind()
                )));
            }
            actors.insert(name.clone(), config);
        }
        let published: Vec<_> = actors.values().flat_map(|a| a.ports().publishes).collect();
        for (name, config) in &actors {
            for input in config.ports().needs {
                if !published.contains(&input) {
                    return Err(StudyError::Manifest(format!(
                        "actor {name} ({}): nothing in the manifest publishes its input {}",
                        config.kind(),
                        input.suffix
                    )));
                }
            }
        }
        Ok(Manifest { file, actors })
    }

    /// Reads and checks a manifest file.
    pub fn load(path: &Path) -> Result<Manifest> {
        let text = files::read_text(path)?;
        Manifest::parse(&text).map_err(|e| StudyError::within(format!("in {}", path.display()), e))
    }

    /// The actors a host runs (all of them when `host` is `None`).
    pub fn actors_of(&self, host: Option<&str>) -> Result<Vec<String>> {
        if let Some(h) = host
            && !self.file.hosts.contains_key(h)
        {
            return Err(StudyError::Manifest(format!(
                "host {h:?} is not in the manifest (hosts: {:?})",
                self.file.hosts.keys().collect::<Vec<_>>()
            )));
        }
        Ok(self
            .file
            .actors
            .iter()
            .filter(|(_, e)| host.is_none() || e.host.as_deref() == host)
            .map(|(n, _)| n.clone())
            .collect())
    }

    /// How the runtime runs the actors `names`: the amplifiers last, so that everything that listens to
    /// the session is subscribed by the time its source, and the referee waiting for it, begin.
    pub fn specs(&self, names: &[String]) -> Vec<aibmi_runtime::NodeSpec> {
        let mut names: Vec<&String> = names.iter().collect();
        names.sort_by_key(|n| matches!(self.actors[*n], ActorConfig::Amplifier(_)));
        names
            .into_iter()
            .map(|n| {
                let mut spec = self.actors[n].spec(n, self.file.actors[n].fault_at_sample);
                spec.remote_faults = self.file.fault_injection;
                spec.hang_at_sample = self.file.actors[n].hang_at_sample;
                spec
            })
            .collect()
    }

    /// Points every relative output path into `out`: recordings, trial files, adapted decoders and a
    /// saved view. Inputs (decoder directories, models, files to replay) are left as written.
    pub fn place_outputs(&mut self, out: &Path) {
        let place = |path: &mut PathBuf| {
            if path.is_relative() {
                *path = out.join(&*path);
            }
        };
        for config in self.actors.values_mut() {
            match config {
                ActorConfig::Recorder(r) => place(&mut r.path),
                ActorConfig::Referee(r) => r.trials_path.iter_mut().for_each(place),
                ActorConfig::Clda(c) => c.save_dir.iter_mut().for_each(place),
                ActorConfig::Arm(a) => a.state_path.iter_mut().for_each(place),
                ActorConfig::Viz(v) => {
                    if let aibmi_viz::RerunTarget::Save { path } = &mut v.target {
                        place(path);
                    }
                }
                _ => {}
            }
        }
    }

    /// The files and folders the actors read (decoder directories, models, files to replay, calibrations),
    /// as written.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut out = Vec::new();
        for config in self.actors.values() {
            input_paths(config, &mut |p| out.push(p.clone()));
        }
        out.sort();
        out.dedup();
        out
    }

    /// Rewrites every input path with `f`.
    pub fn map_inputs(&mut self, mut f: impl FnMut(&Path) -> PathBuf) {
        for config in self.actors.values_mut() {
            input_paths_mut(config, &mut |p| *p = f(p));
        }
    }

    /// Points every relative input path into `dir` (an agent's work folder).
    pub fn place_inputs(&mut self, dir: &Path) {
        self.map_inputs(|p| {
            if p.is_relative() {
                dir.join(p)
            } else {
                p.to_path_buf()
            }
        });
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

/// Calls `f` on each input path of `config`.
fn input_paths(config: &ActorConfig, f: &mut impl FnMut(&PathBuf)) {
    let mut copy = config.clone();
    input_paths_mut(&mut copy, &mut |p| f(p));
}

/// Calls `f` on each input path of `config`, to rewrite it.
fn input_paths_mut(config: &mut ActorConfig, f: &mut impl FnMut(&mut PathBuf)) {
    match config {
        ActorConfig::Amplifier(a) => {
            if let aibmi_amplifier::SourceConfig::Edf { path } = &mut a.source {
                f(path);
            }
        }
        ActorConfig::Decoder(d) => f(&mut d.decoder_dir),
        ActorConfig::Clda(c) => f(&mut c.decoder_dir),
        ActorConfig::Copilot(c) => {
            if let aibmi_copilot::CopilotChoice::Onnx { path } = &mut c.copilot {
                f(path);
            }
        }
        ActorConfig::Vision(v) => {
            if let Some(p) = &mut v.calibration {
                f(p);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped manifests' folder, `deploy/`.
    fn root() -> PathBuf {
        // where cargo runs the test (a shared target directory may hold a binary built in another clone)
        std::env::var_os("CARGO_MANIFEST_DIR")
            .map_or_else(
                || Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf(),
                PathBuf::from,
            )
            .join("../deploy")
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
        assert_eq!(m.file.clock, aibmi_proto::Clock::default());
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
