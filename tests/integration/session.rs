//! `aibmi session`: a short simulated day end to end (open loop -> training -> decorrelated -> training
//! -> center-out with CLDA -> evaluation), its metrics.json, its rerun view read back, and the same seed
//! giving the same bytes (with the view on the first run and off on the second).

use crate::support::{aibmi, run_ok};
use aibmi_proto::AnyMessage;
use std::path::Path;

fn short_session(out: &Path, view: Option<&Path>, lab: Option<&Path>) -> serde_json::Value {
    let mut cmd = aibmi();
    cmd.arg("session");
    if let Some(rrd) = view {
        cmd.args(["--rerun", "save", rrd.to_str().unwrap()]);
    }
    if let Some(lab) = lab {
        cmd.arg("--lab").arg(lab);
    }
    run_ok(cmd.args([
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--open-loop-trials",
        "20",
        "--decorrelated-trials",
        "24",
        "--radial-trials",
        "24",
        "--evaluation-trials",
        "8",
        "--adaptation-blocks",
        "1",
        "--max-epochs",
        "12",
    ]));
    let text = std::fs::read_to_string(out.join("metrics.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn a_short_day_runs_end_to_end_and_the_same_seed_gives_the_same_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let rrd = dir.path().join("view").join("session.rrd");
    let m = short_session(&a, Some(&rrd), None);
    let blocks = m["blocks"].as_array().unwrap();
    let tasks: Vec<&str> = blocks.iter().map(|b| b["task"].as_str().unwrap()).collect();
    // open loop, decorrelated, one CLDA block, one evaluation block per target size
    assert_eq!(
        tasks,
        [
            "open_loop",
            "decorrelated",
            "center_out",
            "center_out",
            "center_out",
            "center_out",
            "center_out"
        ]
    );
    for key in [
        "task",
        "day",
        "copilot",
        "target_diameter",
        "trials",
        "success_pct",
        "hit_rate_per_min",
        "median_trial_time_s",
        "median_first_touch_s",
        "median_dial_in_s",
        "path_efficiency_pct",
        "fitts_itr_bps",
    ] {
        assert!(
            blocks[2].get(key).is_some(),
            "{key} missing from {}",
            blocks[2]
        );
    }
    assert_eq!(blocks[0]["trials"], 20);
    assert_eq!(blocks[1]["trials"], 24);
    let sizes: Vec<f64> = blocks[3..]
        .iter()
        .map(|b| b["target_diameter_cm"].as_f64().unwrap())
        .collect();
    assert_eq!(sizes, [7.0, 4.7, 3.5, 2.9]);
    // the participant steers the cursor: a quarter of the 7 cm targets (the adaptation block's 24 and the
    // evaluation block's 8) at least; a broken path (no velocity, a flipped sign) acquires next to none.
    // A day this short (20 open-loop trials, 12 epochs) trains a weak decoder: seeds 3, 4, 5 give 34, 72, 28 %.
    let hits = |b: &serde_json::Value| {
        b["success_pct"].as_f64().unwrap() / 100.0 * b["trials"].as_f64().unwrap()
    };
    let success = 100.0 * (hits(&blocks[2]) + hits(&blocks[3])) / 32.0;
    assert!(success >= 25.0, "7 cm success {success:.1} %");
    assert!(blocks[3]["median_trial_time_s"].as_f64().unwrap() < 24.0);
    // every block kept its recording and trials
    for b in blocks {
        let name = b["name"].as_str().unwrap();
        assert!(a.join("day1").join(format!("{name}.mcap")).exists());
        assert!(a.join("day1").join(format!("{name}.trials.jsonl")).exists());
    }
    check_view(&rrd, &a, blocks);
    // every block ran from a manifest of its own; the adapting center-out block runs again alone from
    // it and writes the same trials, byte for byte
    let name = blocks[2]["name"].as_str().unwrap();
    let block = a.join("day1").join(format!("{name}.manifest.toml"));
    let again = dir.path().join("again");
    run_ok(
        aibmi()
            .args(["run", "--manifest"])
            .arg(&block)
            .arg("--out")
            .arg(&again),
    );
    let trials = |root: &Path| {
        std::fs::read(root.join("day1").join(format!("{name}.trials.jsonl"))).unwrap()
    };
    let (first, second) = (trials(&a), trials(&again));
    assert!(!first.is_empty());
    assert!(
        first == second,
        "{name} ran again from its manifest with other trials"
    );
    assert!(
        again
            .join("decoders")
            .join(name)
            .join("decoder.toml")
            .exists(),
        "its adapted decoder"
    );
    // the eye-artefact check runs on the session and reports both decoders
    run_ok(aibmi().args([
        "analyze",
        "decodability",
        "--session",
        a.to_str().unwrap(),
        "--max-epochs",
        "12",
        "--json",
    ]));
    let d: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(a.join("analysis/decodability.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(d["chance"], 0.125);
    assert_eq!(
        d["tests"][0]["trials"], 24,
        "the decorrelated block's 24 trials"
    );
    assert_eq!(
        d["tests"][1]["trials"], 32,
        "four evaluation blocks of 8 radial trials"
    );
    // both decoders on the decorrelated block; the center-out one was trained on the evaluation blocks
    for (test, key) in [
        (0, "decorrelated_decoder_accuracy"),
        (0, "center_out_decoder_accuracy"),
        (1, "decorrelated_decoder_accuracy"),
    ] {
        let acc = d["tests"][test][key].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&acc), "{key} {acc}");
    }
    assert!(d["tests"][1]["center_out_decoder_accuracy"].is_null());
    assert_eq!(
        d["decorrelated_decoder_accuracy"], d["tests"][0]["decorrelated_decoder_accuracy"],
        "the headline is the decorrelated test set"
    );
    for who in ["decorrelated", "center_out"] {
        let sig = &d[format!("{who}_decoder_significance")];
        assert_eq!(
            sig["accuracy"],
            d[format!("{who}_decoder_accuracy")],
            "{who}"
        );
        let p = sig["p_value"].as_f64().unwrap();
        // 1000 shuffles: p is a multiple of 1/1001, at least 1/1001
        assert!((1.0 / 1001.0 - 1e-12..=1.0).contains(&p), "{who}: p = {p}");
        let (mean, p95) = (
            sig["null_mean"].as_f64().unwrap(),
            sig["null_p95"].as_f64().unwrap(),
        );
        assert!(
            mean > 0.05 && mean < 0.2 && p95 >= mean,
            "{who}: null {mean} / {p95}"
        );
    }
    // the copilots through the whole pipeline (EEG -> DSP -> decoder -> copilot actor -> referee), on
    // this session's adapted decoder, twice: a second run records beside the first
    for run in [1, 2] {
        let out = run_ok(aibmi().args([
            "eval",
            "copilot",
            "--user",
            "sim-eeg",
            "--seed",
            "3",
            "--out",
            a.to_str().unwrap(),
            "--copilot",
            "none",
            "--copilot",
            "bayes",
            "--trials",
            "8",
            "--json",
        ]));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
        assert_eq!(v["user"], "sim-eeg");
        let results = v["results"].as_array().unwrap();
        let names: Vec<&str> = results
            .iter()
            .map(|r| r["copilot"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["none", "bayes"]);
        for r in results {
            assert_eq!(r["trials"], 8);
            assert!(r["hit_rate_per_min"].is_number(), "{r}");
        }
        for c in [1, 2] {
            let rec = a.join("day1").join(format!("d1-eval{run}-copilot{c}.mcap"));
            assert!(rec.exists(), "{}", rec.display());
        }
    }
    // the same seed again, on a secured lab of four hosts (mutual TLS and access control, an agent per
    // host, each actor on its kind's host, the trainings on decode-pc): byte-identical metrics and
    // trials, and every recording fetched back
    let lab = crate::lab_tls::loopback_tls_lab(&dir.path().join("lab"), "lab-session");
    let _agents = crate::lab::Agents::start(&lab, &dir.path().join("lab").join("hosts"));
    short_session(&b, None, Some(&lab));
    let (ja, jb) = (
        std::fs::read(a.join("metrics.json")).unwrap(),
        std::fs::read(b.join("metrics.json")).unwrap(),
    );
    assert!(
        ja == jb,
        "metrics.json differs between seed 3 in one process and on four hosts"
    );
    for block in blocks {
        let name = block["name"].as_str().unwrap();
        let file = format!("day1/{name}.trials.jsonl");
        assert!(
            std::fs::read(a.join(&file)).unwrap() == std::fs::read(b.join(&file)).unwrap(),
            "{file} differs on four hosts"
        );
        assert!(
            b.join(format!("day1/{name}.mcap")).is_file(),
            "{name}'s recording"
        );
    }
    assert!(
        b.join("decoders/d1-seed/decoder.toml").exists() && !b.join(".lab-inputs").exists(),
        "the trained decoder came back, the staged inputs were removed"
    );
}

/// The saved view holds one recording per block and, for the closed-loop blocks, a cursor and target per
/// referee tick and a decoded-velocity arrow per decoder output, as the recordings have them.
fn check_view(rrd: &Path, out: &Path, blocks: &[serde_json::Value]) {
    let view = aibmi_viz::rrd::summarize(rrd).unwrap();
    assert_eq!(view.recordings.len(), blocks.len(), "{:?}", view.recordings);
    let (mut states, mut outputs, mut windows) = (0u64, 0u64, 0u64);
    for b in &blocks[1..] {
        let name = b["name"].as_str().unwrap();
        let mcap = out.join("day1").join(format!("{name}.mcap"));
        aibmi_recorder::reader::read_recording(&mcap, |m| match m.message.body {
            AnyMessage::TaskState(_) => states += 1,
            AnyMessage::DecoderOutput(_) => outputs += 1,
            AnyMessage::EegWindow(_) => windows += 1,
            _ => {}
        })
        .unwrap();
        assert!(
            !out.join("day1").join(format!("{name}.rrd")).exists(),
            "a block's view is joined into the session's file and removed"
        );
    }
    assert_eq!(
        windows, 0,
        "a session's recordings leave the DSP windows out (recomputed from the raw EEG)"
    );
    let near = |got: u64, want: u64, what: &str| {
        // a block's last message or two may arrive after its end of stream
        assert!(
            got.abs_diff(want) <= 2 * blocks.len() as u64 && want > 1000,
            "{what}: {got} rows in the view, {want} in the recordings"
        );
    };
    near(view.rows("screen/cursor"), states, "cursor");
    near(view.rows("screen/trail"), states, "trail");
    near(
        view.rows("screen/velocity/decoded"),
        outputs,
        "decoded velocity",
    );
    near(view.rows("decoder/logits"), outputs, "logits");
    // the target is drawn (or cleared) on every tick of every block, open loop included
    assert!(view.rows("screen/target") > states, "{view:?}");
    assert!(
        view.rows("screen/velocity/blended") > states / 2,
        "{view:?}"
    );
    // raw channels at 100 Hz: a closed-loop tick (50 ms) is 5 rows, and the open loop adds its own
    let c3 = view.rows("eeg/C3");
    assert!(c3 > 5 * outputs && c3 == view.rows("eeg/AF3"), "{c3}");
    assert!(
        view.rows("kf/gain") >= 2,
        "a CLDA sync per adapting block at least"
    );
    assert!(view.rows("events") > 100, "trial events");
}

/// A robot sequence block (one set) on the loopback lab, arm and vision on robot-pc: the same
/// metrics.json and trial file as in one process.
#[test]
fn a_robot_session_on_the_loopback_lab_over_mutual_tls_gives_the_single_process_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let decoder = crate::support::repo().join("tests/fixtures/decoder");
    let robot = |out: &Path, lab: Option<&Path>| {
        let mut cmd = aibmi();
        cmd.arg("session");
        if let Some(lab) = lab {
            cmd.arg("--lab").arg(lab);
        }
        run_ok(cmd.args([
            "--task",
            "robot-sequence",
            "--robot-sets",
            "1",
            "--decoder",
            decoder.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]));
        let trials = out.join("day1/d1-b10-robot_sequence.trials.jsonl");
        (
            std::fs::read(out.join("metrics.json")).unwrap(),
            std::fs::read(&trials).unwrap_or_else(|e| panic!("{}: {e}", trials.display())),
        )
    };
    let single = robot(&dir.path().join("single"), None);
    // the short day on the plain loopback lab is a_short_day_runs_end_to_end_and_the_same_seed_gives_the_same_metrics
    let lab = crate::lab_tls::loopback_tls_lab(dir.path(), "lab-robot");
    let _agents = crate::lab::Agents::start(&lab, &dir.path().join("hosts"));
    let on_lab = robot(&dir.path().join("lab"), Some(&lab));
    assert!(
        single.0 == on_lab.0,
        "metrics.json differs:\n{}\n{}",
        String::from_utf8_lossy(&single.0),
        String::from_utf8_lossy(&on_lab.0)
    );
    assert!(single.1 == on_lab.1, "the robot block's trials differ");
    let m: serde_json::Value = serde_json::from_slice(&on_lab.0).unwrap();
    assert_eq!(m["robot_blocks"][0]["trials"], 1, "{m}");
}

/// A robot session on a decoder directory it is given (`--decoder`, no day-1 blocks): its metrics.json
/// carries the robot block, and its saved view the arm, cube, cross and detection entities.
#[test]
fn a_robot_session_on_a_given_decoder_saves_the_robot_scene_in_its_view() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot");
    let rrd = dir.path().join("robot.rrd");
    let decoder = crate::support::repo().join("tests/fixtures/decoder");
    run_ok(aibmi().args([
        "session",
        "--task",
        "robot-sequence",
        "--robot-sets",
        "1",
        "--decoder",
        decoder.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--rerun",
        "save",
        rrd.to_str().unwrap(),
    ]));
    let text = std::fs::read_to_string(out.join("metrics.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(m["blocks"].as_array().unwrap().len(), 0, "no day-1 blocks");
    let robot = m["robot_blocks"].as_array().unwrap();
    assert_eq!(robot.len(), 1, "{robot:?}");
    assert_eq!(robot[0]["task"], "robot_sequence");
    assert_eq!(robot[0]["trials"], 1);
    let view = aibmi_viz::rrd::summarize(&rrd).unwrap();
    assert_eq!(view.recordings.len(), 1, "{:?}", view.recordings);
    let ticks = view.rows("screen/cursor");
    assert!(ticks > 100, "{view:?}");
    for entity in ["robot/arm", "robot/ee", "robot/blocks", "robot/crosses"] {
        assert!(
            view.rows(entity) + 2 >= ticks,
            "{entity}: {} rows for {ticks} ticks",
            view.rows(entity)
        );
    }
    // a camera frame every third tick, its detections with it
    assert!(view.rows("robot/camera/detections") * 4 > ticks, "{view:?}");
    assert!(view.rows("robot/camera/image") > 0, "{view:?}");
    assert_eq!(view.rows("robot/workspace"), 1);
}

#[test]
fn a_decoder_is_refused_for_a_cursor_day() {
    let out = aibmi()
        .args([
            "session",
            "--decoder",
            "tests/fixtures/decoder",
            "--out",
            "/nonexistent/x",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--decoder is for the robot tasks"), "{err}");
}

#[test]
fn a_used_output_directory_is_refused_and_left_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let day = dir.path().join("day1");
    std::fs::create_dir(&day).unwrap();
    let trials = day.join("d1-b10-robot_sequence.trials.jsonl");
    std::fs::write(&trials, "{\"trial\":0}\n").unwrap();
    let out = aibmi()
        .args(["session", "--task", "robot-sequence", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("already holds a session (day1)"), "{err}");
    assert_eq!(std::fs::read_to_string(&trials).unwrap(), "{\"trial\":0}\n");
    assert!(!dir.path().join("plan.toml").exists());
}

/// The default day (seed 1) and a 2-day run with 8 radial trials per block give, byte for byte, the
/// `metrics.json` recorded in `tests/fixtures/metrics/` before the blocks became manifests. A default day
/// takes about five minutes on two cores, so this runs only with `AIBMI_SLOW_TESTS=1`.
#[test]
fn the_default_day_and_two_short_days_give_the_metrics_recorded_before() {
    if std::env::var_os("AIBMI_SLOW_TESTS").is_none() {
        eprintln!(
            "skipped: set AIBMI_SLOW_TESTS=1 to run the default day against its recorded metrics"
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let fixtures = crate::support::repo().join("tests/fixtures/metrics");
    for (fixture, args) in [
        ("day-seed1.json", vec!["--seed", "1"]),
        (
            "days2-radial8-seed1.json",
            vec!["--seed", "1", "--days", "2", "--radial-trials", "8"],
        ),
    ] {
        let out = dir.path().join(fixture);
        run_ok(aibmi().arg("session").args(&args).arg("--out").arg(&out));
        let got = std::fs::read(out.join("metrics.json")).unwrap();
        let want = std::fs::read(fixtures.join(fixture)).unwrap();
        assert!(
            got == want,
            "{fixture}: metrics.json differs from the recorded one"
        );
    }
}
