//! EEGNet (SPEC section 3) as a burn module.
//!
//! The forward pass is computed in an equivalent, cheaper order: the first two layers (temporal
//! convolution, batch norm without affine parameters, depthwise spatial convolution) are linear, so the
//! spatial filters are applied first (16 x C x T multiply-adds) and the temporal kernels second
//! (16 x T x 51), instead of convolving all C channels with all 8 kernels (8 x C x T x 51, 13 times more).
//! The first batch norm's statistics over (batch, channel, time) are exact too: they are quadratic forms of
//! the temporal kernels with the batch's lagged moments ([`Moments`]). Everything after is the standard
//! layer order. The exported ONNX graph ([`super::onnx`]) is the standard order; tests check both agree.

use burn::module::Param;
use burn::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::EegNetConfig;
use super::moments::Moments;

/// EEGNet's trainable parameters.
#[derive(Module, Debug)]
pub struct EegNet {
    /// Temporal kernels [F1, K1].
    pub k1: Param<Tensor<2>>,
    /// Temporal biases [F1] (cancelled by the affine-free batch norm in training, kept for parity).
    pub b1: Param<Tensor<1>>,
    /// Depthwise spatial filters [F1 D, C] (before the max-norm).
    pub w2: Param<Tensor<2>>,
    /// Batch norm 2 scale [F1 D].
    pub g2: Param<Tensor<1>>,
    /// Batch norm 2 shift [F1 D].
    pub be2: Param<Tensor<1>>,
    /// Separable depthwise kernels [F1 D, K3].
    pub w3: Param<Tensor<2>>,
    /// Pointwise weights [F2, F1 D].
    pub w4: Param<Tensor<2>>,
    /// Batch norm 3 scale [F2].
    pub g3: Param<Tensor<1>>,
    /// Batch norm 3 shift [F2].
    pub be3: Param<Tensor<1>>,
    /// Dense weights [K, H] (before the max-norm).
    pub wd: Param<Tensor<2>>,
    /// Dense bias [K].
    pub bd: Param<Tensor<1>>,
}

/// Batch-norm running statistics (not trained by the optimiser; updated from batch statistics).
#[derive(Debug, Clone, PartialEq)]
pub struct Running {
    /// BN1 mean and variance [F1].
    pub mean1: Vec<f64>,
    /// BN1 variance.
    pub var1: Vec<f64>,
    /// BN2 mean [F1 D].
    pub mean2: Vec<f64>,
    /// BN2 variance.
    pub var2: Vec<f64>,
    /// BN3 mean [F2].
    pub mean3: Vec<f64>,
    /// BN3 variance.
    pub var3: Vec<f64>,
}

impl Running {
    /// PyTorch's initial state: means 0, variances 1.
    pub fn new(cfg: &EegNetConfig) -> Running {
        Running {
            mean1: vec![0.0; cfg.f1],
            var1: vec![1.0; cfg.f1],
            mean2: vec![0.0; cfg.f1d()],
            var2: vec![1.0; cfg.f1d()],
            mean3: vec![0.0; cfg.f2],
            var3: vec![1.0; cfg.f2],
        }
    }
}

/// Training or evaluation.
pub enum Mode<'a> {
    /// Batch statistics, dropout from `rng`, running statistics updated.
    Train {
        /// The batch's lagged moments (for BN1).
        moments: &'a Moments,
        /// Dropout masks come from here.
        rng: &'a mut ChaCha8Rng,
        /// Updated with this batch's statistics.
        running: &'a mut Running,
    },
    /// Running statistics, no dropout.
    Eval(&'a Running),
}

/// Outputs of a forward pass.
pub struct Forward {
    /// [N, K].
    pub logits: Tensor<2>,
    /// [N, H].
    pub hidden: Tensor<2>,
}

fn uniform(rng: &mut ChaCha8Rng, n: usize, bound: f64) -> Vec<f32> {
    (0..n)
        .map(|_| rng.gen_range(-bound..bound) as f32)
        .collect()
}

fn param1(v: Vec<f32>, device: &Device) -> Param<Tensor<1>> {
    let n = v.len();
    Param::from_tensor(Tensor::from_data(TensorData::new(v, [n]), device))
}

fn param2(v: Vec<f32>, shape: [usize; 2], device: &Device) -> Param<Tensor<2>> {
    Param::from_tensor(Tensor::from_data(TensorData::new(v, shape), device))
}

/// The row-wise max-norm reparametrisation: w * clamp(|w|, 0, max) / (0.01 + |w|), |w| each row's L2 norm.
pub fn max_norm(w: Tensor<2>, max: f64) -> Tensor<2> {
    let norm = w.clone().powi_scalar(2).sum_dim(1).sqrt();
    let scale = norm.clone().clamp(0.0, max).div(norm.add_scalar(0.01));
    w.mul(scale)
}

/// [F] -> [F, 1, 1] for broadcasting over [F, N, T].
fn per_channel(v: Tensor<1>) -> Tensor<3> {
    v.unsqueeze_dim::<2>(1).unsqueeze_dim::<3>(2)
}

/// Toeplitz matrices of kernels `k` [F, K] for a "valid" cross-correlation of inputs of length
/// `len_in` giving `len_out = len_in - K + 1` outputs: T[f, u, t] = k[f, u - t] when 0 <= u - t < K, else 0.
/// Built from copies only (no gather): the kernel followed by zeros, period `len_in + 1`, repeated
/// `len_out` times and cut into rows of `len_in` shifts each row by one.
pub fn toeplitz(k: Tensor<2>, len_in: usize, len_out: usize) -> Tensor<3> {
    let [f, kl] = k.dims();
    assert_eq!(
        len_out + kl,
        len_in + 1,
        "a valid correlation of {len_in} samples with {kl} taps"
    );
    let device = k.device();
    let period = len_in + 1;
    let row = Tensor::cat(vec![k, Tensor::zeros([f, period - kl], &device)], 1); // [F, P]
    let transposed = row
        .repeat_dim(1, len_out)
        .narrow(1, 0, len_out * len_in)
        .reshape([f, len_out, len_in]); // [F, t, u]
    transposed.swap_dims(1, 2)
}

/// Packs channel-major windows (C x T each) as the forward pass takes them: [C, N (T + 2 pad)], each
/// window zero-padded by `pad` samples on both sides.
pub fn pack_windows<'a>(
    windows: impl ExactSizeIterator<Item = &'a [f32]>,
    c: usize,
    t: usize,
    pad: usize,
) -> Vec<f32> {
    let n = windows.len();
    let row = n * (t + 2 * pad);
    let mut out = vec![0f32; c * row];
    for (b, w) in windows.enumerate() {
        for ch in 0..c {
            let at = ch * row + b * (t + 2 * pad) + pad;
            out[at..at + t].copy_from_slice(&w[ch * t..(ch + 1) * t]);
        }
    }
    out
}

fn vec_tensor(v: &[f64], device: &Device) -> Tensor<1> {
    Tensor::from_data(
        TensorData::new(v.iter().map(|x| *x as f32).collect::<Vec<f32>>(), [v.len()]),
        device,
    )
}

fn to_f64(t: Tensor<1>) -> Vec<f64> {
    t.into_data()
        .try_to_vec::<f32>()
        .expect("float tensor")
        .into_iter()
        .map(f64::from)
        .collect()
}

/// Batch norm over (batch, time) of [F, N, T] with batch statistics; returns the output and the biased
/// mean and variance.
fn batch_norm_train(
    x: Tensor<3>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    eps: f64,
) -> (Tensor<3>, Tensor<1>, Tensor<1>) {
    let [f, _, _] = x.dims();
    let mean = x.clone().mean_dim(1).mean_dim(2); // [F, 1, 1]
    let centred = x - mean.clone();
    let var = centred.clone().powi_scalar(2).mean_dim(1).mean_dim(2);
    let out =
        centred.div(var.clone().add_scalar(eps).sqrt()) * per_channel(gamma) + per_channel(beta);
    (out, mean.reshape([f]), var.reshape([f]))
}

fn batch_norm_eval(
    x: Tensor<3>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    mean: &[f64],
    var: &[f64],
    eps: f64,
) -> Tensor<3> {
    let device = x.device();
    let inv: Vec<f64> = var.iter().map(|v| 1.0 / (v + eps).sqrt()).collect();
    (x - per_channel(vec_tensor(mean, &device)))
        * per_channel(vec_tensor(&inv, &device))
        * per_channel(gamma)
        + per_channel(beta)
}

/// ELU (alpha 1) as (x + |x|) / 2 + exp((x - |x|) / 2) - 1: the same function as burn's `elu`, written
/// with arithmetic only (its select-based form dominates the backward pass on this backend).
pub fn elu(x: Tensor<3>) -> Tensor<3> {
    let a = x.clone().abs();
    let positive = (x.clone() + a.clone()).mul_scalar(0.5);
    let negative = (x - a).mul_scalar(0.5);
    positive + negative.exp().sub_scalar(1.0)
}

/// Average pooling over the last axis, stride = width, the remainder dropped (PyTorch's floor mode),
/// as a reshape and a mean (a cheaper backward than a pooling kernel).
fn avg_pool(x: Tensor<3>, width: usize) -> Tensor<3> {
    let [f, n, t] = x.dims();
    let out = t / width;
    x.narrow(2, 0, out * width)
        .reshape([f, n, out, width])
        .mean_dim(3)
        .reshape([f, n, out])
}

fn dropout(x: Tensor<3>, p: f64, rng: &mut ChaCha8Rng) -> Tensor<3> {
    if p <= 0.0 {
        return x;
    }
    let dims = x.dims();
    let keep = 1.0 / (1.0 - p);
    let mask: Vec<f32> = (0..dims.iter().product::<usize>())
        .map(|_| {
            if rng.r#gen::<f64>() < p {
                0.0
            } else {
                keep as f32
            }
        })
        .collect();
    let mask = Tensor::<3>::from_data(TensorData::new(mask, dims), &x.device());
    x * mask
}

fn update(running: &mut [f64], batch: &[f64], momentum: f64) {
    for (r, b) in running.iter_mut().zip(batch) {
        *r = (1.0 - momentum) * *r + momentum * b;
    }
}

impl EegNet {
    /// A freshly initialised network (PyTorch's default uniform bounds 1/sqrt(fan_in)), seeded.
    pub fn init(cfg: &EegNetConfig, rng: &mut ChaCha8Rng, device: &Device) -> EegNet {
        let b1 = 1.0 / (cfg.kernel_1 as f64).sqrt();
        let b2 = 1.0 / (cfg.channels as f64).sqrt();
        let b3 = 1.0 / (cfg.kernel_3 as f64).sqrt();
        let b4 = 1.0 / (cfg.f1d() as f64).sqrt();
        let bd = 1.0 / (cfg.hidden() as f64).sqrt();
        EegNet {
            k1: param2(
                uniform(rng, cfg.f1 * cfg.kernel_1, b1),
                [cfg.f1, cfg.kernel_1],
                device,
            ),
            b1: param1(uniform(rng, cfg.f1, b1), device),
            w2: param2(
                uniform(rng, cfg.f1d() * cfg.channels, b2),
                [cfg.f1d(), cfg.channels],
                device,
            ),
            g2: param1(vec![1.0; cfg.f1d()], device),
            be2: param1(vec![0.0; cfg.f1d()], device),
            w3: param2(
                uniform(rng, cfg.f1d() * cfg.kernel_3, b3),
                [cfg.f1d(), cfg.kernel_3],
                device,
            ),
            w4: param2(
                uniform(rng, cfg.f2 * cfg.f1d(), b4),
                [cfg.f2, cfg.f1d()],
                device,
            ),
            g3: param1(vec![1.0; cfg.f2], device),
            be3: param1(vec![0.0; cfg.f2], device),
            wd: param2(
                uniform(rng, cfg.classes * cfg.hidden(), bd),
                [cfg.classes, cfg.hidden()],
                device,
            ),
            bd: param1(uniform(rng, cfg.classes, bd), device),
        }
    }

    /// Forward pass over a batch packed by [`pack_windows`] without padding: `x` is [C, N T]. Internally
    /// every stage works on [F, N, T] tensors and every convolution is a batched matrix product with a
    /// Toeplitz matrix of its kernel.
    pub fn forward(&self, cfg: &EegNetConfig, x: Tensor<2>, n: usize, mode: Mode<'_>) -> Forward {
        let (f1, f1d, t) = (cfg.f1, cfg.f1d(), cfg.samples);
        let pad = cfg.kernel_1 / 2;
        let device = x.device();
        let w2 = max_norm(self.w2.val(), cfg.max_norm_spatial); // [F1D, C]
        let sum_w2 = w2.clone().sum_dim(1).reshape([f1d]); // [F1D]
        // spatial first: [F1D, N T] -> [F1D, N, T], then the zero padding of the "same" convolution
        // (padding the spatially filtered signals equals filtering the padded channels)
        let z = w2.matmul(x).reshape([f1d, n, t]);
        let zeros = Tensor::<3>::zeros([f1, cfg.depth * n, pad], &device);
        let z = Tensor::cat(
            vec![zeros.clone(), z.reshape([f1, cfg.depth * n, t]), zeros],
            2,
        );
        // spatial filter j = f D + d uses temporal kernel f; the T outputs are computed in `blocks`
        // pieces, each a product with a smaller Toeplitz matrix (fewer multiplications by zero)
        let k = self.k1.val(); // [F1, K1]
        let blocks = if t.is_multiple_of(2) && t / 2 >= pad {
            2
        } else {
            1
        };
        let out_len = t / blocks;
        let in_len = out_len + cfg.kernel_1 - 1;
        let rows = cfg.depth * n;
        let pieces: Vec<Tensor<3>> = (0..blocks)
            .map(|b| z.clone().narrow(2, b * out_len, in_len))
            .collect();
        let u = Tensor::cat(pieces, 1) // [F1, blocks D N, in_len]
            .matmul(toeplitz(k.clone(), in_len, out_len)); // [F1, blocks D N, out_len]
        let u = Tensor::cat(
            (0..blocks)
                .map(|b| u.clone().narrow(1, b * rows, rows))
                .collect(),
            2,
        ) // [F1, D N, T]
        .reshape([f1d, n, t]);
        let repeat = |v: Tensor<1>| {
            v.unsqueeze_dim::<2>(1)
                .repeat_dim(1, cfg.depth)
                .reshape([f1d])
        };
        let (moments, mut rng, running, eval) = match mode {
            Mode::Train {
                moments,
                rng,
                running,
            } => (Some(moments), Some(rng), Some(running), None),
            Mode::Eval(r) => (None, None, None, Some(r)),
        };
        let (bn1_mean, bn1_inv, train_parts) = match (moments, eval) {
            (Some(moments), _) => {
                let m = Tensor::<2>::from_data(
                    TensorData::new(
                        moments.mean.iter().map(|v| *v as f32).collect::<Vec<_>>(),
                        [cfg.kernel_1, 1],
                    ),
                    &device,
                );
                let g = Tensor::<2>::from_data(
                    TensorData::new(
                        moments.gram.iter().map(|v| *v as f32).collect::<Vec<_>>(),
                        [cfg.kernel_1, cfg.kernel_1],
                    ),
                    &device,
                );
                // mean and variance of the bias-free convolution over (batch, channel, time)
                let km = k.clone().matmul(m).reshape([f1]);
                let second = (k.clone().matmul(g) * k.clone()).sum_dim(1).reshape([f1]);
                let var = second - km.clone().powi_scalar(2);
                let inv = var.clone().add_scalar(cfg.bn_epsilon).sqrt().recip();
                // y = (u + (b - mu) sum_w) inv with mu = b + km: the bias cancels
                (km.clone(), inv, Some((km, var)))
            }
            (None, Some(running)) => {
                let mean_minus_b = vec_tensor(&running.mean1, &device) - self.b1.val();
                let inv: Vec<f64> = running
                    .var1
                    .iter()
                    .map(|v| 1.0 / (v + cfg.bn_epsilon).sqrt())
                    .collect();
                (mean_minus_b, vec_tensor(&inv, &device), None)
            }
            (None, None) => unreachable!("a mode is either training or evaluation"),
        };
        let offset = repeat(bn1_mean) * sum_w2;
        let x = (u - per_channel(offset)) * per_channel(repeat(bn1_inv));
        let eps = cfg.bn_epsilon;
        let mut batch_stats: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
        // BN2 and BN3: running statistics in evaluation; batch statistics (kept for the update) in training
        let mut norm =
            |x: Tensor<3>, g: Tensor<1>, b: Tensor<1>, stats: Option<(&[f64], &[f64])>| match stats
            {
                Some((mean, var)) => batch_norm_eval(x, g, b, mean, var, eps),
                None => {
                    let (out, mean, var) = batch_norm_train(x, g, b, eps);
                    batch_stats.push((to_f64(mean.detach()), to_f64(var.detach())));
                    out
                }
            };
        let x = norm(
            x,
            self.g2.val(),
            self.be2.val(),
            eval.map(|r| (&r.mean2[..], &r.var2[..])),
        );
        let x = avg_pool(elu(x), cfg.pool_1);
        let x = match rng.as_deref_mut() {
            Some(rng) => dropout(x, cfg.dropout, rng),
            None => x,
        };
        // separable: depthwise then pointwise, no biases
        let p1 = cfg.after_pool_1();
        let x = x.matmul(toeplitz(self.w3.val(), p1, cfg.after_conv_3())); // [F1D, N, L3]
        let x = self
            .w4
            .val()
            .matmul(x.reshape([f1d, n * cfg.after_conv_3()]))
            .reshape([cfg.f2, n, cfg.after_conv_3()]);
        let x = norm(
            x,
            self.g3.val(),
            self.be3.val(),
            eval.map(|r| (&r.mean3[..], &r.var3[..])),
        );
        let x = avg_pool(elu(x), cfg.pool_2);
        let x = match rng {
            Some(rng) => dropout(x, cfg.dropout, rng),
            None => x,
        };
        let hidden = x.swap_dims(0, 1).reshape([n, cfg.hidden()]);
        let wd = max_norm(self.wd.val(), cfg.max_norm_dense);
        let logits = hidden.clone().matmul(wd.transpose()) + self.bd.val().unsqueeze_dim::<2>(0);
        if let (Some(running), Some((km, var))) = (running, train_parts) {
            let mom = cfg.bn_momentum;
            let b1 = to_f64(self.b1.val().detach());
            let km = to_f64(km.detach());
            let var = to_f64(var.detach());
            let n1 = (n * cfg.channels * t) as f64;
            let mean1: Vec<f64> = km.iter().zip(&b1).map(|(a, b)| a + b).collect();
            let var1: Vec<f64> = var.iter().map(|v| v * n1 / (n1 - 1.0)).collect();
            update(&mut running.mean1, &mean1, mom);
            update(&mut running.var1, &var1, mom);
            let sizes = [(n * t) as f64, (n * cfg.after_conv_3()) as f64];
            let (m2, v2) = &batch_stats[0];
            update(&mut running.mean2, m2, mom);
            let v2: Vec<f64> = v2.iter().map(|v| v * sizes[0] / (sizes[0] - 1.0)).collect();
            update(&mut running.var2, &v2, mom);
            let (m3, v3) = &batch_stats[1];
            update(&mut running.mean3, m3, mom);
            let v3: Vec<f64> = v3
                .iter()
                .map(|v| v * sizes[1] / (sizes[1] - 1.0).max(1.0))
                .collect();
            update(&mut running.var3, &v3, mom);
        }
        Forward { logits, hidden }
    }
}
