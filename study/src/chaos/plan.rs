//! The chaos run's faults: which comes next, into which actor or onto which topic, drawn from a seed.
//! Pure: no Zenoh, no clock of its own.

use std::collections::HashMap;

use aibmi_proto::{FaultKind, Topic};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Shortest time between two failures of one actor (s): at most four in any ten seconds, under the
/// supervisor's default limit of five.
pub const ACTOR_SPACING_S: f64 = 2.6;
/// A slow handler stalls its actor this long, at least and at most (ms).
pub const SLOW_MS: (u32, u32) = (20, 200);
/// Garbage is at most this long (bytes).
pub const GARBAGE_MAX_LEN: usize = 512;

/// One fault to inject.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// Through the runtime's fault injection (`control/fault`): the actor panics, returns an error or
    /// stalls when it reaches a sample.
    Actor {
        /// The actor, by its manifest name.
        actor: String,
        /// How it fails.
        kind: FaultKind,
    },
    /// Bytes that are no message, on a topic: random bytes, or a real message of the topic cut short.
    Garbage {
        /// The topic.
        topic: Topic,
        /// What is sent.
        bytes: Garbage,
    },
    /// A real message of the topic sent again with another schema version.
    WrongVersion {
        /// The topic.
        topic: Topic,
        /// The version it claims.
        version: u16,
    },
}

/// The two kinds of garbage.
#[derive(Debug, Clone, PartialEq)]
pub enum Garbage {
    /// These bytes.
    Random(Vec<u8>),
    /// The newest message heard on the topic, cut to this fraction of its length (its header
    /// intact when the cut leaves it).
    Truncated(f64),
}

impl Fault {
    /// The fault's row in the report: `panic`, `error`, `slow`, `garbage` or `wrong version`.
    pub fn label(&self) -> &'static str {
        match self {
            Fault::Actor {
                kind: FaultKind::Panic,
                ..
            } => "panic",
            Fault::Actor {
                kind: FaultKind::Error,
                ..
            } => "error",
            Fault::Actor {
                kind: FaultKind::Slow(_),
                ..
            } => "slow",
            Fault::Garbage { .. } => "garbage",
            Fault::WrongVersion { .. } => "wrong version",
        }
    }
}

/// Every label, in the report's order.
pub const LABELS: [&str; 5] = ["panic", "error", "slow", "garbage", "wrong version"];

/// Draws faults from a seed: one of the five kinds with equal odds, an actor that has not failed for
/// [`ACTOR_SPACING_S`], a topic some actor takes.
pub struct FaultPlan {
    rng: ChaCha8Rng,
    actors: Vec<String>,
    topics: Vec<Topic>,
    /// Topics a real message can be replayed on (those with traffic).
    versioned: Vec<Topic>,
    mean_gap_s: f64,
    last_failure_s: HashMap<String, f64>,
}

impl FaultPlan {
    /// Faults into `actors` and onto `topics` (garbage), `versioned` (a wrong version), about one every
    /// `mean_gap_s` seconds.
    pub fn new(
        seed: u64,
        actors: Vec<String>,
        topics: Vec<Topic>,
        versioned: Vec<Topic>,
        mean_gap_s: f64,
    ) -> FaultPlan {
        FaultPlan {
            rng: ChaCha8Rng::seed_from_u64(seed),
            actors,
            topics,
            versioned,
            mean_gap_s,
            last_failure_s: HashMap::new(),
        }
    }

    /// The wait before the next fault (s): between half and one and a half mean gaps.
    pub fn gap_s(&mut self) -> f64 {
        self.mean_gap_s * self.rng.gen_range(0.5..1.5)
    }

    /// The next fault at `now_s` (seconds into the run). An actor fault goes to an actor that has been
    /// quiet for [`ACTOR_SPACING_S`]; when none has, the fault is garbage instead.
    pub fn next(&mut self, now_s: f64) -> Fault {
        let pick = self.rng.gen_range(0..LABELS.len());
        let quiet: Vec<&String> = self
            .actors
            .iter()
            .filter(|a| {
                self.last_failure_s
                    .get(*a)
                    .is_none_or(|t| now_s - t >= ACTOR_SPACING_S)
            })
            .collect();
        match pick {
            0..=2 if !quiet.is_empty() => {
                let actor = quiet[self.rng.gen_range(0..quiet.len())].clone();
                let kind = match pick {
                    0 => FaultKind::Panic,
                    1 => FaultKind::Error,
                    _ => FaultKind::Slow(self.rng.gen_range(SLOW_MS.0..=SLOW_MS.1)),
                };
                self.last_failure_s.insert(actor.clone(), now_s);
                Fault::Actor { actor, kind }
            }
            4 if !self.versioned.is_empty() => {
                let topic = self.versioned[self.rng.gen_range(0..self.versioned.len())];
                let mut version = self.rng.r#gen::<u16>();
                if version == aibmi_proto::PROTOCOL_VERSION {
                    version = version.wrapping_add(1);
                }
                Fault::WrongVersion { topic, version }
            }
            _ => {
                let topic = self.topics[self.rng.gen_range(0..self.topics.len())];
                let bytes = if self.rng.gen_bool(0.5) {
                    let len = self.rng.gen_range(0..=GARBAGE_MAX_LEN);
                    let mut b: Vec<u8> = (0..len).map(|_| self.rng.r#gen()).collect();
                    // random bytes that happen to begin like a message are cut before the magic
                    if b.starts_with(&aibmi_proto::envelope::MAGIC) {
                        b[0] ^= 0xff;
                    }
                    Garbage::Random(b)
                } else {
                    Garbage::Truncated(self.rng.gen_range(0.0..1.0))
                };
                Fault::Garbage { topic, bytes }
            }
        }
    }
}

/// `message` cut to `fraction` of its length, at least one byte short.
pub fn truncate(message: &[u8], fraction: f64) -> Vec<u8> {
    let keep = ((message.len() as f64 * fraction) as usize).min(message.len().saturating_sub(1));
    message[..keep].to_vec()
}

/// `message` claiming schema `version` (its header's version field rewritten).
pub fn with_version(message: &[u8], version: u16) -> Vec<u8> {
    let mut out = message.to_vec();
    if out.len() >= 6 {
        out[4..6].copy_from_slice(&version.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use aibmi_proto::keys::{DECODER_OUTPUT, EEG_RAW};

    fn plan(seed: u64) -> FaultPlan {
        FaultPlan::new(
            seed,
            vec!["dsp".into(), "decoder".into(), "recorder".into()],
            vec![EEG_RAW, DECODER_OUTPUT],
            vec![EEG_RAW],
            2.0,
        )
    }

    #[test]
    fn a_seed_gives_the_same_faults_and_every_kind_comes() {
        let draw = |seed| {
            let mut p = plan(seed);
            (0..400)
                .map(|i| {
                    assert!((1.0..3.0).contains(&p.gap_s()));
                    // every actor quiet again at each fault
                    p.next(i as f64 * ACTOR_SPACING_S)
                })
                .collect::<Vec<_>>()
        };
        let a = draw(7);
        assert_eq!(a, draw(7));
        assert_ne!(a, draw(8));
        for label in LABELS {
            let n = a.iter().filter(|f| f.label() == label).count();
            assert!(n > 40, "{label}: {n} of 400");
        }
        for f in &a {
            if let Fault::Actor {
                kind: FaultKind::Slow(ms),
                ..
            } = f
            {
                assert!((SLOW_MS.0..=SLOW_MS.1).contains(ms), "{ms}");
            }
            if let Fault::Garbage {
                bytes: Garbage::Random(b),
                ..
            } = f
            {
                assert!(!b.starts_with(&aibmi_proto::envelope::MAGIC));
            }
        }
    }

    #[test]
    fn no_actor_fails_twice_within_the_spacing() {
        let mut p = plan(3);
        let mut last: HashMap<String, f64> = HashMap::new();
        for i in 0..2000 {
            let t = i as f64 * 0.1;
            if let Fault::Actor { actor, .. } = p.next(t)
                && let Some(before) = last.insert(actor.clone(), t)
            {
                assert!(t - before >= ACTOR_SPACING_S, "{actor} at {before} and {t}");
            }
        }
        assert_eq!(last.len(), 3, "every actor got faults");
    }

    #[test]
    fn a_cut_message_is_shorter_and_a_versioned_one_says_its_version() {
        let header = aibmi_proto::Header::new(aibmi_proto::Kind::Resume, 5);
        let body = aibmi_proto::Resume {
            host: "h".into(),
            ahead_samples: 1,
        };
        let bytes = aibmi_proto::encode(&header, &body).unwrap();
        for f in [0.0, 0.5, 0.999_999] {
            let cut = truncate(&bytes, f);
            assert!(cut.len() < bytes.len());
            assert!(aibmi_proto::decode_any(&cut).is_err());
        }
        let v = with_version(&bytes, 999);
        match aibmi_proto::decode_any(&v) {
            Err(aibmi_proto::DecodeError::WrongVersion { .. }) => {}
            other => panic!("{other:?}"),
        }
    }
}
