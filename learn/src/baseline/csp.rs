//! Common spatial patterns, one class against the rest: spatial filters whose output variance best
//! separates a class from the others (generalised eigenvectors of the class and composite covariances).

use nalgebra::{DMatrix, SymmetricEigen};

use crate::dataset::WindowSet;

/// Trace-normalised spatial covariance of one channel-major window (C x T).
pub fn covariance(window: &[f32], channels: usize, samples: usize) -> DMatrix<f64> {
    let x = DMatrix::from_fn(channels, samples, |c, t| f64::from(window[c * samples + t]));
    let mean = x.column_mean();
    let centred = DMatrix::from_fn(channels, samples, |c, t| x[(c, t)] - mean[c]);
    let cov = &centred * centred.transpose();
    let trace = cov.trace();
    if trace > 0.0 { cov / trace } else { cov }
}

/// CSP filters: `pairs` most and `pairs` least class-variant filters per class, stacked (rows).
#[derive(Debug, Clone)]
pub struct Csp {
    /// (classes x 2 pairs) x C.
    pub filters: DMatrix<f64>,
}

impl Csp {
    /// Fits on `members` of `set` (labels 0..k).
    pub fn fit(
        set: &WindowSet,
        members: &[usize],
        k: usize,
        pairs: usize,
        covs: &[DMatrix<f64>],
    ) -> Csp {
        let c = set.channels.len();
        let mut class_cov = vec![DMatrix::<f64>::zeros(c, c); k];
        let mut counts = vec![0usize; k];
        for &i in members {
            class_cov[set.labels[i]] += &covs[i];
            counts[set.labels[i]] += 1;
        }
        for (m, n) in class_cov.iter_mut().zip(&counts) {
            if *n > 0 {
                *m /= *n as f64;
            }
        }
        let present: Vec<usize> = (0..k).filter(|&j| counts[j] > 0).collect();
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for &j in &present {
            let rest = present
                .iter()
                .filter(|&&o| o != j)
                .fold(DMatrix::zeros(c, c), |acc, &o| acc + &class_cov[o])
                / (present.len() - 1).max(1) as f64;
            let composite = &class_cov[j] + &rest;
            let reg = composite.trace() / c as f64 * 1e-6;
            let composite = composite + DMatrix::identity(c, c) * reg;
            let eig = SymmetricEigen::new(composite);
            let inv_sqrt =
                DMatrix::from_diagonal(&eig.eigenvalues.map(|v| 1.0 / v.max(1e-15).sqrt()));
            let whiten = inv_sqrt * eig.eigenvectors.transpose();
            let inner = &whiten * &class_cov[j] * whiten.transpose();
            let inner = (&inner + inner.transpose()) * 0.5;
            let e = SymmetricEigen::new(inner);
            let mut order: Vec<usize> = (0..c).collect();
            order.sort_by(|&a, &b| e.eigenvalues[b].partial_cmp(&e.eigenvalues[a]).unwrap());
            let chosen = order
                .iter()
                .take(pairs)
                .chain(order.iter().rev().take(pairs));
            for &idx in chosen {
                let filter = e.eigenvectors.column(idx).transpose() * &whiten;
                rows.push(filter.iter().copied().collect());
            }
        }
        let filters = DMatrix::from_fn(rows.len(), c, |r, col| rows[r][col]);
        Csp { filters }
    }

    /// Log-variance features of a window's covariance: log(diag(W cov W^T)).
    pub fn features(&self, cov: &DMatrix<f64>) -> Vec<f64> {
        let projected = &self.filters * cov * self.filters.transpose();
        (0..projected.nrows())
            .map(|i| projected[(i, i)].max(1e-300).ln())
            .collect()
    }
}
