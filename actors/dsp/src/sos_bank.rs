//! A cascade of biquads run over many channels at once, frame-major, in direct form II transposed
//! (the form `scipy.signal.sosfilt` uses), with its state carried across chunks.
//!
//! The inner loop runs over channels, which are independent, so it vectorises; each section runs over the
//! whole chunk before the next one so the chunk stays in cache.

use crate::design::Biquad;

/// Streaming multichannel SOS filter. State starts at zero (SPEC: filters start from zero state at a
/// stream's first sample).
#[derive(Debug, Clone)]
pub struct SosBank {
    sections: Vec<Biquad>,
    n_channels: usize,
    /// `z1[s * n_channels + c]`, `z2[...]`: the two delay values of section `s`, channel `c`.
    z1: Vec<f64>,
    z2: Vec<f64>,
}

impl SosBank {
    /// A bank of `sections` applied to each of `n_channels` channels.
    pub fn new(sections: Vec<Biquad>, n_channels: usize) -> SosBank {
        let n = sections.len() * n_channels;
        SosBank {
            sections,
            n_channels,
            z1: vec![0.0; n],
            z2: vec![0.0; n],
        }
    }

    /// Channels per frame.
    pub fn n_channels(&self) -> usize {
        self.n_channels
    }

    /// Resets the state to zero (after a gap).
    pub fn reset(&mut self) {
        self.z1.fill(0.0);
        self.z2.fill(0.0);
    }

    /// Filters `frames` in place: `frames.len()` must be a multiple of the channel count.
    pub fn process(&mut self, frames: &mut [f64]) {
        debug_assert_eq!(frames.len() % self.n_channels.max(1), 0);
        #[cfg(target_arch = "x86_64")]
        if crate::dispatch::has_avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time).
            unsafe {
                cascade_avx2(
                    &self.sections,
                    self.n_channels,
                    &mut self.z1,
                    &mut self.z2,
                    frames,
                )
            };
            return;
        }
        cascade(
            &self.sections,
            self.n_channels,
            &mut self.z1,
            &mut self.z2,
            frames,
        );
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn cascade_avx2(
    sections: &[Biquad],
    c: usize,
    z1: &mut [f64],
    z2: &mut [f64],
    frames: &mut [f64],
) {
    cascade(sections, c, z1, z2, frames)
}

/// Channels filtered together with their state held in registers across a whole chunk.
const BLOCK: usize = 16;

#[inline(always)]
fn cascade(sections: &[Biquad], c: usize, z1: &mut [f64], z2: &mut [f64], frames: &mut [f64]) {
    let blocks = c / BLOCK;
    for (s, q) in sections.iter().enumerate() {
        let z1 = &mut z1[s * c..(s + 1) * c];
        let z2 = &mut z2[s * c..(s + 1) * c];
        let [b0, b1, b2] = q.b;
        let [a1, a2] = q.a;
        // Blocks of channels: the delay values stay in registers while the block runs over every frame,
        // and the BLOCK independent recursions hide each other's latency.
        for blk in 0..blocks {
            let at = blk * BLOCK;
            let mut s1 = [0.0f64; BLOCK];
            let mut s2 = [0.0f64; BLOCK];
            s1.copy_from_slice(&z1[at..at + BLOCK]);
            s2.copy_from_slice(&z2[at..at + BLOCK]);
            for frame in frames.chunks_exact_mut(c) {
                let x: &mut [f64; BLOCK] = (&mut frame[at..at + BLOCK])
                    .try_into()
                    .expect("block inside the frame");
                for k in 0..BLOCK {
                    let input = x[k];
                    let y = b0 * input + s1[k];
                    s1[k] = b1 * input - a1 * y + s2[k];
                    s2[k] = b2 * input - a2 * y;
                    x[k] = y;
                }
            }
            z1[at..at + BLOCK].copy_from_slice(&s1);
            z2[at..at + BLOCK].copy_from_slice(&s2);
        }
        // the remaining channels, one state array in memory
        let rest = blocks * BLOCK;
        for frame in frames.chunks_exact_mut(c) {
            for ((x, z1), z2) in frame[rest..]
                .iter_mut()
                .zip(z1[rest..].iter_mut())
                .zip(z2[rest..].iter_mut())
            {
                let input = *x;
                let y = b0 * input + *z1;
                *z1 = b1 * input - a1 * y + *z2;
                *z2 = b2 * input - a2 * y;
                *x = y;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_pole_like() -> Vec<Biquad> {
        vec![
            Biquad {
                b: [0.2, 0.3, 0.1],
                a: [-0.5, 0.1],
            },
            Biquad {
                b: [1.0, -1.0, 0.25],
                a: [0.3, 0.2],
            },
        ]
    }

    /// Direct evaluation of the difference equation, one channel, no state tricks.
    fn reference(sections: &[Biquad], x: &[f64]) -> Vec<f64> {
        let mut signal = x.to_vec();
        for q in sections {
            let mut y = vec![0.0; signal.len()];
            for n in 0..signal.len() {
                let xm = |k: usize| if n >= k { signal[n - k] } else { 0.0 };
                let ym = |k: usize, y: &Vec<f64>| if n >= k { y[n - k] } else { 0.0 };
                y[n] = q.b[0] * xm(0) + q.b[1] * xm(1) + q.b[2] * xm(2)
                    - q.a[0] * ym(1, &y)
                    - q.a[1] * ym(2, &y);
            }
            signal = y;
        }
        signal
    }

    #[test]
    fn matches_the_difference_equation_and_chunking_does_not_matter() {
        let channels = 19; // one register block and a remainder
        let n = 200;
        let x: Vec<f64> = (0..n * channels)
            .map(|i| ((i * 7919) % 101) as f64 - 50.0)
            .collect();
        let mut whole = x.clone();
        SosBank::new(one_pole_like(), channels).process(&mut whole);

        let mut chunked = x.clone();
        let mut bank = SosBank::new(one_pole_like(), channels);
        for part in chunked.chunks_mut(channels * 17) {
            bank.process(part);
        }
        assert_eq!(whole, chunked, "chunk boundaries changed the output");

        for ch in 0..channels {
            let column: Vec<f64> = (0..n).map(|t| x[t * channels + ch]).collect();
            let expected = reference(&one_pole_like(), &column);
            for t in 0..n {
                assert!(
                    (whole[t * channels + ch] - expected[t]).abs() < 1e-9,
                    "ch {ch} t {t}"
                );
            }
        }
    }
}
