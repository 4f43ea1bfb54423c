//! The `vision` actor kind.

use crate::source::CameraConfig;
use crate::{VisionConfig, VisionNode};
use aibmi_proto::keys::{ARM_STATUS, DSP_END, SIM_WORLD, VISION_DETECTIONS, VISION_FRAME};
use aibmi_proto::{Clock, ClockMismatch};
use aibmi_runtime::{ActorKind, NodeFactory, Ports};

/// The camera and the detector: blocks and crosses on the table, tracked as the arm moves them.
pub struct VisionKind;

impl ActorKind for VisionKind {
    const NAME: &'static str = "vision";
    const SUMMARY: &'static str =
        "the overhead camera (rendered or real) and the block and cross detector";
    type Config = VisionConfig;

    fn default_config() -> Option<VisionConfig> {
        Some(VisionConfig::default())
    }

    fn ports(config: &VisionConfig) -> Ports {
        // frames are taken on the arm's ticks; the rendered camera draws the simulated table's truth
        let needs: &[_] = match config.camera {
            CameraConfig::Sim { .. } => &[ARM_STATUS, SIM_WORLD],
            CameraConfig::Capture { .. } => &[ARM_STATUS],
        };
        Ports::new(needs, &[VISION_DETECTIONS, VISION_FRAME]).may_take(&[DSP_END])
    }

    fn any_ports() -> Ports {
        Ports::new(&[ARM_STATUS], &[VISION_DETECTIONS, VISION_FRAME])
            .may_take(&[SIM_WORLD, DSP_END])
    }

    fn check_clock(config: &VisionConfig, clock: &Clock) -> Result<(), ClockMismatch> {
        match config.tick_samples {
            Some(samples) => clock.check_tick_samples("vision tick_samples", samples),
            None => Ok(()),
        }
    }

    fn check_host(config: &VisionConfig) -> Result<(), String> {
        match &config.camera {
            CameraConfig::Capture { device } => crate::source::check_device(device),
            CameraConfig::Sim { .. } => Ok(()),
        }
    }

    fn factory(config: VisionConfig) -> NodeFactory {
        VisionNode::factory(config)
    }
}
