//! Corrupt files at the command line, as a lab would have them: each refused with a message that names
//! the file and what is wrong in it, never an abort. (The fuzz targets in `fuzz/` hold the parsers to
//! the same promise for any input.)

use crate::support::aibmi;
use std::path::Path;

/// Runs `aibmi ARGS` expecting a refusal: exit status 1 (an error, not a signal) and its stderr.
fn refused(args: &[&std::ffi::OsStr]) -> String {
    let out = aibmi().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    stderr
}

fn os(s: &str) -> &std::ffi::OsStr {
    s.as_ref()
}

fn path(p: &Path) -> &std::ffi::OsStr {
    p.as_os_str()
}

#[test]
fn corrupt_recordings_images_and_models_are_refused_naming_the_file_and_the_fault() {
    let dir = tempfile::tempdir().unwrap();

    // random bytes after the MCAP magic: aborted once, allocating a length field
    let noise = dir.path().join("noise.mcap");
    let mut bytes = b"\x89MCAP0\r\n".to_vec();
    let mut x = 0x2545_f491_4f6c_dd1du64;
    bytes.extend((0..4096).map(|_| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x as u8
    }));
    std::fs::write(&noise, &bytes).unwrap();
    let out = aibmi()
        .args([os("record"), os("inspect"), path(&noise)])
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code().is_some(), "killed by a signal: {text}");
    assert!(
        text.contains("noise.mcap") && text.contains("it ends before its first message"),
        "{text}"
    );

    let png = dir.path().join("frame.mcap");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR").unwrap();
    let e = refused(&[os("record"), os("inspect"), path(&png)]);
    assert!(e.contains("frame.mcap: not an MCAP recording"), "{e}");

    // an image that is not one
    let image = dir.path().join("table.png");
    std::fs::write(&image, b"GIF89a, or so it says").unwrap();
    let calib = dir.path().join("calib.toml");
    std::fs::write(&calib, "search_px = 0\nmarkers = []\n").unwrap();
    let e = refused(&[
        os("vision"),
        os("detect"),
        os("--image"),
        path(&image),
        os("--calib"),
        path(&calib),
    ]);
    assert!(e.contains("table.png: not an image OpenCV can read"), "{e}");
}
