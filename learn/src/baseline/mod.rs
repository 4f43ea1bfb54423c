//! The standard baseline: CSP (one class against the rest, log-variance features, 8-30 Hz) and
//! shrinkage LDA, evaluated on the same windows and split as EEGNet.

pub mod csp;
pub mod lda;

use aibmi_dsp::DspConfig;
use nalgebra::DMatrix;

use crate::dataset::{LabelledRaw, WindowSet, WindowSpec, extract};
use csp::{Csp, covariance};
use lda::ShrinkageLda;

/// The baseline's preprocessing: the session's chain with an 8-30 Hz pass band and no Laplacian (CSP
/// learns its own spatial filters).
pub fn baseline_dsp(session: &DspConfig) -> DspConfig {
    DspConfig {
        lowpass_hz: 30.0,
        highpass_hz: 8.0,
        bandpass: true,
        bandpass_hz: [8.0, 30.0],
        laplacian: false,
        ..session.clone()
    }
}

/// A fitted CSP + LDA pipeline.
#[derive(Debug, Clone)]
pub struct CspLda {
    csp: Csp,
    lda: ShrinkageLda,
    k: usize,
}

impl CspLda {
    /// Fits on every window of `set`.
    pub fn fit(set: &WindowSet, k: usize, pairs: usize) -> CspLda {
        let covs: Vec<DMatrix<f64>> = (0..set.len())
            .map(|i| covariance(set.window(i), set.channels.len(), set.samples))
            .collect();
        let all: Vec<usize> = (0..set.len()).collect();
        let csp = Csp::fit(set, &all, k, pairs, &covs);
        let x: Vec<Vec<f64>> = covs.iter().map(|c| csp.features(c)).collect();
        let lda = ShrinkageLda::fit(&x, &set.labels, k);
        CspLda { csp, lda, k }
    }

    /// Class scores per window of `set` (row-major, k per window).
    pub fn scores(&self, set: &WindowSet) -> Vec<f32> {
        (0..set.len())
            .flat_map(|i| {
                let cov = covariance(set.window(i), set.channels.len(), set.samples);
                self.lda
                    .scores(&self.csp.features(&cov))
                    .into_iter()
                    .map(|v| v as f32)
            })
            .collect()
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.k
    }
}

/// Windows for the baseline from labelled streams.
pub fn baseline_windows(
    raws: &[LabelledRaw],
    session: &DspConfig,
    spec: &WindowSpec,
) -> Result<WindowSet, crate::LearnError> {
    let dsp = baseline_dsp(session);
    let mut set = WindowSet::default();
    for raw in raws {
        set.append(extract(raw, &dsp, spec)?)?;
    }
    Ok(set)
}
