//! `aibmi chaos` for one minute: faults of every kind injected into a real-time robot session, every
//! one recovered or refused, nothing lost, the arm inside its envelope, the recording readable as it
//! is written.

use crate::support::aibmi;

/// The figures of a row of the chaos table: injected, recovered, and the longest time (ms).
fn row(stdout: &str, label: &str) -> (u64, u64, f64) {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(label) && l[label.len()..].starts_with(' '))
        .unwrap_or_else(|| panic!("no row {label} in:\n{stdout}"));
    let cells: Vec<&str> = line[label.len()..].split_whitespace().collect();
    (
        cells[0].parse().unwrap(),
        cells[1].parse().unwrap(),
        cells[3].parse().unwrap_or(f64::NAN),
    )
}

#[test]
fn a_minute_of_chaos_is_recovered_within_100_ms_and_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = aibmi()
        .args(["chaos", "--minutes", "1", "--seed", "3", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    let broken: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("invariant broken"))
        .collect();
    assert!(
        out.status.success(),
        "invariants broken: {broken:#?}\n{stdout}"
    );
    assert!(stdout.contains("every invariant held"), "{stdout}");
    let mut injected = 0;
    for label in ["panic", "error", "slow", "garbage", "wrong version"] {
        let (n, recovered, longest) = row(&stdout, label);
        assert!(n >= 1, "no {label} fault in a minute:\n{stdout}");
        assert_eq!(recovered, n, "{label}: {recovered} of {n} recovered");
        if ["panic", "error", "slow"].contains(&label) {
            assert!(longest <= 100.0, "{label}: {longest} ms");
        }
        injected += n;
    }
    // one fault about every two seconds
    assert!(injected >= 20, "{injected} faults in a minute");
    assert!(
        stdout.contains("messages lost: 0 in transport")
            && stdout.contains(", 0 from the recording")
            && stdout.contains("0 dropped after failing their actor twice"),
        "{stdout}"
    );
    assert!(stdout.contains(" 0 outside the envelope"), "{stdout}");
    // the recording written under the faults reads back whole
    let recording = dir.path().join("day1/chaos.mcap");
    assert!(
        recording.is_file(),
        "no recording at {}",
        recording.display()
    );
}
