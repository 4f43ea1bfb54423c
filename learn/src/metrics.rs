//! Classification metrics: confusion matrices and accuracies.

use serde::{Deserialize, Serialize};

/// A K x K confusion matrix, rows = true class, columns = predicted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Confusion {
    /// counts[true][predicted].
    pub counts: Vec<Vec<usize>>,
}

impl Confusion {
    /// Empty, K classes.
    pub fn new(k: usize) -> Confusion {
        Confusion {
            counts: vec![vec![0; k]; k],
        }
    }

    /// Counts one decision.
    pub fn add(&mut self, truth: usize, predicted: usize) {
        self.counts[truth][predicted] += 1;
    }

    /// Total decisions.
    pub fn total(&self) -> usize {
        self.counts.iter().flatten().sum()
    }

    /// Fraction correct (0 if empty).
    pub fn accuracy(&self) -> f64 {
        let correct: usize = (0..self.counts.len()).map(|i| self.counts[i][i]).sum();
        correct as f64 / self.total().max(1) as f64
    }

    /// A printable table with class names.
    pub fn table(&self, classes: &[String]) -> String {
        let mut s = format!("{:>10}", "true\\pred");
        for c in classes {
            s += &format!("{c:>8}");
        }
        s.push('\n');
        for (i, row) in self.counts.iter().enumerate() {
            s += &format!("{:>10}", classes.get(i).map(String::as_str).unwrap_or("?"));
            for v in row {
                s += &format!("{v:>8}");
            }
            s.push('\n');
        }
        s
    }
}
