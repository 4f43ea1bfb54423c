//! Every actor kind of the registry, started alone on a Zenoh session of its own: it subscribes to exactly
//! the topics its registration declares (plus the runtime's control topics), observed from outside through
//! Zenoh's matching status. What it may publish is held by the runtime, which fails an actor that publishes
//! on a topic its kind does not declare (a runtime test shows it).

use std::collections::BTreeSet;
use std::time::Duration;

use aibmi_amplifier::{AmplifierConfig, AmplifierKind, SourceConfig, Speed};
use aibmi_arm::{ArmConfig, ArmKind};
use aibmi_copilot::{CopilotConfig, CopilotKind};
use aibmi_decoder::actor::DecoderConfig;
use aibmi_decoder::trainer_actor::TrainerConfig;
use aibmi_decoder::{CldaKind, DecoderKind};
use aibmi_dsp::{DspConfig, DspKind};
use aibmi_proto::keys::{ALL_TOPICS, CONTROL_FAULT, CONTROL_RESUME, CONTROL_STOP};
use aibmi_proto::{Clock, SessionKeys, Topic};
use aibmi_recorder::{RecorderConfig, RecorderKind};
use aibmi_referee::robot::RobotTaskConfig;
use aibmi_referee::{
    CenterOutConfig, OpenLoopConfig, RefereeConfig, RefereeKind, TaskConfig, VelocityFrom,
};
use aibmi_runtime::{
    ActorKind, Inputs, NodeSpec, RestartPolicy, ZenohConfig, open_session, run_nodes,
    subscribed_topics, wait_until_alive,
};
use aibmi_vision::{VisionConfig, VisionKind};
use aibmi_viz::{RerunTarget, VizConfig, VizKind};

use crate::support::{aibmi, repo, run_ok};

/// Starts `spec` alone and returns the topics some subscriber of its session takes once it is alive.
fn subscriptions_of(session_name: &str, spec: NodeSpec) -> BTreeSet<&'static str> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let keys = SessionKeys::new(session_name).unwrap();
    let name = spec.name.clone();
    let taken = rt.block_on(async {
        let session = open_session(&ZenohConfig::default()).await.unwrap();
        let (s, k) = (session.clone(), keys.clone());
        let _run = tokio::spawn(async move {
            run_nodes(
                &s,
                &k,
                Clock::default(),
                vec![spec],
                RestartPolicy::default(),
            )
            .await
        });
        wait_until_alive(
            &session,
            &keys,
            std::slice::from_ref(&name),
            Duration::from_secs(30),
        )
        .await
        .unwrap_or_else(|missing| panic!("{missing:?} never came alive"));
        subscribed_topics(&session, &keys).await.unwrap()
    });
    // the actors of this probe go with the runtime
    rt.shutdown_background();
    taken.iter().map(|t| t.suffix).collect()
}

/// What the runtime should subscribe to for an actor whose kind declares `inputs`.
fn expected(inputs: Inputs) -> BTreeSet<&'static str> {
    let topics: Vec<Topic> = match inputs {
        Inputs::Everything => ALL_TOPICS.to_vec(),
        Inputs::Topics(mut t) => {
            t.extend([CONTROL_FAULT, CONTROL_STOP, CONTROL_RESUME]);
            t
        }
    };
    topics.iter().map(|t| t.suffix).collect()
}

fn check<K: ActorKind + 'static>(case: &str, config: K::Config) -> &'static str {
    let declared = K::ports(&config);
    // a secured lab's access control is made from any_ports: it must cover every configuration
    assert_eq!(
        declared.outside(&K::any_ports()),
        None,
        "{case}: a {} so configured, beside its any_ports",
        K::NAME
    );
    let got = subscriptions_of(&format!("kinds-{case}"), K::spec(K::NAME, config, None));
    assert_eq!(
        got,
        expected(declared.inputs()),
        "{case}: a {} subscribes to",
        K::NAME
    );
    K::NAME
}

#[test]
fn every_kind_subscribes_to_exactly_what_its_registration_declares() {
    let dir = tempfile::tempdir().unwrap();
    let decoder_dir = repo().join("tests/fixtures/decoder");
    let mut probed = BTreeSet::new();
    let amplifier = |follow_task| AmplifierConfig {
        source: SourceConfig::Sim {
            profile: "healthy".into(),
            seed: 1,
            day: 0,
            line_hz: 60.0,
            duration_s: 120.0,
            follow_task,
            block: 0,
        },
        chunk_ms: None,
        speed: Speed::Realtime,
        wait_for: Vec::new(),
    };
    probed.insert(check::<AmplifierKind>("amplifier", amplifier(false)));
    probed.insert(check::<AmplifierKind>("amplifier-follows", amplifier(true)));
    probed.insert(check::<DspKind>("dsp", DspConfig::default()));
    probed.insert(check::<RecorderKind>(
        "recorder",
        RecorderConfig::new(dir.path().join("probe.mcap")),
    ));
    probed.insert(check::<DecoderKind>(
        "decoder",
        DecoderConfig {
            decoder_dir: decoder_dir.clone(),
            lockstep: false,
        },
    ));
    probed.insert(check::<CldaKind>(
        "clda",
        TrainerConfig {
            decoder_dir,
            ..TrainerConfig::default()
        },
    ));
    let referee = |task, velocity_from| RefereeConfig {
        task,
        velocity_from,
        ..RefereeConfig::default()
    };
    for (case, task, from) in [
        (
            "referee-open-loop",
            TaskConfig::OpenLoop(OpenLoopConfig::default()),
            VelocityFrom::Decoder,
        ),
        (
            "referee-decoder",
            TaskConfig::CenterOut(CenterOutConfig::default()),
            VelocityFrom::Decoder,
        ),
        (
            "referee-copilot",
            TaskConfig::CenterOut(CenterOutConfig::default()),
            VelocityFrom::Copilot,
        ),
        (
            "referee-robot",
            TaskConfig::RobotPaired(RobotTaskConfig::default()),
            VelocityFrom::Decoder,
        ),
    ] {
        probed.insert(check::<RefereeKind>(case, referee(task, from)));
    }
    probed.insert(check::<CopilotKind>("copilot", CopilotConfig::default()));
    probed.insert(check::<ArmKind>("arm", ArmConfig::default()));
    probed.insert(check::<VisionKind>("vision", VisionConfig::default()));
    probed.insert(check::<VizKind>(
        "viz",
        VizConfig::new(RerunTarget::Save {
            path: dir.path().join("probe.rrd"),
        }),
    ));
    // every kind of the registry was probed
    let out = run_ok(aibmi().args(["kinds", "--json"]));
    let listed: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    let listed: BTreeSet<&str> = listed.iter().map(|k| k["name"].as_str().unwrap()).collect();
    assert_eq!(probed, listed);
}
