//! The simulated participant as an amplifier source: following the built-in open-loop cue schedule, or
//! watching the task referee's screen ([`TaskUser`]) when a task closes the loop.

use crate::sim::{
    Fixations, Intent, OpenLoopSchedule, Profile, SIM_RATE_HZ, Seen, SimParticipant, TaskUser,
};
use crate::source::{ReadOutcome, Source, SourceError};
use aibmi_proto::{StreamInfo, TaskState};
use rand::{Rng, SeedableRng};

/// Samples per closed-loop tick: a screen is acted on for at most this long.
const TICK_SAMPLES: u64 = 50;

/// Samples between gaze jitters during fixation.
const FIXATION_SAMPLES: u64 = 500;

/// The simulated participant streaming for `duration_s`, imagining the open-loop prompts.
#[derive(Clone)]
pub struct SimSource {
    sim: SimParticipant,
    schedule: OpenLoopSchedule,
    end_sample: u64,
    gaze_rng: rand_chacha::ChaCha8Rng,
    gaze: [f64; 2],
    /// Watching the referee instead of the cue schedule.
    user: Option<(TaskUser, rand_chacha::ChaCha8Rng)>,
    seed: u64,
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
            user: None,
            seed,
        }
    }

    /// The same participant watching the task referee's screen with its profile's reaction delay; the
    /// stream ends when the referee's block is over (or after `duration_s`, a cap).
    pub fn following_task(
        profile: Profile,
        seed: u64,
        day: u32,
        line_hz: f64,
        duration_s: f64,
    ) -> SimSource {
        let lag = (profile.reaction_ms * SIM_RATE_HZ / 1000.0).round() as u64;
        let ms = |ms: f64| (ms * SIM_RATE_HZ / 1000.0).round() as u64;
        let fixations = Fixations {
            target_samples: ms(profile.fixation_target_ms),
            cursor_samples: ms(profile.fixation_cursor_ms),
        };
        let user = TaskUser::new(
            lag,
            profile.error_rate,
            ms(profile.error_noticed_ms),
            fixations,
        )
        .steering_clear(profile.steer_clearance)
        .resting_inside(profile.rest_fraction);
        let rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x7A5C ^ u64::from(day) << 32);
        let mut s = SimSource::new(profile, seed, day, line_hz, duration_s);
        s.user = Some((user, rng));
        s
    }

    /// The same participant and day in block `block` of the day: a fresh noise stream (block 0 keeps the
    /// stream [`SimSource::new`] starts with).
    pub fn with_block(mut self, block: u32) -> SimSource {
        if block > 0 {
            let salt = u64::from(block).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            self.sim.reseed_noise(self.seed ^ salt);
            self.gaze_rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed ^ salt ^ 0x6A2E);
            if let Some((_, rng)) = self.user.as_mut() {
                *rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed ^ salt ^ 0x7A5C);
            }
        }
        self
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

    fn snapshot(&self) -> Option<Box<dyn Source>> {
        Some(Box::new(self.clone()))
    }

    fn read(&mut self, max_frames: usize, out: &mut Vec<f32>) -> Result<ReadOutcome, SourceError> {
        let at = self.sim.sample_index();
        if at >= self.end_sample {
            return Ok(ReadOutcome::End);
        }
        // stop at the next fixation change (and tick) so that the samples do not depend on the chunk size
        let to_fixation = FIXATION_SAMPLES - at % FIXATION_SAMPLES;
        let mut n = (max_frames as u64)
            .min(self.end_sample - at)
            .min(to_fixation);
        let intent = match self.user.as_mut() {
            Some((user, rng)) => {
                n = n
                    .min(TICK_SAMPLES - at % TICK_SAMPLES)
                    .min(user.fixations().samples_to_switch(at));
                match user.act(rng, at) {
                    Seen::NotYet => return Ok(ReadOutcome::Pending),
                    Seen::Done => return Ok(ReadOutcome::End),
                    Seen::Act(i) => i,
                }
            }
            None => Intent {
                class: self.schedule.class_at(at),
                gaze_au: [0.0, 0.0],
            },
        };
        let n = n as usize;
        if at.is_multiple_of(FIXATION_SAMPLES) {
            self.gaze = [
                self.gaze_rng.gen_range(-0.05..0.05),
                self.gaze_rng.gen_range(-0.05..0.05),
            ];
        }
        self.sim.set_intent(Intent {
            class: intent.class,
            gaze_au: [
                intent.gaze_au[0] + self.gaze[0],
                intent.gaze_au[1] + self.gaze[1],
            ],
        });
        self.sim.generate(n, out);
        Ok(ReadOutcome::Frames(n))
    }

    fn follows_task(&self) -> bool {
        self.user.is_some()
    }

    fn observe(&mut self, state: &TaskState) {
        if let Some((user, _)) = self.user.as_mut() {
            user.observe(state);
        }
    }

    fn release(&mut self, samples: u64) {
        let at = self.sim.sample_index();
        if let Some((user, _)) = self.user.as_mut() {
            user.release(at + samples);
        }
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
