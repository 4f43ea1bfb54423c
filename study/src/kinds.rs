//! The one list of actor kinds. Everything that needs to know the kinds (the manifest loader, the
//! session's blocks, `aibmi run` and `aibmi node`, the docs' table) reads it from here; each kind's name, configuration, topics and
//! factory are declared by its own crate as an [`ActorKind`].

use crate::error::{Result, StudyError};
use aibmi_runtime::{ActorKind, NodeSpec, Ports};

macro_rules! kinds {
    ($($(#[$doc:meta])* $variant:ident => $kind:ty),* $(,)?) => {
        /// An actor's configuration, typed by its kind.
        #[derive(Debug, Clone)]
        pub enum ActorConfig {
            $($(#[$doc])* $variant(<$kind as ActorKind>::Config)),*
        }

        /// Every kind: its name and one line on what it does.
        pub const KINDS: &[(&str, &str)] = &[$((<$kind>::NAME, <$kind>::SUMMARY)),*];

        /// Every topic an actor of kind `kind` may take or publish, whatever its configuration
        /// (`None` for an unknown kind).
        pub fn any_ports(kind: &str) -> Option<Ports> {
            match kind {
                $(<$kind>::NAME => Some(<$kind>::any_ports()),)*
                _ => None,
            }
        }

        impl ActorConfig {
            /// The configuration of an actor of kind `kind` from its manifest table (its kind's defaults
            /// when there is none).
            pub fn parse(actor: &str, kind: &str, table: Option<toml::Value>) -> Result<ActorConfig> {
                match kind {
                    $(<$kind>::NAME => Ok(ActorConfig::$variant(typed::<$kind>(actor, table)?)),)*
                    other => Err(StudyError::Manifest(format!(
                        "actor {actor}: unknown kind {other:?} ({})",
                        KINDS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
                    ))),
                }
            }

            /// The configuration as a manifest's `config` table.
            pub fn to_toml(&self) -> Result<toml::Value> {
                let value = match self {
                    $(ActorConfig::$variant(c) => toml::Value::try_from(c),)*
                };
                value.map_err(|e| {
                    StudyError::Format(format!("a {} configuration as TOML: {e}", self.kind()))
                })
            }

            /// Refuses a configuration that restates the tick or the raw rate otherwise than `clock`.
            pub fn check_clock(
                &self,
                clock: &aibmi_proto::Clock,
            ) -> Result<(), aibmi_proto::ClockMismatch> {
                match self {
                    $(ActorConfig::$variant(c) => <$kind>::check_clock(c, clock),)*
                }
            }

            /// What this host lacks to run the actor, in words.
            pub fn check_host(&self) -> Result<(), String> {
                match self {
                    $(ActorConfig::$variant(c) => <$kind>::check_host(c),)*
                }
            }

            /// The kind's name.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(ActorConfig::$variant(_) => <$kind>::NAME,)*
                }
            }

            /// The topics the actor takes and publishes.
            pub fn ports(&self) -> Ports {
                match self {
                    $(ActorConfig::$variant(c) => <$kind>::ports(c),)*
                }
            }

            /// How the runtime runs it.
            pub fn spec(&self, name: &str, fault_at_sample: Option<u64>) -> NodeSpec {
                match self {
                    $(ActorConfig::$variant(c) => <$kind>::spec(name, c.clone(), fault_at_sample),)*
                }
            }
        }
    };
}

kinds! {
    /// The amplifier.
    Amplifier => aibmi_amplifier::AmplifierKind,
    /// The DSP.
    Dsp => aibmi_dsp::DspKind,
    /// The recorder.
    Recorder => aibmi_recorder::RecorderKind,
    /// The decoder (EEGNet + Kalman filter).
    Decoder => aibmi_decoder::DecoderKind,
    /// The CLDA trainer.
    Clda => aibmi_decoder::CldaKind,
    /// The task referee.
    Referee => aibmi_referee::RefereeKind,
    /// The rerun view.
    Viz => aibmi_viz::VizKind,
    /// The cursor copilot.
    Copilot => aibmi_copilot::CopilotKind,
    /// The robot arm driver.
    Arm => aibmi_arm::ArmKind,
    /// The camera and vision detector.
    Vision => aibmi_vision::VisionKind,
}

fn typed<K: ActorKind>(actor: &str, table: Option<toml::Value>) -> Result<K::Config> {
    match (table, K::default_config()) {
        (Some(v), _) => v
            .try_into()
            .map_err(|e| StudyError::Format(format!("actor {actor}: config: {e}"))),
        (None, Some(d)) => Ok(d),
        (None, None) => Err(StudyError::Manifest(format!(
            "actor {actor}: a {} needs a [actors.{actor}.config] table",
            K::NAME
        ))),
    }
}

/// The table of kinds as Markdown (the README's table is this text, checked by a test).
pub fn markdown_table() -> String {
    let mut text = String::from("| kind | what it does |\n|---|---|\n");
    for (name, summary) in KINDS {
        text.push_str(&format!("| `{name}` | {summary} |\n"));
    }
    text
}

/// The kinds as JSON (`aibmi kinds --json`): a list of `{ name, summary, takes, publishes }`, the
/// topics by their suffixes as [`any_ports`] gives them (`takes` is `"everything"` for the recorder).
pub fn json() -> serde_json::Value {
    let suffixes =
        |topics: &[aibmi_proto::Topic]| -> Vec<&str> { topics.iter().map(|t| t.suffix).collect() };
    KINDS
        .iter()
        .map(|(name, summary)| {
            let ports = any_ports(name).unwrap_or_default();
            let takes = if ports.everything {
                serde_json::json!("everything")
            } else {
                let taken: Vec<_> = ports.needs.iter().chain(&ports.may_take).copied().collect();
                serde_json::json!(suffixes(&taken))
            };
            serde_json::json!({
                "name": name,
                "summary": summary,
                "takes": takes,
                "publishes": suffixes(&ports.publishes),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readme_lists_every_kind_as_the_registry_does() {
        let root = std::env::var_os("CARGO_MANIFEST_DIR").map_or_else(
            || std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")),
            std::path::PathBuf::from,
        );
        let readme = std::fs::read_to_string(root.join("../README.md")).unwrap();
        let (begin, end) = ("<!-- kinds:begin -->\n", "<!-- kinds:end -->");
        let start = readme
            .find(begin)
            .expect("README.md lacks <!-- kinds:begin -->")
            + begin.len();
        let stop = readme[start..]
            .find(end)
            .expect("README.md lacks <!-- kinds:end -->")
            + start;
        assert_eq!(
            &readme[start..stop],
            markdown_table(),
            "README.md's table of kinds is stale; put this between the markers:\n{}",
            markdown_table()
        );
    }

    /// The tick is written once, in the manifest's `[clock]`: no kind's defaults restate it.
    #[test]
    fn no_kind_restates_the_clock_by_default() {
        fn keys(v: &toml::Value, out: &mut Vec<String>) {
            if let toml::Value::Table(t) = v {
                for (k, v) in t {
                    out.push(k.clone());
                    keys(v, out);
                }
            }
        }
        let mut checked = 0;
        for (name, _) in KINDS {
            let Ok(config) = ActorConfig::parse("a", name, None) else {
                continue; // a kind whose config must be written
            };
            let mut found = Vec::new();
            keys(&config.to_toml().unwrap(), &mut found);
            for key in [
                "tick_s",
                "raw_rate_hz",
                "sample_rate_hz",
                "tick_samples",
                "chunk_ms",
            ] {
                assert!(
                    !found.iter().any(|k| k == key),
                    "{name}'s defaults restate the clock as {key}"
                );
            }
            checked += 1;
        }
        assert!(checked >= 5, "only {checked} kinds have defaults");
    }

    #[test]
    fn every_kind_parses_by_its_name_and_an_unknown_one_is_refused_with_the_list() {
        for (name, _) in KINDS {
            match ActorConfig::parse("a", name, None) {
                Ok(c) => assert_eq!(c.kind(), *name),
                Err(e) => assert!(
                    format!("{e:#}").contains("needs a [actors.a.config]"),
                    "{e:#}"
                ),
            }
        }
        let e = ActorConfig::parse("a", "dps", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"dps\"") && e.contains("dsp, recorder"), "{e}");
    }
}
