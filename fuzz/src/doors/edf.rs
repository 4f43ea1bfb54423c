//! The EDF/BDF reader (`source = { type = "edf" }`, `aibmi train eegnet --data`). Seeds: cuts of the
//! EEGMMIDB runs (EDF+) and a BDF+ export of a recording. An accepted file holds finite samples at a
//! finite rate, as many per channel.

use crate::{Door, fuzz_door};

/// The shared runs are 2.6 MB; the seeds are cuts of a few records, and inputs stay near them.
const EDF: Door = Door {
    max_len: 256 << 10,
    ..Door::new("edf")
};

fn promise(door: &Door, input: &[u8]) {
    if let Ok(rec) = door.open_file(input, "recording.edf", aibmi_amplifier::edf::read_edf) {
        let c = rec.info.channels.len();
        assert!(c > 0, "an accepted EDF has channels");
        assert!(
            rec.info.rate_hz.is_finite() && rec.info.rate_hz > 0.0,
            "an accepted EDF has a rate: {}",
            rec.info.rate_hz
        );
        assert_eq!(rec.data.len() % c, 0, "whole frames");
        assert!(rec.data.iter().all(|v| v.is_finite()), "finite samples");
    }
}

fuzz_door!(EDF, edf, edf_mutated, promise);
