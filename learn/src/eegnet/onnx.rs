//! EEGNet exported to ONNX: the served graph (an exactly equivalent reordering, ~10x cheaper) and the
//! textbook layer order (Conv, BatchNormalization, grouped Conv, BatchNormalization, Elu, AveragePool,
//! depthwise and pointwise Conv, BatchNormalization, Elu, AveragePool, Flatten, Gemm). Inputs and outputs follow the decoder's contract
//! ([`aibmi_decoder::eegnet`]): `input` [N, 1, C, T] -> `logits` [N, K], `hidden` [N, H].

use burn::prelude::*;

use super::config::EegNetConfig;
use super::model::{EegNet, Running, max_norm};
use crate::onnx_writer::{Attr, Dim, GraphBuilder};

/// Plain-number copy of a trained EEGNet with its running statistics (max-norms applied).
#[derive(Debug, Clone, PartialEq)]
pub struct EegNetWeights {
    /// The shape.
    pub cfg: EegNetConfig,
    /// [F1, K1].
    pub k1: Vec<f32>,
    /// [F1].
    pub b1: Vec<f32>,
    /// [F1 D, C], after the max-norm.
    pub w2: Vec<f32>,
    /// [F1 D].
    pub g2: Vec<f32>,
    /// [F1 D].
    pub be2: Vec<f32>,
    /// [F1 D, K3].
    pub w3: Vec<f32>,
    /// [F2, F1 D].
    pub w4: Vec<f32>,
    /// [F2].
    pub g3: Vec<f32>,
    /// [F2].
    pub be3: Vec<f32>,
    /// [K, H], after the max-norm.
    pub wd: Vec<f32>,
    /// [K].
    pub bd: Vec<f32>,
    /// Batch-norm running statistics.
    pub running: Running,
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("float tensor")
}

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|x| *x as f32).collect()
}

impl EegNetWeights {
    /// Copies the weights out of a model (evaluation view).
    pub fn from_model(model: &EegNet, running: &Running, cfg: &EegNetConfig) -> EegNetWeights {
        let m = model.valid();
        EegNetWeights {
            cfg: cfg.clone(),
            k1: values(m.k1.val()),
            b1: values(m.b1.val()),
            w2: values(max_norm(m.w2.val(), cfg.max_norm_spatial)),
            g2: values(m.g2.val()),
            be2: values(m.be2.val()),
            w3: values(m.w3.val()),
            w4: values(m.w4.val()),
            g3: values(m.g3.val()),
            be3: values(m.be3.val()),
            wd: values(max_norm(m.wd.val(), cfg.max_norm_dense)),
            bd: values(m.bd.val()),
            running: running.clone(),
        }
    }

    /// The served graph: the same function reordered for speed (spatial filters first, then the temporal
    /// kernels as a depthwise convolution with the first batch norm folded into its weights and bias),
    /// about ten times fewer multiply-adds than the textbook order. `input` [N,1,C,T] -> `logits`, `hidden`.
    pub fn to_onnx(&self) -> Vec<u8> {
        let c = &self.cfg;
        let i = |v: usize| v as i64;
        let mut g = self
            .graph("eegnet (served order: spatial, temporal with BN1 folded, then EEGNet's tail)");
        let w2 = g.constant("w_spatial", &[c.f1d(), 1, c.channels, 1], self.w2.clone());
        g.node(
            "Conv",
            &["input", &w2],
            &["spatial"],
            &[("kernel_shape", Attr::Ints(vec![i(c.channels), 1]))],
        );
        // temporal kernel f = j / D for spatial filter j, scaled by BN1's 1/sqrt(var + eps); bias folds
        // the conv bias and BN1's mean through the spatial weights' sum
        let mut wt = Vec::with_capacity(c.f1d() * c.kernel_1);
        let mut bt = Vec::with_capacity(c.f1d());
        for j in 0..c.f1d() {
            let f = j / c.depth;
            let inv = 1.0 / (self.running.var1[f] + c.bn_epsilon).sqrt();
            wt.extend(
                self.k1[f * c.kernel_1..(f + 1) * c.kernel_1]
                    .iter()
                    .map(|k| (f64::from(*k) * inv) as f32),
            );
            let sum_w: f64 = self.w2[j * c.channels..(j + 1) * c.channels]
                .iter()
                .map(|v| f64::from(*v))
                .sum();
            bt.push(((f64::from(self.b1[f]) - self.running.mean1[f]) * sum_w * inv) as f32);
        }
        let wt = g.constant("w_temporal", &[c.f1d(), 1, 1, c.kernel_1], wt);
        let bt = g.constant("b_temporal", &[c.f1d()], bt);
        let pad = i(c.kernel_1 / 2);
        g.node(
            "Conv",
            &["spatial", &wt, &bt],
            &["conv2"],
            &[
                ("kernel_shape", Attr::Ints(vec![1, i(c.kernel_1)])),
                ("pads", Attr::Ints(vec![0, pad, 0, pad])),
                ("group", Attr::Int(i(c.f1d()))),
            ],
        );
        self.tail(&mut g);
        g.to_bytes("aibmi train eegnet")
    }

    /// The textbook layer order (Conv 1 -> F1 over time, BatchNormalization, depthwise Conv over
    /// channels, ...), for tools that expect EEGNet's usual graph. Same outputs as [`Self::to_onnx`].
    pub fn to_onnx_standard(&self) -> Vec<u8> {
        let c = &self.cfg;
        let i = |v: usize| v as i64;
        let mut g = self.graph("EEGNet-8,2 (SPEC section 3), textbook layer order");
        let eps = Attr::Float(c.bn_epsilon as f32);
        let pad = i(c.kernel_1 / 2);
        let w1 = g.constant("w1", &[c.f1, 1, 1, c.kernel_1], self.k1.clone());
        let b1 = g.constant("b1", &[c.f1], self.b1.clone());
        g.node(
            "Conv",
            &["input", &w1, &b1],
            &["conv1"],
            &[
                ("kernel_shape", Attr::Ints(vec![1, i(c.kernel_1)])),
                ("pads", Attr::Ints(vec![0, pad, 0, pad])),
                ("strides", Attr::Ints(vec![1, 1])),
                ("group", Attr::Int(1)),
            ],
        );
        let ones = g.constant("bn1_scale", &[c.f1], vec![1.0; c.f1]);
        let zeros = g.constant("bn1_bias", &[c.f1], vec![0.0; c.f1]);
        let rm1 = g.constant("bn1_mean", &[c.f1], f32s(&self.running.mean1));
        let rv1 = g.constant("bn1_var", &[c.f1], f32s(&self.running.var1));
        g.node(
            "BatchNormalization",
            &["conv1", &ones, &zeros, &rm1, &rv1],
            &["bn1"],
            &[("epsilon", eps)],
        );
        let w2 = g.constant("w2", &[c.f1d(), 1, c.channels, 1], self.w2.clone());
        g.node(
            "Conv",
            &["bn1", &w2],
            &["conv2"],
            &[
                ("kernel_shape", Attr::Ints(vec![i(c.channels), 1])),
                ("group", Attr::Int(i(c.f1))),
            ],
        );
        self.tail(&mut g);
        g.to_bytes("aibmi train eegnet")
    }

    fn graph(&self, doc: &str) -> GraphBuilder {
        let c = &self.cfg;
        let mut g = GraphBuilder::new("eegnet", doc);
        g.input(
            "input",
            &[
                Dim::Named("N"),
                Dim::Fixed(1),
                Dim::Fixed(c.channels as i64),
                Dim::Fixed(c.samples as i64),
            ],
        );
        g
    }

    /// From `conv2` (the depthwise spatial output, [N, F1 D, 1, T]) to `logits` and `hidden`.
    fn tail(&self, g: &mut GraphBuilder) {
        let c = &self.cfg;
        let i = |v: usize| v as i64;
        let eps = Attr::Float(c.bn_epsilon as f32);
        let g2 = g.constant("bn2_scale", &[c.f1d()], self.g2.clone());
        let be2 = g.constant("bn2_bias", &[c.f1d()], self.be2.clone());
        let rm2 = g.constant("bn2_mean", &[c.f1d()], f32s(&self.running.mean2));
        let rv2 = g.constant("bn2_var", &[c.f1d()], f32s(&self.running.var2));
        g.node(
            "BatchNormalization",
            &["conv2", &g2, &be2, &rm2, &rv2],
            &["bn2"],
            &[("epsilon", eps.clone())],
        );
        g.node("Elu", &["bn2"], &["elu2"], &[("alpha", Attr::Float(1.0))]);
        g.node(
            "AveragePool",
            &["elu2"],
            &["pool2"],
            &[
                ("kernel_shape", Attr::Ints(vec![1, i(c.pool_1)])),
                ("strides", Attr::Ints(vec![1, i(c.pool_1)])),
            ],
        );
        let w3 = g.constant("w3", &[c.f1d(), 1, 1, c.kernel_3], self.w3.clone());
        g.node(
            "Conv",
            &["pool2", &w3],
            &["conv3"],
            &[
                ("kernel_shape", Attr::Ints(vec![1, i(c.kernel_3)])),
                ("group", Attr::Int(i(c.f1d()))),
            ],
        );
        let w4 = g.constant("w4", &[c.f2, c.f1d(), 1, 1], self.w4.clone());
        g.node(
            "Conv",
            &["conv3", &w4],
            &["conv4"],
            &[("kernel_shape", Attr::Ints(vec![1, 1]))],
        );
        let g3 = g.constant("bn3_scale", &[c.f2], self.g3.clone());
        let be3 = g.constant("bn3_bias", &[c.f2], self.be3.clone());
        let rm3 = g.constant("bn3_mean", &[c.f2], f32s(&self.running.mean3));
        let rv3 = g.constant("bn3_var", &[c.f2], f32s(&self.running.var3));
        g.node(
            "BatchNormalization",
            &["conv4", &g3, &be3, &rm3, &rv3],
            &["bn3"],
            &[("epsilon", eps)],
        );
        g.node("Elu", &["bn3"], &["elu3"], &[("alpha", Attr::Float(1.0))]);
        g.node(
            "AveragePool",
            &["elu3"],
            &["pool3"],
            &[
                ("kernel_shape", Attr::Ints(vec![1, i(c.pool_2)])),
                ("strides", Attr::Ints(vec![1, i(c.pool_2)])),
            ],
        );
        g.node(
            "Flatten",
            &["pool3"],
            &["hidden"],
            &[("axis", Attr::Int(1))],
        );
        let wd = g.constant("dense_w", &[c.classes, c.hidden()], self.wd.clone());
        let bd = g.constant("dense_b", &[c.classes], self.bd.clone());
        g.node(
            "Gemm",
            &["hidden", &wd, &bd],
            &["logits"],
            &[("transB", Attr::Int(1))],
        );
        g.output("logits", &[Dim::Named("N"), Dim::Fixed(i(c.classes))]);
        g.output("hidden", &[Dim::Named("N"), Dim::Fixed(i(c.hidden()))]);
    }
}
