//! DSP configuration (SPEC section 2). Every default is SPEC's number.

use serde::{Deserialize, Serialize};

/// One notch filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NotchConfig {
    /// Centre frequency as a multiple of the line frequency (1 = 60 Hz in a 60 Hz lab).
    pub harmonic: u32,
    /// Quality factor (centre frequency / bandwidth).
    pub quality: f64,
}

/// How the resampling to the CNN rate is done.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResampleMethod {
    /// Causal polyphase FIR (Kaiser-windowed sinc), streaming: the default.
    Polyphase,
}

/// Which neighbours the spatial Laplacian subtracts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LaplacianRing {
    /// The electrodes one grid step away (small Laplacian).
    Nearest,
    /// The electrodes two grid steps away (large Laplacian; SPEC's "next-nearest", the default).
    NextNearest,
}

/// Configuration of the DSP chain and the windows it cuts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DspConfig {
    /// Low-pass cut-off, Hz (default 40).
    pub lowpass_hz: f64,
    /// Low-pass Butterworth order (default 4).
    pub lowpass_order: usize,
    /// High-pass cut-off, Hz (default 4).
    pub highpass_hz: f64,
    /// High-pass Butterworth order (default 5).
    pub highpass_order: usize,
    /// Mains frequency, Hz (default 60; 50 in European labs).
    pub line_hz: f64,
    /// Notch filters, applied in order (default 1x Q10, 1x Q4, 2x Q5, 3x Q2: 60, 60, 120, 180 Hz).
    pub notches: Vec<NotchConfig>,
    /// Apply the 4-40 Hz band-pass (default true: the paper lists it; the authors' code omits it).
    pub bandpass: bool,
    /// Band-pass edges, Hz (default 4 and 40).
    pub bandpass_hz: [f64; 2],
    /// Band-pass Butterworth order (default 5).
    pub bandpass_order: usize,
    /// Apply the spatial Laplacian (default true).
    pub laplacian: bool,
    /// Neighbour ring of the Laplacian (default next_nearest).
    pub laplacian_ring: LaplacianRing,
    /// Normalise each channel to unit running RMS (default true).
    pub normalize: bool,
    /// Smallest RMS normalisation divides by, in the input's unit (default 1e-6).
    pub normalize_floor: f64,
    /// Settling time of the filters after a stream starts or resumes after a gap, ms (default 1000):
    /// the normalisation statistics of the first settle_ms of a stream are discarded, those after a gap
    /// are not updated, and windows that reach into a settling period are marked `after_gap`.
    pub settle_ms: f64,
    /// Rate the windows are resampled to, Hz (default 100).
    pub window_rate_hz: f64,
    /// Resampling method (default polyphase).
    pub resample: ResampleMethod,
    /// Window length, ms (default 1000).
    pub window_ms: f64,
    /// Window stride, ms (default: the default session clock's tick, 50 ms). One window is one
    /// closed-loop tick, so a session refuses a stride that differs from its clock's tick.
    pub stride_ms: f64,
    /// Channels dropped before decoding, by 10-10 label (default EOG, Fp1, Fpz, Fp2, M1, M2); channels of
    /// kind EOG or trigger are always dropped.
    pub drop_channels: Vec<String>,
    /// A raw channel whose peak-to-peak range in a chunk is below this is flagged flat, physical units
    /// (default 0.01 uV).
    pub flat_ptp: f64,
    /// A filtered channel whose absolute value exceeds this is flagged over threshold (default 150 uV).
    pub amplitude_threshold: f64,
}

impl Default for DspConfig {
    fn default() -> Self {
        DspConfig {
            lowpass_hz: 40.0,
            lowpass_order: 4,
            highpass_hz: 4.0,
            highpass_order: 5,
            line_hz: 60.0,
            notches: vec![
                NotchConfig {
                    harmonic: 1,
                    quality: 10.0,
                },
                NotchConfig {
                    harmonic: 1,
                    quality: 4.0,
                },
                NotchConfig {
                    harmonic: 2,
                    quality: 5.0,
                },
                NotchConfig {
                    harmonic: 3,
                    quality: 2.0,
                },
            ],
            bandpass: true,
            bandpass_hz: [4.0, 40.0],
            bandpass_order: 5,
            laplacian: true,
            laplacian_ring: LaplacianRing::NextNearest,
            normalize: true,
            normalize_floor: 1e-6,
            settle_ms: 1000.0,
            window_rate_hz: 100.0,
            resample: ResampleMethod::Polyphase,
            window_ms: 1000.0,
            stride_ms: aibmi_proto::Clock::default().tick_ms(),
            drop_channels: ["EOG", "Fp1", "Fpz", "Fp2", "M1", "M2"]
                .map(String::from)
                .to_vec(),
            flat_ptp: 0.01,
            amplitude_threshold: 150.0,
        }
    }
}
