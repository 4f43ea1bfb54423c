//! Per-channel normalisation to unit RMS with running statistics (Welford), updated online.

/// Frames during which the divisor is refreshed on every frame (the statistics move fast at first).
const EVERY_FRAME_UNTIL: u64 = 1000;
/// Afterwards the divisor is refreshed every this many frames (16 ms at 1 kHz); the statistics themselves
/// are updated on every frame. The schedule depends only on the frame count, never on chunking.
const REFRESH_EVERY: u64 = 16;

/// Running mean and variance per channel (Welford), and the division by the running RMS.
#[derive(Debug, Clone)]
pub struct RunningRms {
    /// Frames still to pass before the statistics are cleared (settling after a stream start).
    provisional: u64,
    /// Frames still to pass without updating the statistics (settling after a gap).
    frozen: u64,
    count: u64,
    mean: Vec<f64>,
    m2: Vec<f64>,
    inv_rms: Vec<f64>,
    floor: f64,
}

impl RunningRms {
    /// Statistics for `n_channels`; the RMS used for division is never below `floor`.
    pub fn new(n_channels: usize, floor: f64) -> RunningRms {
        RunningRms {
            provisional: 0,
            frozen: 0,
            count: 0,
            mean: vec![0.0; n_channels],
            m2: vec![0.0; n_channels],
            inv_rms: vec![1.0 / floor; n_channels],
            floor,
        }
    }

    /// The statistics gathered over the next `frames` frames are provisional: used for division, then
    /// cleared, so the filters' start-up transient does not stay in them for the whole session.
    pub fn restart_after(&mut self, frames: u64) {
        self.provisional = frames;
        self.frozen = 0;
    }

    /// The next `frames` frames do not update the statistics (filters settling after a gap); division
    /// goes on with the statistics as they are.
    pub fn freeze_for(&mut self, frames: u64) {
        self.frozen = frames;
    }

    /// Samples seen per channel.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Current RMS of channel `c`: sqrt(variance + mean^2) of everything seen.
    pub fn rms(&self, c: usize) -> f64 {
        if self.count == 0 {
            return self.floor;
        }
        (self.m2[c] / self.count as f64 + self.mean[c] * self.mean[c])
            .sqrt()
            .max(self.floor)
    }

    /// Updates the statistics with each frame, then divides the frame by the running RMS (refreshed on
    /// every frame for the first second, then every 16 frames), in place.
    pub fn process(&mut self, frames: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if crate::dispatch::has_avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time).
            unsafe { welford_avx2(self, frames) };
            return;
        }
        welford(self, frames);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn welford_avx2(s: &mut RunningRms, frames: &mut [f64]) {
    welford(s, frames)
}

#[inline(always)]
fn welford(s: &mut RunningRms, frames: &mut [f64]) {
    let c = s.mean.len();
    for frame in frames.chunks_exact_mut(c) {
        if s.frozen > 0 {
            s.frozen -= 1;
            for (x, inv) in frame.iter_mut().zip(&s.inv_rms) {
                *x *= *inv;
            }
            continue;
        }
        if s.provisional > 0 {
            s.provisional -= 1;
            if s.provisional == 0 {
                // settling over: start the statistics afresh (the divisor in use stays until refreshed)
                s.count = 0;
                s.mean.fill(0.0);
                s.m2.fill(0.0);
            }
        }
        s.count += 1;
        let inv_n = 1.0 / s.count as f64;
        for ((x, mean), m2) in frame.iter().zip(s.mean.iter_mut()).zip(s.m2.iter_mut()) {
            let delta = *x - *mean;
            *mean += delta * inv_n;
            *m2 += delta * (*x - *mean);
        }
        if s.count <= EVERY_FRAME_UNTIL || s.count.is_multiple_of(REFRESH_EVERY) {
            for ((inv, mean), m2) in s.inv_rms.iter_mut().zip(&s.mean).zip(&s.m2) {
                *inv = 1.0 / (*m2 * inv_n + *mean * *mean).sqrt().max(s.floor);
            }
        }
        for (x, inv) in frame.iter_mut().zip(&s.inv_rms) {
            *x *= *inv;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_start_transient_does_not_stay_in_the_statistics() {
        let mut n = RunningRms::new(1, 1e-12);
        n.restart_after(1000);
        // a huge transient in the first 1000 frames, then a unit-RMS signal
        let mut x: Vec<f64> = (0..1000)
            .map(|i| 1e4 * (-(i as f64) / 100.0).exp())
            .collect();
        x.extend((0..20_000).map(|i| 2f64.sqrt() * ((i as f64) * 0.37).sin()));
        n.process(&mut x);
        assert!((n.rms(0) - 1.0).abs() < 0.01, "rms {}", n.rms(0));
        let tail = &x[15_000..];
        let rms = (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt();
        assert!((rms - 1.0).abs() < 0.01, "output rms {rms}");
        // frozen frames leave the statistics alone
        let before = n.rms(0);
        n.freeze_for(100);
        let mut spike = vec![1e6; 100];
        n.process(&mut spike);
        assert_eq!(n.rms(0), before);
    }

    #[test]
    fn output_tends_to_unit_rms_whatever_the_scale() {
        for scale in [1e-3, 1.0, 250.0] {
            let mut n = RunningRms::new(1, 1e-12);
            let mut x: Vec<f64> = (0..20_000)
                .map(|i| scale * ((i as f64) * 0.37).sin())
                .collect();
            n.process(&mut x);
            let tail = &x[10_000..];
            let rms = (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt();
            assert!((rms - 1.0).abs() < 0.01, "scale {scale}: rms {rms}");
            assert!((n.rms(0) - scale / 2f64.sqrt()).abs() < 0.01 * scale);
        }
    }
}
