//! `aibmi kf run` against the independent NumPy reference (`scripts/kf_reference.py`, fixtures in
//! `tests/fixtures/kf*`): the same decoded states, with and without adaptation, and the same final
//! parameters.

use crate::support::{aibmi, read_npy, repo, run_ok};
use std::path::Path;

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn check(fixture: &str, half_life: &str) {
    let dir = repo().join("tests/fixtures").join(fixture);
    let tmp = tempfile::tempdir().unwrap();
    for (adapt, expected) in [(false, "states_fixed.npy"), (true, "states_adapt.npy")] {
        let out = tmp.path().join(format!("states_{adapt}.npy"));
        let saved = tmp.path().join(format!("params_{adapt}"));
        let mut cmd = aibmi();
        cmd.args(["kf", "run", "--half-life", half_life])
            .arg("--params")
            .arg(dir.join("params"))
            .arg("--obs")
            .arg(dir.join("obs.npy"))
            .arg("--cursor")
            .arg(dir.join("cur.npy"))
            .arg("--target")
            .arg(dir.join("tgt.npy"))
            .arg("--trial-start")
            .arg(dir.join("start.npy"))
            .arg("--out")
            .arg(&out)
            .arg("--save-params")
            .arg(&saved);
        if adapt {
            cmd.arg("--adapt");
        }
        run_ok(&mut cmd);
        let (shape, got) = read_npy(&out);
        let (want_shape, want) = read_npy(&dir.join(expected));
        assert_eq!(shape, want_shape);
        assert_eq!(shape[1], 7);
        let d = max_diff(&got, &want);
        eprintln!(
            "{fixture} adapt={adapt}: max |rust - numpy| = {d:e} over {} ticks",
            shape[0]
        );
        assert!(d < 1e-9, "{fixture} adapt={adapt}: {d}");
        if adapt {
            for name in ["R", "S", "T", "N", "P", "K"] {
                let file = |d: &Path| d.join(format!("{name}.npy"));
                let (_, got) = read_npy(&file(&saved));
                let (_, want) = read_npy(&file(&dir.join("final_adapt")));
                let scale = want.iter().map(|v| v.abs()).fold(1.0, f64::max);
                let d = max_diff(&got, &want) / scale;
                assert!(d < 1e-9, "{fixture} final {name}: relative {d}");
            }
        }
    }
    // adapting changes the decoding after the first sync, and only then
    let (_, fixed) = read_npy(&tmp.path().join("states_false.npy"));
    let (_, adapted) = read_npy(&tmp.path().join("states_true.npy"));
    assert!(max_diff(&fixed, &adapted) > 0.1);
}

#[test]
fn kf_run_matches_numpy_with_a_half_life() {
    check("kf", "2000");
}

#[test]
fn kf_run_matches_numpy_without_forgetting_and_other_m() {
    check("kf_inf", "inf");
}
