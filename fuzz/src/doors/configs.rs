//! The text files a lab writes: manifests, session plans, lab files, participant profiles, camera
//! calibrations and detector settings. Each error names the file; each value accepted is checked
//! further (a manifest written back reads again, a calibration solves or says why not).

use crate::{Door, fuzz_door};
use aibmi_amplifier::sim::profile::Profile;
use aibmi_study::lab::LabFile;
use aibmi_study::{Manifest, SessionPlan};
use aibmi_vision::{CalibrationConfig, DetectorConfig};

const MANIFEST: Door = Door::new("manifest");
const PLAN: Door = Door::new("plan");
const LAB: Door = Door::new("lab");
const PROFILE: Door = Door::new("profile");
const CALIBRATION: Door = Door::new("calibration");
const DETECTOR: Door = Door::new("detector_config");

fn manifest(door: &Door, input: &[u8]) {
    if let Ok(m) = door.open_file(input, "block.toml", Manifest::load) {
        let dir = tempfile::tempdir().unwrap();
        let again = dir.path().join("again.toml");
        m.file.write(&again).expect("an accepted manifest writes");
        if let Err(e) = Manifest::load(&again) {
            panic!("an accepted manifest, written back, is refused: {e}");
        }
    }
}

fn plan(door: &Door, input: &[u8]) {
    let _ = door.open_file(input, "plan.toml", |p| SessionPlan::load(Some(p)));
}

fn lab(door: &Door, input: &[u8]) {
    let _ = door.open_file(input, "lab.toml", LabFile::load);
}

fn profile(door: &Door, input: &[u8]) {
    if let Ok(p) = door.open_file(input, "participant.toml", |p| {
        Profile::resolve(&p.display().to_string())
    }) {
        p.validate().expect("an accepted profile is valid");
    }
}

fn calibration(door: &Door, input: &[u8]) {
    if let Ok(c) = door.open_file(input, "calibration.toml", CalibrationConfig::load) {
        // the markers' own positions: a solve either fits or says why not
        let _ = c.solve(None);
    }
}

fn detector(door: &Door, input: &[u8]) {
    let _ = door.open(input, |b| {
        let text = std::str::from_utf8(b).map_err(|e| e.to_string())?;
        let cfg: DetectorConfig = toml::from_str(text).map_err(|e| e.to_string())?;
        cfg.build().map(|_| ()).map_err(|e| e.to_string())
    });
}

fuzz_door!(MANIFEST, manifest_file, manifest_file_mutated, manifest);
fuzz_door!(PLAN, plan_file, plan_file_mutated, plan);
fuzz_door!(LAB, lab_file, lab_file_mutated, lab);
fuzz_door!(PROFILE, profile_file, profile_file_mutated, profile);
fuzz_door!(
    CALIBRATION,
    calibration_file,
    calibration_file_mutated,
    calibration
);
fuzz_door!(DETECTOR, detector_config, detector_config_mutated, detector);
