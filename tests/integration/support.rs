//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `aibmi` binary built for these tests, logging warnings, or what `AIBMI_TEST_LOG` says (a
/// `RUST_LOG` filter for the processes a test starts, to see inside one that fails).
pub fn aibmi() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_aibmi"));
    c.env(
        "RUST_LOG",
        std::env::var("AIBMI_TEST_LOG").unwrap_or_else(|_| "warn".to_owned()),
    );
    c
}

/// The repository root.
pub fn repo() -> PathBuf {
    // where cargo runs the tests, not where they were compiled: a target directory shared between clones
    // may hold a test binary built from another clone's path
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(
            || Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf(),
            PathBuf::from,
        )
        .join("..")
}

/// The real EEG shipped with the repository (EEGMMIDB subject 1, runs 3-10).
pub fn eegmmidb() -> PathBuf {
    repo().join("data/eegmmidb-s001")
}

/// Runs a command and fails the test with its output if it did not succeed.
pub fn run_ok(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("cannot start command");
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `aibmi record inspect --json` of a recording.
pub fn inspect(path: &Path) -> serde_json::Value {
    let out = run_ok(aibmi().args(["record", "inspect", "--json"]).arg(path));
    serde_json::from_slice(&out.stdout).expect("inspect printed no JSON")
}

/// A TCP port on 127.0.0.1 that was free a moment ago.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("no free port")
}

/// Writes a manifest into `dir` and returns its path.
pub fn manifest(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("cannot write manifest");
    p
}

/// Runs `aibmi run` on a manifest with `dir` as the output directory.
pub fn run_manifest(path: &Path, dir: &Path) -> Output {
    run_ok(
        aibmi()
            .args(["run", "--manifest"])
            .arg(path)
            .arg("--out")
            .arg(dir),
    )
}

/// Reads a 2-D float64 .npy file: (shape, values in C order).
pub fn read_npy(path: &Path) -> (Vec<u64>, Vec<f64>) {
    let bytes = std::fs::read(path).expect("cannot read npy");
    let npy = npyz::NpyFile::new(&bytes[..]).expect("not an npy file");
    let shape = npy.shape().to_vec();
    (shape, npy.into_vec::<f64>().expect("not float64"))
}

/// Messages recorded on a key, from an inspection.
pub fn count(ins: &serde_json::Value, suffix: &str) -> u64 {
    ins["topics"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["key"].as_str().unwrap().ends_with(suffix))
        .map(|t| t["messages"].as_u64().unwrap())
        .sum()
}

/// Logs of in-process runs go to the test's output (shown on failure); `RUST_LOG` picks the level.
pub fn init_logs() {
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,zenoh=warn".into()),
        )
        .with_test_writer()
        .try_init();
}

/// Runs `specs` under a supervisor in this process over a Zenoh session of its own, `name` (tests run
/// side by side), on a `workers`-thread Tokio runtime; panics if the run takes longer than `timeout`
/// or an actor failed too often. The run's report.
pub fn run_in_process(
    name: &str,
    specs: Vec<aibmi_runtime::NodeSpec>,
    workers: usize,
    timeout: std::time::Duration,
) -> aibmi_runtime::RunReport {
    use aibmi_runtime::{RestartPolicy, ZenohConfig, open_session, run_nodes};
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(workers)
        .enable_all()
        .build()
        .unwrap();
    let keys = aibmi_proto::SessionKeys::new(name).unwrap();
    let report = rt
        .block_on(async {
            let session = open_session(&ZenohConfig::default()).await.unwrap();
            let run = tokio::spawn(async move {
                run_nodes(
                    &session,
                    &keys,
                    aibmi_proto::Clock::default(),
                    specs,
                    RestartPolicy::default(),
                )
                .await
            });
            tokio::time::timeout(timeout, run).await
        })
        .unwrap_or_else(|_| panic!("{name}: timed out after {timeout:?}"))
        .unwrap()
        .unwrap();
    assert!(report.gave_up.is_none(), "{report:?}");
    report
}

/// Waits until `done` holds, checking every 50 ms; fails saying `what` never happened after `timeout`.
pub fn wait_until(what: &str, timeout: std::time::Duration, mut done: impl FnMut() -> bool) {
    let started = std::time::Instant::now();
    while !done() {
        assert!(started.elapsed() < timeout, "{what} within {timeout:?}");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

/// The one file `rel` under some run folder of an agent's `runs` (`runs/<run>/rel`).
pub fn in_some_run(runs: &Path, rel: &str) -> Option<PathBuf> {
    std::fs::read_dir(runs)
        .ok()?
        .flatten()
        .map(|e| e.path().join(rel))
        .find(|p| p.is_file())
}

/// `aibmi bench latency --lab LAB... --seconds S --out OUT` run by `cmd` (an `aibmi` command, perhaps in
/// a namespace) on each of `labs`; its stdout, printed, once it succeeded.
pub fn bench_latency(mut cmd: Command, labs: &[&Path], seconds: u32, out: &Path) -> String {
    cmd.args(["bench", "latency", "--seconds", &seconds.to_string()]);
    for lab in labs {
        cmd.arg("--lab").arg(lab);
    }
    let o = cmd.arg("--out").arg(out).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    println!("{stdout}");
    stdout
}
