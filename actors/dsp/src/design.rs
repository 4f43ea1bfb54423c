//! Filter design: the SOS cascade of SPEC section 2 for a given sampling rate, with scipy's conventions
//! (Butterworth sections from sci-rs, notches by `scipy.signal.iirnotch`'s formula).

use crate::{DspConfig, DspError};
use sci_rs::signal::filter::design::{DigitalFilter, FilterBandType, FilterOutputType, butter_dyn};

/// One second-order section, normalised so that `a0 = 1`: `b0, b1, b2, a1, a2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    /// Numerator coefficients.
    pub b: [f64; 3],
    /// Denominator coefficients a1, a2 (a0 is 1).
    pub a: [f64; 2],
}

/// A designed stage of the chain, for logs and tests.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// What the stage is (`lowpass 40 Hz order 4`).
    pub name: String,
    /// Its sections.
    pub sections: Vec<Biquad>,
}

/// The whole filter cascade for one sampling rate, plus the notches that had to be skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterDesign {
    /// Stages in the order they are applied.
    pub stages: Vec<Stage>,
    /// Human-readable reasons for skipped stages (a notch at or above Nyquist).
    pub skipped: Vec<String>,
}

impl FilterDesign {
    /// All sections of all stages, in order.
    pub fn sections(&self) -> Vec<Biquad> {
        self.stages
            .iter()
            .flat_map(|s| s.sections.iter().copied())
            .collect()
    }
}

fn butter(
    order: usize,
    wn: Vec<f64>,
    band: FilterBandType,
    fs: f64,
) -> Result<Vec<Biquad>, DspError> {
    let nyquist = fs / 2.0;
    if order == 0 {
        return Err(DspError::Design("Butterworth order 0".into()));
    }
    if let Some(bad) = wn.iter().find(|&&w| !(w > 0.0 && w < nyquist)) {
        return Err(DspError::Design(format!(
            "cut-off {bad} Hz outside (0, {nyquist}) at {fs} Hz"
        )));
    }
    match butter_dyn(
        order,
        wn,
        Some(band),
        Some(false),
        Some(FilterOutputType::Sos),
        Some(fs),
    ) {
        DigitalFilter::Sos(sos) => Ok(sos
            .sos
            .iter()
            .map(|s| Biquad {
                b: [s.b[0] / s.a[0], s.b[1] / s.a[0], s.b[2] / s.a[0]],
                a: [s.a[1] / s.a[0], s.a[2] / s.a[0]],
            })
            .collect()),
        _ => Err(DspError::Design(
            "sci-rs returned no second-order sections".into(),
        )),
    }
}

/// `scipy.signal.iirnotch(f0, q, fs)` as one section.
pub fn notch(f0_hz: f64, quality: f64, fs: f64) -> Result<Biquad, DspError> {
    if !(f0_hz > 0.0 && f0_hz < fs / 2.0) {
        return Err(DspError::Design(format!(
            "notch {f0_hz} Hz outside (0, {}) Hz",
            fs / 2.0
        )));
    }
    if quality.is_nan() || quality <= 0.0 {
        return Err(DspError::Design(format!(
            "notch quality {quality} is not positive"
        )));
    }
    let w0 = 2.0 * f0_hz / fs * std::f64::consts::PI;
    let bw = w0 / quality;
    // scipy: gb = 1/sqrt(2); beta = sqrt(1 - gb^2)/gb * tan(bw/2) = tan(bw/2)
    let beta = (bw / 2.0).tan();
    let gain = 1.0 / (1.0 + beta);
    Ok(Biquad {
        b: [gain, -2.0 * gain * w0.cos(), gain],
        a: [-2.0 * gain * w0.cos(), 2.0 * gain - 1.0],
    })
}

/// Designs the cascade of SPEC section 2 steps 1-4 for sampling rate `fs`. A notch at or above Nyquist is
/// skipped and reported in [`FilterDesign::skipped`]; any other impossible stage is an error.
pub fn design(config: &DspConfig, fs: f64) -> Result<FilterDesign, DspError> {
    if !(fs.is_finite() && fs > 0.0) {
        return Err(DspError::Design(format!("sampling rate {fs} Hz")));
    }
    let mut stages = vec![
        Stage {
            name: format!(
                "lowpass {} Hz order {}",
                config.lowpass_hz, config.lowpass_order
            ),
            sections: butter(
                config.lowpass_order,
                vec![config.lowpass_hz],
                FilterBandType::Lowpass,
                fs,
            )?,
        },
        Stage {
            name: format!(
                "highpass {} Hz order {}",
                config.highpass_hz, config.highpass_order
            ),
            sections: butter(
                config.highpass_order,
                vec![config.highpass_hz],
                FilterBandType::Highpass,
                fs,
            )?,
        },
    ];
    let mut skipped = Vec::new();
    for n in &config.notches {
        let f0 = config.line_hz * n.harmonic as f64;
        if f0 >= fs / 2.0 {
            skipped.push(format!(
                "notch {f0} Hz (Q {}) skipped: at or above Nyquist {} Hz",
                n.quality,
                fs / 2.0
            ));
            continue;
        }
        stages.push(Stage {
            name: format!("notch {f0} Hz Q {}", n.quality),
            sections: vec![notch(f0, n.quality, fs)?],
        });
    }
    if config.bandpass {
        let [lo, hi] = config.bandpass_hz;
        stages.push(Stage {
            name: format!("bandpass {lo}-{hi} Hz order {}", config.bandpass_order),
            sections: butter(
                config.bandpass_order,
                vec![lo, hi],
                FilterBandType::Bandpass,
                fs,
            )?,
        });
    }
    Ok(FilterDesign { stages, skipped })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// scipy.signal.iirnotch(60, 10, fs=1000) printed with 17 digits.
    #[test]
    fn notch_matches_scipy() {
        let q = notch(60.0, 10.0, 1000.0).unwrap();
        let b = [
            0.981_497_025_475_107_6,
            -1.825_145_710_512_034_3,
            0.981_497_025_475_107_6,
        ];
        let a = [-1.825_145_710_512_034_3, 0.962_994_050_950_215_3];
        for (got, want) in q.b.iter().zip(b).chain(q.a.iter().zip(a)) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn stage_counts_follow_the_orders() {
        let d = design(&DspConfig::default(), 1000.0).unwrap();
        let counts: Vec<usize> = d.stages.iter().map(|s| s.sections.len()).collect();
        assert_eq!(counts, vec![2, 3, 1, 1, 1, 1, 5]);
        assert!(d.skipped.is_empty());
    }

    #[test]
    fn notches_above_nyquist_are_skipped_and_reported() {
        let d = design(&DspConfig::default(), 160.0).unwrap();
        assert_eq!(d.skipped.len(), 2, "{:?}", d.skipped);
        assert!(d.skipped[0].contains("120"));
        assert_eq!(d.stages.len(), 5);
    }

    #[test]
    fn impossible_cutoffs_are_errors() {
        let config = DspConfig {
            lowpass_hz: 60.0,
            ..DspConfig::default()
        };
        assert!(matches!(design(&config, 100.0), Err(DspError::Design(_))));
    }
}
