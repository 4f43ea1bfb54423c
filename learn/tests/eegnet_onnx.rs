//! EEGNet: the fast forward equals the standard layer order, and the exported ONNX run by tract equals
//! the training framework's evaluation forward within 1e-5 (batch norm, depthwise and separable
//! convolutions all present).

use aibmi_decoder::eegnet::EegNetRunner;
use aibmi_learn::eegnet::model::{max_norm, pack_windows};
use aibmi_learn::eegnet::moments::{batch_moments, window_moments};
use aibmi_learn::eegnet::{EegNet, EegNetConfig, EegNetWeights, Mode, Running};
use burn::prelude::*;
use burn::tensor::activation::elu;
use burn::tensor::module::{avg_pool1d, conv2d};
use burn::tensor::ops::{AvgPoolOptions, ConvOptions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn windows(rng: &mut ChaCha8Rng, n: usize, c: usize, t: usize) -> Vec<f32> {
    (0..n * c * t)
        .map(|_| rng.gen_range(-2.0f32..2.0))
        .collect()
}

/// [N, C, T] channel-major windows packed for the fast forward.
fn packed(w: &[f32], n: usize, cfg: &EegNetConfig) -> Tensor<2> {
    let per = cfg.channels * cfg.samples;
    let data = pack_windows(
        (0..n).map(|b| &w[b * per..(b + 1) * per]),
        cfg.channels,
        cfg.samples,
        0,
    );
    let cols = n * cfg.samples;
    Tensor::from_data(
        TensorData::new(data, [cfg.channels, cols]),
        &Device::default(),
    )
}

fn bn(
    x: Tensor<4>,
    mean: Tensor<1>,
    var: Tensor<1>,
    g: Tensor<1>,
    b: Tensor<1>,
    eps: f64,
) -> Tensor<4> {
    let f = |v: Tensor<1>| {
        v.unsqueeze_dim::<2>(0)
            .unsqueeze_dim::<3>(2)
            .unsqueeze_dim::<4>(3)
    };
    (x - f(mean)) / f(var.add_scalar(eps).sqrt()) * f(g) + f(b)
}

fn stats(x: &Tensor<4>) -> (Tensor<1>, Tensor<1>) {
    let f = x.dims()[1];
    let m = x.clone().mean_dim(0).mean_dim(2).mean_dim(3);
    let v = (x.clone() - m.clone())
        .powi_scalar(2)
        .mean_dim(0)
        .mean_dim(2)
        .mean_dim(3);
    (m.reshape([f]), v.reshape([f]))
}

/// EEGNet in the textbook layer order with conv2d, no dropout; batch statistics when `running` is None.
fn reference(
    net: &EegNet,
    cfg: &EegNetConfig,
    x: &[f32],
    n: usize,
    running: Option<&Running>,
) -> Vec<f32> {
    let device = Device::default();
    let t = |v: &[f64]| {
        Tensor::<1>::from_data(
            TensorData::new(v.iter().map(|x| *x as f32).collect::<Vec<_>>(), [v.len()]),
            &device,
        )
    };
    let x = Tensor::<4>::from_data(
        TensorData::new(x.to_vec(), [n, 1, cfg.channels, cfg.samples]),
        &device,
    );
    let pad = cfg.kernel_1 / 2;
    let w1 = net.k1.val().reshape([cfg.f1, 1, 1, cfg.kernel_1]);
    let x = conv2d(
        x,
        w1,
        Some(net.b1.val()),
        ConvOptions::new([1, 1], [0, pad], [1, 1], 1),
    );
    let ones = Tensor::<1>::ones([cfg.f1], &device);
    let zeros = Tensor::<1>::zeros([cfg.f1], &device);
    let (m, v) = match running {
        Some(r) => (t(&r.mean1), t(&r.var1)),
        None => stats(&x),
    };
    let x = bn(x, m, v, ones, zeros, cfg.bn_epsilon);
    let w2 = max_norm(net.w2.val(), cfg.max_norm_spatial).reshape([cfg.f1d(), 1, cfg.channels, 1]);
    let x = conv2d(
        x,
        w2,
        None,
        ConvOptions::new([1, 1], [0, 0], [1, 1], cfg.f1),
    );
    let (m, v) = match running {
        Some(r) => (t(&r.mean2), t(&r.var2)),
        None => stats(&x),
    };
    let x = bn(x, m, v, net.g2.val(), net.be2.val(), cfg.bn_epsilon);
    let x = elu(x, 1.0).reshape([n, cfg.f1d(), cfg.samples]);
    let x = avg_pool1d(x, AvgPoolOptions::new([cfg.pool_1])).unsqueeze_dim::<4>(2);
    let w3 = net.w3.val().reshape([cfg.f1d(), 1, 1, cfg.kernel_3]);
    let x = conv2d(
        x,
        w3,
        None,
        ConvOptions::new([1, 1], [0, 0], [1, 1], cfg.f1d()),
    );
    let w4 = net.w4.val().reshape([cfg.f2, cfg.f1d(), 1, 1]);
    let x = conv2d(x, w4, None, ConvOptions::new([1, 1], [0, 0], [1, 1], 1));
    let (m, v) = match running {
        Some(r) => (t(&r.mean3), t(&r.var3)),
        None => stats(&x),
    };
    let x = bn(x, m, v, net.g3.val(), net.be3.val(), cfg.bn_epsilon);
    let x = elu(x, 1.0).reshape([n, cfg.f2, cfg.after_conv_3()]);
    let h = avg_pool1d(x, AvgPoolOptions::new([cfg.pool_2])).reshape([n, cfg.hidden()]);
    let wd = max_norm(net.wd.val(), cfg.max_norm_dense);
    let logits = h.matmul(wd.transpose()) + net.bd.val().unsqueeze_dim::<2>(0);
    logits.into_data().try_to_vec::<f32>().unwrap()
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

fn setup(channels: usize) -> (EegNetConfig, EegNet, Running, ChaCha8Rng) {
    let cfg = EegNetConfig {
        channels,
        dropout: 0.0,
        ..EegNetConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let net = EegNet::init(&cfg, &mut rng, &Device::default());
    // non-trivial running statistics and affine parameters
    let mut running = Running::new(&cfg);
    for v in [&mut running.mean1, &mut running.mean2, &mut running.mean3] {
        v.iter_mut().for_each(|x| *x = rng.gen_range(-0.5..0.5));
    }
    for v in [&mut running.var1, &mut running.var2, &mut running.var3] {
        v.iter_mut().for_each(|x| *x = rng.gen_range(0.2..3.0));
    }
    (cfg, net, running, rng)
}

#[test]
fn fast_forward_equals_the_standard_layer_order_in_training_and_evaluation() {
    let (cfg, net, running, mut rng) = setup(12);
    let n = 6;
    let x = windows(&mut rng, n, cfg.channels, cfg.samples);
    let cn = packed(&x, n, &cfg);
    // evaluation
    let fast = net
        .forward(&cfg, cn.clone(), n, Mode::Eval(&running))
        .logits
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    let slow = reference(&net, &cfg, &x, n, Some(&running));
    assert!(
        max_diff(&fast, &slow) < 1e-5,
        "eval: {}",
        max_diff(&fast, &slow)
    );
    // training: batch statistics from the lagged moments
    let per = cfg.channels * cfg.samples;
    let all: Vec<_> = (0..n)
        .map(|b| {
            window_moments(
                &x[b * per..(b + 1) * per],
                cfg.channels,
                cfg.samples,
                cfg.kernel_1,
            )
        })
        .collect();
    let moments = batch_moments(&all, &(0..n).collect::<Vec<_>>(), cfg.channels, cfg.samples);
    let mut r = running.clone();
    let fast = net
        .forward(
            &cfg,
            cn,
            n,
            Mode::Train {
                moments: &moments,
                rng: &mut rng,
                running: &mut r,
            },
        )
        .logits
        .into_data()
        .try_to_vec::<f32>()
        .unwrap();
    let slow = reference(&net, &cfg, &x, n, None);
    assert!(
        max_diff(&fast, &slow) < 1e-4,
        "train: {}",
        max_diff(&fast, &slow)
    );
    assert_ne!(r, running, "running statistics move in training");
}

fn round_trip(standard: bool) {
    let (cfg, net, running, mut rng) = setup(58);
    let weights = EegNetWeights::from_model(&net, &running, &cfg);
    let bytes = if standard {
        weights.to_onnx_standard()
    } else {
        weights.to_onnx()
    };
    let n = 5;
    let x = windows(&mut rng, n, cfg.channels, cfg.samples);
    let mut runner = EegNetRunner::from_bytes(&bytes, n, cfg.channels, cfg.samples).unwrap();
    assert_eq!((runner.n_logits(), runner.n_hidden()), (4, 16));
    let out = runner.run(&x).unwrap();
    let fwd = net.forward(&cfg, packed(&x, n, &cfg), n, Mode::Eval(&running));
    let logits = fwd.logits.into_data().try_to_vec::<f32>().unwrap();
    let hidden = fwd.hidden.into_data().try_to_vec::<f32>().unwrap();
    let tract_logits: Vec<f32> = out.iter().flat_map(|o| o.logits.clone()).collect();
    let tract_hidden: Vec<f32> = out.iter().flat_map(|o| o.hidden.clone()).collect();
    let (dl, dh) = (
        max_diff(&logits, &tract_logits),
        max_diff(&hidden, &tract_hidden),
    );
    eprintln!(
        "tract ({}) vs burn: logits {dl:e}, hidden {dh:e}",
        if standard {
            "textbook graph"
        } else {
            "served graph"
        }
    );
    assert!(dl < 1e-5 && dh < 1e-5, "logits {dl}, hidden {dh}");
    // the outputs are not trivially small
    assert!(logits.iter().any(|v| v.abs() > 0.05));
    assert!(hidden.iter().map(|v| v.abs()).sum::<f32>() > 0.5);
    // a batch-1 runner gives the same per window
    let mut one = EegNetRunner::from_bytes(&bytes, 1, cfg.channels, cfg.samples).unwrap();
    let per = cfg.channels * cfg.samples;
    let single = one.run(&x[2 * per..3 * per]).unwrap();
    assert!(max_diff(&single[0].hidden, &out[2].hidden) < 1e-6);
}

#[test]
fn tract_runs_the_textbook_onnx_graph_like_the_training_framework() {
    round_trip(true);
}

#[test]
fn tract_runs_the_served_onnx_graph_like_the_training_framework() {
    round_trip(false);
}
