//! Noise generators of the simulated participant: pink (1/f) noise and narrow-band rhythms.

/// Pink (1/f) noise from white noise (Paul Kellet's economy filter: three one-pole sections), unit-ish RMS.
#[derive(Debug, Clone, Default)]
pub struct Pink {
    b: [f64; 3],
}

impl Pink {
    /// Next pink sample from one white sample.
    pub fn next(&mut self, white: f64) -> f64 {
        self.b[0] = 0.99765 * self.b[0] + white * 0.0990460;
        self.b[1] = 0.96300 * self.b[1] + white * 0.2965164;
        self.b[2] = 0.57000 * self.b[2] + white * 1.0526913;
        (self.b[0] + self.b[1] + self.b[2] + white * 0.1848) * 0.25
    }
}

/// A stochastic oscillation: an AR(2) resonator at `freq_hz` with pole radius `r`, driven by white noise
/// and scaled to unit RMS.
#[derive(Debug, Clone)]
pub struct Resonator {
    a1: f64,
    a2: f64,
    gain: f64,
    y1: f64,
    y2: f64,
}

impl Resonator {
    /// A resonator at `freq_hz` for sampling rate `fs`, bandwidth about `(1 - r) * fs / pi` Hz.
    pub fn new(freq_hz: f64, r: f64, fs: f64) -> Resonator {
        let w = 2.0 * std::f64::consts::PI * freq_hz / fs;
        let (a1, a2) = (2.0 * r * w.cos(), -r * r);
        // stationary variance of y for unit white input
        let var = (1.0 + r * r)
            / ((1.0 - r * r) * ((1.0 + r * r).powi(2) - 4.0 * r * r * w.cos().powi(2)));
        Resonator {
            a1,
            a2,
            gain: 1.0 / var.sqrt(),
            y1: 0.0,
            y2: 0.0,
        }
    }

    /// Next sample from one white sample.
    pub fn next(&mut self, white: f64) -> f64 {
        let y = self.a1 * self.y1 + self.a2 * self.y2 + white;
        self.y2 = self.y1;
        self.y1 = y;
        y * self.gain
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn resonator_has_unit_rms_and_its_peak_at_the_frequency() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let fs = 1000.0;
        let mut r = Resonator::new(10.0, 0.99, fs);
        let x: Vec<f64> = (0..100_000)
            .map(|_| r.next(StandardNormal.sample(&mut rng)))
            .collect();
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        assert!((rms - 1.0).abs() < 0.1, "rms {rms}");
        let power = |f: f64| {
            let (mut re, mut im) = (0.0, 0.0);
            for (n, v) in x.iter().enumerate() {
                let p = 2.0 * std::f64::consts::PI * f * n as f64 / fs;
                re += v * p.cos();
                im += v * p.sin();
            }
            re * re + im * im
        };
        assert!(power(10.0) > 20.0 * power(30.0), "no peak at 10 Hz");
    }

    #[test]
    fn pink_noise_has_more_power_at_low_frequencies() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut p = Pink::default();
        let x: Vec<f64> = (0..50_000)
            .map(|_| p.next(StandardNormal.sample(&mut rng)))
            .collect();
        // compare variance of block means (low frequencies) to white noise's expectation
        let block = 100;
        let means: Vec<f64> = x
            .chunks(block)
            .map(|c| c.iter().sum::<f64>() / block as f64)
            .collect();
        let var_means = means.iter().map(|m| m * m).sum::<f64>() / means.len() as f64;
        let var = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
        assert!(
            var_means > 5.0 * var / block as f64,
            "not 1/f-like: {var_means} vs {}",
            var / block as f64
        );
    }
}
