//! Sufficient statistics of the velocity Kalman filter (SPEC section 5) and the observation model they give.

use nalgebra::{DMatrix, DVector};

use crate::state::{POSITION, STATE_DIM};

/// R = sum x x^T, S = sum y x^T, T = sum y y^T and N = sum of weights, with exponential forgetting.
#[derive(Debug, Clone, PartialEq)]
pub struct SufficientStats {
    /// 7 x 7.
    pub r: DMatrix<f64>,
    /// m x 7 (m observations).
    pub s: DMatrix<f64>,
    /// m x m.
    pub t: DMatrix<f64>,
    /// Effective sample count.
    pub n: f64,
}

impl SufficientStats {
    /// Empty statistics for `m` observations.
    pub fn zeros(m: usize) -> SufficientStats {
        SufficientStats {
            r: DMatrix::zeros(STATE_DIM, STATE_DIM),
            s: DMatrix::zeros(m, STATE_DIM),
            t: DMatrix::zeros(m, m),
            n: 0.0,
        }
    }

    /// Number of observations m.
    pub fn n_obs(&self) -> usize {
        self.t.nrows()
    }

    /// Multiplies everything by `lambda` (once per tick).
    pub fn decay(&mut self, lambda: f64) {
        if lambda != 1.0 {
            self.r *= lambda;
            self.s *= lambda;
            self.t *= lambda;
            self.n *= lambda;
        }
    }

    /// Adds one sample: state `x`, observation `y`, weight `w`.
    pub fn add(&mut self, x: &DVector<f64>, y: &DVector<f64>, w: f64) {
        self.r.ger(w, x, x, 1.0);
        self.s.ger(w, y, x, 1.0);
        self.t.ger(w, y, y, 1.0);
        self.n += w;
    }

    /// C = S R^+ with the position columns zeroed, and Q = (T - C S^T) / N.
    pub fn observation_model(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let mut c = &self.s * pinv(&self.r);
        for &col in &POSITION {
            c.column_mut(col).fill(0.0);
        }
        let n = if self.n > 0.0 { self.n } else { 1.0 };
        let q = (&self.t - &c * self.s.transpose()) / n;
        (c, q)
    }
}

/// Moore-Penrose pseudo-inverse with NumPy's cut-off (singular values below 1e-15 x the largest are zero).
pub fn pinv(m: &DMatrix<f64>) -> DMatrix<f64> {
    let svd = m.clone().svd(true, true);
    let max = svd.singular_values.max();
    let cutoff = 1e-15 * max;
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let mut out = DMatrix::zeros(m.ncols(), m.nrows());
    for (i, &sv) in svd.singular_values.iter().enumerate() {
        if sv > cutoff && sv > 0.0 {
            out.ger(
                1.0 / sv,
                &vt.row(i).transpose(),
                &u.column(i).into_owned(),
                1.0,
            );
        }
    }
    out
}

/// Inverse of a symmetric positive (semi-)definite matrix: Cholesky, else LU, else the pseudo-inverse.
pub fn spd_inverse(m: &DMatrix<f64>) -> DMatrix<f64> {
    if let Some(ch) = m.clone().cholesky() {
        return ch.inverse();
    }
    m.clone().try_inverse().unwrap_or_else(|| pinv(m))
}
