//! Linear discriminant analysis with Ledoit-Wolf shrinkage of the pooled covariance (on standardised
//! features, as scikit-learn's `LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto")`), equal
//! class priors.

use nalgebra::{DMatrix, DVector};

/// A fitted classifier: score_k(x) = w_k . x + b_k.
#[derive(Debug, Clone)]
pub struct ShrinkageLda {
    /// k x F.
    pub weights: DMatrix<f64>,
    /// k.
    pub bias: DVector<f64>,
    /// The shrinkage intensity chosen.
    pub shrinkage: f64,
}

/// Ledoit-Wolf shrinkage intensity of centred samples (rows).
pub fn ledoit_wolf_shrinkage(x: &DMatrix<f64>) -> f64 {
    let (n, p) = (x.nrows() as f64, x.ncols() as f64);
    let x2 = x.map(|v| v * v);
    let emp_trace: f64 = x2.sum() / n;
    let mu = emp_trace / p;
    let beta_ = (x2.transpose() * &x2).sum();
    let xtx = x.transpose() * x;
    let delta_ = xtx.map(|v| v * v).sum() / (n * n);
    let beta = (1.0 / (p * n)) * (beta_ / n - delta_);
    let delta = (delta_ - 2.0 * mu * emp_trace + p * mu * mu) / p;
    let beta = beta.min(delta);
    if beta <= 0.0 || delta <= 0.0 {
        0.0
    } else {
        beta / delta
    }
}

impl ShrinkageLda {
    /// Fits on feature rows `x` with labels in 0..k (classes without samples get no votes).
    pub fn fit(x: &[Vec<f64>], y: &[usize], k: usize) -> ShrinkageLda {
        let f = x[0].len();
        let mut means = vec![DVector::<f64>::zeros(f); k];
        let mut counts = vec![0usize; k];
        for (row, &label) in x.iter().zip(y) {
            means[label] += DVector::from_column_slice(row);
            counts[label] += 1;
        }
        for (m, n) in means.iter_mut().zip(&counts) {
            if *n > 0 {
                *m /= *n as f64;
            }
        }
        let n = x.len();
        let centred = DMatrix::from_fn(n, f, |i, j| x[i][j] - means[y[i]][j]);
        // standardise, shrink, scale back
        let scale: Vec<f64> = (0..f)
            .map(|j| {
                (centred.column(j).map(|v| v * v).sum() / n as f64)
                    .sqrt()
                    .max(1e-12)
            })
            .collect();
        let z = DMatrix::from_fn(n, f, |i, j| centred[(i, j)] / scale[j]);
        let shrinkage = ledoit_wolf_shrinkage(&z);
        let emp = z.transpose() * &z / n as f64;
        let mu = emp.trace() / f as f64;
        let shrunk = emp * (1.0 - shrinkage) + DMatrix::identity(f, f) * (shrinkage * mu);
        let cov = DMatrix::from_fn(f, f, |a, b| shrunk[(a, b)] * scale[a] * scale[b]);
        let inv = cov
            .clone()
            .try_inverse()
            .unwrap_or_else(|| aibmi_decoder::stats::pinv(&cov));
        let mut weights = DMatrix::zeros(k, f);
        let mut bias = DVector::from_element(k, f64::NEG_INFINITY);
        for c in 0..k {
            if counts[c] == 0 {
                continue;
            }
            let w = &inv * &means[c];
            bias[c] = -0.5 * means[c].dot(&w);
            weights.row_mut(c).copy_from(&w.transpose());
        }
        ShrinkageLda {
            weights,
            bias,
            shrinkage,
        }
    }

    /// Class scores of one feature row.
    pub fn scores(&self, x: &[f64]) -> Vec<f64> {
        let v = &self.weights * DVector::from_column_slice(x) + &self.bias;
        v.iter().copied().collect()
    }
}
