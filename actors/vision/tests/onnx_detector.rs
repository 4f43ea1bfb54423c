//! The ONNX detector interface: a model written here to the contract (its boxes fixed, its scores
//! computed from the frame) is loaded by tract, its boxes go through the resize and the calibration
//! to the table, and what the contract says to drop is dropped; a model off the contract is refused
//! with a message that names what is missing.

use aibmi_learn::onnx_writer::{Attr, Dim, GraphBuilder};
use aibmi_table::Polygon;
use aibmi_vision::onnx::{Label, OnnxDetector, OnnxDetectorConfig};
use aibmi_vision::{
    CalibrationConfig, CameraModel, Class, Colour, Detector, RenderConfig, Scene, SimCamera,
};
use rand::SeedableRng;

const W: usize = 640;
const H: usize = 400;

/// A "detector" with fixed boxes whose scores are `base + 0 * mean(frame)` (so it reads its input).
fn write_model(
    dir: &std::path::Path,
    boxes: &[[f32; 4]],
    scores: &[f32],
    labels: &[f32],
    outputs: &[&str],
) -> std::path::PathBuf {
    let n = scores.len();
    let mut g = GraphBuilder::new("test-detector", "fixed boxes for the contract test");
    g.input(
        "images",
        &[
            Dim::Fixed(1),
            Dim::Fixed(3),
            Dim::Fixed(H as i64),
            Dim::Fixed(W as i64),
        ],
    );
    let b = g.constant(
        "boxes_c",
        &[n, 4],
        boxes.iter().flatten().copied().collect(),
    );
    let s = g.constant("scores_c", &[n], scores.to_vec());
    let l = g.constant("labels_c", &[n], labels.to_vec());
    let zero = g.constant("zero", &[1], vec![0.0]);
    let mean = g.node(
        "ReduceMean",
        &["images"],
        &["mean"],
        &[("keepdims", Attr::Int(0))],
    );
    let none = g.node("Mul", &[&mean, &zero], &["none"], &[]);
    for (name, src) in [("boxes", &b), ("scores", &s), ("labels", &l)] {
        if !outputs.contains(&name) {
            continue;
        }
        let src = if name == "scores" {
            g.node("Add", &[src, &none], &["scores_live"], &[])
        } else {
            src.clone()
        };
        g.node("Identity", &[&src], &[name], &[]);
        let dims: Vec<Dim> = if name == "boxes" {
            vec![Dim::Fixed(n as i64), Dim::Fixed(4)]
        } else {
            vec![Dim::Fixed(n as i64)]
        };
        g.output(name, &dims);
    }
    let path = dir.join("detector.onnx");
    std::fs::write(&path, g.to_bytes("aibmi-test")).unwrap();
    path
}

fn config(path: std::path::PathBuf) -> OnnxDetectorConfig {
    OnnxDetectorConfig {
        path,
        input_size: [W, H],
        channel_order: Default::default(),
        scale: 1.0 / 255.0,
        min_score: 0.5,
        labels: vec![
            Label {
                class: Class::Cube,
                colour: Colour::Green,
            },
            Label {
                class: Class::Cross,
                colour: Colour::Orange,
            },
        ],
        mask_margin_m: 0.04,
    }
}

/// A box of half-width `r` input pixels around where `table` falls in the full frame.
fn box_at(model: &CameraModel, table: [f64; 2], r: f64) -> [f32; 4] {
    let p = model.project_table(table).unwrap();
    // full-frame pixel centres to input pixel edges (the input is half size)
    let (x, y) = ((p[0] + 0.5) / 2.0, (p[1] + 0.5) / 2.0);
    [
        (x - r) as f32,
        (y - r) as f32,
        (x + r) as f32,
        (y + r) as f32,
    ]
}

#[test]
fn an_onnx_detector_on_the_contract_finds_its_objects_on_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let model = CameraModel::nominal();
    let green = [0.675, -0.179];
    let orange = [0.388, -0.052];
    let boxes = [
        box_at(&model, green, 8.0),
        box_at(&model, orange, 14.0),
        box_at(&model, [0.5, 0.0], 8.0),  // too unsure: dropped
        box_at(&model, [0.6, 0.1], 8.0),  // a second green cube, less sure: the first is kept
        box_at(&model, [0.5, 0.05], 8.0), // a label the lab did not name: dropped
        box_at(&model, [1.2, 0.0], 8.0),  // off the table: dropped
    ];
    let scores = [0.9, 0.8, 0.2, 0.7, 0.9, 0.95];
    let labels = [0.0, 1.0, 0.0, 0.0, 7.0, 1.0];
    let path = write_model(
        dir.path(),
        &boxes,
        &scores,
        &labels,
        &["boxes", "scores", "labels"],
    );
    let mut det = OnnxDetector::load(&config(path)).unwrap();
    assert_eq!(det.name(), "onnx:detector.onnx");

    let camera = SimCamera::new(model, RenderConfig::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let frame = camera.frame(&Scene::paired(), &mut rng).unwrap();
    let calib = CalibrationConfig::for_camera(&model)
        .solve(Some(&frame))
        .unwrap();
    let found = det.detect(&frame, &calib, &Polygon::spec()).unwrap();
    println!("{found:#?}");
    assert_eq!(found.len(), 2, "{found:?}");
    let err = |t: [f64; 2], d: [f64; 2]| (t[0] - d[0]).hypot(t[1] - d[1]);
    let g = found.iter().find(|d| d.colour == Colour::Green).unwrap();
    assert_eq!(g.class, Class::Cube);
    assert!((g.score - 0.9).abs() < 1e-6);
    assert!(err(g.table, green) < 0.003, "green at {:?}", g.table);
    let o = found.iter().find(|d| d.colour == Colour::Orange).unwrap();
    assert_eq!(o.class, Class::Cross);
    assert!(err(o.table, orange) < 0.003, "orange at {:?}", o.table);
    // its box: 28 input px = 56 full-frame px, about 4.3 cm at 1300 px/m
    assert!((o.size_px[0] - 56.0).abs() < 1e-3, "{:?}", o.size_px);
    assert!(o.area_cm2 > 10.0 && o.area_cm2 < 30.0, "{} cm2", o.area_cm2);
}

#[test]
fn a_model_off_the_contract_is_refused_with_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_model(
        dir.path(),
        &[[0.0, 0.0, 1.0, 1.0]],
        &[0.9],
        &[0.0],
        &["boxes", "scores"],
    );
    let e = OnnxDetector::load(&config(path.clone()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no output `labels`"), "{e}");
    let mut cfg = config(path);
    cfg.labels.clear();
    let e = OnnxDetector::load(&cfg).unwrap_err().to_string();
    assert!(e.contains("no labels"), "{e}");
}
