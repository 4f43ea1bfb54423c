//! The `recorder` actor kind.

use crate::RecorderConfig;
use crate::actor::RecorderNode;
use aibmi_runtime::{ActorKind, NodeFactory, Ports};

/// Every message of the session into an MCAP file.
pub struct RecorderKind;

impl ActorKind for RecorderKind {
    const NAME: &'static str = "recorder";
    const SUMMARY: &'static str =
        "every message of the session into an MCAP file, flushed as it goes";
    type Config = RecorderConfig;

    fn ports(_: &RecorderConfig) -> Ports {
        Self::any_ports()
    }

    fn any_ports() -> Ports {
        Ports::everything(&[])
    }

    fn factory(config: RecorderConfig) -> NodeFactory {
        RecorderNode::factory(config)
    }
}
