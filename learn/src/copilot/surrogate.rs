//! The surrogate user of SPEC 8, which stands in for decoded CNN-KF velocities while a copilot trains.
//!
//! The user heads for the goal at a speed drawn from N(0.5, 0.1) a.u./s. Each heading is the goal's
//! direction plus N(0, pi/3) of angular noise, held for U[300, 600] ms; the change to the next heading is
//! a linear blend over U[200, 300] ms (the authors' 15-30 and 10-15 ticks of 20 ms). On top comes additive
//! velocity noise N(0, 0.03^2 I) every tick. All constants are configuration.

use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// The surrogate user's constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurrogateConfig {
    /// Mean speed toward the goal (a.u./s).
    pub speed: f64,
    /// Its standard deviation across headings (a.u./s).
    pub speed_sd: f64,
    /// Angular noise of each new heading (rad).
    pub heading_sd: f64,
    /// How long a heading is held (ms, uniform between the two).
    pub hold_ms: [f64; 2],
    /// How long the change to the next heading takes (ms, uniform between the two).
    pub blend_ms: [f64; 2],
    /// Additive velocity noise per axis (a.u./s).
    pub noise_sd: f64,
    /// Per-trial variation (`None`: every trial has the constants above, SPEC 8's user).
    pub vary: Option<Variation>,
}

/// A user that differs from trial to trial: each trial draws its heading noise and mean speed uniformly
/// from these ranges. A copilot trained on it has to judge from the velocities how much to trust them,
/// as it must with a decoder that is worse than SPEC 8's user.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variation {
    /// Range of the heading noise (rad).
    pub heading_sd: [f64; 2],
    /// Range of the mean speed (a.u./s).
    pub speed: [f64; 2],
}

impl Default for SurrogateConfig {
    fn default() -> Self {
        SurrogateConfig {
            speed: 0.5,
            speed_sd: 0.1,
            heading_sd: std::f64::consts::PI / 3.0,
            hold_ms: [300.0, 600.0],
            blend_ms: [200.0, 300.0],
            noise_sd: 0.03,
            vary: None,
        }
    }
}

/// The surrogate user's state.
#[derive(Debug, Clone)]
pub struct SurrogateUser {
    cfg: SurrogateConfig,
    /// This trial's heading noise and mean speed.
    heading_sd: f64,
    speed: f64,
    dt_ms: f64,
    /// Velocity of the heading being left and of the one being taken (a.u./s).
    from: [f64; 2],
    to: [f64; 2],
    /// Time in the current heading, its blend and its hold (ms).
    t_ms: f64,
    blend_ms: f64,
    hold_ms: f64,
}

fn uniform(rng: &mut impl Rng, r: [f64; 2]) -> f64 {
    if r[1] > r[0] {
        rng.gen_range(r[0]..r[1])
    } else {
        r[0]
    }
}

impl SurrogateUser {
    /// A user stepping every `dt_s` seconds.
    pub fn new(cfg: SurrogateConfig, dt_s: f64) -> SurrogateUser {
        SurrogateUser {
            heading_sd: cfg.heading_sd,
            speed: cfg.speed,
            cfg,
            dt_ms: dt_s * 1000.0,
            from: [0.0, 0.0],
            to: [0.0, 0.0],
            t_ms: 0.0,
            blend_ms: 0.0,
            hold_ms: 0.0,
        }
    }

    /// A new trial: the next tick picks a heading at once (no blend from the last trial's); a varying
    /// user draws this trial's heading noise and speed (a fixed one leaves `rng` alone).
    pub fn reset(&mut self, rng: &mut impl Rng) {
        if let Some(v) = &self.cfg.vary {
            self.heading_sd = uniform(rng, v.heading_sd);
            self.speed = uniform(rng, v.speed);
        }
        self.from = [0.0, 0.0];
        self.to = [0.0, 0.0];
        self.t_ms = 0.0;
        self.blend_ms = 0.0;
        self.hold_ms = 0.0;
    }

    fn heading(&self, rng: &mut impl Rng, cursor: [f64; 2], goal: [f64; 2]) -> [f64; 2] {
        let base = (goal[1] - cursor[1]).atan2(goal[0] - cursor[0]);
        let angle =
            base + Normal::new(0.0, self.heading_sd.max(0.0)).map_or(0.0, |n| n.sample(rng));
        let speed = Normal::new(self.speed, self.cfg.speed_sd.max(0.0))
            .map_or(self.speed, |n| n.sample(rng))
            .max(0.0);
        [speed * angle.cos(), speed * angle.sin()]
    }

    /// The "decoded" velocity of this tick (a.u./s) toward `goal` from `cursor`.
    pub fn step(&mut self, rng: &mut impl Rng, cursor: [f64; 2], goal: [f64; 2]) -> [f64; 2] {
        let first = self.hold_ms == 0.0;
        if first || self.t_ms >= self.hold_ms {
            let next = self.heading(rng, cursor, goal);
            if first {
                self.from = next;
                self.blend_ms = 0.0;
            } else {
                self.from = self.current();
                self.blend_ms = uniform(rng, self.cfg.blend_ms);
            }
            self.to = next;
            self.hold_ms = uniform(rng, self.cfg.hold_ms).max(self.dt_ms);
            self.t_ms = 0.0;
        }
        self.t_ms += self.dt_ms;
        let v = self.current();
        let noise = Normal::new(0.0, self.cfg.noise_sd.max(0.0)).ok();
        let mut n = || noise.map_or(0.0, |d| d.sample(rng));
        [v[0] + n(), v[1] + n()]
    }

    fn current(&self) -> [f64; 2] {
        let w = if self.blend_ms > 0.0 {
            (self.t_ms / self.blend_ms).min(1.0)
        } else {
            1.0
        };
        [
            self.from[0] + w * (self.to[0] - self.from[0]),
            self.from[1] + w * (self.to[1] - self.from[1]),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_user_heads_for_the_goal_on_average_at_its_speed() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut u = SurrogateUser::new(SurrogateConfig::default(), 0.05);
        let (mut along, mut across, n) = (0.0, 0.0, 20_000);
        for _ in 0..n {
            let v = u.step(&mut rng, [0.0, 0.0], [0.0, 0.8]);
            along += v[1];
            across += v[0];
        }
        let (along, across) = (along / n as f64, across / n as f64);
        // E[cos] of N(0, pi/3) headings is exp(-sigma^2/2) = 0.58, so the mean drift is ~0.29 (the blend
        // between two headings pulls it a little lower)
        assert!((0.22..0.32).contains(&along), "along {along}");
        assert!(across.abs() < 0.02, "across {across}");
    }

    #[test]
    fn a_varying_user_draws_its_speed_each_trial_and_a_fixed_one_leaves_the_rng_alone() {
        let cfg = SurrogateConfig {
            speed_sd: 0.0,
            noise_sd: 0.0,
            vary: Some(Variation {
                heading_sd: [0.0, 0.0],
                speed: [0.1, 0.3],
            }),
            ..SurrogateConfig::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut u = SurrogateUser::new(cfg, 0.05);
        let speeds: Vec<f64> = (0..50)
            .map(|_| {
                u.reset(&mut rng);
                u.step(&mut rng, [0.0, 0.0], [0.0, 0.8])[1]
            })
            .collect();
        assert!(speeds.iter().all(|s| (0.1..0.3).contains(s)), "{speeds:?}");
        let (lo, hi) = speeds
            .iter()
            .fold((1.0f64, 0.0f64), |(a, b), s| (a.min(*s), b.max(*s)));
        assert!(lo < 0.13 && hi > 0.27, "{lo} {hi}");
        // SPEC 8's fixed user: a reset draws nothing
        let mut fixed = SurrogateUser::new(SurrogateConfig::default(), 0.05);
        let (mut a, b) = (
            rand_chacha::ChaCha8Rng::seed_from_u64(9),
            rand_chacha::ChaCha8Rng::seed_from_u64(9),
        );
        fixed.reset(&mut a);
        assert_eq!(a, b);
    }

    #[test]
    fn a_heading_changes_by_a_linear_blend() {
        let cfg = SurrogateConfig {
            heading_sd: 0.0,
            speed_sd: 0.0,
            noise_sd: 0.0,
            hold_ms: [100.0, 100.0],
            blend_ms: [100.0, 100.0],
            ..SurrogateConfig::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut u = SurrogateUser::new(cfg, 0.05);
        assert_eq!(u.step(&mut rng, [0.0, 0.0], [1.0, 0.0]), [0.5, 0.0]);
        assert_eq!(u.step(&mut rng, [0.0, 0.0], [1.0, 0.0]), [0.5, 0.0]);
        // the goal moves behind the user: halfway after 50 ms, there after 100 ms
        let v = u.step(&mut rng, [0.0, 0.0], [-1.0, 0.0]);
        assert!(v[0].abs() < 1e-12, "{v:?}");
        let v = u.step(&mut rng, [0.0, 0.0], [-1.0, 0.0]);
        assert!((v[0] + 0.5).abs() < 1e-12, "{v:?}");
    }
}
