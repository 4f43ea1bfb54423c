//! Named parameter sets of the simulated participant.

use serde::{Deserialize, Serialize};

/// How a simulated participant's EEG and behaviour look. Amplitudes are in microvolts at the source or
/// electrode as named. The defaults of the two named profiles are documented in the README's calibration
/// section; a profile file (see [`Profile::resolve`]) overrides any field of one of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Profile name.
    pub name: String,
    /// Fractional drop of mu/beta amplitude at the active motor site during imagery (0 = none, 1 = all).
    pub erd_depth: f64,
    /// Time constant of ERD onset and offset, ms.
    pub erd_tau_ms: f64,
    /// RMS of the 1/f background per cortical source, uV.
    pub background_uv: f64,
    /// Posterior alpha (~10 Hz) RMS per source at occipital sites, uV.
    pub alpha_uv: f64,
    /// Sensorimotor mu (~10-12 Hz) RMS per source at motor sites, uV.
    pub mu_uv: f64,
    /// Sensorimotor beta (~20 Hz) RMS per source at motor sites, uV.
    pub beta_uv: f64,
    /// White sensor noise per electrode, uV RMS.
    pub sensor_noise_uv: f64,
    /// Mains interference amplitude at the fundamental, uV (harmonics at half and a quarter of it).
    pub line_noise_uv: f64,
    /// EOG potential at the most frontal sites per a.u. of gaze displacement, uV.
    pub eog_uv_per_au: f64,
    /// Blinks per second.
    pub blink_rate_hz: f64,
    /// Blink amplitude at Fpz, uV.
    pub blink_uv: f64,
    /// Electrode DC offsets, standard deviation, uV.
    pub offset_uv: f64,
    /// Slow baseline drift (random walk), uV per sqrt(second).
    pub drift_uv_per_sqrt_s: f64,
    /// Channel gain drift within a session (random walk), fraction per sqrt(minute).
    pub gain_drift_per_sqrt_min: f64,
    /// Channel gain change from one day to the next, standard deviation (fraction).
    pub gain_change_per_day: f64,
    /// Change of ERD depth from one day to the next, standard deviation (fraction of depth).
    pub erd_change_per_day: f64,
    /// How differently the cap sits from one day to the next: a tilt of this standard deviation about
    /// each horizontal axis, degrees (1 cm on the scalp is about 6 degrees). The default 3.5 (0.6 cm per
    /// axis, 0.8 cm radial RMS) is the repeat-placement error cap studies report (0.5-1 cm).
    pub cap_shift_deg_per_day: f64,
    /// Reaction delay of the simulated user, ms.
    pub reaction_ms: f64,
    /// In a closed-loop task the eyes dwell on the target this long (ms), then glance at the cursor:
    /// every switch is a saccade, whose direction follows where the target is.
    pub fixation_target_ms: f64,
    /// How long each glance at the cursor lasts, ms.
    pub fixation_cursor_ms: f64,
    /// Probability that a chosen action is a wrong one.
    pub error_rate: f64,
    /// How long a wrong action goes on before the user sees the cursor (or arm) go the wrong way and
    /// decides again, ms.
    pub error_noticed_ms: f64,
    /// How far the user keeps the hand from the cubes and crosses the robot's vision copilot would act
    /// on (other than the goal), in multiples of the copilot's reach; 0 heads straight at the goal.
    pub steer_clearance: f64,
    /// In a cursor task, the user stops imagining movement once the cursor (as seen, a reaction delay
    /// late) is inside this fraction of the target's radius; 0 never stops and keeps steering at the
    /// target's centre with the four actions (the study's decoder has no rest class).
    pub rest_fraction: f64,
}

impl Profile {
    /// A proficient healthy participant.
    pub fn healthy() -> Profile {
        Profile {
            name: "healthy".into(),
            erd_depth: 0.6,
            erd_tau_ms: 300.0,
            background_uv: 15.0,
            alpha_uv: 8.0,
            mu_uv: 6.0,
            beta_uv: 3.0,
            sensor_noise_uv: 1.0,
            line_noise_uv: 15.0,
            eog_uv_per_au: 200.0,
            blink_rate_hz: 0.2,
            blink_uv: 150.0,
            offset_uv: 5000.0,
            drift_uv_per_sqrt_s: 2.0,
            gain_drift_per_sqrt_min: 0.01,
            gain_change_per_day: 0.1,
            erd_change_per_day: 0.1,
            cap_shift_deg_per_day: 3.5,
            reaction_ms: 350.0,
            fixation_target_ms: 600.0,
            fixation_cursor_ms: 200.0,
            error_rate: 0.05,
            error_noticed_ms: 1000.0,
            steer_clearance: 2.0,
            rest_fraction: 0.5,
        }
    }

    /// A low-SNR participant (like the study's paralysed participant): noisier, slower, more often
    /// wrong and less stable from day to day. Its ERD depth is calibrated so that day 1 lands near the
    /// study's figures for that participant (README, calibration); at 0.3 the CNN was at chance.
    pub fn low_snr() -> Profile {
        Profile {
            name: "low-snr".into(),
            erd_depth: 0.65,
            background_uv: 16.0,
            sensor_noise_uv: 2.0,
            reaction_ms: 500.0,
            error_rate: 0.10,
            error_noticed_ms: 1500.0,
            erd_change_per_day: 0.2,
            ..Profile::healthy()
        }
    }

    /// The named profile (`healthy`, `low-snr`).
    pub fn named(name: &str) -> Option<Profile> {
        match name {
            "healthy" => Some(Profile::healthy()),
            "low-snr" => Some(Profile::low_snr()),
            _ => None,
        }
    }

    /// A named profile, or a profile file: TOML with `base = "healthy" | "low-snr"` (default healthy)
    /// and any of the fields to override, e.g. `base = "low-snr"` and `erd_depth = 0.45`. Unknown keys
    /// and wrong types are errors that name the file.
    pub fn resolve(spec: &str) -> Result<Profile, ProfileError> {
        if let Some(p) = Profile::named(spec) {
            return Ok(p);
        }
        if !spec.ends_with(".toml") {
            return Err(ProfileError::Unknown(spec.to_owned()));
        }
        let text = std::fs::read_to_string(spec).map_err(|e| ProfileError::Read {
            path: spec.to_owned(),
            reason: aibmi_proto::io_in_words(&e),
        })?;
        Profile::from_overrides(&text).map_err(|e| ProfileError::File {
            path: spec.to_owned(),
            reason: Box::new(e),
        })
    }

    /// A profile from the text of a profile file (see [`Profile::resolve`]).
    pub fn from_overrides(text: &str) -> Result<Profile, ProfileError> {
        let toml_error = |e: &dyn std::fmt::Display| ProfileError::Toml(e.to_string());
        let mut table: toml::Table = toml::from_str(text).map_err(|e| toml_error(&e))?;
        let base = match table.remove("base") {
            None => "healthy".to_string(),
            Some(toml::Value::String(s)) => s,
            Some(other) => return Err(ProfileError::BaseNotAName(other.to_string())),
        };
        let base = Profile::named(&base).ok_or(ProfileError::UnknownBase(base))?;
        let mut merged = toml::Table::try_from(&base).map_err(|e| toml_error(&e))?;
        for (key, value) in table {
            if !merged.contains_key(&key) {
                return Err(ProfileError::UnknownField(key));
            }
            merged.insert(key, value);
        }
        let profile: Profile = merged
            .try_into()
            .map_err(|e: toml::de::Error| toml_error(&e))?;
        profile.validate()?;
        Ok(profile)
    }

    /// Checks that every number can drive a simulation: all finite; amplitudes, rates and times not
    /// negative; fractions within [0, 1]. The daily changes and the cap shift may have either sign.
    pub fn validate(&self) -> Result<(), ProfileError> {
        let table = toml::Table::try_from(self).map_err(|e| ProfileError::Toml(e.to_string()))?;
        for (key, value) in &table {
            let Some(v) = value.as_float().or(value.as_integer().map(|i| i as f64)) else {
                continue;
            };
            let signed = key.ends_with("_per_day") || key == "offset_uv";
            let fraction = matches!(key.as_str(), "erd_depth" | "error_rate" | "rest_fraction");
            let ok = v.is_finite() && (signed || v >= 0.0) && (!fraction || v <= 1.0);
            if !ok {
                let want = if fraction {
                    "a fraction within [0, 1]"
                } else if signed {
                    "a finite number"
                } else {
                    "a finite number, not negative"
                };
                return Err(ProfileError::OutOfRange {
                    field: key.clone(),
                    value: v,
                    want,
                });
            }
        }
        Ok(())
    }
}

/// Why a profile could not be had.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// Neither a profile's name nor a `.toml` file.
    #[error("unknown profile {0:?} (healthy, low-snr, or a profile file FILE.toml)")]
    Unknown(String),
    /// The profile file cannot be read.
    #[error("reading profile file {path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// What is wrong, in words.
        reason: String,
    },
    /// The profile file's content is wrong.
    #[error("profile file {path}: {reason}")]
    File {
        /// The file.
        path: String,
        /// What is wrong in it.
        reason: Box<ProfileError>,
    },
    /// Not TOML, or a field of the wrong type.
    #[error("{0}")]
    Toml(String),
    /// `base` is not a string.
    #[error("base must be a profile name, not {0}")]
    BaseNotAName(String),
    /// `base` names no profile.
    #[error("unknown base profile {0:?} (healthy, low-snr)")]
    UnknownBase(String),
    /// A key that is no field of a profile.
    #[error("unknown profile field {0:?}")]
    UnknownField(String),
    /// A field whose value no simulation can use.
    #[error("profile field {field} = {value}: it must be {want}")]
    OutOfRange {
        /// The field.
        field: String,
        /// Its value.
        value: f64,
        /// What it must be, in words.
        want: &'static str,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_profile_file_overrides_fields_of_its_base() {
        let p = Profile::from_overrides("base = \"low-snr\"\nerd_depth = 0.45\nname = \"mine\"\n")
            .unwrap();
        assert_eq!(p.erd_depth, 0.45);
        assert_eq!(p.name, "mine");
        assert_eq!(p.error_rate, Profile::low_snr().error_rate);
        assert_eq!(Profile::from_overrides("").unwrap(), Profile::healthy());
        let e = Profile::from_overrides("erd_dept = 0.4")
            .unwrap_err()
            .to_string();
        assert!(e.contains("erd_dept"), "{e}");
        assert!(Profile::from_overrides("erd_depth = \"deep\"").is_err());
        for bad in [
            "erd_depth = nan",
            "erd_depth = 1.5",
            "reaction_ms = -10.0",
            "blink_uv = inf",
        ] {
            let e = Profile::from_overrides(bad).unwrap_err().to_string();
            let field = bad.split(' ').next().unwrap();
            assert!(e.contains(field) && e.contains("must be"), "{bad}: {e}");
        }
        assert!(Profile::from_overrides("gain_change_per_day = -0.02").is_ok());
        Profile::healthy().validate().unwrap();
        Profile::low_snr().validate().unwrap();
        assert!(
            Profile::from_overrides("base = \"tired\"")
                .unwrap_err()
                .to_string()
                .contains("tired")
        );
        assert!(
            Profile::resolve("nobody")
                .unwrap_err()
                .to_string()
                .contains("profile file")
        );
    }
}
