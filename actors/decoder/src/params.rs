//! The decoder's saved parameter set: sufficient statistics plus A, W, P and K, one float64 `.npy` file each.
//!
//! A directory holds `R` (7x7), `S` (m x 7), `T` (m x m), `N` (scalar), `A` (7x7), `W` (7x7), `P` (7x7) and
//! `K` (7 x m). C and Q are derived from the statistics (SPEC 4-5). Decoder directories written by
//! `aibmi train eegnet` hold the same files next to the model.

use std::path::Path;

use nalgebra::DMatrix;

use crate::DecoderError;
use crate::config::KfConfig;
use crate::npy::{read_matrix, write_2d, write_matrix};
use crate::riccati::riccati_step;
use crate::state::{DOWN, LEFT, RIGHT, STATE_DIM, UP, VELOCITY};
use crate::stats::SufficientStats;

/// Everything that defines a velocity Kalman filter and its adaptation state.
#[derive(Debug, Clone, PartialEq)]
pub struct KfParams {
    /// Sufficient statistics (R, S, T, N).
    pub stats: SufficientStats,
    /// State transition (7x7).
    pub a: DMatrix<f64>,
    /// Process noise (7x7).
    pub w: DMatrix<f64>,
    /// A-posteriori error covariance (7x7), position rows and columns zero.
    pub p: DMatrix<f64>,
    /// Kalman gain (7 x m).
    pub k: DMatrix<f64>,
}

/// SPEC 4's A: identity on positions and the constant, p += g dt (v+ - v-), velocity diagonal a^dt.
pub fn transition(cfg: &KfConfig) -> DMatrix<f64> {
    let mut a = DMatrix::identity(STATE_DIM, STATE_DIM);
    let gd = cfg.gain * cfg.dt;
    a[(0, RIGHT)] = gd;
    a[(0, LEFT)] = -gd;
    a[(1, UP)] = gd;
    a[(1, DOWN)] = -gd;
    let decay = cfg.velocity_decay_per_s.powf(cfg.dt);
    for &v in &VELOCITY {
        a[(v, v)] = decay;
    }
    a
}

/// SPEC 4's W: `w` on the four velocity entries, zero elsewhere.
pub fn process_noise(w: f64) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(STATE_DIM, STATE_DIM);
    for &v in &VELOCITY {
        m[(v, v)] = w;
    }
    m
}

fn expect_shape(
    name: &str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), DecoderError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(DecoderError::Shape(format!(
            "{name} is {}x{}, expected {rows}x{cols}",
            m.nrows(),
            m.ncols()
        )));
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(DecoderError::NotFinite(format!(
            "{name} holds NaN or infinity"
        )));
    }
    Ok(())
}

impl KfParams {
    /// The seed filter from training pairs (state, observation): C = S R^+, Q = (T - C S^T) / N, and the
    /// steady-state gain of the Riccati recursion started from P = 0.
    pub fn seed(stats: SufficientStats, cfg: &KfConfig, w: f64) -> KfParams {
        let m = stats.n_obs();
        let mut params = KfParams {
            stats,
            a: transition(cfg),
            w: process_noise(w),
            p: DMatrix::zeros(STATE_DIM, STATE_DIM),
            k: DMatrix::zeros(STATE_DIM, m),
        };
        let (c, q) = params.stats.observation_model();
        for _ in 0..cfg.seed_riccati_iterations {
            let previous = params.k.clone();
            riccati_step(&mut params.p, &mut params.k, &params.a, &params.w, &c, &q);
            if (&params.k - previous).amax() < 1e-13 {
                break;
            }
        }
        params
    }

    /// Number of observations m.
    pub fn n_obs(&self) -> usize {
        self.stats.n_obs()
    }

    /// Checks shapes and finiteness.
    pub fn validate(&self) -> Result<(), DecoderError> {
        let m = self.n_obs();
        expect_shape("R", &self.stats.r, STATE_DIM, STATE_DIM)?;
        expect_shape("S", &self.stats.s, m, STATE_DIM)?;
        expect_shape("T", &self.stats.t, m, m)?;
        expect_shape("A", &self.a, STATE_DIM, STATE_DIM)?;
        expect_shape("W", &self.w, STATE_DIM, STATE_DIM)?;
        expect_shape("P", &self.p, STATE_DIM, STATE_DIM)?;
        expect_shape("K", &self.k, STATE_DIM, m)?;
        if !self.stats.n.is_finite() || self.stats.n < 0.0 {
            return Err(DecoderError::NotFinite(format!("N = {}", self.stats.n)));
        }
        Ok(())
    }

    /// Reads a parameter directory.
    pub fn load(dir: &Path) -> Result<KfParams, DecoderError> {
        let get = |name: &str| read_matrix(&dir.join(format!("{name}.npy")));
        let n = get("N")?;
        if n.len() != 1 {
            return Err(DecoderError::Shape(format!(
                "N has {} values, expected 1",
                n.len()
            )));
        }
        let params = KfParams {
            stats: SufficientStats {
                r: get("R")?,
                s: get("S")?,
                t: get("T")?,
                n: n[0],
            },
            a: get("A")?,
            w: get("W")?,
            p: get("P")?,
            k: get("K")?,
        };
        params.validate()?;
        Ok(params)
    }

    /// Writes a parameter directory (created if missing).
    pub fn save(&self, dir: &Path) -> Result<(), DecoderError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| DecoderError::Io(format!("{}: {e}", dir.display())))?;
        let put = |name: &str, m: &DMatrix<f64>| write_2d(&dir.join(format!("{name}.npy")), m);
        put("R", &self.stats.r)?;
        put("S", &self.stats.s)?;
        put("T", &self.stats.t)?;
        write_matrix(
            &dir.join("N.npy"),
            &DMatrix::from_element(1, 1, self.stats.n),
            &[],
        )?;
        put("A", &self.a)?;
        put("W", &self.w)?;
        put("P", &self.p)?;
        put("K", &self.k)
    }
}
