//! The decoder and its adaptation run over recorded arrays, tick by tick, in SPEC section 5's order. This
//! is what `aibmi kf run` does; the actors run the same pieces split across two processes.

use nalgebra::{DMatrix, DVector};

use crate::DecoderError;
use crate::clda::Clda;
use crate::config::{CldaConfig, KfConfig};
use crate::intention::toward_target;
use crate::kalman::KalmanFilter;
use crate::params::KfParams;

/// Inputs of an offline run, one row per tick.
#[derive(Debug, Clone)]
pub struct OfflineInputs {
    /// Observations (ticks x m).
    pub obs: DMatrix<f64>,
    /// Cursor positions (ticks x 2).
    pub cursor: DMatrix<f64>,
    /// Target positions (ticks x 2).
    pub target: DMatrix<f64>,
    /// 1 on the first tick of each trial (ticks).
    pub trial_start: Vec<bool>,
}

/// Options of an offline run.
#[derive(Debug, Clone, Default)]
pub struct OfflineOptions {
    /// Update the statistics on every non-start tick (after `clda.adapt_after_s` into the trial).
    pub adapt: bool,
}

/// Decoded states (ticks x 7) and the final parameters.
pub fn run_offline(
    params: KfParams,
    inputs: &OfflineInputs,
    kf_cfg: &KfConfig,
    clda_cfg: &CldaConfig,
    options: &OfflineOptions,
) -> Result<(DMatrix<f64>, KfParams), DecoderError> {
    let ticks = inputs.obs.nrows();
    for (name, rows, cols) in [
        ("cursor", inputs.cursor.nrows(), inputs.cursor.ncols()),
        ("target", inputs.target.nrows(), inputs.target.ncols()),
    ] {
        if rows != ticks || cols != 2 {
            return Err(DecoderError::Shape(format!(
                "{name} is {rows}x{cols}, expected {ticks}x2 (one row per observation tick)"
            )));
        }
    }
    if inputs.trial_start.len() != ticks {
        return Err(DecoderError::Shape(format!(
            "trial-start has {} ticks, observations {ticks}",
            inputs.trial_start.len()
        )));
    }
    if inputs.obs.ncols() != params.n_obs() {
        return Err(DecoderError::Shape(format!(
            "observations have {} columns, the parameters expect {}",
            inputs.obs.ncols(),
            params.n_obs()
        )));
    }
    let mut kf = KalmanFilter::new(&params, kf_cfg)?;
    let mut clda = Clda::new(params, kf_cfg, clda_cfg);
    let mut out = DMatrix::zeros(ticks, 7);
    let delay_ticks = (clda_cfg.adapt_after_s / kf_cfg.dt - 1e-9).ceil().max(0.0) as usize;
    let mut since_start = 0usize;
    for t in 0..ticks {
        if inputs.trial_start[t] {
            since_start = 0;
        }
        let cursor = [inputs.cursor[(t, 0)], inputs.cursor[(t, 1)]];
        let target = [inputs.target[(t, 0)], inputs.target[(t, 1)]];
        kf.set_position(cursor);
        let samples = toward_target(cursor, target, clda_cfg);
        let y = DVector::from_iterator(inputs.obs.ncols(), inputs.obs.row(t).iter().copied());
        let state = kf.step(&y)?;
        out.row_mut(t).copy_from(&state.transpose());
        if inputs.trial_start[t] {
            kf.sync(clda.params())?;
        } else if options.adapt && since_start >= delay_ticks {
            clda.observe(&samples, &y);
        }
        since_start += 1;
    }
    Ok((out, clda.params().clone()))
}
