//! Closed-loop decoder adaptation (SPEC section 5): sufficient statistics with forgetting, and one Riccati
//! iteration of the running gain per adapting tick. Plain logic; the CLDA trainer actor wraps it.

use nalgebra::DVector;

use crate::config::{CldaConfig, KfConfig};
use crate::intention::IntentSample;
use crate::params::KfParams;
use crate::riccati::riccati_step;

/// The adapting side of a decoder: statistics and the running gain.
#[derive(Debug, Clone)]
pub struct Clda {
    params: KfParams,
    lambda: f64,
    updates: u64,
}

impl Clda {
    /// Adaptation starting from `params` with forgetting from `clda` at tick length `kf.dt`.
    pub fn new(params: KfParams, kf: &KfConfig, clda: &CldaConfig) -> Clda {
        Clda {
            params,
            lambda: clda.lambda(kf.dt),
            updates: 0,
        }
    }

    /// One adapting tick: decay the statistics once, add the tick's intention samples with observation `y`,
    /// then one Riccati iteration with C and Q from the updated statistics.
    pub fn observe(&mut self, samples: &[IntentSample], y: &DVector<f64>) {
        let stats = &mut self.params.stats;
        stats.decay(self.lambda);
        for s in samples {
            stats.add(&s.state, y, s.weight);
        }
        let (c, q) = stats.observation_model();
        let p = &mut self.params;
        riccati_step(&mut p.p, &mut p.k, &p.a, &p.w, &c, &q);
        self.updates += 1;
    }

    /// The current parameters (what a sync hands to the decoder, and what is saved).
    pub fn params(&self) -> &KfParams {
        &self.params
    }

    /// The forgetting factor per tick.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// Adapting ticks seen so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }
}
