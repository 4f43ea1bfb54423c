//! Issue 6's detector acceptance on 200 rendered scenes: >= 99 % of the visible objects found, with a
//! median position error <= 1 cm after calibration. (Speed is printed by `aibmi bench vision`.)

use aibmi_vision::bench::{BenchConfig, run};
use aibmi_vision::{ColourShapeConfig, ColourShapeDetector};

#[test]
fn detector_finds_99_pct_within_1_cm_on_200_scenes() {
    let mut det = ColourShapeDetector::new(ColourShapeConfig::default());
    let r = run(&BenchConfig::default(), &mut det).unwrap();
    println!("{}", serde_json::to_string_pretty(&r).unwrap());
    assert_eq!(r.objects, 1600);
    assert!(
        r.visible >= 1400,
        "the arm hides too much: {} visible",
        r.visible
    );
    assert!(r.found_pct >= 99.0, "found {:.2} %", r.found_pct);
    assert!(
        r.median_error_cm <= 1.0,
        "median error {:.2} cm",
        r.median_error_cm
    );
    assert!(
        r.false_detections * 100 <= r.objects,
        "{} false detections",
        r.false_detections
    );
    // the mounting error is real: without the markers the positions would be off by more
    assert!(r.uncalibrated_error_cm > 2.0 * r.median_error_cm);
}
