//! The ONNX model loaders, each against its contract: the EEGNet decoder, the copilot policy, the
//! vision detector. A model accepted runs on one input, or says why it cannot.

use crate::{Door, fuzz_door};
use aibmi_copilot::Copilot;

/// tract checks and optimises a model on load: slower than the parsers, and models are bigger.
const fn model_door(name: &'static str) -> Door {
    Door {
        max_len: 160 << 10,
        alloc_bound: 256 << 20,
        ..Door::new(name)
    }
}

const EEGNET: Door = model_door("eegnet_model");
const POLICY: Door = model_door("copilot_model");
const DETECTOR: Door = model_door("detector_model");

/// The shipped decoder's window: 58 channels of 100 samples.
const CHANNELS: usize = 58;
const SAMPLES: usize = 100;

fn eegnet(door: &Door, input: &[u8]) {
    let runner = door.open(input, |b| {
        aibmi_decoder::eegnet::EegNetRunner::from_bytes(b, 1, CHANNELS, SAMPLES)
    });
    if let Ok(mut runner) = runner
        && let Ok(out) = runner.run(&vec![0.0; CHANNELS * SAMPLES])
    {
        assert_eq!(out.len(), 1, "one output per window");
    }
}

fn policy(door: &Door, input: &[u8]) {
    let policy = door.open(input, |b| {
        aibmi_copilot::policy::OnnxPolicy::from_bytes(b, "fuzz")
    });
    if let Ok(mut p) = policy {
        let obs = aibmi_copilot::Observation {
            cursor: [0.1, -0.2],
            decoded: [0.3, 0.0],
        };
        if let Ok(actions) = p.act(obs) {
            assert_eq!(actions.len(), p.n_actions(), "one action per candidate");
            assert!(actions.iter().all(|a| a.is_finite()), "finite actions");
        }
    }
}

fn detector(door: &Door, input: &[u8]) {
    let _ = door.open_file(input, "detector.onnx", |p| {
        aibmi_vision::onnx::OnnxDetector::load(&super::seeds::detector_config(p.to_owned()))
    });
}

fuzz_door!(EEGNET, eegnet_model, eegnet_model_mutated, eegnet);
fuzz_door!(POLICY, copilot_model, copilot_model_mutated, policy);
fuzz_door!(DETECTOR, detector_model, detector_model_mutated, detector);
