//! The copilot's recurrent actor-critic (SPEC 8) as a burn module: the sb3-contrib RecurrentPPO layout,
//! obs -> LSTM(H) -> MLP 64-64 tanh -> action mean, with a learned state-independent log-std, and a
//! separate critic LSTM(H) -> MLP 64-64 tanh -> value.
//!
//! The LSTM's gates are stored in ONNX's order (input, output, forget, cell) with the input and recurrent
//! weights as [in, 4H] and [H, 4H] matrices and one bias, so the export ([`super::export`]) writes them as
//! they are. Sequences are [T] steps of [B, 4]; `starts[t][b]` marks the first step of an episode, where
//! the LSTM state is zeroed before the step (the trial-start reset), in training as in the rollout.

use burn::module::Param;
use burn::prelude::*;
use burn::tensor::activation::sigmoid;
use rand::Rng;

/// Observation size (cursor x, y, decoded vx, vy).
pub const OBS: usize = 4;
/// Hidden units of each MLP layer.
pub const MLP: usize = 64;

fn uniform(rng: &mut impl Rng, n: usize, bound: f64) -> Vec<f32> {
    (0..n)
        .map(|_| rng.gen_range(-bound..bound) as f32)
        .collect()
}

fn param2(v: Vec<f32>, shape: [usize; 2], device: &Device) -> Param<Tensor<2>> {
    Param::from_tensor(Tensor::from_data(TensorData::new(v, shape), device))
}

fn param1(v: Vec<f32>, device: &Device) -> Param<Tensor<1>> {
    let n = v.len();
    Param::from_tensor(Tensor::from_data(TensorData::new(v, [n]), device))
}

/// An LSTM layer (gates i, o, f, c).
#[derive(Module, Debug)]
pub struct Lstm {
    /// Input weights [in, 4H].
    pub wx: Param<Tensor<2>>,
    /// Recurrent weights [H, 4H].
    pub wh: Param<Tensor<2>>,
    /// Bias [4H] (ONNX's input and recurrent biases summed; the recurrent one is written as zero).
    pub b: Param<Tensor<1>>,
}

impl Lstm {
    fn init(rng: &mut impl Rng, input: usize, hidden: usize, device: &Device) -> Lstm {
        // PyTorch's default: U(-1/sqrt(H), 1/sqrt(H)); the forget gate's bias starts at 1
        let k = 1.0 / (hidden as f64).sqrt();
        let mut b = uniform(rng, 4 * hidden, k);
        b[2 * hidden..3 * hidden].iter_mut().for_each(|v| *v += 1.0);
        Lstm {
            wx: param2(
                uniform(rng, input * 4 * hidden, k),
                [input, 4 * hidden],
                device,
            ),
            wh: param2(
                uniform(rng, hidden * 4 * hidden, k),
                [hidden, 4 * hidden],
                device,
            ),
            b: param1(b, device),
        }
    }

    /// Hidden width H.
    pub fn hidden(&self) -> usize {
        self.wh.dims()[0]
    }

    /// Runs `xs` ([T] x [B, in]) from state `(h, c)` ([B, H] each), zeroing the state where `masks[t]`
    /// ([B, 1]) is 0; returns every step's h stacked as [T * B, H] (time-major) and the last state.
    pub fn run(
        &self,
        xs: &[Tensor<2>],
        masks: &[Tensor<2>],
        mut h: Tensor<2>,
        mut c: Tensor<2>,
    ) -> (Tensor<2>, Tensor<2>, Tensor<2>) {
        let hd = self.hidden();
        let bsz = h.dims()[0];
        let t = xs.len();
        // the input projection of every step at once
        let x = Tensor::cat(xs.to_vec(), 0);
        let xw = x.matmul(self.wx.val()) + self.b.val().unsqueeze::<2>();
        let mut outs = Vec::with_capacity(t);
        for (s, mask) in masks.iter().enumerate() {
            h = h * mask.clone();
            c = c * mask.clone();
            let g = xw.clone().narrow(0, s * bsz, bsz) + h.clone().matmul(self.wh.val());
            let i = sigmoid(g.clone().narrow(1, 0, hd));
            let o = sigmoid(g.clone().narrow(1, hd, hd));
            let f = sigmoid(g.clone().narrow(1, 2 * hd, hd));
            let cc = g.narrow(1, 3 * hd, hd).tanh();
            c = f * c + i * cc;
            h = o * c.clone().tanh();
            outs.push(h.clone());
        }
        (Tensor::cat(outs, 0), h, c)
    }
}

/// A 2-layer tanh MLP with a linear output.
#[derive(Module, Debug)]
pub struct Mlp {
    /// Layer weights [in, out] and biases.
    pub w1: Param<Tensor<2>>,
    /// Bias 1.
    pub b1: Param<Tensor<1>>,
    /// Layer 2 weights.
    pub w2: Param<Tensor<2>>,
    /// Bias 2.
    pub b2: Param<Tensor<1>>,
    /// Output weights.
    pub w3: Param<Tensor<2>>,
    /// Output bias.
    pub b3: Param<Tensor<1>>,
}

impl Mlp {
    fn init(rng: &mut impl Rng, input: usize, out: usize, out_scale: f64, device: &Device) -> Mlp {
        let layer = |rng: &mut dyn rand::RngCore, i: usize, o: usize, s: f64| {
            // uniform with the variance of sb3's orthogonal init at gain s
            let bound = s * (3.0 / i as f64).sqrt();
            (0..i * o)
                .map(|_| rng.gen_range(-bound..bound) as f32)
                .collect::<Vec<f32>>()
        };
        let g = 2f64.sqrt();
        Mlp {
            w1: param2(layer(rng, input, MLP, g), [input, MLP], device),
            b1: param1(vec![0.0; MLP], device),
            w2: param2(layer(rng, MLP, MLP, g), [MLP, MLP], device),
            b2: param1(vec![0.0; MLP], device),
            w3: param2(layer(rng, MLP, out, out_scale), [MLP, out], device),
            b3: param1(vec![0.0; out], device),
        }
    }

    /// [N, in] -> [N, out].
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let a = (x.matmul(self.w1.val()) + self.b1.val().unsqueeze::<2>()).tanh();
        let a = (a.matmul(self.w2.val()) + self.b2.val().unsqueeze::<2>()).tanh();
        a.matmul(self.w3.val()) + self.b3.val().unsqueeze::<2>()
    }
}

/// The actor and the critic.
#[derive(Module, Debug)]
pub struct ActorCritic {
    /// Actor LSTM.
    pub actor_lstm: Lstm,
    /// Actor head (action mean).
    pub actor_mlp: Mlp,
    /// Log standard deviation of each action [A].
    pub log_std: Param<Tensor<1>>,
    /// Critic LSTM.
    pub critic_lstm: Lstm,
    /// Critic head (value).
    pub critic_mlp: Mlp,
}

/// LSTM states of the actor and the critic, [B, H] each.
#[derive(Debug, Clone)]
pub struct States {
    /// Actor h.
    pub ah: Tensor<2>,
    /// Actor c.
    pub ac: Tensor<2>,
    /// Critic h.
    pub ch: Tensor<2>,
    /// Critic c.
    pub cc: Tensor<2>,
}

impl States {
    /// Zero states for `batch` sequences of width `hidden`.
    pub fn zeros(batch: usize, hidden: usize, device: &Device) -> States {
        let z = || Tensor::<2>::zeros([batch, hidden], device);
        States {
            ah: z(),
            ac: z(),
            ch: z(),
            cc: z(),
        }
    }
}

/// What a sequence forward gives, time-major [T * B, ...].
#[derive(Debug)]
pub struct SeqOut {
    /// Action means [T * B, A].
    pub mean: Tensor<2>,
    /// Values [T * B, 1].
    pub value: Tensor<2>,
    /// The states after the last step.
    pub last: States,
}

impl ActorCritic {
    /// A fresh model with `actions` outputs and LSTMs of width `hidden`.
    pub fn init(rng: &mut impl Rng, actions: usize, hidden: usize, device: &Device) -> ActorCritic {
        ActorCritic {
            actor_lstm: Lstm::init(rng, OBS, hidden, device),
            actor_mlp: Mlp::init(rng, hidden, actions, 0.01, device),
            log_std: param1(vec![0.0; actions], device),
            critic_lstm: Lstm::init(rng, OBS, hidden, device),
            critic_mlp: Mlp::init(rng, hidden, 1, 1.0, device),
        }
    }

    /// LSTM width H.
    pub fn hidden(&self) -> usize {
        self.actor_lstm.hidden()
    }

    /// Runs sequences `xs` ([T] x [B, 4]) with episode-start `masks` ([T] x [B, 1], 0 at a start) from
    /// `states`.
    pub fn forward(&self, xs: &[Tensor<2>], masks: &[Tensor<2>], states: States) -> SeqOut {
        let (ah_all, ah, ac) = self.actor_lstm.run(xs, masks, states.ah, states.ac);
        let (ch_all, ch, cc) = self.critic_lstm.run(xs, masks, states.ch, states.cc);
        SeqOut {
            mean: self.actor_mlp.forward(ah_all),
            value: self.critic_mlp.forward(ch_all),
            last: States { ah, ac, ch, cc },
        }
    }
}
