//! Trial-level k-fold splits, stratified by class: each class's trials in time order are cut into k
//! contiguous blocks (so neighbouring windows of one trial, and neighbouring trials, stay together).

use serde::{Deserialize, Serialize};

/// How trials are dealt to folds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FoldSplit {
    /// Contiguous blocks of each class's trials (tracks drift over a session; the default).
    #[default]
    Blocked,
    /// Round-robin over each class's trials.
    Interleaved,
}

/// The fold (0..k) of each trial, given each trial's class.
pub fn assign_folds(
    trial_class: &[usize],
    n_classes: usize,
    k: usize,
    split: FoldSplit,
) -> Vec<usize> {
    let mut fold = vec![0; trial_class.len()];
    for class in 0..n_classes {
        let members: Vec<usize> = (0..trial_class.len())
            .filter(|&t| trial_class[t] == class)
            .collect();
        let n = members.len();
        for (rank, &t) in members.iter().enumerate() {
            fold[t] = match split {
                FoldSplit::Blocked => (rank * k / n.max(1)).min(k - 1),
                FoldSplit::Interleaved => rank % k,
            };
        }
    }
    fold
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folds_are_stratified_and_blocked() {
        let classes: Vec<usize> = (0..40).map(|t| t % 4).collect();
        let f = assign_folds(&classes, 4, 5, FoldSplit::Blocked);
        for fold in 0..5 {
            for class in 0..4 {
                let n = (0..40)
                    .filter(|&t| f[t] == fold && classes[t] == class)
                    .count();
                assert_eq!(n, 2, "fold {fold} class {class}");
            }
        }
        // blocked: the first trials of a class are in fold 0, the last in fold 4
        assert_eq!((f[0], f[36]), (0, 4));
        let g = assign_folds(&classes, 4, 5, FoldSplit::Interleaved);
        assert_eq!((g[0], g[4], g[8]), (0, 1, 2));
    }
}
