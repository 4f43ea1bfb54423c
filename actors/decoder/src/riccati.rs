//! One iteration of the Kalman filter's Riccati recursion, ReFIT style (SPEC section 4).

use nalgebra::DMatrix;

use crate::state::{POSITION, STATE_DIM};
use crate::stats::spd_inverse;

/// Predict P- = A P A^T + W, gain K = P- C^T (C P- C^T + Q)^-1, update P = (I - K C) P-, then zero the
/// position rows and columns of P (position is known). Updates `p` and `k` in place.
pub fn riccati_step(
    p: &mut DMatrix<f64>,
    k: &mut DMatrix<f64>,
    a: &DMatrix<f64>,
    w: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q: &DMatrix<f64>,
) {
    let prior = a * &*p * a.transpose() + w;
    let innovation = c * &prior * c.transpose() + q;
    let gain = &prior * c.transpose() * spd_inverse(&innovation);
    let mut post = (DMatrix::identity(STATE_DIM, STATE_DIM) - &gain * c) * &prior;
    for &i in &POSITION {
        post.row_mut(i).fill(0.0);
        post.column_mut(i).fill(0.0);
    }
    *p = post;
    *k = gain;
}
