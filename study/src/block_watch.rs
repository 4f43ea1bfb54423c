//! The coordinator's eye on a running block: subscriptions to the block's topics (all but the large
//! windows and camera frames) feeding a [`StallWatch`], so that a block whose loop stands still with
//! every host up stops, naming where it stood.

use std::time::Instant;

use aibmi_proto::keys::{DSP_WINDOW, VISION_FRAME, data_topics};
use aibmi_runtime::{Session, Subscription, subscribe_raw};

use crate::error::Result;
use crate::manifest::ManifestFile;
use crate::stall::StallWatch;

/// One topic's subscription and what it received (key, bytes).
type Heard = (Subscription, flume::Receiver<(String, Vec<u8>)>);

/// A block's topics as heard by the coordinator, and their watch.
pub struct BlockWatch {
    prefix: String,
    topics: Vec<Heard>,
    watch: StallWatch,
}

impl BlockWatch {
    /// Watches the block of `manifest` (its text as sent to the agents) when it has a referee, whose
    /// screens are the loop's progress; `None` for a block without one (a stream, a recording).
    pub async fn start(
        session: &Session,
        manifest: &str,
        stall_s: f64,
    ) -> Result<Option<BlockWatch>> {
        let Ok(file) = toml::from_str::<ManifestFile>(manifest) else {
            return Ok(None);
        };
        if !file.actors.values().any(|a| a.kind == "referee") {
            return Ok(None);
        }
        let prefix = format!("aibmi/{}/", file.session);
        let mut topics = Vec::new();
        for topic in data_topics().filter(|t| ![DSP_WINDOW, VISION_FRAME].contains(t)) {
            topics.push(subscribe_raw(session, &format!("{prefix}{}", topic.suffix)).await?);
        }
        Ok(Some(BlockWatch {
            prefix,
            topics,
            watch: StallWatch::new(std::time::Duration::from_secs_f64(stall_s)),
        }))
    }

    /// Takes in what arrived since the last call, as heard `now`.
    pub fn drain(&mut self, now: Instant) {
        for (_, rx) in &self.topics {
            while let Ok((key, bytes)) = rx.try_recv() {
                if let (Some(topic), Ok(h)) = (
                    key.strip_prefix(&self.prefix),
                    aibmi_proto::decode_header(&bytes),
                ) {
                    self.watch.heard(topic, h.sample_index, now);
                }
            }
        }
    }

    /// The loop waits for a reason the coordinator knows (a host away or starting again).
    pub fn excuse(&mut self, now: Instant) {
        self.watch.excuse(now);
    }

    /// Why the block is stalled at `now`, if it is ([`StallWatch::stalled`]).
    pub fn stalled(&self, now: Instant) -> Option<String> {
        self.watch.stalled(now)
    }
}
