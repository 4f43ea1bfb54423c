//! The `decoder` and `clda` actor kinds.

use crate::actor::{DecoderConfig, DecoderNode};
use crate::trainer_actor::{TrainerConfig, TrainerNode};
use aibmi_proto::keys::{CLDA_PARAMS, DECODER_OUTPUT, DSP_END, DSP_INFO, DSP_WINDOW, TASK_STATE};
use aibmi_runtime::{ActorKind, NodeFactory, Ports};

/// EEGNet and the Kalman filter: decoder windows in, decoded velocities out.
pub struct DecoderKind;

impl ActorKind for DecoderKind {
    const NAME: &'static str = "decoder";
    const SUMMARY: &'static str =
        "EEGNet (ONNX) and the Kalman filter: windows in, decoded velocity out";
    type Config = DecoderConfig;

    fn ports(_: &DecoderConfig) -> Ports {
        Self::any_ports()
    }

    fn any_ports() -> Ports {
        // without a trainer it keeps its parameters; without a referee it decodes open loop
        Ports::new(&[DSP_INFO, DSP_WINDOW], &[DECODER_OUTPUT]).may_take(&[
            DSP_END,
            CLDA_PARAMS,
            TASK_STATE,
        ])
    }

    fn factory(config: DecoderConfig) -> NodeFactory {
        DecoderNode::factory(config)
    }
}

/// The CLDA trainer: adapts the Kalman filter from the decoder's outputs and the task's screens.
pub struct CldaKind;

impl ActorKind for CldaKind {
    const NAME: &'static str = "clda";
    const SUMMARY: &'static str =
        "closed-loop decoder adaptation: new Kalman parameters at trial boundaries";
    type Config = TrainerConfig;

    fn ports(_: &TrainerConfig) -> Ports {
        Self::any_ports()
    }

    fn any_ports() -> Ports {
        Ports::new(&[DECODER_OUTPUT, TASK_STATE], &[CLDA_PARAMS]).may_take(&[DSP_END])
    }

    fn factory(config: TrainerConfig) -> NodeFactory {
        TrainerNode::factory(config)
    }
}
