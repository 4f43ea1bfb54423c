//! The `dsp` actor kind.

use crate::DspConfig;
use crate::actor::DspNode;
use aibmi_proto::keys::{
    DSP_ARTEFACTS, DSP_END, DSP_GAP, DSP_INFO, DSP_WINDOW, EEG_END, EEG_INFO, EEG_RAW,
};
use aibmi_proto::{Clock, ClockMismatch};
use aibmi_runtime::{ActorKind, NodeFactory, Ports};

/// The preprocessing of SPEC section 2: raw chunks in, decoder windows out.
pub struct DspKind;

impl ActorKind for DspKind {
    const NAME: &'static str = "dsp";
    const SUMMARY: &'static str =
        "filters, Laplacian, normalisation and resampling into decoder windows";
    type Config = DspConfig;

    fn default_config() -> Option<DspConfig> {
        Some(DspConfig::default())
    }

    fn ports(_: &DspConfig) -> Ports {
        Self::any_ports()
    }

    fn any_ports() -> Ports {
        Ports::new(
            &[EEG_INFO, EEG_RAW],
            &[DSP_INFO, DSP_WINDOW, DSP_ARTEFACTS, DSP_GAP, DSP_END],
        )
        .may_take(&[EEG_END])
    }

    fn check_clock(config: &DspConfig, clock: &Clock) -> Result<(), ClockMismatch> {
        // one window per closed-loop tick
        clock.check_tick_ms("dsp stride_ms", config.stride_ms)
    }

    fn factory(config: DspConfig) -> NodeFactory {
        DspNode::factory(config)
    }
}
