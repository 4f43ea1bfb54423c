//! The simulated participant's EEG (SPEC section 10): cortical sources with 1/f background, alpha, mu and
//! beta rhythms, mixed to the electrodes by distance (volume conduction); event-related desynchronisation
//! of mu/beta over the motor site of the imagined movement; EOG from gaze and blinks; mains interference;
//! electrode offsets, drift and gain changes within and across days. Seeded: the same seed, profile and
//! day give the same samples, bit for bit.

use super::intent::{Intent, MotorClass};
use super::noise::{Pink, Resonator};
use super::profile::Profile;
use aibmi_proto::montage::{WAVEGUARD_64, position};
use aibmi_proto::{ChannelInfo, ChannelKind, StreamInfo};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

/// Sampling rate of the simulated amplifier, Hz (SPEC section 1).
pub const SIM_RATE_HZ: f64 = 1000.0;
/// Spatial spread of volume conduction (chord distance on the unit head sphere).
const CONDUCTION_SIGMA: f64 = 0.30;
/// Scales the pink-noise generator to unit RMS (its raw output has an RMS of about 0.745).
const PINK_GAIN: f64 = 1.0 / 0.745;
/// Spatial extent of a motor site's ERD.
const SITE_SIGMA: f64 = 0.25;

#[derive(Clone)]
struct CorticalSource {
    pink: Pink,
    alpha: Resonator,
    mu: Resonator,
    beta: Resonator,
    alpha_amp: f64,
    mu_amp: f64,
    beta_amp: f64,
    /// Weight of each motor site (C3, C4, Cz) at this source.
    site_weight: [f64; 3],
}

/// Samples per step of the slow random walks (10 ms): far below the DSP's 4 Hz high-pass, and a tenth
/// of the normal draws they would cost per sample.
const SLOW_STEP: u64 = 10;

/// Generator of the simulated participant's raw EEG, 63 scalp channels + EOG + trigger at 1000 Hz.
/// A clone goes on exactly as the original would (a restarted amplifier's participant).
#[derive(Clone)]
pub struct SimParticipant {
    profile: Profile,
    info: StreamInfo,
    /// The sample-by-sample noise: ~300 normal draws per sample, so a fast generator (PCG) rather than
    /// ChaCha, which the once-per-participant draws (anatomy, day, cap) keep.
    rng: Pcg64Mcg,
    sources: Vec<CorticalSource>,
    /// `mixing[e * n_sources + k]`: source k's contribution to scalp electrode e.
    mixing: Vec<f64>,
    n_scalp: usize,
    eog_vertical: Vec<f64>,
    eog_horizontal: Vec<f64>,
    offsets: Vec<f64>,
    drift: Vec<f64>,
    gains: Vec<f64>,
    /// Per channel and harmonic: amplitude x (cos phase, sin phase).
    line_quadrature: Vec<[[f64; 2]; 3]>,
    line_hz: f64,
    erd_depth: f64,
    erd_level: [f64; 3],
    blink_left: u64,
    gaze: [f64; 2],
    intent: Intent,
    sample: u64,
    source_values: Vec<f64>,
}

/// Dot product with eight independent partial sums (the compiler vectorises it; a single running sum
/// would wait on every addition).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// `p` rotated by `ax` about the left-right axis (front-back tilt), then by `ay` about the front-back
/// axis (sideways tilt).
fn rotate_xy(p: [f64; 3], ax: f64, ay: f64) -> [f64; 3] {
    let (s, c) = ax.sin_cos();
    let q = [p[0], c * p[1] - s * p[2], s * p[1] + c * p[2]];
    let (s, c) = ay.sin_cos();
    [c * q[0] + s * q[2], q[1], -s * q[0] + c * q[2]]
}

fn chord(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn normal(rng: &mut impl Rng) -> f64 {
    StandardNormal.sample(rng)
}

impl SimParticipant {
    /// A participant with `profile`, on study day `day` (0-based), reproducible from `seed`. `line_hz` is
    /// the mains frequency (60 or 50).
    pub fn new(profile: Profile, seed: u64, day: u32, line_hz: f64) -> SimParticipant {
        // Anatomy and electrode properties of this participant: from the seed alone.
        let mut anatomy = ChaCha8Rng::seed_from_u64(seed ^ 0xA1B2_C3D4);
        // Day-to-day changes: from seed and day.
        let mut daily =
            ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9).wrapping_add(day as u64 + 1));
        let scalp: Vec<[f64; 3]> = WAVEGUARD_64
            .iter()
            .map(|l| position(l).unwrap_or([0.0, 0.0, 1.0]))
            .collect();
        let n_scalp = scalp.len();
        let sites =
            [position("C3"), position("C4"), position("Cz")].map(|p| p.unwrap_or([0.0, 0.0, 1.0]));
        let occipital = position("Oz").unwrap_or([0.0, -1.0, 0.0]);
        let fs = SIM_RATE_HZ;
        let sources: Vec<CorticalSource> = scalp
            .iter()
            .map(|&p| {
                let site_weight =
                    sites.map(|s| (-chord(p, s).powi(2) / (2.0 * SITE_SIGMA * SITE_SIGMA)).exp());
                let motor = site_weight.iter().copied().fold(0.0, f64::max);
                let posterior = (-chord(p, occipital).powi(2) / (2.0 * 0.5 * 0.5)).exp();
                let mu_hz = 10.5 + anatomy.gen_range(-1.0..1.0);
                let beta_hz = 20.0 + anatomy.gen_range(-2.0..2.0);
                CorticalSource {
                    pink: Pink::default(),
                    alpha: Resonator::new(10.0 + anatomy.gen_range(-0.5..0.5), 0.995, fs),
                    mu: Resonator::new(mu_hz, 0.995, fs),
                    beta: Resonator::new(beta_hz, 0.99, fs),
                    alpha_amp: profile.alpha_uv * posterior,
                    mu_amp: profile.mu_uv * (0.15 + motor),
                    beta_amp: profile.beta_uv * (0.15 + motor),
                    site_weight,
                }
            })
            .collect();
        let n_src = sources.len();
        // the cap sits a little differently every day (day 0 is the reference): the electrodes move over
        // the same cortical sources, which per-channel normalisation cannot undo
        let placed: Vec<[f64; 3]> = {
            let mut cap = ChaCha8Rng::seed_from_u64(seed ^ 0xCA95 ^ (u64::from(day) << 40));
            let sd = if day == 0 {
                0.0
            } else {
                profile.cap_shift_deg_per_day.to_radians()
            };
            let (ax, ay) = (sd * normal(&mut cap), sd * normal(&mut cap));
            scalp.iter().map(|&p| rotate_xy(p, ax, ay)).collect()
        };
        let mut mixing = vec![0.0; n_scalp * n_src];
        for (e, pe) in placed.iter().enumerate() {
            let row = &mut mixing[e * n_src..(e + 1) * n_src];
            for (k, pk) in scalp.iter().enumerate() {
                row[k] =
                    (-chord(*pe, *pk).powi(2) / (2.0 * CONDUCTION_SIGMA * CONDUCTION_SIGMA)).exp();
            }
            let norm = row.iter().map(|w| w * w).sum::<f64>().sqrt();
            row.iter_mut().for_each(|w| *w /= norm);
        }
        // EOG topography from positions: vertical strongest at the front pole, horizontal at the temples.
        let n_ch = n_scalp + 1; // + EOG electrode under the eye
        let mut eog_vertical: Vec<f64> = scalp.iter().map(|p| p[1].max(0.0).powi(4)).collect();
        let mut eog_horizontal: Vec<f64> =
            scalp.iter().map(|p| p[0] * p[1].max(0.0).powi(2)).collect();
        eog_vertical.push(-1.2);
        eog_horizontal.push(0.3);
        // electrode offsets: the participant's own, shifted from day to day (re-gelled electrodes)
        let offsets = (0..n_ch)
            .map(|_| profile.offset_uv * (normal(&mut anatomy) + 0.2 * normal(&mut daily)))
            .collect();
        let gains = (0..n_ch)
            .map(|_| (1.0 + profile.gain_change_per_day * normal(&mut daily)).max(0.2))
            .collect();
        let line_amp: Vec<[f64; 3]> = (0..n_ch)
            .map(|_| {
                let a = profile.line_noise_uv * anatomy.gen_range(0.3..1.0);
                [a, a / 2.0, a / 4.0]
            })
            .collect();
        let line_phase: Vec<[f64; 3]> = (0..n_ch)
            .map(|_| [0; 3].map(|_| anatomy.gen_range(0.0..std::f64::consts::TAU)))
            .collect();
        let erd_depth = (profile.erd_depth
            * (1.0 + profile.erd_change_per_day * normal(&mut daily)))
        .clamp(0.0, 0.95);

        let mut channels: Vec<ChannelInfo> = WAVEGUARD_64
            .iter()
            .map(|l| ChannelInfo {
                label: (*l).to_owned(),
                kind: ChannelKind::Eeg,
                unit: "uV".into(),
            })
            .collect();
        channels.push(ChannelInfo {
            label: "EOG".into(),
            kind: ChannelKind::Eog,
            unit: "uV".into(),
        });
        channels.push(ChannelInfo {
            label: "TRIGGER".into(),
            kind: ChannelKind::Trigger,
            unit: "".into(),
        });
        let info = StreamInfo {
            source: format!("sim:{}:seed={seed}:day={day}", profile.name),
            rate_hz: fs,
            channels,
        };
        SimParticipant {
            rng: Pcg64Mcg::seed_from_u64(
                seed.wrapping_add(0x5EED).wrapping_add((day as u64) << 32),
            ),
            sources,
            mixing,
            n_scalp,
            eog_vertical,
            eog_horizontal,
            offsets,
            drift: vec![0.0; n_ch],
            gains,
            line_quadrature: line_amp
                .iter()
                .zip(&line_phase)
                .map(|(a, ph)| std::array::from_fn(|h| [a[h] * ph[h].cos(), a[h] * ph[h].sin()]))
                .collect(),
            line_hz,
            erd_depth,
            erd_level: [0.0; 3],
            blink_left: 0,
            gaze: [0.0, 0.0],
            intent: Intent::default(),
            sample: 0,
            source_values: vec![0.0; n_src],
            info,
            profile,
        }
    }

    /// The stream description.
    pub fn info(&self) -> &StreamInfo {
        &self.info
    }

    /// The profile in use.
    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    /// ERD depth in effect today (the profile's, changed by the day).
    pub fn erd_depth(&self) -> f64 {
        self.erd_depth
    }

    /// Sets what the user does from the next sample on.
    pub fn set_intent(&mut self, intent: Intent) {
        self.intent = intent;
    }

    /// The next sample index to be generated.
    pub fn sample_index(&self) -> u64 {
        self.sample
    }

    /// Random numbers for the user's own decisions (one stream with the EEG, so a session is reproducible).
    /// Restarts the sample-by-sample noise from `seed` (a fresh block of the same participant and day).
    pub fn reseed_noise(&mut self, seed: u64) {
        self.rng = Pcg64Mcg::seed_from_u64(seed);
    }

    fn site_targets(class: MotorClass) -> [f64; 3] {
        match class {
            MotorClass::Rest => [0.0, 0.0, 0.0],
            MotorClass::RightHand => [1.0, 0.0, 0.0], // left hemisphere (C3)
            MotorClass::LeftHand => [0.0, 1.0, 0.0],  // right hemisphere (C4)
            MotorClass::BothHands => [1.0, 1.0, 0.0],
            MotorClass::Feet => [0.0, 0.0, 1.0],
        }
    }

    /// Generates `n_frames` frames, appending them (frame-major) to `out`.
    pub fn generate(&mut self, n_frames: usize, out: &mut Vec<f32>) {
        let fs = SIM_RATE_HZ;
        let p = &self.profile;
        let n_src = self.sources.len();
        let n_ch = self.n_scalp + 1;
        let erd_alpha = 1.0 - (-1000.0 / (p.erd_tau_ms.max(1.0) * fs)).exp();
        let gaze_alpha = 1.0 - (-1.0 / (0.02 * fs)).exp(); // saccades settle in ~20 ms
        // the slow random walks (baseline drift, gain drift) step every SLOW_STEP samples
        let slow_fs = fs / SLOW_STEP as f64;
        let drift_step = p.drift_uv_per_sqrt_s / slow_fs.sqrt();
        let gain_step = p.gain_drift_per_sqrt_min / (60.0 * slow_fs).sqrt();
        let targets = Self::site_targets(self.intent.class);
        let blink_p = p.blink_rate_hz / fs;
        let blink_len = (0.2 * fs) as u64;
        let trigger = self.intent.class.trigger_code();
        out.reserve(n_frames * (n_ch + 1));
        for _ in 0..n_frames {
            for (level, target) in self.erd_level.iter_mut().zip(targets) {
                *level += erd_alpha * (target - *level);
            }
            for (g, t) in self.gaze.iter_mut().zip(self.intent.gaze_au) {
                *g += gaze_alpha * (t - *g);
            }
            for (k, s) in self.sources.iter_mut().enumerate() {
                let drop: f64 = s
                    .site_weight
                    .iter()
                    .zip(self.erd_level)
                    .map(|(w, l)| w * l)
                    .sum();
                let keep = (1.0 - self.erd_depth * drop.min(1.0)).max(0.05);
                let v = p.background_uv * PINK_GAIN * s.pink.next(normal(&mut self.rng))
                    + s.alpha_amp * s.alpha.next(normal(&mut self.rng))
                    + keep
                        * (s.mu_amp * s.mu.next(normal(&mut self.rng))
                            + s.beta_amp * s.beta.next(normal(&mut self.rng)));
                self.source_values[k] = v;
            }
            if self.blink_left == 0 && self.rng.gen_bool(blink_p.clamp(0.0, 1.0)) {
                self.blink_left = blink_len;
            }
            let blink = if self.blink_left > 0 {
                let phase = 1.0 - self.blink_left as f64 / blink_len as f64;
                self.blink_left -= 1;
                p.blink_uv * (std::f64::consts::PI * phase).sin()
            } else {
                0.0
            };
            let slow_step = self.sample.is_multiple_of(SLOW_STEP);
            let t = self.sample as f64 / fs;
            let harmonics: [(f64, f64); 3] = std::array::from_fn(|h| {
                (std::f64::consts::TAU * self.line_hz * (h + 1) as f64 * t).sin_cos()
            });
            for e in 0..n_ch {
                let brain = if e < self.n_scalp {
                    dot(
                        &self.mixing[e * n_src..(e + 1) * n_src],
                        &self.source_values,
                    )
                } else {
                    0.0
                };
                let eog = p.eog_uv_per_au
                    * (self.eog_vertical[e] * self.gaze[1] + self.eog_horizontal[e] * self.gaze[0])
                    + blink * self.eog_vertical[e].abs();
                // A sin(w t + phi) = A cos(phi) sin(w t) + A sin(phi) cos(w t): three harmonics' sin and cos
                // once per sample, not per channel
                let mut line = 0.0;
                for (h, (sin_h, cos_h)) in harmonics.iter().enumerate() {
                    line += self.line_quadrature[e][h][0] * sin_h
                        + self.line_quadrature[e][h][1] * cos_h;
                }
                if slow_step {
                    self.drift[e] += drift_step * normal(&mut self.rng);
                    self.gains[e] *= 1.0 + gain_step * normal(&mut self.rng);
                }
                let v = self.gains[e] * (brain + eog)
                    + line
                    + self.offsets[e]
                    + self.drift[e]
                    + p.sensor_noise_uv * normal(&mut self.rng);
                out.push(v as f32);
            }
            out.push(trigger);
            self.sample += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band_power(x: &[f64], fs: f64, f: f64) -> f64 {
        let (mut re, mut im) = (0.0, 0.0);
        for (n, v) in x.iter().enumerate() {
            let ph = std::f64::consts::TAU * f * n as f64 / fs;
            re += v * ph.cos();
            im += v * ph.sin();
        }
        (re * re + im * im) / x.len() as f64
    }

    fn channel(frames: &[f32], n_ch: usize, label: &str) -> Vec<f64> {
        let i = WAVEGUARD_64.iter().position(|l| *l == label).unwrap();
        frames.chunks_exact(n_ch).map(|f| f[i] as f64).collect()
    }

    /// Mu power (9-12 Hz, summed over bins) at an electrode, after removing its mean.
    fn mu_power(x: &[f64]) -> f64 {
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let c: Vec<f64> = x.iter().map(|v| v - mean).collect();
        (9..=12)
            .map(|f| band_power(&c, SIM_RATE_HZ, f as f64))
            .sum()
    }

    #[test]
    fn the_same_seed_gives_the_same_samples() {
        let mut a = SimParticipant::new(Profile::healthy(), 7, 0, 60.0);
        let mut b = SimParticipant::new(Profile::healthy(), 7, 0, 60.0);
        let mut c = SimParticipant::new(Profile::healthy(), 8, 0, 60.0);
        let (mut xa, mut xb, mut xc) = (Vec::new(), Vec::new(), Vec::new());
        a.generate(500, &mut xa);
        b.generate(500, &mut xb);
        c.generate(500, &mut xc);
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
        assert_eq!(xa.len(), 500 * 65);
        assert_eq!(a.info().channels.len(), 65);
    }

    #[test]
    fn right_hand_imagery_desynchronises_c3_more_than_c4() {
        let n_ch = 65;
        let mut sim = SimParticipant::new(Profile::healthy(), 11, 0, 60.0);
        let mut rest = Vec::new();
        sim.generate(8000, &mut rest);
        sim.set_intent(Intent {
            class: MotorClass::RightHand,
            gaze_au: [0.0, 0.0],
        });
        let mut settle = Vec::new();
        sim.generate(1000, &mut settle);
        let mut right = Vec::new();
        sim.generate(8000, &mut right);
        let ratio = |label: &str| {
            mu_power(&channel(&right, n_ch, label)) / mu_power(&channel(&rest, n_ch, label))
        };
        let (c3, c4) = (ratio("C3"), ratio("C4"));
        assert!(c3 < 0.75, "no ERD at C3: {c3}");
        assert!(c3 < c4 * 0.8, "C3 {c3} vs C4 {c4}");
    }

    #[test]
    fn gaze_moves_frontal_potentials_not_occipital_ones() {
        let n_ch = 65;
        // the same participant and noise twice, once looking up: the difference is the eyes' alone
        let (mut still, mut looking) = (
            SimParticipant::new(Profile::healthy(), 5, 0, 60.0),
            SimParticipant::new(Profile::healthy(), 5, 0, 60.0),
        );
        looking.set_intent(Intent {
            class: MotorClass::Rest,
            gaze_au: [0.0, 0.8],
        });
        let (mut a, mut b) = (Vec::new(), Vec::new());
        still.generate(2000, &mut a);
        looking.generate(2000, &mut b);
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        let shift = |label: &str| {
            (mean(&channel(&b[200 * n_ch..], n_ch, label))
                - mean(&channel(&a[200 * n_ch..], n_ch, label)))
            .abs()
        };
        // 200 uV per a.u. at the most frontal sites: 0.8 a.u. up is ~130 uV at Fpz, ~70 uV at AF3
        assert!(
            (110.0..150.0).contains(&shift("Fpz")),
            "Fpz shift {}",
            shift("Fpz")
        );
        assert!(
            shift("AF3") > 40.0 && shift("AF3") < shift("Fpz"),
            "AF3 {}",
            shift("AF3")
        );
        assert!(shift("Oz") < 1e-9, "Oz shift {}", shift("Oz"));
    }

    #[test]
    fn days_differ_but_each_day_is_reproducible() {
        let mut d0 = SimParticipant::new(Profile::healthy(), 1, 0, 60.0);
        let mut d1 = SimParticipant::new(Profile::healthy(), 1, 1, 60.0);
        assert_ne!(d0.erd_depth(), d1.erd_depth());
        let (mut a, mut b) = (Vec::new(), Vec::new());
        d0.generate(10, &mut a);
        d1.generate(10, &mut b);
        assert_ne!(a, b);
    }
}
