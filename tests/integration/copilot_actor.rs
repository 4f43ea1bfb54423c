//! The copilot actor over Zenoh, lock-stepped with a scripted decoder and referee: one copilot output per
//! decoder output, resets exactly at trial starts, and the same velocities as the pure `Assist` replayed
//! offline, for the Bayesian copilot and for an ONNX policy the project exported.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use aibmi_copilot::{CopilotChoice, CopilotConfig, CopilotKind, Observation};
use aibmi_proto::keys::{COPILOT_OUTPUT, DECODER_OUTPUT, DSP_END, TASK_STATE};
use aibmi_proto::{AnyMessage, CopilotOutput, DecoderOutput, EndOfStream, TaskState};
use aibmi_runtime::{ActorKind, Flow, Node, NodeError, NodeSpec, Outbox, Ports, Received};

use crate::support::run_in_process;

const TICKS: u64 = 60;
const TRIAL: u64 = 15;

fn end(k: u64) -> u64 {
    1000 + 50 * k
}

/// The decoded velocity of tick k: toward (0.7, 0) with a deterministic wobble.
fn velocity(k: u64) -> [f64; 2] {
    let a = (k as f64 * 0.9).sin() * 0.8;
    [0.5 * a.cos(), 0.5 * a.sin()]
}

struct Script {
    k: u64,
    cursor: [f64; 2],
    sent: Vec<DecoderOutput>,
    log: Arc<Mutex<Vec<(DecoderOutput, CopilotOutput)>>>,
}

impl Script {
    fn send(&mut self, out: &mut Outbox) {
        let o = DecoderOutput {
            end_sample: end(self.k),
            logits: vec![0.0; 4],
            hidden: vec![0.0; 16],
            state: [0.0; 7],
            cursor: self.cursor.into(),
            velocity: velocity(self.k).into(),
            params_version: 0,
            bad_channels: vec![],
            latency_ns: 0,
        };
        out.publish(&DECODER_OUTPUT, o.end_sample, &o);
        self.sent.push(o);
    }
}

impl Node for Script {
    fn wait_for(&self) -> Vec<String> {
        vec!["copilot".into()]
    }
    fn start(&mut self, out: &mut Outbox) -> Result<Flow, NodeError> {
        self.k = 1;
        self.send(out);
        Ok(Flow::Wait)
    }
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        let AnyMessage::CopilotOutput(c) = &input.message.body else {
            return Ok(Flow::Wait);
        };
        assert_eq!(
            c.end_sample,
            end(self.k),
            "copilot outputs come in tick order"
        );
        let sent = self.sent.last().unwrap().clone();
        self.log.lock().unwrap().push((sent, c.clone()));
        let trial_end = self.k.is_multiple_of(TRIAL);
        self.cursor = if trial_end {
            [0.0, 0.0]
        } else {
            [
                (self.cursor[0] + 0.05 * c.velocity[0]).clamp(-1.0, 1.0),
                (self.cursor[1] + 0.05 * c.velocity[1]).clamp(-1.0, 1.0),
            ]
        };
        let state = TaskState {
            end_sample: c.end_sample,
            task: aibmi_proto::task_kind::CENTER_OUT,
            trial: ((self.k - 1) / TRIAL) as u32,
            cursor: self.cursor.into(),
            target: Some([0.7, 0.0].into()),
            target_diameter: 0.2,
            avoid: Vec::new(),
            prompted: None,
            rest: false,
            adapt: false,
            trial_end,
            sync: false,
            done: self.k == TICKS,
        };
        out.publish(&TASK_STATE, c.end_sample, &state);
        if self.k == TICKS {
            let e = EndOfStream {
                end_sample: end(TICKS),
                source: "script".into(),
            };
            out.publish(&DSP_END, end(TICKS), &e);
            return Ok(Flow::Done);
        }
        self.k += 1;
        self.send(out);
        Ok(Flow::Wait)
    }
}

fn run(config: CopilotConfig, name: &str) -> Vec<(DecoderOutput, CopilotOutput)> {
    let log = Arc::new(Mutex::new(Vec::new()));
    let script = Arc::new(Mutex::new(Some(Script {
        k: 0,
        cursor: [0.0, 0.0],
        sent: Vec::new(),
        log: log.clone(),
    })));
    let specs = vec![
        CopilotKind::spec("copilot", config, None),
        NodeSpec {
            name: "script".into(),
            kind: "test".into(),
            ports: Ports::new(&[COPILOT_OUTPUT], &[DECODER_OUTPUT, TASK_STATE, DSP_END]),
            factory: Arc::new(move |_, _| {
                Ok(Box::new(script.lock().unwrap().take().ok_or("restarted")?) as Box<dyn Node>)
            }),
            fault_at_sample: None,
            hang_at_sample: None,
            first_epoch: 0,
            remote_faults: false,
        },
    ];
    run_in_process(name, specs, 2, Duration::from_secs(60));
    Arc::try_unwrap(log).unwrap().into_inner().unwrap()
}

/// The actor's outputs equal the pure tick path replayed offline with resets at the trial starts.
fn check(config: &CopilotConfig, log: &[(DecoderOutput, CopilotOutput)]) {
    assert_eq!(
        log.len() as u64,
        TICKS,
        "one copilot output per decoder output"
    );
    let mut assist = config.build(&aibmi_proto::Clock::default()).unwrap();
    for (k, (d, c)) in log.iter().enumerate() {
        let starts = (k as u64).is_multiple_of(TRIAL);
        assert_eq!(c.reset, starts, "tick {}: reset flag", k + 1);
        if starts {
            assist.reset();
        }
        let want = assist
            .step(Observation {
                cursor: *d.cursor,
                decoded: *d.velocity,
            })
            .unwrap();
        assert_eq!(c.velocity, want.velocity, "tick {}", k + 1);
        assert_eq!(c.charges, want.charges, "tick {}", k + 1);
        assert_eq!(c.goals.len(), 9);
        assert!((c.charges.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
}

#[test]
fn the_bayes_copilot_actor_matches_the_pure_path_and_resets_at_trial_starts() {
    let config = CopilotConfig {
        copilot: CopilotChoice::Bayes(Default::default()),
        lockstep: true,
        ..CopilotConfig::default()
    };
    let log = run(config.clone(), "copilot-bayes");
    check(&config, &log);
    // the copilot pulls toward (0.7, 0): late in a trial its charge there dominates
    let last = &log[TRIAL as usize - 1].1;
    let best = (0..9)
        .max_by(|&a, &b| last.charges[a].total_cmp(&last.charges[b]))
        .unwrap();
    assert_eq!(last.goals[best], [0.7, 0.0], "{:?}", last.charges);
}

#[test]
fn an_exported_onnx_policy_is_served_by_the_actor() {
    use rand::SeedableRng;
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("policy.onnx");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let model = aibmi_learn::copilot::net::ActorCritic::init(
        &mut rng,
        9,
        12,
        &burn::prelude::Device::default(),
    );
    std::fs::write(
        &path,
        aibmi_learn::copilot::export::ActorWeights::of(&model).to_onnx(),
    )
    .unwrap();
    let config = CopilotConfig {
        copilot: CopilotChoice::Onnx { path },
        lockstep: true,
        ..CopilotConfig::default()
    };
    let log = run(config.clone(), "copilot-onnx");
    check(&config, &log);
}
