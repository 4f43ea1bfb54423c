//! Channel units: every stage after the amplifier works in microvolts, so a voltage channel recorded in
//! mV, V or nV is scaled on the way in, and a channel whose unit is no voltage is refused.

use aibmi_proto::ChannelKind;

/// The unit of every voltage channel the amplifier publishes.
pub const MICROVOLTS: &str = "uV";

/// The factor from `unit` to µV, for the spellings amplifiers and files use (an empty unit is taken as
/// µV, as EDF writers and LSL outlets that leave it out mean); `None` for a unit that is no voltage.
pub fn to_microvolts(unit: &str) -> Option<f64> {
    match unit.trim().to_lowercase().as_str() {
        "" | "uv" | "µv" | "μv" | "microvolt" | "microvolts" => Some(1.0),
        "mv" | "millivolt" | "millivolts" => Some(1e3),
        "v" | "volt" | "volts" => Some(1e6),
        "nv" | "nanovolt" | "nanovolts" => Some(1e-3),
        _ => None,
    }
}

/// Whether channels of `kind` carry a voltage (and so are scaled to µV).
pub fn is_voltage(kind: ChannelKind) -> bool {
    matches!(kind, ChannelKind::Eeg | ChannelKind::Eog)
}

/// The factor that brings channel `label` of `kind`, in `unit`, to what the stream publishes (µV for a
/// voltage channel, its own unit for a trigger or other channel), or why it cannot be used.
pub fn scale_of(label: &str, kind: ChannelKind, unit: &str) -> Result<f64, String> {
    if !is_voltage(kind) {
        return Ok(1.0);
    }
    to_microvolts(unit).ok_or_else(|| {
        format!(
            "channel {label}: its unit {unit:?} is not a voltage (an EEG or EOG channel must be in \
             uV, mV, V or nV)"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voltages_scale_to_microvolts_and_other_units_are_refused() {
        assert_eq!(to_microvolts("uV"), Some(1.0));
        assert_eq!(to_microvolts(" µV "), Some(1.0));
        assert_eq!(to_microvolts("mV"), Some(1e3));
        assert_eq!(to_microvolts("V"), Some(1e6));
        assert_eq!(to_microvolts("nV"), Some(1e-3));
        assert_eq!(to_microvolts("microvolts"), Some(1.0));
        assert_eq!(to_microvolts("degC"), None);
        assert_eq!(scale_of("TRIG", ChannelKind::Trigger, "boolean"), Ok(1.0));
        let e = scale_of("C3", ChannelKind::Eeg, "degC").unwrap_err();
        assert!(e.contains("C3") && e.contains("\"degC\""), "{e}");
    }
}
