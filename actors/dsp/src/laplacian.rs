//! The spatial Laplacian: each channel minus the mean of its neighbours.

/// A sparse Laplacian over frame-major data.
#[derive(Debug, Clone)]
pub struct Laplacian {
    neighbours: Vec<Vec<usize>>,
    /// `1 / neighbours[i].len()` (0 for a channel without neighbours).
    weights: Vec<f64>,
    scratch: Vec<f64>,
}

impl Laplacian {
    /// From neighbour sets (indices into the same channel list); a channel with none is left as it is.
    pub fn new(neighbours: Vec<Vec<usize>>) -> Laplacian {
        let n = neighbours.len();
        let weights = neighbours
            .iter()
            .map(|v| {
                if v.is_empty() {
                    0.0
                } else {
                    1.0 / v.len() as f64
                }
            })
            .collect();
        Laplacian {
            neighbours,
            weights,
            scratch: vec![0.0; n],
        }
    }

    /// Neighbour sets.
    pub fn neighbours(&self) -> &[Vec<usize>] {
        &self.neighbours
    }

    /// Applies the Laplacian in place.
    pub fn process(&mut self, frames: &mut [f64]) {
        let c = self.neighbours.len();
        for frame in frames.chunks_exact_mut(c) {
            self.scratch.copy_from_slice(frame);
            for ((out, n), w) in frame.iter_mut().zip(&self.neighbours).zip(&self.weights) {
                let sum: f64 = n.iter().map(|&j| self.scratch[j]).sum();
                *out -= sum * w;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subtracts_the_neighbour_mean_and_removes_common_signals() {
        let mut l = Laplacian::new(vec![vec![1, 2], vec![0], vec![]]);
        let mut x = vec![10.0, 4.0, 2.0, 5.0, 5.0, 5.0];
        l.process(&mut x);
        assert_eq!(x, vec![7.0, -6.0, 2.0, 0.0, 0.0, 5.0]);
    }
}
