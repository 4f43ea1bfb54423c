//! Per-channel normalisation to unit RMS with running statistics (Welford), updated online.

/// Running mean and variance per channel (Welford), and the division by the running RMS.
#[derive(Debug, Clone)]
pub struct RunningRms {
    count: u64,
    mean: Vec<f64>,
    m2: Vec<f64>,
    floor: f64,
}

impl RunningRms {
    /// Statistics for `n_channels`; the RMS used for division is never below `floor`.
    pub fn new(n_channels: usize, floor: f64) -> RunningRms {
        RunningRms { count: 0, mean: vec![0.0; n_channels], m2: vec![0.0; n_channels], floor }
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
        (self.m2[c] / self.count as f64 + self.mean[c] * self.mean[c]).sqrt().max(self.floor)
    }

    /// Updates the statistics with each frame, then divides the frame by the updated RMS, in place.
    pub fn process(&mut self, frames: &mut [f64]) {
        let c = self.mean.len();
        for frame in frames.chunks_exact_mut(c) {
            self.count += 1;
            let n = self.count as f64;
            for ((x, mean), m2) in frame.iter_mut().zip(self.mean.iter_mut()).zip(self.m2.iter_mut()) {
                let delta = *x - *mean;
                *mean += delta / n;
                *m2 += delta * (*x - *mean);
                let rms = (*m2 / n + *mean * *mean).sqrt().max(self.floor);
                *x /= rms;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_tends_to_unit_rms_whatever_the_scale() {
        for scale in [1e-3, 1.0, 250.0] {
            let mut n = RunningRms::new(1, 1e-12);
            let mut x: Vec<f64> = (0..20_000).map(|i| scale * ((i as f64) * 0.37).sin()).collect();
            n.process(&mut x);
            let tail = &x[10_000..];
            let rms = (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt();
            assert!((rms - 1.0).abs() < 0.01, "scale {scale}: rms {rms}");
            assert!((n.rms(0) - scale / 2f64.sqrt()).abs() < 0.01 * scale);
        }
    }
}
