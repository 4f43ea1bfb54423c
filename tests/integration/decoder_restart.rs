//! Decoder and CLDA trainer over Zenoh with a scripted lock-step task: trial ends make the trainer sync
//! new parameters; the decoder panics mid-session and resumes with the newest synced parameters (not the
//! trained ones); the trainer panics too and continues its version count and statistics.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use aibmi_decoder::actor::DecoderConfig;
use aibmi_decoder::decoder_dir::DecoderDir;
use aibmi_decoder::kalman::KalmanFilter;
use aibmi_decoder::params_msg::from_message;
use aibmi_decoder::trainer_actor::TrainerConfig;
use aibmi_decoder::{CldaKind, DecoderKind};
use aibmi_proto::keys::{CLDA_PARAMS, DECODER_OUTPUT, DSP_END, DSP_INFO, DSP_WINDOW, TASK_STATE};
use aibmi_proto::{
    AnyMessage, DecoderOutput, DecoderParams, DspInfo, EegWindow, EndOfStream, TaskState,
};
use aibmi_runtime::{ActorKind, Flow, Node, NodeError, NodeSpec, Outbox, Ports, Received};
use nalgebra::DVector;
use rand::{Rng, SeedableRng};

use crate::support::{repo, run_in_process};

const TICKS: u64 = 200;
const TRIAL: u64 = 40;

fn end(k: u64) -> u64 {
    1000 + 50 * k
}

#[derive(Default)]
struct Log {
    outputs: Vec<DecoderOutput>,
    params: Vec<DecoderParams>,
}

/// A lock-step stand-in for the task referee: one window per tick, the task state after each decoder
/// output, and at each trial end it waits for the trainer's new parameters before the next window.
struct ScriptedTask {
    channels: Vec<String>,
    samples: usize,
    k: u64,
    awaiting_params: bool,
    log: Arc<Mutex<Log>>,
}

impl ScriptedTask {
    fn window(&self, k: u64) -> EegWindow {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(k);
        let n = self.channels.len() * self.samples;
        EegWindow {
            end_sample: end(k),
            n_channels: self.channels.len() as u16,
            n_samples: self.samples as u16,
            samples: (0..n).map(|_| rng.gen_range(-1.5f32..1.5)).collect(),
            bad_channels: vec![],
            after_gap: false,
        }
    }

    fn next(&mut self, out: &mut Outbox) -> Flow {
        self.k += 1;
        if self.k > TICKS {
            out.publish(
                &DSP_END,
                end(TICKS),
                &EndOfStream {
                    end_sample: end(TICKS),
                    source: "task".into(),
                },
            );
            return Flow::Done;
        }
        out.publish(&DSP_WINDOW, end(self.k), &self.window(self.k));
        Flow::After(Duration::from_millis(500))
    }
}

impl ScriptedTask {
    fn begin(&mut self, out: &mut Outbox) -> Flow {
        let info = DspInfo {
            channels: self.channels.clone(),
            rate_hz: 100.0,
            window_samples: self.samples as u32,
            raw_rate_hz: 1000.0,
            delay_ms: 40.0,
        };
        out.publish(&DSP_INFO, 0, &info);
        self.next(out)
    }
}

impl Node for ScriptedTask {
    fn wait_for(&self) -> Vec<String> {
        vec!["decoder".into(), "clda".into()]
    }
    fn start(&mut self, out: &mut Outbox) -> Result<Flow, NodeError> {
        Ok(self.begin(out))
    }
    fn on_message(&mut self, input: &Received<'_>, out: &mut Outbox) -> Result<Flow, NodeError> {
        match &input.message.body {
            AnyMessage::DecoderOutput(o)
                if o.end_sample == end(self.k) && !self.awaiting_params =>
            {
                self.log.lock().unwrap().outputs.push(o.clone());
                let trial_end = self.k.is_multiple_of(TRIAL);
                // the cursor follows the decoded velocity, the target is fixed up and to the right
                let c = [
                    (o.cursor[0] + 0.05 * o.velocity[0]).clamp(-1.0, 1.0),
                    (o.cursor[1] + 0.05 * o.velocity[1]).clamp(-1.0, 1.0),
                ];
                let state = TaskState {
                    end_sample: o.end_sample,
                    task: aibmi_proto::task_kind::CENTER_OUT,
                    trial: (self.k / TRIAL) as u32,
                    cursor: (if trial_end { [0.0, 0.0] } else { c }).into(),
                    target: Some([0.5, 0.35].into()),
                    target_diameter: 0.6,
                    avoid: Vec::new(),
                    prompted: None,
                    rest: false,
                    adapt: !trial_end && self.k % TRIAL >= 20,
                    trial_end,
                    sync: trial_end,
                    done: false,
                };
                out.publish(&TASK_STATE, o.end_sample, &state);
                if trial_end {
                    self.awaiting_params = true;
                    return Ok(Flow::Wait);
                }
                Ok(self.next(out))
            }
            AnyMessage::DecoderParams(p) => {
                self.log.lock().unwrap().params.push(p.clone());
                if self.awaiting_params {
                    self.awaiting_params = false;
                    return Ok(self.next(out));
                }
                Ok(Flow::Wait)
            }
            _ => Ok(Flow::Wait),
        }
    }
    fn tick(&mut self, out: &mut Outbox) -> Result<Flow, NodeError> {
        // no output for this tick yet (the decoder was restarted while handling it): send it again
        if !self.awaiting_params && self.k <= TICKS {
            out.publish(&DSP_WINDOW, end(self.k), &self.window(self.k));
        }
        Ok(Flow::After(Duration::from_millis(500)))
    }
}

#[test]
fn decoder_and_trainer_resume_with_the_newest_parameters_after_a_restart() {
    crate::support::init_logs();
    let fixture = repo().join("tests/fixtures/decoder");
    let dir = DecoderDir::load(&fixture).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let saved = tmp.path().join("adapted");
    let log = Arc::new(Mutex::new(Log::default()));
    let task = ScriptedTask {
        channels: dir.manifest.channels.clone(),
        samples: dir.manifest.samples,
        k: 0,
        awaiting_params: false,
        log: log.clone(),
    };
    let task = Arc::new(Mutex::new(Some(task)));
    let decoder_fault = end(130);
    let trainer_fault = end(100);
    let specs = vec![
        DecoderKind::spec(
            "decoder",
            DecoderConfig {
                decoder_dir: fixture.clone(),
                lockstep: false,
            },
            Some(decoder_fault),
        ),
        CldaKind::spec(
            "clda",
            TrainerConfig {
                decoder_dir: fixture.clone(),
                save_dir: Some(saved.clone()),
                ..TrainerConfig::default()
            },
            Some(trainer_fault),
        ),
        NodeSpec {
            name: "task".into(),
            kind: "test".into(),
            ports: Ports::new(
                &[DECODER_OUTPUT, CLDA_PARAMS],
                &[DSP_INFO, DSP_WINDOW, DSP_END, TASK_STATE],
            ),
            factory: Arc::new(move |_, _| {
                Ok(Box::new(task.lock().unwrap().take().ok_or("task restarted")?) as Box<dyn Node>)
            }),
            fault_at_sample: None,
            hang_at_sample: None,
            first_epoch: 0,
            remote_faults: false,
        },
    ];
    let report = run_in_process("restart", specs, 4, Duration::from_secs(120));
    let restarts: std::collections::BTreeMap<_, _> = report.restarts.iter().cloned().collect();
    assert_eq!(restarts.get("decoder"), Some(&1), "{report:?}");
    assert_eq!(restarts.get("clda"), Some(&1), "{report:?}");

    let log = log.lock().unwrap();
    assert_eq!(log.outputs.len() as u64, TICKS, "one output per tick");
    // the trainer's versions count on through its restart: 1..5 at ticks 40, 80, ..., 200
    let versions: Vec<u64> = log.params.iter().map(|p| p.version).collect();
    assert_eq!(versions, vec![1, 2, 3, 4, 5]);
    // the decoder decodes tick k with the parameters synced at the previous trial end
    for o in log.outputs.iter() {
        let k = (o.end_sample - 1000) / 50;
        assert_eq!(o.params_version, (k - 1) / TRIAL, "tick {k}");
    }
    // right after its restart the decoder holds version 3 with zeroed velocities: its first output is
    // exactly one step of a filter synced to version 3's parameters
    let first = log
        .outputs
        .iter()
        .find(|o| o.end_sample == decoder_fault)
        .unwrap();
    assert_eq!(first.params_version, 3);
    let v3 = from_message(&log.params[2]).unwrap();
    let mut kf = KalmanFilter::new(&v3, &dir.manifest.kf).unwrap();
    kf.set_position(*first.cursor);
    let y = DVector::from_iterator(
        first.hidden.len(),
        first.hidden.iter().map(|v| f64::from(*v)),
    );
    let expected = kf.step(&y).unwrap().clone();
    let got = DVector::from_column_slice(&first.state);
    assert!(
        (expected - &got).amax() < 1e-9,
        "state after restart {got:?}"
    );
    // and the adapted parameters differ from the trained ones
    let trained = KalmanFilter::new(&dir.params, &dir.manifest.kf).unwrap();
    let (m1_trained, _) = trained.matrices();
    let (m1_v3, _) = kf.matrices();
    assert!((m1_trained - m1_v3).amax() > 1e-6);
    // the trainer saved a decoder directory that loads, at version 5
    let s = DecoderDir::load(&saved).unwrap();
    assert_eq!(s.manifest.syncs, 5);
}
