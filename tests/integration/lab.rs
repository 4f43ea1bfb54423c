//! A lab of four hosts on this machine: an agent per host as its own process on loopback ports, and a
//! manifest run through them with each actor on its kind's host.

use crate::support::{aibmi, bench_latency, free_port, in_some_run, run_ok, wait_until};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const HOSTS: [&str; 4] = ["amp-pc", "decode-pc", "robot-pc", "display-pc"];

/// A lab file of the four hosts on free loopback ports, each listening on its own and connecting to the
/// others'.
pub fn loopback_lab(dir: &Path, name: &str) -> PathBuf {
    let ports: Vec<u16> = HOSTS.iter().map(|_| free_port()).collect();
    // a 2 s lease: the whole suite's processes share two cores here, and a 750 ms lease (the shipped
    // labs') can run out on a starved link; the namespace tests time the 750 ms detection
    let mut text = format!("lab = \"{name}\"\ncoordinator = \"display-pc\"\nlease_ms = 2000\n");
    for (i, host) in HOSTS.iter().enumerate() {
        let others: Vec<String> = (0..HOSTS.len())
            .filter(|&j| j != i)
            .map(|j| format!("\"tcp/127.0.0.1:{}\"", ports[j]))
            .collect();
        text.push_str(&format!(
            "[hosts.{host}]\nzenoh = {{ listen = [\"tcp/127.0.0.1:{}\"], connect = [{}] }}\n",
            ports[i],
            others.join(", ")
        ));
    }
    text.push_str(
        "[place]\namplifier = \"amp-pc\"\ndsp = \"decode-pc\"\ndecoder = \"decode-pc\"\nclda = \"decode-pc\"\n\
         copilot = \"decode-pc\"\ntraining = \"decode-pc\"\narm = \"robot-pc\"\nvision = \"robot-pc\"\n\
         referee = \"display-pc\"\nviz = \"display-pc\"\nrecorder = \"display-pc\"\n",
    );
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The agents of `lab`, each with a work folder of its own under `dir`; killed when dropped.
pub struct Agents(Vec<Child>);

impl Agents {
    /// Starts an agent for each host.
    pub fn start(lab: &Path, dir: &Path) -> Agents {
        Agents(
            HOSTS
                .iter()
                .map(|host| agent(lab, host, &dir.join(host)))
                .collect(),
        )
    }
}

impl Drop for Agents {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// An agent of `host`, its log in `WORK.log` beside its work folder.
fn agent(lab: &Path, host: &str, work: &Path) -> Child {
    std::fs::create_dir_all(work.parent().unwrap()).unwrap();
    let log = std::fs::File::create(work.with_extension("log")).unwrap();
    aibmi()
        .args(["agent", "--lab"])
        .arg(lab)
        .args(["--host", host, "--work"])
        .arg(work)
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap()
}

/// A block of the simulated amplifier on amp-pc (paced in real time, `seconds` long), the DSP on
/// decode-pc and the recorder on display-pc.
pub fn streaming_block(dir: &Path, session: &str, seconds: f64) -> PathBuf {
    let path = dir.join(format!("{session}.manifest.toml"));
    std::fs::write(
        &path,
        format!(
            "session = \"{session}\"\n[actors.amplifier]\nkind = \"amplifier\"\n\
             config = {{ source = {{ type = \"sim\", duration_s = {seconds} }}, speed = \"realtime\", wait_for = [\"dsp\", \"recorder\"] }}\n\
             [actors.dsp]\nkind = \"dsp\"\n\
             [actors.recorder]\nkind = \"recorder\"\nconfig = {{ path = \"block.mcap\" }}\n"
        ),
    )
    .unwrap();
    path
}

/// `lab` with a lost host given `seconds` to come back.
fn with_lost_host_s(lab: &Path, seconds: f64) {
    let text = std::fs::read_to_string(lab).unwrap();
    std::fs::write(lab, format!("lost_host_s = {seconds}\n{text}")).unwrap();
}

/// `cmd` (the `aibmi` binary, here or inside a host's namespace) as the coordinator of `manifest` on
/// `lab`, its outputs into `out`.
pub fn run_on_lab(mut cmd: Command, lab: &Path, manifest: &Path, out: &Path) -> Command {
    cmd.args(["run", "--lab"])
        .arg(lab)
        .arg("--manifest")
        .arg(manifest)
        .arg("--out")
        .arg(out);
    cmd
}

/// A coordinator running in the background, its errors kept.
pub fn spawn_quiet(mut cmd: Command) -> Child {
    cmd.stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Runs `manifest` on `lab` and expects the coordinator to refuse it; returns its errors and how long
/// it took.
fn refused(lab: &Path, manifest: &Path, out: &Path) -> (String, Duration) {
    let started = Instant::now();
    let run = run_on_lab(aibmi(), lab, manifest, out).output().unwrap();
    assert!(
        !run.status.success(),
        "the coordinator ran {}",
        manifest.display()
    );
    (
        String::from_utf8_lossy(&run.stderr).into_owned(),
        started.elapsed(),
    )
}

#[test]
fn a_host_without_an_agent_is_named_with_its_endpoints() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_lab(dir.path(), "lab-missing");
    let manifest = dir.path().join("m.toml");
    std::fs::write(
        &manifest,
        "session = \"lab-missing\"\n[actors.amplifier]\nkind = \"amplifier\"\n\
         config = { source = { type = \"sim\", duration_s = 1.0 }, wait_for = [\"dsp\"] }\n\
         [actors.dsp]\nkind = \"dsp\"\n",
    )
    .unwrap();
    let (err, took) = refused(&lab, &manifest, &dir.path().join("out"));
    assert!(
        err.contains("no agent answers for host amp-pc") && err.contains("tcp/127.0.0.1:"),
        "{err}"
    );
    assert!(took < Duration::from_secs(30), "{took:?}");
}

#[test]
fn a_second_agent_for_one_host_is_refused_and_the_first_keeps_running() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_lab(dir.path(), "lab-twice");
    let mut first = Agents(vec![agent(&lab, "decode-pc", &dir.path().join("a"))]);
    std::thread::sleep(Duration::from_secs(2));
    let second = aibmi()
        .args(["agent", "--lab"])
        .arg(&lab)
        .args(["--host", "decode-pc", "--work"])
        .arg(dir.path().join("b"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(!second.status.success(), "the second agent ran");
    assert!(
        err.contains("host decode-pc already has an agent") && err.contains("pid"),
        "{err}"
    );
    assert!(
        first.0[0].try_wait().unwrap().is_none(),
        "the first agent stopped"
    );
}

/// Kills a host with `kill` while the coordinator `run` runs a block on a lab whose `lost_host_s` is 3,
/// and checks that the coordinator fails within the timeout and the other hosts' stop, naming the host
/// (`named`: its name, or its name and endpoints, as the message has them).
pub fn stops_for_a_lost_host(run: Child, kill: impl FnOnce(), named: &str) {
    let killed = Instant::now();
    kill();
    let result = run.wait_with_output().unwrap();
    let waited = killed.elapsed();
    let err = String::from_utf8_lossy(&result.stderr);
    assert!(!result.status.success());
    assert!(
        err.contains(named) && err.contains("did not come back within 3 s"),
        "{err}"
    );
    // the timeout, then the other hosts stop and send their files: long before the block would end
    assert!(
        waited >= Duration::from_secs(3) && waited < Duration::from_secs(25),
        "stopped {waited:?} after the kill"
    );
}

/// The inspection of a recording that its recorder closed (no unfinished tail).
pub fn closed_recording(path: &Path) -> serde_json::Value {
    let ins = crate::support::inspect(path);
    assert!(ins["damaged_tail"].is_null(), "{ins}");
    ins
}

#[test]
fn a_host_that_never_comes_back_stops_the_block_cleanly_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_lab(dir.path(), "lab-gone");
    with_lost_host_s(&lab, 3.0);
    let mut agents = Agents::start(&lab, &dir.path().join("hosts"));
    let block = streaming_block(dir.path(), "lab-gone", 60.0);
    let out = dir.path().join("out");
    let run = spawn_quiet(run_on_lab(aibmi(), &lab, &block, &out));
    // decode-pc dies (kill -9) a few seconds into the block, and stays away
    std::thread::sleep(Duration::from_secs(6));
    stops_for_a_lost_host(run, || agents.0[1].kill().unwrap(), "host decode-pc");
    // display-pc's recorder closed its file, and it came back readable, with the stream up to the loss
    let ins = closed_recording(&out.join("block.mcap"));
    assert!(ins["raw"]["discontinuities"].as_array().unwrap().is_empty());
    // the ~6 s streamed before the kill (and the paused stream after it, if the DSP's last answer let it on)
    let kept_s = ins["raw"]["samples_per_channel"].as_f64().unwrap() / 1000.0;
    assert!((3.0..20.0).contains(&kept_s), "{kept_s} s kept: {ins}");
}

/// A lab `name` in `dir` (3 s to stay lost), its agents (logs in `DIR/hosts`), and a 60 s streaming
/// block whose coordinator dies `after` its recording began: the block is orphaned.
fn orphaned_block(dir: &Path, name: &str, after: Duration) -> (PathBuf, Agents) {
    let lab = loopback_lab(dir, name);
    with_lost_host_s(&lab, 3.0);
    let hosts = dir.join("hosts");
    let agents = Agents::start(&lab, &hosts);
    let block = streaming_block(dir, name, 60.0);
    let mut coordinator = spawn_quiet(run_on_lab(aibmi(), &lab, &block, &dir.join("out")));
    let runs = hosts.join("display-pc").join("runs");
    wait_until("a block started", Duration::from_secs(30), || {
        in_some_run(&runs, "block.mcap").is_some()
    });
    std::thread::sleep(after);
    coordinator.kill().unwrap();
    coordinator.wait().unwrap();
    (lab, agents)
}

#[test]
fn agents_stop_their_actors_when_the_coordinator_stays_gone_and_take_the_next_job() {
    let dir = tempfile::tempdir().unwrap();
    // 3 s into the block, the coordinator dies
    let (lab, _agents) = orphaned_block(dir.path(), "lab-orphan", Duration::from_secs(3));
    let hosts = dir.path().join("hosts");
    let runs = hosts.join("display-pc").join("runs");
    let recording = || in_some_run(&runs, "block.mcap");
    let killed_unix_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    // within the timeout (and the grace to close files), display-pc's recorder has finished its file:
    // it was told to stop (a recording read mid-stream may end on a whole chunk and look finished)
    let deadline = Instant::now() + Duration::from_secs(20);
    let display_log = hosts.join("display-pc.log");
    let recorder_stopped = || {
        std::fs::read_to_string(&display_log).is_ok_and(|log| {
            log.lines()
                .any(|l| l.contains("closing up") && l.contains("recorder"))
        })
    };
    let finished = loop {
        let done = recording().filter(|_| recorder_stopped()).and_then(|p| {
            let o = aibmi()
                .args(["record", "inspect", "--json"])
                .arg(&p)
                .output()
                .ok()?;
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).ok()?;
            v["damaged_tail"].is_null().then_some(v)
        });
        if let Some(v) = done {
            break v;
        }
        assert!(
            Instant::now() < deadline,
            "the orphaned recording was never closed"
        );
        std::thread::sleep(Duration::from_millis(500));
    };
    // the stream ran on (nothing paused it) after the kill until the agents stopped the job, the 3 s
    // timeout later; timed from the kill, since the amplifier's wait for its peers after the recording
    // opened varies with the machine's load
    let last_unix_s =
        finished["first_unix_s"].as_f64().unwrap() + finished["wall_span_s"].as_f64().unwrap();
    let ran_on_s = last_unix_s - killed_unix_s;
    assert!(
        (2.0..15.0).contains(&ran_on_s),
        "the stream ran {ran_on_s:.2} s after the kill: {finished}"
    );
    // the same agents take the next coordinator's job
    let out = dir.path().join("again");
    let next = streaming_block(dir.path(), "lab-orphan2", 2.0);
    run_ok(&mut run_on_lab(aibmi(), &lab, &next, &out));
    assert!(out.join("block.mcap").is_file());
}

/// The next session's coordinator, started at once after the last one died: its jobs reach agents
/// still running the orphaned block. They wait there and run once the orphan has stopped (the lab's
/// 3 s timeout), where an agent used to drop them and the coordinator to wait for ever.
#[test]
fn a_job_of_the_next_coordinator_waits_for_the_orphaned_block_to_stop_and_then_runs() {
    let dir = tempfile::tempdir().unwrap();
    let (lab, _agents) = orphaned_block(dir.path(), "lab-next", Duration::ZERO);
    let hosts = dir.path().join("hosts");
    let out = dir.path().join("next");
    let next = streaming_block(dir.path(), "lab-next2", 2.0);
    run_ok(&mut run_on_lab(aibmi(), &lab, &next, &out));
    assert!(out.join("block.mcap").is_file());
    let log = std::fs::read_to_string(hosts.join("amp-pc.log")).unwrap();
    assert!(
        log.contains("a job of another coordinator waits until this one stops"),
        "{log}"
    );
}

#[test]
fn an_agent_of_another_protocol_version_is_refused_at_join_with_both_versions() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_lab(dir.path(), "lab-version");
    let file = aibmi_study::lab::LabFile::load(&lab).unwrap();
    // amp-pc's agent as a build of another protocol would announce itself: its hello says which
    let ours = aibmi_proto::PROTOCOL_VERSION;
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let _other = runtime.block_on(async {
        let session = aibmi_runtime::open_session(&file.zenoh_of("amp-pc").unwrap())
            .await
            .unwrap();
        let hello = aibmi_runtime::AgentHello {
            host: "amp-pc".into(),
            protocol: ours + 1,
            build: "aibmi 9.9.9".into(),
            pid: std::process::id(),
        };
        let keys = aibmi_runtime::LabKeys::new("lab-version").unwrap();
        let presence =
            aibmi_runtime::announce_agent(&session, &keys, hello, Duration::from_millis(300))
                .await
                .unwrap();
        (session, presence)
    });
    let block = streaming_block(dir.path(), "lab-version", 2.0);
    let (err, _) = refused(&lab, &block, &dir.path().join("out"));
    assert!(
        err.contains(&format!(
            "host amp-pc's agent (aibmi 9.9.9) speaks protocol {}, this coordinator {ours}",
            ours + 1
        )),
        "{err}"
    );
}

#[test]
fn a_host_that_lacks_what_its_actors_need_is_reported_before_the_block_starts() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_lab(dir.path(), "lab-lacks");
    let hosts = dir.path().join("hosts");
    let _agents = Agents::start(&lab, &hosts);
    // amp-pc's amplifier needs a liblsl that is not there
    let manifest = dir.path().join("lacks.manifest.toml");
    std::fs::write(
        &manifest,
        "session = \"lab-lacks\"\n[actors.amplifier]\nkind = \"amplifier\"\n\
         config = { source = { type = \"lsl\", name = \"Amp\", library = \"/no/such/liblsl.so.2\" }, wait_for = [\"recorder\"] }\n\
         [actors.recorder]\nkind = \"recorder\"\nconfig = { path = \"lacks.mcap\" }\n",
    )
    .unwrap();
    let (err, took) = refused(&lab, &manifest, &dir.path().join("out"));
    assert!(
        err.contains("host amp-pc: cannot run its share of the block: amplifier:")
            && err.contains("/no/such/liblsl.so.2"),
        "{err}"
    );
    assert!(took < Duration::from_secs(30), "{took:?}");
    // no actor started anywhere: display-pc's recorder never made its file
    let recordings: Vec<PathBuf> = std::fs::read_dir(hosts.join("display-pc").join("runs"))
        .into_iter()
        .flatten()
        .flatten()
        .map(|r| r.path().join("lacks.mcap"))
        .filter(|p| p.exists())
        .collect();
    assert!(recordings.is_empty(), "{recordings:?}");
}

#[test]
fn an_agent_told_to_stop_closes_its_recording_and_exits() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_lab(dir.path(), "lab-term");
    with_lost_host_s(&lab, 3.0);
    let hosts = dir.path().join("hosts");
    let mut agents = Agents::start(&lab, &hosts);
    let block = streaming_block(dir.path(), "lab-term", 60.0);
    let run = spawn_quiet(run_on_lab(aibmi(), &lab, &block, &dir.path().join("out")));
    std::thread::sleep(Duration::from_secs(5));
    // the service manager stops display-pc's agent (systemctl stop: SIGTERM)
    let display = &mut agents.0[3];
    run_ok(Command::new("kill").args(["-TERM", &display.id().to_string()]));
    let started = Instant::now();
    let status = loop {
        if let Some(s) = display.try_wait().unwrap() {
            break s;
        }
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "the agent did not stop"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(status.success(), "{status:?}");
    let recording = std::fs::read_dir(hosts.join("display-pc").join("runs"))
        .unwrap()
        .flatten()
        .map(|r| r.path().join("block.mcap"))
        .find(|p| p.is_file())
        .expect("display-pc's recording");
    let ins = closed_recording(&recording);
    let kept_s = ins["raw"]["samples_per_channel"].as_f64().unwrap() / 1000.0;
    // the stream from its start (a few seconds after the agents) to the stop
    assert!((1.0..20.0).contains(&kept_s), "{kept_s} s kept");
    // the coordinator stops the block (the other hosts' actors too), saying why
    let result = run.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&result.stderr);
    assert!(!result.status.success());
    assert!(
        err.contains("host display-pc: its agent was stopped (SIGTERM)"),
        "{err}"
    );
    assert!(
        started.elapsed() < Duration::from_secs(30),
        "{:?}",
        started.elapsed()
    );
}

/// Checks `aibmi bench latency --lab` output for `labs` labs: each stage's p50, p99 and max in one
/// process and on each lab (p50 <= p99 <= max), the p99 ratio they give, and at least `ticks` ticks
/// timed in each run.
pub fn a_whole_latency_table(stdout: &str, ticks: usize, labs: usize) {
    let mut rows = 0;
    for stage in ["DSP:", "decoder:", "referee:", "total:"] {
        let line = stdout
            .lines()
            .find(|l| l.starts_with(stage))
            .unwrap_or_else(|| panic!("no {stage} row:\n{stdout}"));
        let n: Vec<f64> = line
            .split_whitespace()
            .filter_map(|t| t.trim_end_matches('x').parse().ok())
            .collect();
        assert_eq!(n.len(), 3 + 4 * labs, "{line}");
        for cell in n[3..].chunks(4).map(|c| &c[..3]).chain([&n[0..3]]) {
            assert!(
                cell[0] > 0.0 && cell[0] <= cell[1] && cell[1] <= cell[2],
                "{line}"
            );
        }
        for lab in n[3..].chunks(4) {
            let ratio = lab[1] / n[1];
            assert!((ratio - lab[3]).abs() <= 0.01 + 0.01 * ratio, "{line}");
        }
        rows += 1;
    }
    assert_eq!(rows, 4);
    let counts: Vec<usize> = stdout
        .lines()
        .find(|l| l.starts_with("ticks timed:"))
        .unwrap_or_else(|| panic!("{stdout}"))
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|t| t.parse().ok())
        .collect();
    assert_eq!(counts.len(), 1 + labs, "{stdout}");
    assert!(
        counts.iter().all(|&c| c >= ticks),
        "{counts:?} ticks:\n{stdout}"
    );
}

#[test]
fn the_latency_benchmark_times_every_stage_in_one_process_and_on_two_labs_with_tls_s_cost() {
    let dir = tempfile::tempdir().unwrap();
    let plain = loopback_lab(dir.path(), "lab-latency");
    let tls = crate::lab_tls::loopback_tls_lab(&dir.path().join("tls"), "lab-latency-tls");
    let _agents = Agents::start(&plain, &dir.path().join("hosts"));
    let _tls_agents = Agents::start(&tls, &dir.path().join("tls-hosts"));
    let stdout = bench_latency(aibmi(), &[&plain, &tls], 4, &dir.path().join("bench"));
    // 4 s of stream at 20 ticks a second, less the first window's second
    a_whole_latency_table(&stdout, 50, 2);
    let cost = stdout
        .lines()
        .find_map(|l| {
            l.strip_prefix("total p99 on lab lab-latency-tls (TLS) / on lab lab-latency: ")
        })
        .unwrap_or_else(|| panic!("no TLS cost:\n{stdout}"));
    let cost: f64 = cost.trim_end_matches('x').parse().unwrap();
    assert!(cost > 0.0, "{cost}");
}

/// A closed-loop block whose decoder freezes at sample 2000 (alive, its token held, handling nothing
/// more), on a lab that calls a loop stalled after 5 s: every host stays up, so only the stall watch
/// can end it. The block stops within seconds, naming the stall and the last sample of each topic,
/// and the recording is closed and fetched.
#[test]
fn a_block_whose_loop_stands_still_with_every_host_up_stops_naming_where_it_stood() {
    let dir = tempfile::tempdir().unwrap();
    let lab = loopback_lab(dir.path(), "lab-stall");
    let text = std::fs::read_to_string(&lab).unwrap();
    std::fs::write(&lab, format!("stall_s = 5.0\n{text}")).unwrap();
    let _agents = Agents::start(&lab, &dir.path().join("hosts"));
    let block = crate::netns::center_out_block(dir.path(), "lab-stall");
    let text = std::fs::read_to_string(&block).unwrap();
    let decoder = "[actors.decoder]\nkind = \"decoder\"\n";
    assert!(text.contains(decoder));
    std::fs::write(
        &block,
        text.replace(decoder, &format!("{decoder}hang_at_sample = 2000\n")),
    )
    .unwrap();
    let out = dir.path().join("out");
    let started = Instant::now();
    let run = run_on_lab(aibmi(), &lab, &block, &out).output().unwrap();
    let took = started.elapsed();
    let err = String::from_utf8_lossy(&run.stderr);
    println!(
        "{}",
        err.lines().find(|l| l.contains("stalled")).unwrap_or("")
    );
    assert!(
        !run.status.success(),
        "a frozen decoder's block ran through"
    );
    assert!(
        err.contains("the loop stalled: no new screen for 5 s after sample 1"),
        "{err}"
    );
    for topic in ["decoder/output 1", "task/state 1", "eeg/raw "] {
        assert!(err.contains(topic), "{topic}: {err}");
    }
    assert!(err.contains("the block stopped"), "{err}");
    // stopped by the watch (5 s), not by a lost host (60 s) or never; the frozen actor is let go after
    // its grace
    assert!(took < Duration::from_secs(50), "{took:?}");
    let ins = closed_recording(&out.join("co.mcap"));
    assert!(ins["topics"].as_array().unwrap().len() > 3, "{ins}");
}
