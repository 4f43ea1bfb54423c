//! Causal streaming rational resampler (polyphase FIR), designed like `scipy.signal.resample_poly`:
//! a Kaiser-windowed sinc (beta 5) with cut-off at the lower Nyquist, applied without look-ahead.

use crate::DspError;

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// Modified Bessel function of the first kind, order 0 (power series).
fn bessel_i0(x: f64) -> f64 {
    let (mut sum, mut term, q) = (1.0, 1.0, x * x / 4.0);
    for k in 1..200 {
        term *= q / (k as f64 * k as f64);
        sum += term;
        if term < sum * 1e-17 {
            break;
        }
    }
    sum
}

/// `scipy.signal.firwin(n, cutoff, window=('kaiser', beta))` with `cutoff` relative to Nyquist, scaled to
/// unit gain at DC.
pub fn firwin_kaiser(n: usize, cutoff: f64, beta: f64) -> Vec<f64> {
    let m = (n as f64 - 1.0) / 2.0;
    let mut h: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 - m;
            let sinc = if t == 0.0 {
                1.0
            } else {
                (std::f64::consts::PI * cutoff * t).sin() / (std::f64::consts::PI * cutoff * t)
            };
            let r = if m > 0.0 { (i as f64 - m) / m } else { 0.0 };
            let w = bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / bessel_i0(beta);
            cutoff * sinc * w
        })
        .collect();
    let sum: f64 = h.iter().sum();
    h.iter_mut().for_each(|v| *v /= sum);
    h
}

/// Streaming resampler from `rate_in` to `rate_out` over frame-major multichannel input.
#[derive(Debug, Clone)]
pub struct Resampler {
    up: usize,
    down: usize,
    /// Filter taps, scaled by `up`.
    taps: Vec<f64>,
    n_channels: usize,
    /// History of the last `hist_len` input frames, written twice (at `pos` and `pos + hist_len`) so that
    /// the newest `hist_len` frames are always one contiguous slice.
    history: Vec<f64>,
    hist_len: usize,
    pos: usize,
    /// Inputs consumed so far.
    n_in: u64,
    /// Outputs produced so far.
    n_out: u64,
}

impl Resampler {
    /// A resampler for rates that are whole numbers of Hz (or whose ratio is rational at 1e-6 Hz).
    /// `half_taps_per_rate` sets the filter length: `2 * half_taps_per_rate * max(up, down) + 1` taps
    /// (scipy's default is 10; 4 keeps the delay at 40 ms for 1000 -> 100 Hz).
    pub fn new(
        rate_in: f64,
        rate_out: f64,
        n_channels: usize,
        half_taps_per_rate: usize,
    ) -> Result<Resampler, DspError> {
        let scale = 1e6;
        let (a, b) = (
            (rate_in * scale).round() as u64,
            (rate_out * scale).round() as u64,
        );
        if a == 0 || b == 0 {
            return Err(DspError::Config(format!(
                "cannot resample {rate_in} Hz to {rate_out} Hz"
            )));
        }
        let g = gcd(a, b);
        let (up, down) = ((b / g) as usize, (a / g) as usize);
        if up > 1000 || down > 1000 {
            return Err(DspError::Config(format!(
                "resampling ratio {up}/{down} is too fine"
            )));
        }
        let max_rate = up.max(down);
        let half_len = half_taps_per_rate.max(1) * max_rate;
        let taps: Vec<f64> = if up == 1 && down == 1 {
            vec![1.0]
        } else {
            firwin_kaiser(2 * half_len + 1, 1.0 / max_rate as f64, 5.0)
                .into_iter()
                .map(|h| h * up as f64)
                .collect()
        };
        let hist_len = taps.len().div_ceil(up);
        Ok(Resampler {
            up,
            down,
            taps,
            n_channels,
            history: vec![0.0; 2 * hist_len * n_channels],
            hist_len,
            pos: 0,
            n_in: 0,
            n_out: 0,
        })
    }

    /// Group delay of the filter, in input samples.
    pub fn delay_in_samples(&self) -> f64 {
        (self.taps.len() as f64 - 1.0) / 2.0 / self.up as f64
    }

    /// Outputs produced so far.
    pub fn produced(&self) -> u64 {
        self.n_out
    }

    /// Clears the history (after a gap); counters restart from zero.
    pub fn reset(&mut self) {
        self.history.fill(0.0);
        self.pos = 0;
        self.n_in = 0;
        self.n_out = 0;
    }

    /// Consumes input frames and appends every output frame that became computable to `out`.
    pub fn process(&mut self, frames: &[f64], out: &mut Vec<f64>) {
        let c = self.n_channels;
        for frame in frames.chunks_exact(c) {
            // push the frame into the doubled ring
            let (a, b) = (self.pos * c, (self.pos + self.hist_len) * c);
            self.history[a..a + c].copy_from_slice(frame);
            self.history[b..b + c].copy_from_slice(frame);
            self.pos = (self.pos + 1) % self.hist_len;
            self.n_in += 1;
            let newest = self.n_in - 1;
            // every output m with floor(m * down / up) == newest
            loop {
                let j = self.n_out * self.down as u64;
                let i_m = j / self.up as u64;
                if i_m > newest {
                    break;
                }
                let phase = (j % self.up as u64) as usize;
                // newest frame sits at ring slot pos-1 (+hist_len in the doubled copy); frame newest-l at slot pos-1-l
                let base = self.pos + self.hist_len - 1;
                let start = out.len();
                out.resize(start + c, 0.0);
                let dst = &mut out[start..];
                // i_m == newest whenever we get here, so frame i_m - l is at ring slot base - l
                let n_taps = ((self.taps.len() - phase).div_ceil(self.up)).min(i_m as usize + 1);
                let args: PhaseArgs<'_> = (&self.taps, phase, self.up, n_taps, base, c);
                #[cfg(target_arch = "x86_64")]
                if crate::dispatch::has_avx2() {
                    // SAFETY: the CPU supports AVX2 (checked at run time).
                    unsafe { polyphase_avx2(args, &self.history, dst) };
                } else {
                    polyphase(args, &self.history, dst);
                }
                #[cfg(not(target_arch = "x86_64"))]
                polyphase(args, &self.history, dst);
                self.n_out += 1;
            }
        }
    }
}

/// Taps, phase, up factor, number of taps of this phase, newest ring slot, channels.
type PhaseArgs<'a> = (&'a [f64], usize, usize, usize, usize, usize);

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn polyphase_avx2(args: PhaseArgs<'_>, history: &[f64], dst: &mut [f64]) {
    polyphase(args, history, dst)
}

/// One output frame: the dot product of one polyphase branch with the newest input frames.
#[inline(always)]
fn polyphase((taps, phase, up, n_taps, base, c): PhaseArgs<'_>, history: &[f64], dst: &mut [f64]) {
    for l in 0..n_taps {
        let h = taps[phase + l * up];
        let src = &history[(base - l) * c..(base - l + 1) * c];
        for (d, s) in dst.iter_mut().zip(src) {
            *d += h * s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kaiser_design_matches_scipy_firwin() {
        // scipy.signal.firwin(9, 0.5, window=('kaiser', 5.0))
        let expected = [
            0.0,
            -0.024_371_974_377_369_248,
            0.0,
            0.275_287_077_246_544_4,
            0.498_169_794_261_649_6,
        ];
        let h = firwin_kaiser(9, 0.5, 5.0);
        for (i, e) in expected.iter().enumerate() {
            assert!(
                (h[i] - e).abs() < 1e-12 && (h[8 - i] - e).abs() < 1e-12,
                "tap {i}: {} vs {e}",
                h[i]
            );
        }
    }

    /// A band-limited test signal resampled from 1000 to 100 Hz equals the signal sampled at 100 Hz,
    /// shifted by the filter's delay, within 1 % of its amplitude.
    #[test]
    fn decimation_preserves_in_band_signals() {
        let signal = |t: f64| {
            (2.0 * std::f64::consts::PI * 10.0 * t).sin()
                + 0.5 * (2.0 * std::f64::consts::PI * 23.0 * t + 1.0).sin()
        };
        let mut r = Resampler::new(1000.0, 100.0, 2, 4).unwrap();
        let x: Vec<f64> = (0..3000)
            .flat_map(|n| [signal(n as f64 / 1000.0), -signal(n as f64 / 1000.0)])
            .collect();
        let mut out = Vec::new();
        for chunk in x.chunks(2 * 50) {
            r.process(chunk, &mut out);
        }
        assert_eq!(out.len() / 2, 300);
        let delay_s = r.delay_in_samples() / 1000.0;
        let mut worst: f64 = 0.0;
        for m in 20..300 {
            let expected = signal(m as f64 / 100.0 - delay_s);
            worst = worst
                .max((out[2 * m] - expected).abs())
                .max((out[2 * m + 1] + expected).abs());
        }
        assert!(worst < 0.015, "worst error {worst}");
    }

    #[test]
    fn rational_ratios_and_identity() {
        let r = Resampler::new(160.0, 100.0, 1, 4).unwrap();
        assert_eq!((r.up, r.down), (5, 8));
        let mut id = Resampler::new(100.0, 100.0, 1, 4).unwrap();
        let mut out = Vec::new();
        id.process(&[1.0, 2.0, 3.0], &mut out);
        assert_eq!(out, vec![1.0, 2.0, 3.0]);
        let mut r = Resampler::new(160.0, 100.0, 1, 4).unwrap();
        let mut out = Vec::new();
        r.process(&vec![1.0; 1600], &mut out);
        assert_eq!(out.len(), 1000);
        assert!((out[999] - 1.0).abs() < 1e-3, "DC gain {}", out[999]);
    }
}
