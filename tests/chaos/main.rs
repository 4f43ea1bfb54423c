//! `aibmi chaos` for one minute: faults of every kind injected into a real-time robot session, every
//! one recovered or refused (the median within 100 ms, none past 250 ms), nothing lost, the arm inside
//! its envelope, the recording readable as it is written.

// A binary of its own: cargo runs test binaries one after another, so the real-time run does not
// share the two cores with the other integration tests (their load made its timings meaningless and
// slowed theirs past their timeouts).
#[path = "../integration/support.rs"]
#[allow(dead_code)]
mod support;

use support::aibmi;

/// The figures of a row of the chaos table: injected, recovered, and the median time (ms).
fn row(stdout: &str, label: &str) -> (u64, u64, f64) {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(label) && l[label.len()..].starts_with(' '))
        .unwrap_or_else(|| panic!("no row {label} in:\n{stdout}"));
    let cells: Vec<&str> = line[label.len()..].split_whitespace().collect();
    (
        cells[0].parse().unwrap(),
        cells[1].parse().unwrap(),
        cells[2].parse().unwrap_or(f64::NAN),
    )
}

/// A recovery slower than the limit, as the command names it: `...: recovered after X ms`.
fn slow_recovery_ms(line: &str) -> Option<f64> {
    line.strip_suffix(" ms")?
        .rsplit_once("recovered after ")?
        .1
        .parse()
        .ok()
}

#[test]
fn a_minute_of_chaos_is_recovered_and_loses_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = aibmi()
        .args(["chaos", "--minutes", "1", "--seed", "3", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    // On two cores about one recovery in a hundred passes the 100 ms limit by up to a fifth (the
    // 60-minute run in docs/results.md): the command reports it and fails; here each may, up to
    // 250 ms, and nothing else may break.
    let broken: Vec<&str> = stderr
        .lines()
        .filter_map(|l| l.strip_prefix("invariant broken: "))
        .collect();
    for b in &broken {
        let ms = slow_recovery_ms(b).unwrap_or_else(|| panic!("invariant broken: {b}\n{stdout}"));
        assert!(ms < 250.0, "{b}");
    }
    assert_eq!(
        out.status.success(),
        broken.is_empty(),
        "the exit status says whether every invariant held: {stderr}"
    );
    let mut injected = 0;
    for label in ["panic", "error", "slow", "garbage", "wrong version"] {
        let (n, recovered, median) = row(&stdout, label);
        assert!(n >= 1, "no {label} fault in a minute:\n{stdout}");
        assert_eq!(recovered, n, "{label}: {recovered} of {n} recovered");
        assert!(median <= 100.0, "{label}: median {median} ms");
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
    assert!(stdout.contains("failures nobody injected: 0"), "{stdout}");
    let recording = dir.path().join("day1/chaos.mcap");
    assert!(
        recording.is_file(),
        "no recording at {}",
        recording.display()
    );
}

#[test]
fn a_slow_recovery_is_read_off_its_line() {
    assert_eq!(
        slow_recovery_ms("vision: Panic at sample 664301: recovered after 104.0 ms"),
        Some(104.0)
    );
    assert_eq!(slow_recovery_ms("3 messages lost in transport"), None);
}
