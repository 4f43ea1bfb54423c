//! The simulated participant as an amplifier source, following the open-loop cue schedule until a task
//! closes the loop.

use crate::sim::{Intent, OpenLoopSchedule, Profile, SIM_RATE_HZ, SimParticipant};
use crate::source::{ReadOutcome, Source, SourceError};
use aibmi_proto::StreamInfo;
use rand::{Rng, SeedableRng};

/// Samples between gaze jitters during fixation.
const FIXATION_SAMPLES: u64 = 500;

/// The simulated participant streaming for `duration_s`, imagining the open-loop prompts.
pub struct SimSource {
    sim: SimParticipant,
    schedule: OpenLoopSchedule,
    end_sample: u64,
    gaze_rng: rand_chacha::ChaCha8Rng,
    gaze: [f64; 2],
}

impl SimSource {
    /// A simulated session of `duration_s` seconds.
    pub fn new(profile: Profile, seed: u64, day: u32, line_hz: f64, duration_s: f64) -> SimSource {
        let mut schedule_rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x0C0E);
        let n_trials = (duration_s / 22.0).ceil() as usize + 1;
        let schedule = OpenLoopSchedule::new(&mut schedule_rng, SIM_RATE_HZ, 20.0, 2.0, n_trials);
        SimSource {
            sim: SimParticipant::new(profile, seed, day, line_hz),
            schedule,
            end_sample: (duration_s * SIM_RATE_HZ).round() as u64,
            gaze_rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x6A2E),
            gaze: [0.0, 0.0],
        }
    }

    /// The participant (for a task that sets the intent itself).
    pub fn participant_mut(&mut self) -> &mut SimParticipant {
        &mut self.sim
    }
}

impl Source for SimSource {
    fn info(&self) -> &StreamInfo {
        self.sim.info()
    }

    fn read(&mut self, max_frames: usize, out: &mut Vec<f32>) -> Result<ReadOutcome, SourceError> {
        let at = self.sim.sample_index();
        if at >= self.end_sample {
            return Ok(ReadOutcome::End);
        }
        // stop at the next fixation change so that the samples do not depend on the chunk size
        let to_fixation = FIXATION_SAMPLES - at % FIXATION_SAMPLES;
        let n = (max_frames as u64)
            .min(self.end_sample - at)
            .min(to_fixation) as usize;
        if at.is_multiple_of(FIXATION_SAMPLES) {
            self.gaze = [
                self.gaze_rng.gen_range(-0.05..0.05),
                self.gaze_rng.gen_range(-0.05..0.05),
            ];
        }
        self.sim.set_intent(Intent {
            class: self.schedule.class_at(at),
            gaze_au: self.gaze,
        });
        self.sim.generate(n, out);
        Ok(ReadOutcome::Frames(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stream(chunk: usize) -> Vec<f32> {
        let mut s = SimSource::new(Profile::healthy(), 3, 0, 60.0, 3.0);
        let mut out = Vec::new();
        while let Ok(ReadOutcome::Frames(_)) = s.read(chunk, &mut out) {}
        out
    }

    #[test]
    fn the_samples_do_not_depend_on_the_chunk_size() {
        let a = stream(50);
        assert_eq!(a.len(), 3000 * 65);
        assert_eq!(a, stream(37));
        assert_eq!(a, stream(1000));
    }
}
