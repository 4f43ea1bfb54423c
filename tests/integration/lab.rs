//! A lab of four hosts on this machine: an agent per host as its own process on loopback ports, and a
//! manifest run through them with each actor on its kind's host.

use crate::support::{aibmi, free_port, run_ok};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

const HOSTS: [&str; 4] = ["amp-pc", "decode-pc", "robot-pc", "display-pc"];

/// A lab file of the four hosts on free loopback ports, each listening on its own and connecting to the
/// others'.
pub fn loopback_lab(dir: &Path, name: &str) -> PathBuf {
    let ports: Vec<u16> = HOSTS.iter().map(|_| free_port()).collect();
    let mut text = format!("lab = \"{name}\"\ncoordinator = \"display-pc\"\n");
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

fn agent(lab: &Path, host: &str, work: &Path) -> Child {
    aibmi()
        .args(["agent", "--lab"])
        .arg(lab)
        .args(["--host", host, "--work"])
        .arg(work)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Runs `manifest` through a fresh loopback lab of four agents; what they wrote is copied into `out`.
pub fn run_on_loopback_lab(manifest: &Path, out: &Path, dir: &Path) {
    let lab = loopback_lab(dir, "lab-block");
    let _agents = Agents::start(&lab, &dir.join("hosts"));
    run_ok(
        aibmi()
            .args(["run", "--lab"])
            .arg(&lab)
            .arg("--manifest")
            .arg(manifest)
            .arg("--out")
            .arg(out),
    );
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
    let started = Instant::now();
    let out = aibmi()
        .args(["run", "--lab"])
        .arg(&lab)
        .arg("--manifest")
        .arg(&manifest)
        .arg("--out")
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("no agent answers for host amp-pc") && err.contains("tcp/127.0.0.1:"),
        "{err}"
    );
    assert!(
        started.elapsed() < Duration::from_secs(30),
        "{:?}",
        started.elapsed()
    );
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
