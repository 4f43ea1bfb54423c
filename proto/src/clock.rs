//! The session clock: the amplifier's raw sample index, and the closed-loop tick as a number of raw
//! samples. A manifest states it once (`[clock]`) and every node reads it from its context. An actor
//! configuration may restate the tick or the raw rate (for a reader's sake); it must then agree with it.

use serde::{Deserialize, Serialize};

/// The raw sample rate and the closed-loop tick of a session.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Clock {
    /// Raw samples per second of the amplifier (default 1000).
    pub raw_rate_hz: f64,
    /// Raw samples per closed-loop tick (default 50: 50 ms at 1000 Hz).
    pub tick_samples: u64,
}

impl Default for Clock {
    fn default() -> Self {
        Clock {
            raw_rate_hz: 1000.0,
            tick_samples: 50,
        }
    }
}

/// A setting that restates the clock otherwise: its key, its value and the clock's, in words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} is {restated} but the session clock's {clock}")]
pub struct ClockMismatch {
    /// The setting (`referee tick_s`).
    pub key: String,
    /// Its value with its unit (`0.1 s`).
    pub restated: String,
    /// What the clock says instead (`tick is 0.05 s (50 samples at 1000 Hz)`).
    pub clock: String,
}

/// Relative tolerance when a setting in seconds or milliseconds restates the tick.
const TOLERANCE: f64 = 1e-9;

impl Clock {
    /// The tick, seconds.
    pub fn tick_s(&self) -> f64 {
        self.tick_samples as f64 / self.raw_rate_hz
    }

    /// The tick, milliseconds.
    pub fn tick_ms(&self) -> f64 {
        self.tick_samples as f64 * 1000.0 / self.raw_rate_hz
    }

    /// Refuses a setting `key` that restates the tick as `seconds` when it differs from the clock's.
    pub fn check_tick_s(&self, key: &str, seconds: f64) -> Result<(), ClockMismatch> {
        if (seconds - self.tick_s()).abs() > TOLERANCE * self.tick_s() {
            return Err(ClockMismatch {
                key: key.to_owned(),
                restated: format!("{seconds} s"),
                clock: format!(
                    "tick is {} s ({} samples at {} Hz)",
                    self.tick_s(),
                    self.tick_samples,
                    self.raw_rate_hz
                ),
            });
        }
        Ok(())
    }

    /// As [`Clock::check_tick_s`], for a setting in milliseconds.
    pub fn check_tick_ms(&self, key: &str, ms: f64) -> Result<(), ClockMismatch> {
        self.check_tick_s(key, ms / 1000.0)
            .map_err(|_| ClockMismatch {
                key: key.to_owned(),
                restated: format!("{ms} ms"),
                clock: format!(
                    "tick is {} ms ({} samples at {} Hz)",
                    self.tick_ms(),
                    self.tick_samples,
                    self.raw_rate_hz
                ),
            })
    }

    /// Refuses a setting `key` that restates the tick as a number of raw samples when it differs.
    pub fn check_tick_samples(&self, key: &str, samples: u64) -> Result<(), ClockMismatch> {
        if samples != self.tick_samples {
            return Err(ClockMismatch {
                key: key.to_owned(),
                restated: format!("{samples} samples"),
                clock: format!("tick is {} samples", self.tick_samples),
            });
        }
        Ok(())
    }

    /// Refuses a setting `key` that restates the raw sample rate when it differs.
    pub fn check_raw_rate_hz(&self, key: &str, hz: f64) -> Result<(), ClockMismatch> {
        if (hz - self.raw_rate_hz).abs() > TOLERANCE * self.raw_rate_hz {
            return Err(ClockMismatch {
                key: key.to_owned(),
                restated: format!("{hz} Hz"),
                clock: format!("raw rate is {} Hz", self.raw_rate_hz),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_setting_that_restates_the_tick_is_checked_against_the_clock_naming_both_values() {
        let c = Clock::default();
        assert!(c.check_tick_s("referee tick_s", 0.05).is_ok());
        assert!(c.check_tick_ms("dsp stride_ms", 50.0).is_ok());
        let e = c
            .check_tick_s("referee tick_s", 0.1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("referee tick_s is 0.1 s") && e.contains("0.05 s"),
            "{e}"
        );
        let e = c
            .check_tick_ms("dsp stride_ms", 40.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("40 ms") && e.contains("50 ms"), "{e}");
        let e = c
            .check_tick_samples("vision tick_samples", 100)
            .unwrap_err()
            .to_string();
        assert!(e.contains("100") && e.contains("50"), "{e}");
        assert!(c.check_raw_rate_hz("arm sample_rate_hz", 500.0).is_err());
        let slow = Clock {
            raw_rate_hz: 500.0,
            tick_samples: 25,
        };
        assert!(slow.check_tick_s("tick", 0.05).is_ok());
    }
}
