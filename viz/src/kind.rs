//! The `viz` actor kind.

use crate::{VizConfig, VizNode};
use aibmi_proto::keys::{
    CLDA_PARAMS, DECODER_OUTPUT, DSP_END, EEG_END, EEG_INFO, EEG_RAW, SIM_WORLD, TASK_STATE,
    VISION_DETECTIONS, VISION_FRAME,
};
use aibmi_runtime::{ActorKind, NodeFactory, Ports};

/// The live view in rerun: whatever of its topics the session has.
pub struct VizKind;

impl ActorKind for VizKind {
    const NAME: &'static str = "viz";
    const SUMMARY: &'static str =
        "the live view in rerun: EEG, cursor, decoded velocities, the arm, blocks and camera";
    type Config = VizConfig;

    fn ports(_: &VizConfig) -> Ports {
        Self::any_ports()
    }

    fn any_ports() -> Ports {
        Ports::new(&[], &[]).may_take(&[
            EEG_INFO,
            EEG_RAW,
            EEG_END,
            DSP_END,
            DECODER_OUTPUT,
            CLDA_PARAMS,
            TASK_STATE,
            SIM_WORLD,
            VISION_DETECTIONS,
            VISION_FRAME,
        ])
    }

    fn factory(config: VizConfig) -> NodeFactory {
        VizNode::factory(config)
    }
}
