//! A lab of four hosts in network namespaces the test makes itself: a bridge in a namespace of its own,
//! a namespace per host with one link on the bridge (10.77.0.1-4), and an agent per host. A host dies
//! (kill -9) or drops off the network (its link down) as a lab PC would. Needs root (CI runs as root);
//! without it each test says so and passes nothing off as tested.

use crate::lab::{
    a_whole_latency_table, closed_recording, run_on_lab, spawn_quiet, stops_for_a_lost_host,
};
use crate::support::{aibmi, bench_latency, in_some_run, repo, run_ok, wait_until};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

const HOSTS: [&str; 4] = ["amp-pc", "decode-pc", "robot-pc", "display-pc"];
const DECODE: usize = 1;
const ROBOT: usize = 2;
pub(crate) const DISPLAY: usize = 3;
/// The intruder's namespace in a secured lab ([`NetLab::start_secured`]).
pub(crate) const INTRUDER: usize = 4;
/// Every namespace's host name, the intruder's last.
const NAMES: [&str; 5] = ["amp-pc", "decode-pc", "robot-pc", "display-pc", "intruder"];

fn ip(args: &str) {
    let out = Command::new("ip")
        .args(args.split_whitespace())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "ip {args}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Four hosts on a bridge, each in its namespace, with its agent.
pub struct NetLab {
    tag: String,
    dir: PathBuf,
    /// The lab file.
    pub lab: PathBuf,
    agents: Vec<Option<Child>>,
    /// How many namespaces of [`NAMES`] it made (the intruder's in a secured lab).
    hosts: usize,
}

impl NetLab {
    /// Makes the namespaces and the lab file (`lost_host_s` as given) and starts the four agents;
    /// `None` (and a line saying why) when this process may not make namespaces.
    pub fn start(dir: &Path, name: &str, lost_host_s: f64) -> Option<NetLab> {
        Self::start_with(dir, name, lost_host_s, false)
    }

    /// [`NetLab::start`], secured: mutual TLS on every link (`tls/` endpoints, the certificates of
    /// `aibmi lab certs` in `DIR/certs`), access control, fault injection enabled (from display-pc
    /// only), and a fifth host `intruder` (10.77.0.5) with a lab certificate, no actors and no agent.
    pub fn start_secured(dir: &Path, name: &str, lost_host_s: f64) -> Option<NetLab> {
        Self::start_with(dir, name, lost_host_s, true)
    }

    fn start_with(dir: &Path, name: &str, lost_host_s: f64, secured: bool) -> Option<NetLab> {
        static N: AtomicU32 = AtomicU32::new(0);
        let root = Command::new("id")
            .arg("-u")
            .output()
            .is_ok_and(|o| o.stdout.starts_with(b"0\n"));
        if !root {
            eprintln!("skipped: making network namespaces needs root");
            return None;
        }
        let tag = format!(
            "aibmi{}x{}",
            std::process::id(),
            N.fetch_add(1, Ordering::SeqCst)
        );
        let mut lab = NetLab {
            tag,
            dir: dir.to_path_buf(),
            lab: dir.join(format!("{name}.toml")),
            agents: Vec::new(),
            hosts: if secured { NAMES.len() } else { HOSTS.len() },
        };
        let br = lab.bridge();
        ip(&format!("netns add {br}"));
        ip(&format!("-n {br} link add br0 type bridge"));
        ip(&format!("-n {br} link set br0 up"));
        for i in 0..lab.hosts {
            let ns = lab.ns(i);
            ip(&format!("netns add {ns}"));
            ip(&format!(
                "-n {br} link add v{i} type veth peer name eth0 netns {ns}"
            ));
            ip(&format!("-n {br} link set v{i} master br0 up"));
            ip(&format!("-n {ns} addr add {}/24 dev eth0", Self::addr(i)));
            ip(&format!("-n {ns} link set eth0 up"));
            ip(&format!("-n {ns} link set lo up"));
        }
        let mut text = format!(
            "lab = \"{name}\"\ncoordinator = \"display-pc\"\nlost_host_s = {lost_host_s}\n"
        );
        let scheme = if secured {
            // TLS costs CPU the suite's two cores share: a 750 ms lease (the shipped labs') can run
            // out on a starved link, as on loopback
            text.push_str("fault_injection = true\nlease_ms = 2000\n");
            "tls"
        } else {
            "tcp"
        };
        for (i, host) in NAMES[..lab.hosts].iter().enumerate() {
            // the agents' hosts connect to each other; the intruder connects to them
            let others: Vec<String> = (0..HOSTS.len())
                .filter(|&j| j != i)
                .map(|j| format!("\"{scheme}/{}:7447\"", Self::addr(j)))
                .collect();
            text.push_str(&format!(
                "[hosts.{host}]\nzenoh = {{ listen = [\"{scheme}/{}:7447\"], connect = [{}] }}\n",
                Self::addr(i),
                others.join(", ")
            ));
        }
        text.push_str(
            "[place]\namplifier = \"amp-pc\"\ndsp = \"decode-pc\"\ndecoder = \"decode-pc\"\nclda = \"decode-pc\"\n\
             copilot = \"decode-pc\"\ntraining = \"decode-pc\"\narm = \"robot-pc\"\nvision = \"robot-pc\"\n\
             referee = \"display-pc\"\nviz = \"display-pc\"\nrecorder = \"display-pc\"\n",
        );
        if secured {
            text.push_str("[security]\ncerts = \"certs\"\n");
        }
        std::fs::write(&lab.lab, text).unwrap();
        if secured {
            run_ok(
                aibmi()
                    .args(["lab", "certs", "--lab"])
                    .arg(&lab.lab)
                    .arg("--out")
                    .arg(dir.join("certs")),
            );
        }
        for i in 0..HOSTS.len() {
            lab.agents.push(None);
            lab.start_agent(i);
        }
        Some(lab)
    }

    fn bridge(&self) -> String {
        format!("{}-br", self.tag)
    }

    fn ns(&self, i: usize) -> String {
        format!("{}-{}", self.tag, NAMES[i])
    }

    fn addr(i: usize) -> String {
        format!("10.77.0.{}", i + 1)
    }

    /// `aibmi ARGS` inside host `i`'s namespace.
    pub fn aibmi_on(&self, i: usize) -> Command {
        self.exec_on(i, env!("CARGO_BIN_EXE_aibmi"))
    }

    /// `program ARGS` inside host `i`'s namespace.
    pub fn exec_on(&self, i: usize, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.ns(i)]);
        c.arg(program);
        c
    }

    /// Starts host `i`'s agent (its log in `hosts/NAME.log`, appended to across lives).
    pub fn start_agent(&mut self, i: usize) {
        let work = self.dir.join("hosts").join(HOSTS[i]);
        std::fs::create_dir_all(&work).unwrap();
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(work.with_extension("log"))
            .unwrap();
        let child = self
            .aibmi_on(i)
            .args(["agent", "--lab"])
            .arg(&self.lab)
            .args(["--host", HOSTS[i], "--work"])
            .arg(&work)
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap();
        self.agents[i] = Some(child);
    }

    /// Kills host `i`'s agent (kill -9: `ip netns exec` became the agent).
    pub fn kill_agent(&mut self, i: usize) {
        if let Some(mut c) = self.agents[i].take() {
            c.kill().unwrap();
            c.wait().unwrap();
        }
    }

    /// Takes host `i`'s link down or up.
    pub fn link(&self, i: usize, up: bool) {
        ip(&format!(
            "-n {} link set eth0 {}",
            self.ns(i),
            if up { "up" } else { "down" }
        ));
    }

    /// Host `i`'s agent log so far.
    pub fn log(&self, i: usize) -> String {
        std::fs::read_to_string(self.dir.join("hosts").join(format!("{}.log", HOSTS[i])))
            .unwrap_or_default()
    }
}

impl Drop for NetLab {
    fn drop(&mut self) {
        for i in 0..self.agents.len() {
            self.kill_agent(i);
        }
        for ns in (0..self.hosts).map(|i| self.ns(i)).chain([self.bridge()]) {
            let _ = Command::new("ip").args(["netns", "del", &ns]).status();
        }
    }
}

/// A closed-loop center-out block of 16 radial trials on the shipped test decoder: referee and recorder,
/// DSP and decoder, and the simulated participant's amplifier, lock-stepped.
pub fn center_out_block(dir: &Path, session: &str) -> PathBuf {
    write_center_out(dir, session, false)
}

/// The same block adapting: a CLDA trainer syncs the decoder at every trial's end and saves it
/// (`co.decoder/`), so a restarted decode host starts from its last sync.
fn adapting_center_out_block(dir: &Path, session: &str) -> PathBuf {
    write_center_out(dir, session, true)
}

fn write_center_out(dir: &Path, session: &str, adapt: bool) -> PathBuf {
    let decoder = repo().join("tests/fixtures/decoder");
    let path = dir.join(format!("{session}.manifest.toml"));
    let clda = if adapt {
        format!(
            "[actors.clda]\nkind = \"clda\"\n\
             config = {{ decoder_dir = \"{}\", save_dir = \"co.decoder\" }}\n",
            decoder.display()
        )
    } else {
        String::new()
    };
    std::fs::write(
        &path,
        format!(
            "session = \"{session}\"\n\
             [actors.referee]\nkind = \"referee\"\n\
             config = {{ task = {{ kind = \"center_out\", radial_trials = 16 }}, seed = 5, adapt = {adapt}, trials_path = \"co.trials.jsonl\", wait_for = [\"amplifier\"] }}\n\
             [actors.recorder]\nkind = \"recorder\"\n\
             config = {{ path = \"co.mcap\", end_topics = [\"eeg/end\", \"dsp/end\"] }}\n\
             [actors.dsp]\nkind = \"dsp\"\n\
             [actors.decoder]\nkind = \"decoder\"\n\
             config = {{ decoder_dir = \"{}\", lockstep = true }}\n\
             {clda}\
             [actors.amplifier]\nkind = \"amplifier\"\n\
             config = {{ source = {{ type = \"sim\", seed = 5, duration_s = 3600.0, follow_task = true }}, wait_for = [\"recorder\", \"dsp\", \"decoder\"] }}\n",
            decoder.display()
        ),
    )
    .unwrap();
    path
}

/// The radial trials of a block's trial file.
fn radial_trials(out: &Path) -> usize {
    String::from_utf8(trials(out))
        .unwrap()
        .lines()
        .filter(|l| l.contains("\"kind\":\"radial\""))
        .count()
}

/// The recording of a block that paused once for decode-pc and went on: the raw stream whole, the
/// windows' only jump marked by the restarted DSP, the loop's ticks paused exactly once, and the
/// resume recorded.
fn paused_once_for_decode_pc(ins: &serde_json::Value) {
    assert_eq!(
        ins["raw"]["discontinuities"],
        serde_json::json!([]),
        "{ins}"
    );
    assert_eq!(
        ins["windows"]["unmarked_gaps"],
        serde_json::json!([]),
        "{ins}"
    );
    assert_eq!(ins["windows"]["marked_gaps"], 1, "{ins}");
    let restarts: Vec<&serde_json::Value> = ins["gaps"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|g| g["reason"] == "Restart")
        .collect();
    assert_eq!(restarts.len(), 1, "one gap mark, the restart's: {ins}");
    let pauses = ins["ticks"]["gaps"].as_array().unwrap();
    assert_eq!(pauses.len(), 1, "the loop paused once: {ins}");
    assert_eq!(ins["resumed"], serde_json::json!(["decode-pc"]), "{ins}");
    let [from, to] = [
        pauses[0][0].as_u64().unwrap(),
        pauses[0][1].as_u64().unwrap(),
    ];
    println!(
        "the loop paused between ticks {from} and {to} ({:.2} s of the stream); {} ticks",
        (to - from) as f64 / 1000.0,
        ins["ticks"]["count"]
    );
}

fn trials(out: &Path) -> Vec<u8> {
    std::fs::read(out.join("co.trials.jsonl")).unwrap()
}

#[test]
fn a_center_out_block_on_four_hosts_in_namespaces_writes_the_single_process_trials() {
    let dir = tempfile::tempdir().unwrap();
    let Some(lab) = NetLab::start(dir.path(), "ns-four", 60.0) else {
        return;
    };
    let block = center_out_block(dir.path(), "ns-four");
    let single = dir.path().join("single");
    run_ok(
        aibmi()
            .args(["run", "--manifest"])
            .arg(&block)
            .arg("--out")
            .arg(&single),
    );
    assert_eq!(
        radial_trials(&single),
        16,
        "16 radial trials (and the returns to the centre between them)"
    );
    let on_lab = dir.path().join("lab");
    run_ok(&mut run_on_lab(
        lab.aibmi_on(DISPLAY),
        &lab.lab,
        &block,
        &on_lab,
    ));
    assert!(
        trials(&on_lab) == trials(&single),
        "the trials on four hosts differ from one process's"
    );
    closed_recording(&on_lab.join("co.mcap"));
}

#[test]
fn a_host_killed_for_good_stops_the_block_after_the_timeout_with_its_name() {
    let dir = tempfile::tempdir().unwrap();
    let Some(mut lab) = NetLab::start(dir.path(), "ns-gone", 3.0) else {
        return;
    };
    let block = center_out_block(dir.path(), "ns-gone");
    let out = dir.path().join("out");
    let run = spawn_quiet(run_on_lab(lab.aibmi_on(DISPLAY), &lab.lab, &block, &out));
    // once the block is under way (the recorder has its file), decode-pc dies and stays away
    block_started(dir.path());
    std::thread::sleep(Duration::from_secs(1));
    stops_for_a_lost_host(
        run,
        || lab.kill_agent(DECODE),
        "host decode-pc (endpoints [\"tcp/10.77.0.2:7447\"]) was lost",
    );
    // the recording from display-pc, closed and readable
    let ins = closed_recording(&out.join("co.mcap"));
    assert!(ins["raw"]["samples_per_channel"].as_u64().unwrap() > 0);
    assert!(
        lab.log(DISPLAY).contains("stopped before its end"),
        "{}",
        lab.log(DISPLAY)
    );
}

#[test]
fn the_robot_host_killed_for_good_stops_a_robot_session_cleanly_after_the_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let Some(mut lab) = NetLab::start(dir.path(), "ns-robot-gone", 3.0) else {
        return;
    };
    let out = dir.path().join("out");
    let run = spawn_quiet(robot_session(&lab, &out));
    // once display-pc records the robot block, robot-pc (arm and vision) dies and stays away
    robot_block_started(dir.path());
    std::thread::sleep(Duration::from_secs(1));
    stops_for_a_lost_host(
        run,
        || lab.kill_agent(ROBOT),
        "host robot-pc (endpoints [\"tcp/10.77.0.3:7447\"]) was lost",
    );
    // the metrics of the finished blocks (none before this robot block) and why the session stopped
    let m = metrics(&out);
    assert!(
        m["stopped"].as_str().unwrap().contains("host robot-pc"),
        "{m}"
    );
    assert_eq!(m["robot_blocks"], serde_json::json!([]), "{m}");
    // display-pc's recording, closed and readable, with the arm's ticks up to the loss
    let ins = closed_recording(&out.join(ROBOT_BLOCK));
    let arm = ins["topics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["key"].as_str().unwrap().ends_with("/arm/status"))
        .unwrap_or_else(|| panic!("no arm status recorded: {ins}"));
    assert!(arm["messages"].as_u64().unwrap() > 10, "{arm}");
}

/// The robot block of [`robot_session`], as display-pc records it.
const ROBOT_BLOCK: &str = "day1/d1-b10-robot_sequence.mcap";

/// A study day of one robot-sequence block of 3 sets on `lab`, with the shipped test decoder, into
/// `out`.
fn robot_session(lab: &NetLab, out: &Path) -> Command {
    let mut session = lab.aibmi_on(DISPLAY);
    session
        .args(["session", "--lab"])
        .arg(&lab.lab)
        .args(["--task", "robot-sequence", "--robot-sets", "3", "--decoder"])
        .arg(repo().join("tests/fixtures/decoder"))
        .arg("--out")
        .arg(out);
    session
}

/// Waits until display-pc records the robot block.
fn robot_block_started(dir: &Path) {
    let runs = dir.join("hosts/display-pc/runs");
    wait_until("a robot block started", Duration::from_secs(60), || {
        in_some_run(&runs, ROBOT_BLOCK).is_some()
    });
}

fn metrics(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap()
}

/// A robot session that lost robot-pc once and went on: it ran through, the robot block's metrics
/// are there, and its recording is whole: robot-pc's share resumed once, no tick missing on any topic,
/// the raw stream contiguous, and the arm stopped where it stood while the loop waited (its status after
/// the longest pause is one tick's step at most from the one before). Returns the recording's
/// inspection.
fn robot_block_went_on(result: std::process::Output, out: &Path) -> serde_json::Value {
    let err = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "{err}");
    assert!(err.contains("host back: its share started again"), "{err}");
    let m = metrics(out);
    assert!(m["stopped"].is_null(), "{m}");
    assert_eq!(m["robot_blocks"].as_array().unwrap().len(), 1, "{m}");
    let path = out.join(ROBOT_BLOCK);
    let ins = closed_recording(&path);
    assert_eq!(ins["resumed"], serde_json::json!(["robot-pc"]), "{ins}");
    assert_eq!(
        ins["raw"]["discontinuities"],
        serde_json::json!([]),
        "{ins}"
    );
    for t in ins["topics"].as_array().unwrap() {
        assert_eq!(t["holes"], serde_json::json!([]), "ticks missing: {t}");
    }
    let mut statuses: Vec<(u64, [f64; 3])> = Vec::new();
    aibmi_recorder::reader::read_recording(&path, |m| {
        if let aibmi_proto::AnyMessage::ArmStatus(s) = &m.message.body {
            statuses.push((m.log_time_ns, s.position));
        }
    })
    .unwrap();
    // where the loop waited longest: the arm's status after it is at most one step of a 50 ms tick at
    // the 5 cm/s limit (horizontal, or a grasp motion's vertical 5 cm/s) from the one before
    let gap = |i: usize| statuses[i + 1].0 - statuses[i].0;
    let at = (0..statuses.len() - 1).max_by_key(|&i| gap(i)).unwrap();
    let longest = gap(at);
    let moved = (0..3)
        .map(|j| (statuses[at + 1].1[j] - statuses[at].1[j]).abs())
        .fold(0.0, f64::max);
    assert!(
        moved <= 0.05 * 0.05 + 1e-9,
        "the arm moved {moved} m across the pause"
    );
    println!(
        "the arm's statuses paused {:.2} s at status {at} of {}, and went on from where it stood",
        longest as f64 / 1e9,
        statuses.len()
    );
    ins
}

#[test]
fn a_robot_host_killed_and_restarted_after_two_seconds_goes_on_where_its_arm_stood() {
    let dir = tempfile::tempdir().unwrap();
    let Some(mut lab) = NetLab::start(dir.path(), "ns-robot-kill", 60.0) else {
        return;
    };
    let out = dir.path().join("out");
    let run = spawn_quiet(robot_session(&lab, &out));
    robot_block_started(dir.path());
    std::thread::sleep(Duration::from_millis(1500));
    lab.kill_agent(ROBOT);
    std::thread::sleep(Duration::from_secs(2));
    lab.start_agent(ROBOT);
    let ins = robot_block_went_on(run.wait_with_output().unwrap(), &out);
    let log = lab.log(ROBOT);
    assert!(log.contains("the arm goes on where it stood"), "{log}");
    assert!(ins["silences"].as_array().unwrap().len() == 1, "{ins}");
}

#[test]
fn a_robot_host_cut_off_for_two_seconds_waits_where_it_stood_and_the_report_names_the_cut() {
    let dir = tempfile::tempdir().unwrap();
    let Some(lab) = NetLab::start(dir.path(), "ns-robot-cut", 60.0) else {
        return;
    };
    let out = dir.path().join("out");
    let run = spawn_quiet(robot_session(&lab, &out));
    robot_block_started(dir.path());
    std::thread::sleep(Duration::from_millis(1500));
    let cut_at = unix_s(std::time::SystemTime::now());
    lab.link(ROBOT, false);
    std::thread::sleep(Duration::from_secs(2));
    let up_at = unix_s(std::time::SystemTime::now());
    lab.link(ROBOT, true);
    let ins = robot_block_went_on(run.wait_with_output().unwrap(), &out);
    // one silence, from the cut to after the link was back, and robot-pc's topics in it
    let silences = ins["silences"].as_array().unwrap();
    assert_eq!(silences.len(), 1, "{ins}");
    let first = ins["first_unix_s"].as_f64().unwrap();
    let [from, to] = ["from_s", "to_s"].map(|k| first + silences[0][k].as_f64().unwrap());
    println!(
        "cut {:.3}..{:.3} s, recorded silence {:.3}..{:.3} s (from the cut)",
        0.0,
        up_at - cut_at,
        from - cut_at,
        to - cut_at
    );
    assert!(
        from <= cut_at + 0.2 && from >= cut_at - 1.0,
        "{from} vs cut {cut_at}"
    );
    assert!(to >= up_at, "{to} vs link up {up_at}");
    let keys = silences[0]["keys"].to_string();
    for topic in ["/arm/status", "/vision/detections", "/sim/world"] {
        assert!(keys.contains(topic), "{topic} not in {keys}");
    }
}

/// Seconds since 1970 of `t`.
fn unix_s(t: std::time::SystemTime) -> f64 {
    t.duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

#[test]
fn the_latency_benchmark_across_namespaces_prints_each_stage_beside_one_process() {
    let dir = tempfile::tempdir().unwrap();
    let Some(lab) = NetLab::start(dir.path(), "ns-latency", 60.0) else {
        return;
    };
    let stdout = bench_latency(
        lab.aibmi_on(DISPLAY),
        &[&lab.lab],
        10,
        &dir.path().join("bench"),
    );
    a_whole_latency_table(&stdout, 150, 1);
}

/// Waits until display-pc's agent has a run folder: the block's actors are under way.
fn block_started(dir: &Path) {
    let runs = dir.join("hosts/display-pc/runs");
    wait_until("a block started", Duration::from_secs(30), || {
        std::fs::read_dir(&runs).is_ok_and(|mut d| d.next().is_some())
    });
}

#[test]
fn a_decode_host_killed_and_restarted_after_two_seconds_resumes_from_its_last_sync_and_the_block_completes()
 {
    let dir = tempfile::tempdir().unwrap();
    let Some(mut lab) = NetLab::start(dir.path(), "ns-kill", 60.0) else {
        return;
    };
    let block = adapting_center_out_block(dir.path(), "ns-kill");
    let out = dir.path().join("out");
    let run = spawn_quiet(run_on_lab(lab.aibmi_on(DISPLAY), &lab.lab, &block, &out));
    // once the CLDA trainer on decode-pc has saved a sync, decode-pc dies (kill -9) and its service
    // manager (the test) starts it again 2 s later
    let runs = dir.path().join("hosts/decode-pc/runs");
    wait_until("a sync saved", Duration::from_secs(60), || {
        in_some_run(&runs, "co.decoder/decoder.toml").is_some()
    });
    std::thread::sleep(Duration::from_millis(700));
    lab.kill_agent(DECODE);
    std::thread::sleep(Duration::from_secs(2));
    lab.start_agent(DECODE);
    let result = run.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "{err}");
    assert!(err.contains("host back: its share started again"), "{err}");
    let log = lab.log(DECODE);
    assert!(
        log.contains("restarting from the decoder saved at the last sync"),
        "{log}"
    );
    assert_eq!(radial_trials(&out), 16, "the block completed");
    paused_once_for_decode_pc(&closed_recording(&out.join("co.mcap")));
}

#[test]
fn a_link_down_for_two_seconds_is_noticed_within_a_second_and_the_block_goes_on_after_it() {
    let dir = tempfile::tempdir().unwrap();
    let Some(lab) = NetLab::start(dir.path(), "ns-cut", 60.0) else {
        return;
    };
    let block = center_out_block(dir.path(), "ns-cut");
    let out = dir.path().join("out");
    let run = spawn_quiet(run_on_lab(lab.aibmi_on(DISPLAY), &lab.lab, &block, &out));
    block_started(dir.path());
    std::thread::sleep(Duration::from_millis(500));
    let cut_at = seconds_of_day(std::time::SystemTime::now());
    lab.link(DECODE, false);
    std::thread::sleep(Duration::from_secs(2));
    lab.link(DECODE, true);
    let result = run.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&result.stderr);
    // not a session that looks connected while nothing flows: the loss is noticed, and the block
    // goes on once the link is back
    assert!(result.status.success(), "{err}");
    assert!(err.contains("host back: its share started again"), "{err}");
    // noticed within a second of the cut (the lab's 750 ms lease), by the coordinator's log line's
    // time (one machine: the test's clock is the coordinator's)
    let lost = err
        .lines()
        .find(|l| l.contains("host lost"))
        .unwrap_or_else(|| panic!("{err}"));
    let noticed = logged_at(lost) - cut_at;
    println!("link down noticed after {noticed:.3} s");
    assert!(
        (0.0..=1.0).contains(&noticed),
        "noticed after {noticed} s: {lost}"
    );
    assert_eq!(radial_trials(&out), 16, "the block completed");
    paused_once_for_decode_pc(&closed_recording(&out.join("co.mcap")));
}

/// Seconds since midnight (UTC) of `t`.
fn seconds_of_day(t: std::time::SystemTime) -> f64 {
    unix_s(t) % 86_400.0
}

/// Seconds since midnight (UTC) of a log line's timestamp (`2026-12-21T09:23:03.123456Z ...`, colours
/// and all).
fn logged_at(line: &str) -> f64 {
    let time = line
        .split('T')
        .nth(1)
        .and_then(|r| r.split('Z').next())
        .unwrap_or_else(|| panic!("no time in {line}"));
    time.split(':')
        .map(|p| p.parse::<f64>().unwrap())
        .fold(0.0, |acc, x| acc * 60.0 + x)
}
