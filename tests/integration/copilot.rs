//! `aibmi eval copilot`: the copilots side by side through the referee's center-out rules.

use crate::support::{aibmi, run_ok};

#[test]
fn eval_copilot_prints_one_metrics_block_per_copilot_and_both_copilots_beat_none() {
    let out = run_ok(aibmi().args([
        "eval",
        "copilot",
        "--copilot",
        "none",
        "--copilot",
        "bayes",
        "--copilot",
        "ppo",
        "--user",
        "surrogate",
        "--target-diameter",
        "0.2",
        "--trials",
        "32",
        "--seed",
        "3",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let results = v["results"].as_array().expect("results");
    assert_eq!(results.len(), 3);
    for (r, name) in results.iter().zip(["none", "bayes", "ppo"]) {
        assert_eq!(r["copilot"], name);
        assert_eq!(r["task"], "center_out");
        assert_eq!(r["trials"], 32);
        assert!((r["target_diameter"].as_f64().unwrap() - 0.2).abs() < 1e-12);
        for key in [
            "success_pct",
            "hit_rate_per_min",
            "median_trial_time_s",
            "median_dial_in_s",
            "path_efficiency_pct",
            "fitts_itr_bps",
        ] {
            assert!(r[key].is_number(), "{name}: {key} = {}", r[key]);
        }
    }
    let hits = |i: usize| results[i]["hit_rate_per_min"].as_f64().unwrap();
    assert!(
        hits(1) > 1.3 * hits(0),
        "bayes {} vs none {}",
        hits(1),
        hits(0)
    );
    // the shipped policy helps the surrogate user as much as it did when it was shipped (2.26x here)
    assert!(
        hits(2) > 2.0 * hits(0),
        "ppo {} vs none {}",
        hits(2),
        hits(0)
    );
    assert_eq!(v["assist"]["charge"]["softmax_temperature"], 0.2);
    assert_eq!(v["assist"]["blend"]["form"], "alpha");
}

#[test]
fn eval_copilot_over_several_seeds_gives_each_seed_and_all_of_them_as_one() {
    let run = |seeds: &[&str]| -> serde_json::Value {
        let mut cmd = aibmi();
        cmd.args([
            "eval",
            "copilot",
            "--copilot",
            "none",
            "--copilot",
            "bayes",
            "--user",
            "surrogate",
            "--trials",
            "16",
            "--json",
        ]);
        for s in seeds {
            cmd.args(["--seed", s]);
        }
        serde_json::from_slice(&run_ok(&mut cmd).stdout).expect("JSON")
    };
    let both = run(&["3", "4"]);
    let alone = run(&["4"]);
    assert_eq!(both["seeds"], serde_json::json!([3, 4]));
    assert!(
        alone.get("per_seed").is_none(),
        "one seed has no per_seed list"
    );
    let per_seed = both["per_seed"].as_array().expect("per_seed");
    assert_eq!(per_seed.len(), 2);
    assert_eq!(per_seed[0]["seed"], 3);
    // a seed's blocks are what that seed alone gives
    assert_eq!(per_seed[1]["results"], alone["results"]);
    for (i, name) in ["none", "bayes"].iter().enumerate() {
        let all = &both["results"][i];
        assert_eq!(all["copilot"], *name);
        assert_eq!(all["trials"], 32);
        assert_eq!(all["sets"].as_array().unwrap().len(), 4);
        // two sets per seed: the rate over all is the mean of the two seeds' rates
        let rate = |v: &serde_json::Value| v["hit_rate_per_min"].as_f64().unwrap();
        let mean = (rate(&per_seed[0]["results"][i]) + rate(&per_seed[1]["results"][i])) / 2.0;
        assert!(
            (rate(all) - mean).abs() < 1e-9,
            "{name}: {} vs {mean}",
            rate(all)
        );
        let minutes = |v: &serde_json::Value| v["task_minutes"].as_f64().unwrap();
        let sum = minutes(&per_seed[0]["results"][i]) + minutes(&per_seed[1]["results"][i]);
        assert!((minutes(all) - sum).abs() < 1e-9);
    }
    assert_ne!(
        per_seed[0]["results"], per_seed[1]["results"],
        "two seeds, two users"
    );
    let out = aibmi()
        .args([
            "eval",
            "copilot",
            "--copilot",
            "none",
            "--seed",
            "2",
            "--seed",
            "2",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("given twice"));
}

#[test]
fn eval_copilot_runs_a_copilot_from_its_actor_configuration() {
    let dir = tempfile::tempdir().unwrap();
    let told = dir.path().join("told.toml");
    std::fs::write(
        &told,
        "kind = \"bayes\"\nprior = { kind = \"center_out_and_back\", weight = 40.0, start_radius = 0.1 }\n",
    )
    .unwrap();
    let out = run_ok(
        aibmi()
            .args(["eval", "copilot", "--copilot", "bayes-task", "--copilot"])
            .arg(&told)
            .args([
                "--copilot",
                "bayes",
                "--trials",
                "16",
                "--seed",
                "2",
                "--json",
            ]),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let r = &v["results"];
    assert_eq!(r[1]["copilot"], told.display().to_string());
    let mut file = r[1].clone();
    file["copilot"] = "bayes-task".into();
    assert_eq!(file, r[0], "the file is the built-in bayes-task");
    assert_ne!(
        r[0]["hit_rate_per_min"], r[2]["hit_rate_per_min"],
        "the prior changes the figures"
    );
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "kind = \"bayes\"\nsigmaa = 0.3\n").unwrap();
    let out = aibmi()
        .args(["eval", "copilot", "--copilot"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("sigmaa"), "{err}");
}

#[test]
fn eval_copilot_refuses_a_missing_model_clearly() {
    let out = aibmi()
        .args(["eval", "copilot", "--copilot", "/nonexistent/policy.onnx"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/policy.onnx"), "{err}");
    let out = aibmi()
        .args(["eval", "copilot", "--copilot", "mystery"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains(
            "expected none, ppo, bayes, bayes-task, oracle, a FILE.onnx or a COPILOT.toml"
        )
    );
}

/// The in-process participant a copilot can train with (`aibmi_learn::copilot::eeg_user`) is the
/// session's pipeline: the same block over Zenoh (amplifier, DSP, decoder, copilot, referee actors) and
/// in process ends every trial at the same sample.
#[test]
fn the_in_process_participant_runs_the_trials_the_session_runs() {
    use aibmi_learn::copilot::eeg_user::{EegParticipant, LoadedParticipant};
    use aibmi_learn::copilot::env::{CursorEnv, EnvConfig};
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("eval");
    // the fixture decoder was trained for the healthy participant of seed 3
    let fixture = crate::support::repo().join("tests/fixtures/decoder");
    let decoder = out.join("decoders/d1-b03-center_out-day1");
    std::fs::create_dir_all(&decoder).unwrap();
    for f in std::fs::read_dir(&fixture).unwrap() {
        let f = f.unwrap();
        std::fs::copy(f.path(), decoder.join(f.file_name())).unwrap();
    }
    let (trials, diameter, seed) = (3usize, 0.6, 3u64);
    run_ok(aibmi().args([
        "eval",
        "copilot",
        "--copilot",
        "none",
        "--user",
        "sim-eeg",
        "--profile",
        "healthy",
        "--seed",
        &seed.to_string(),
        "--trials",
        &trials.to_string(),
        "--target-diameter",
        &diameter.to_string(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]));
    let text = std::fs::read_to_string(out.join("day1/d1-eval1-copilot1.trials.jsonl")).unwrap();
    let session: Vec<(u64, u64, bool)> = text
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["start_sample"].as_u64().unwrap(),
                v["end_sample"].as_u64().unwrap(),
                v["success"].as_bool().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        session.len(),
        2 * trials - 1,
        "radial trials and the centre trials between"
    );

    let p = LoadedParticipant::load(&EegParticipant {
        profile: "healthy".into(),
        seed,
        decoder: decoder.clone(),
        share: 1,
    })
    .unwrap();
    let mut cfg = EnvConfig::default();
    cfg.task.radial_trials = trials;
    cfg.task.diameter = diameter;
    cfg.task.hold_s = 0.5;
    // the session's referee seed and evaluation block (day 1, block 20)
    let referee_seed = seed.wrapping_mul(1_000_003).wrapping_add(100 + 20);
    let mut env = CursorEnv::with_participant(cfg, referee_seed, &p, 20).unwrap();
    let mut decoded_speed = 0.0f64;
    while !env.finished() {
        let o = env.observation();
        decoded_speed = decoded_speed.max(o.decoded[0].hypot(o.decoded[1]));
        env.step(None).unwrap();
    }
    let in_process: Vec<(u64, u64, bool)> = env
        .records()
        .iter()
        .map(|r| (r.start_sample, r.end_sample, r.success))
        .collect();
    assert_eq!(in_process, session);
    assert!(decoded_speed > 0.1, "decoded speed {decoded_speed}");
}

/// The configuration the shipped policy was trained with parses, and its participants' decoders load
/// (`aibmi train copilot --config models/copilot/ppo.toml` reproduces the shipped policy).
#[test]
fn the_shipped_training_configuration_names_participants_whose_decoders_load() {
    use aibmi_learn::copilot::eeg_user::LoadedParticipant;
    use aibmi_learn::copilot::ppo::PpoConfig;
    let repo = crate::support::repo();
    let text = std::fs::read_to_string(repo.join("models/copilot/ppo.toml")).unwrap();
    let cfg: PpoConfig = toml::from_str(&text).unwrap();
    assert_eq!(cfg.participants.len(), 2);
    assert!(cfg.participant_fraction > 0.0 && cfg.participant_fraction < 1.0);
    // the Bayesian copilot told the task's order teaches it all through training
    let teacher = cfg
        .teacher
        .as_ref()
        .expect("the shipped policy has a teacher");
    assert_eq!(teacher.until_step, None);
    assert_eq!(teacher.coef_at(cfg.total_steps), teacher.coef);
    for p in &cfg.participants {
        let mut p = p.clone();
        p.decoder = repo.join(&p.decoder);
        let loaded = LoadedParticipant::load(&p).unwrap();
        assert!(loaded.decoder_path().join("model.onnx").is_file());
    }
}
