//! EEGNet-8,2's shape (SPEC section 3); C and T come from the data.

use serde::{Deserialize, Serialize};

/// Layer sizes and constants of EEGNet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EegNetConfig {
    /// Input channels C (from the data).
    pub channels: usize,
    /// Input samples T (from the data).
    pub samples: usize,
    /// Temporal filters F1.
    pub f1: usize,
    /// Depth multiplier D (spatial filters per temporal filter).
    pub depth: usize,
    /// Pointwise filters F2.
    pub f2: usize,
    /// Temporal kernel length (odd, "same" padding).
    pub kernel_1: usize,
    /// First average pool width.
    pub pool_1: usize,
    /// Separable depthwise kernel length.
    pub kernel_3: usize,
    /// Second average pool width.
    pub pool_2: usize,
    /// Dropout probability.
    pub dropout: f64,
    /// Number of classes K.
    pub classes: usize,
    /// Max-norm of each depthwise spatial filter.
    pub max_norm_spatial: f64,
    /// Max-norm of each dense unit's weights.
    pub max_norm_dense: f64,
    /// Batch-norm epsilon.
    pub bn_epsilon: f64,
    /// Batch-norm running-statistics momentum.
    pub bn_momentum: f64,
}

impl Default for EegNetConfig {
    fn default() -> Self {
        EegNetConfig {
            channels: 58,
            samples: 100,
            f1: 8,
            depth: 2,
            f2: 16,
            kernel_1: 51,
            pool_1: 3,
            kernel_3: 16,
            pool_2: 16,
            dropout: 0.5,
            classes: 4,
            max_norm_spatial: 1.0,
            max_norm_dense: 0.25,
            bn_epsilon: 1e-5,
            bn_momentum: 0.1,
        }
    }
}

impl EegNetConfig {
    /// Spatial filters F1 x D.
    pub fn f1d(&self) -> usize {
        self.f1 * self.depth
    }

    /// Samples after the first pool.
    pub fn after_pool_1(&self) -> usize {
        self.samples / self.pool_1
    }

    /// Samples after the separable depthwise convolution.
    pub fn after_conv_3(&self) -> usize {
        (self.after_pool_1() + 1).saturating_sub(self.kernel_3)
    }

    /// Samples after the second pool.
    pub fn after_pool_2(&self) -> usize {
        self.after_conv_3() / self.pool_2
    }

    /// Length of the hidden state h (the Kalman filter's observation).
    pub fn hidden(&self) -> usize {
        self.f2 * self.after_pool_2()
    }

    /// Checks that the shapes work out.
    pub fn validate(&self) -> Result<(), crate::LearnError> {
        if self.kernel_1.is_multiple_of(2) {
            return Err(crate::LearnError::Config(format!(
                "kernel_1 = {} must be odd for same padding",
                self.kernel_1
            )));
        }
        if self.hidden() == 0 {
            return Err(crate::LearnError::Config(format!(
                "{} samples are too few: the hidden state would be empty (need T / {} >= {} + {} - 1)",
                self.samples, self.pool_1, self.kernel_3, self.pool_2
            )));
        }
        if self.channels == 0 || self.classes < 2 {
            return Err(crate::LearnError::Config(
                "need at least one channel and two classes".into(),
            ));
        }
        Ok(())
    }
}
