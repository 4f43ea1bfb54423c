//! Window- and trial-level accuracy of any classifier's scores on a labelled window set (a trial's
//! decision is the arg-max of its windows' mean scores).

use serde::Serialize;

use crate::dataset::WindowSet;
use crate::metrics::Confusion;

/// What `aibmi eval decoder --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    /// Fraction of windows classified right.
    pub window_accuracy: f64,
    /// Fraction of trials classified right.
    pub trial_accuracy: f64,
    /// Class names in output order.
    pub classes: Vec<String>,
    /// Window-level confusion, rows true, columns predicted.
    pub confusion: Vec<Vec<usize>>,
    /// Trial-level confusion.
    pub trial_confusion: Vec<Vec<usize>>,
    /// Windows evaluated.
    pub windows: usize,
    /// Trials evaluated.
    pub trials: usize,
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |best, i| if v[i] > v[best] { i } else { best })
}

/// Evaluates `scores` (k per window, in `set` order).
pub fn evaluate(scores: &[f32], set: &WindowSet, classes: &[String]) -> Evaluation {
    let k = classes.len();
    let mut windows = Confusion::new(k);
    let n_trials = set.n_trials();
    let mut trial_sum = vec![vec![0f64; k]; n_trials];
    let mut trial_label = vec![usize::MAX; n_trials];
    for i in 0..set.len() {
        let s: Vec<f64> = scores[i * k..(i + 1) * k]
            .iter()
            .map(|v| f64::from(*v))
            .collect();
        windows.add(set.labels[i], argmax(&s));
        let t = set.trials[i];
        for (acc, v) in trial_sum[t].iter_mut().zip(&s) {
            *acc += v;
        }
        trial_label[t] = set.labels[i];
    }
    let mut trials = Confusion::new(k);
    for t in 0..n_trials {
        if trial_label[t] != usize::MAX {
            trials.add(trial_label[t], argmax(&trial_sum[t]));
        }
    }
    Evaluation {
        window_accuracy: windows.accuracy(),
        trial_accuracy: trials.accuracy(),
        classes: classes.to_vec(),
        windows: windows.total(),
        trials: trials.total(),
        confusion: windows.counts,
        trial_confusion: trials.counts,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trial_votes_average_the_windows() {
        let set = WindowSet {
            labels: vec![0, 0, 0, 1, 1],
            trials: vec![0, 0, 0, 1, 1],
            ..Default::default()
        };
        // trial 0: windows say 0, 1, 0 (mean favours 0); trial 1: 0 then strongly 1
        let scores = [0.9, 0.1, 0.4, 0.6, 0.8, 0.2, 0.6, 0.4, 0.0, 1.0];
        let e = evaluate(&scores, &set, &["a".into(), "b".into()]);
        assert!((e.window_accuracy - 0.6).abs() < 1e-12);
        assert_eq!(e.trial_accuracy, 1.0);
        assert_eq!(e.confusion, vec![vec![2, 1], vec![1, 1]]);
    }
}
