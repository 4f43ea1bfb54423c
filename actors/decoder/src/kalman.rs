//! The decoding half of the velocity Kalman filter: s_t = M1 s_{t-1} + M2 y_t with M1 = A - K C A and
//! M2 = K frozen between syncs, then the L1 clip of the velocity part (SPEC section 4).

use nalgebra::{DMatrix, DVector};

use crate::DecoderError;
use crate::config::KfConfig;
use crate::params::KfParams;
use crate::state::{CONSTANT, DOWN, LEFT, POSITION, RIGHT, STATE_DIM, UP, VELOCITY};

/// A decoder's running filter.
#[derive(Debug, Clone)]
pub struct KalmanFilter {
    m1: DMatrix<f64>,
    m2: DMatrix<f64>,
    state: DVector<f64>,
    gain: f64,
    max_l1: f64,
}

impl KalmanFilter {
    /// A filter decoding with `params`' gain, from the state [0, 0, 0, 0, 0, 0, 1].
    pub fn new(params: &KfParams, cfg: &KfConfig) -> Result<KalmanFilter, DecoderError> {
        params.validate()?;
        let mut state = DVector::zeros(STATE_DIM);
        state[CONSTANT] = 1.0;
        let mut kf = KalmanFilter {
            m1: DMatrix::zeros(STATE_DIM, STATE_DIM),
            m2: DMatrix::zeros(STATE_DIM, params.n_obs()),
            state,
            gain: cfg.gain,
            max_l1: cfg.max_l1,
        };
        kf.load_matrices(params);
        Ok(kf)
    }

    fn load_matrices(&mut self, params: &KfParams) {
        let (c, _) = params.stats.observation_model();
        self.m1 = &params.a - &params.k * &c * &params.a;
        self.m2 = params.k.clone();
    }

    /// Number of observations the filter expects.
    pub fn n_obs(&self) -> usize {
        self.m2.ncols()
    }

    /// Sets the position entries to the task's cursor (done before each step).
    pub fn set_position(&mut self, cursor: [f64; 2]) {
        self.state[POSITION[0]] = cursor[0];
        self.state[POSITION[1]] = cursor[1];
    }

    /// One tick: s = M1 s + M2 y, then the velocity part is scaled to L1 norm <= `max_l1`.
    pub fn step(&mut self, y: &DVector<f64>) -> Result<&DVector<f64>, DecoderError> {
        if y.len() != self.n_obs() {
            return Err(DecoderError::Shape(format!(
                "observation has {} values, the filter expects {}",
                y.len(),
                self.n_obs()
            )));
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(DecoderError::NotFinite("observation".into()));
        }
        self.state = &self.m1 * &self.state + &self.m2 * y;
        let l1: f64 = VELOCITY.iter().map(|&i| self.state[i].abs()).sum();
        if l1 > self.max_l1 {
            let scale = self.max_l1 / l1;
            for &i in &VELOCITY {
                self.state[i] *= scale;
            }
        }
        Ok(&self.state)
    }

    /// Takes new parameters (a sync): M1 and M2 from their gain, velocities zeroed.
    pub fn sync(&mut self, params: &KfParams) -> Result<(), DecoderError> {
        params.validate()?;
        if params.n_obs() != self.n_obs() {
            return Err(DecoderError::Shape(format!(
                "parameters for {} observations, filter has {}",
                params.n_obs(),
                self.n_obs()
            )));
        }
        self.load_matrices(params);
        for &i in &VELOCITY {
            self.state[i] = 0.0;
        }
        Ok(())
    }

    /// The current state (7).
    pub fn state(&self) -> &DVector<f64> {
        &self.state
    }

    /// Decoded 2-D velocity in a.u./s: g (v+x - v-x, v+y - v-y).
    pub fn velocity(&self) -> [f64; 2] {
        direction(&self.state).map(|v| v * self.gain)
    }

    /// The decoding matrices (M1, M2).
    pub fn matrices(&self) -> (&DMatrix<f64>, &DMatrix<f64>) {
        (&self.m1, &self.m2)
    }
}

/// (v+x - v-x, v+y - v-y) of a state.
pub fn direction(state: &DVector<f64>) -> [f64; 2] {
    [state[RIGHT] - state[LEFT], state[UP] - state[DOWN]]
}
