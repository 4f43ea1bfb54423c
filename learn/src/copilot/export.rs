//! The trained actor as ONNX, in the copilot's contract ([`aibmi_copilot::policy`]): inputs `obs` [1, 4],
//! `h_in` and `c_in` [1, 1, H]; outputs `action` [1, A] (the deterministic mean, clipped to [-1, 1]),
//! `h_out` and `c_out`. One LSTM step written with elementary operators (MatMul, Slice, Sigmoid, Tanh),
//! so no runtime has to agree on an LSTM operator's gate layout.

use burn::prelude::*;

use super::net::{ActorCritic, OBS};
use crate::onnx_writer::{Dim, GraphBuilder};

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("float tensor")
}

/// The actor's weights as plain arrays (row-major, [in, out] matrices).
#[derive(Debug, Clone, PartialEq)]
pub struct ActorWeights {
    /// LSTM width H.
    pub hidden: usize,
    /// Actions A.
    pub actions: usize,
    /// LSTM input weights [4, 4H], recurrent [H, 4H], bias [4H] (gates i, o, f, c).
    pub wx: Vec<f32>,
    /// Recurrent weights.
    pub wh: Vec<f32>,
    /// Bias.
    pub b: Vec<f32>,
    /// MLP: [H, 64], [64], [64, 64], [64], [64, A], [A].
    pub mlp: [Vec<f32>; 6],
}

impl ActorWeights {
    /// The actor part of `model`.
    pub fn of(model: &ActorCritic) -> ActorWeights {
        let m = &model.actor_mlp;
        ActorWeights {
            hidden: model.hidden(),
            actions: m.b3.dims()[0],
            wx: values(model.actor_lstm.wx.val()),
            wh: values(model.actor_lstm.wh.val()),
            b: values(model.actor_lstm.b.val()),
            mlp: [
                values(m.w1.val()),
                values(m.b1.val()),
                values(m.w2.val()),
                values(m.b2.val()),
                values(m.w3.val()),
                values(m.b3.val()),
            ],
        }
    }

    /// The ONNX file.
    pub fn to_onnx(&self) -> Vec<u8> {
        let (h, a) = (self.hidden, self.actions);
        let hi = h as i64;
        let mut g = GraphBuilder::new(
            "aibmi copilot policy",
            "obs [1,4] (cursor x, y, decoded vx, vy), h_in/c_in [1,1,H] -> action [1,A] in [-1,1] (the \
             deterministic mean), h_out/c_out; actions are the candidate goals sorted by (x, y)",
        );
        g.input("obs", &[Dim::Fixed(1), Dim::Fixed(OBS as i64)]);
        g.input("h_in", &[Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(hi)]);
        g.input("c_in", &[Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(hi)]);
        g.output("action", &[Dim::Fixed(1), Dim::Fixed(a as i64)]);
        g.output("h_out", &[Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(hi)]);
        g.output("c_out", &[Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(hi)]);
        let flat = g.constant_i64("shape_flat", vec![1, hi]);
        let deep = g.constant_i64("shape_deep", vec![1, 1, hi]);
        g.node("Reshape", &["h_in", &flat], &["h"], &[]);
        g.node("Reshape", &["c_in", &flat], &["c"], &[]);
        let wx = g.constant("lstm_wx", &[OBS, 4 * h], self.wx.clone());
        let wh = g.constant("lstm_wh", &[h, 4 * h], self.wh.clone());
        let b = g.constant("lstm_b", &[4 * h], self.b.clone());
        g.node("MatMul", &["obs", &wx], &["gx"], &[]);
        g.node("MatMul", &["h", &wh], &["gh"], &[]);
        g.node("Add", &["gx", "gh"], &["gxh"], &[]);
        g.node("Add", &["gxh", &b], &["gates"], &[]);
        let axes = g.constant_i64("axis1", vec![1]);
        for (k, name) in ["i", "o", "f", "g"].iter().enumerate() {
            let s = g.constant_i64(&format!("start_{name}"), vec![k as i64 * hi]);
            let e = g.constant_i64(&format!("end_{name}"), vec![(k as i64 + 1) * hi]);
            let raw = format!("{name}_raw");
            g.node("Slice", &["gates", &s, &e, &axes], &[&raw], &[]);
            let act = if *name == "g" { "Tanh" } else { "Sigmoid" };
            g.node(act, &[&raw], &[&format!("gate_{name}")], &[]);
        }
        g.node("Mul", &["gate_f", "c"], &["fc"], &[]);
        g.node("Mul", &["gate_i", "gate_g"], &["ig"], &[]);
        g.node("Add", &["fc", "ig"], &["c_new"], &[]);
        g.node("Tanh", &["c_new"], &["tanh_c"], &[]);
        g.node("Mul", &["gate_o", "tanh_c"], &["h_new"], &[]);
        g.node("Reshape", &["h_new", &deep], &["h_out"], &[]);
        g.node("Reshape", &["c_new", &deep], &["c_out"], &[]);
        let mlp = &self.mlp;
        let dims: [(usize, usize); 3] = [(h, 64), (64, 64), (64, a)];
        let mut x = "h_new".to_string();
        for (l, (i, o)) in dims.iter().enumerate() {
            let w = g.constant(&format!("mlp_w{l}"), &[*i, *o], mlp[2 * l].clone());
            let bb = g.constant(&format!("mlp_b{l}"), &[*o], mlp[2 * l + 1].clone());
            let mm = g.node("MatMul", &[&x, &w], &[&format!("mlp_mm{l}")], &[]);
            let add = g.node("Add", &[&mm, &bb], &[&format!("mlp_add{l}")], &[]);
            x = if l < 2 {
                g.node("Tanh", &[&add], &[&format!("mlp_tanh{l}")], &[])
            } else {
                add
            };
        }
        let lo = g.constant("clip_lo", &[], vec![-1.0]);
        let hi_c = g.constant("clip_hi", &[], vec![1.0]);
        g.node("Clip", &[&x, &lo, &hi_c], &["action"], &[]);
        g.to_bytes("aibmi train copilot")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::copilot::net::States;
    use aibmi_copilot::{Copilot, Observation, policy::OnnxPolicy};
    use rand::SeedableRng;

    /// The exported graph, run by tract through the copilot's own runner, equals burn's forward step by
    /// step (LSTM state carried), for two widths H.
    #[test]
    fn the_exported_policy_matches_burn_and_carries_its_state() {
        for hidden in [8usize, 24] {
            let device = Device::default();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(hidden as u64);
            let model = ActorCritic::init(&mut rng, 9, hidden, &device);
            let onnx = ActorWeights::of(&model).to_onnx();
            let mut policy = OnnxPolicy::from_bytes(&onnx, "test").unwrap();
            assert_eq!(policy.hidden(), hidden);
            assert_eq!(policy.n_actions(), 9);
            let mut states = States::zeros(1, hidden, &device);
            let mut worst = 0f64;
            for step in 0..6 {
                let obs = [0.1 * step as f32, -0.2, 0.4, 0.3 - 0.1 * step as f32];
                let out = model.forward(
                    &[Tensor::from_data(
                        TensorData::new(obs.to_vec(), [1, 4]),
                        &device,
                    )],
                    &[Tensor::ones([1, 1], &device)],
                    states,
                );
                states = out.last;
                let want = values(out.mean);
                let got = policy
                    .act(Observation {
                        cursor: [f64::from(obs[0]), f64::from(obs[1])],
                        decoded: [f64::from(obs[2]), f64::from(obs[3])],
                    })
                    .unwrap();
                for (w, g) in want.iter().zip(&got) {
                    worst = worst.max((f64::from(w.clamp(-1.0, 1.0)) - g).abs());
                }
            }
            assert!(worst < 1e-5, "H = {hidden}: worst difference {worst}");
            // a reset puts the state back to zero: the first step repeats
            policy.reset();
            let first = model.forward(
                &[Tensor::from_data(
                    TensorData::new(vec![0.0f32, -0.2, 0.4, 0.3], [1, 4]),
                    &device,
                )],
                &[Tensor::ones([1, 1], &device)],
                States::zeros(1, hidden, &device),
            );
            let got = policy
                .act(Observation {
                    cursor: [0.0, -0.2],
                    decoded: [0.4, 0.3],
                })
                .unwrap();
            let diff = values(first.mean)
                .iter()
                .zip(&got)
                .map(|(w, g)| (f64::from(w.clamp(-1.0, 1.0)) - g).abs())
                .fold(0.0, f64::max);
            assert!(diff < 1e-5, "after reset: {diff}");
        }
    }
}
