//! The cursor copilot's training side (SPEC 8): the surrogate user (or a simulated EEG participant), the environment it is trained and
//! evaluated in, the recurrent actor-critic, PPO, and the ONNX export of the trained policy.

pub mod eeg_user;
pub mod env;
pub mod export;
pub mod gae;
pub mod minibatch;
pub mod net;
pub mod pool;
pub mod ppo;
pub mod surrogate;
