//! `aibmi vision detect` (an image's detections in table coordinates), `aibmi vision render` (a rendered
//! scene of the simulated table with its calibration file, to try the detector on) and
//! `aibmi bench vision` (the detector on random rendered scenes).

use std::path::Path;

use aibmi_arm::Polygon;
use aibmi_vision::bench::{BenchConfig, run};
use aibmi_vision::{
    CalibrationConfig, CameraModel, ColourShapeConfig, ColourShapeDetector, DetectorConfig,
    RenderConfig, Scene, SimCamera,
};
use anyhow::{Context, Result};
use opencv::core::Vector;
use opencv::imgcodecs;
use opencv::prelude::*;
use rand::SeedableRng;
use serde::Serialize;

/// One detection as printed.
#[derive(Debug, Serialize)]
struct Printed {
    class: aibmi_vision::Class,
    colour: aibmi_vision::Colour,
    /// Table position (m, base frame).
    x: f64,
    y: f64,
    /// Image position (px).
    u: f64,
    v: f64,
    area_cm2: f64,
    score: f64,
}

/// `aibmi vision detect --image F --calib C [--detector D.toml] [--json]`.
pub fn detect(image: &Path, calib: &Path, detector: Option<&Path>, json: bool) -> Result<()> {
    let img = imgcodecs::imread(image, imgcodecs::IMREAD_COLOR)
        .with_context(|| format!("reading {}", image.display()))?;
    if img.empty() {
        anyhow::bail!("{}: not an image OpenCV can read", image.display());
    }
    let cfg = CalibrationConfig::load(calib)?;
    let h = cfg.solve(Some(&img))?;
    let det_cfg: DetectorConfig = match detector {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            toml::from_str(&text).with_context(|| format!("{}", path.display()))?
        }
        None => DetectorConfig::default(),
    };
    let mut det = det_cfg.build()?;
    let started = std::time::Instant::now();
    let found = det.detect(&img, &h, &Polygon::spec())?;
    let ms = started.elapsed().as_secs_f64() * 1e3;
    let printed: Vec<Printed> = found
        .iter()
        .map(|d| Printed {
            class: d.class,
            colour: d.colour,
            x: d.table[0],
            y: d.table[1],
            u: d.pixel[0],
            v: d.pixel[1],
            area_cm2: d.area_cm2,
            score: d.score,
        })
        .collect();
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "image": image.display().to_string(),
                "width": img.cols(),
                "height": img.rows(),
                "detector": det.name(),
                "markers_px": h.marker_pixels,
                "detect_ms": ms,
                "detections": printed,
            }))?
        );
    } else {
        println!(
            "{} objects in {} ({ms:.1} ms):",
            printed.len(),
            image.display()
        );
        for p in &printed {
            println!(
                "  {:<6} {:<5} at ({:.3}, {:.3}) m   pixel ({:.0}, {:.0})",
                p.colour.name(),
                format!("{:?}", p.class).to_lowercase(),
                p.x,
                p.y,
                p.u,
                p.v
            );
        }
    }
    Ok(())
}

/// `aibmi vision render --out F.png --calib-out C.toml [--seed N] [--layout paired|random]`: the
/// simulated camera's view of a table, the calibration file of the planned rig, and the truth (JSON
/// on stdout).
pub fn render(out: &Path, calib_out: &Path, seed: u64, random: bool) -> Result<()> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut scene = if random {
        Scene::random(&mut rng, &Polygon::spec(), 0.03, 0.06)
    } else {
        Scene::paired()
    };
    if scene.arm.is_none() {
        scene.arm = Scene::paired().arm;
    }
    let camera = SimCamera::new(
        CameraModel::jittered(&mut rng, 0.01, 1f64.to_radians()),
        RenderConfig::default(),
    );
    let frame = camera.render(&scene, &mut rng)?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    if !imgcodecs::imwrite(out, &frame.image, &Vector::new())? {
        anyhow::bail!("could not write {}", out.display());
    }
    CalibrationConfig::for_camera(&CameraModel::nominal()).save(calib_out)?;
    println!("{}", serde_json::to_string_pretty(&scene.objects)?);
    eprintln!("wrote {} and {}", out.display(), calib_out.display());
    Ok(())
}

/// `aibmi bench vision [--scenes N] [--seed S]`.
pub fn bench(scenes: usize, seed: u64) -> Result<()> {
    let mut det = ColourShapeDetector::new(ColourShapeConfig::default());
    let cfg = BenchConfig {
        scenes,
        seed,
        ..BenchConfig::default()
    };
    let r = run(&cfg, &mut det)?;
    println!(
        "detector on {} rendered 1280 x 800 scenes: {}/{} visible objects found ({:.2} %), {} hidden by the arm ({} of them found anyway), {} false detections",
        r.scenes,
        r.found,
        r.visible,
        r.found_pct,
        r.objects - r.visible,
        r.found_hidden,
        r.false_detections
    );
    println!(
        "position error after calibration: median {:.2} cm, p95 {:.2} cm (the planned rig's homography without the markers: up to {:.1} cm)",
        r.median_error_cm, r.p95_error_cm, r.uncalibrated_error_cm
    );
    println!(
        "detection per frame: p50 {:.2} ms, p95 {:.2} ms, max {:.2} ms (budget 10 ms); reference, one full-frame BGR->HSV conversion: p50 {:.2} ms (ratio {:.1}x); calibration p50 {:.2} ms",
        r.detect_ms_p50,
        r.detect_ms_p95,
        r.detect_ms_max,
        r.reference_ms_p50,
        r.detect_ms_p50 / r.reference_ms_p50.max(1e-9),
        r.calibrate_ms_p50
    );
    println!("{}", serde_json::to_string(&r)?);
    Ok(())
}
