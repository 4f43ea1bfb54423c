//! Lagged first and second moments of zero-padded windows: what the first batch norm's exact statistics
//! need (see [`super::model`]). Computed once per window, summed per batch.

/// Sums over channels and time of a window's padded samples at each lag (`sum`, K1 values) and of their
/// products at each pair of lags (`gram`, K1 x K1, row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct WindowMoments {
    /// Sum over (c, t) of p[c, t + tau].
    pub sum: Vec<f64>,
    /// Sum over (c, t) of p[c, t + tau] p[c, t + tau'].
    pub gram: Vec<f64>,
}

/// Batch averages: mean[tau] and gram[tau, tau'] over (window, channel, time).
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    /// K1 values.
    pub mean: Vec<f64>,
    /// K1 x K1, row-major.
    pub gram: Vec<f64>,
}

/// The moments of one channel-major window (`channels` x `samples`) for a "same" convolution of odd
/// length `kernel`.
pub fn window_moments(
    window: &[f32],
    channels: usize,
    samples: usize,
    kernel: usize,
) -> WindowMoments {
    let pad = kernel / 2;
    let len = samples + 2 * pad;
    let mut padded = vec![0f64; len];
    let mut lagged = vec![0f64; kernel * len];
    let mut sum_p = vec![0f64; len];
    for c in 0..channels {
        for (dst, src) in padded[pad..pad + samples]
            .iter_mut()
            .zip(&window[c * samples..(c + 1) * samples])
        {
            *dst = f64::from(*src);
        }
        for (s, p) in sum_p.iter_mut().zip(&padded) {
            *s += p;
        }
        for d in 0..kernel {
            let row = &mut lagged[d * len..(d + 1) * len];
            for u in 0..len - d {
                row[u] += padded[u] * padded[u + d];
            }
        }
    }
    // prefix sums turn window sums into differences
    let prefix = |v: &[f64]| {
        let mut out = vec![0f64; v.len() + 1];
        for (i, x) in v.iter().enumerate() {
            out[i + 1] = out[i] + x;
        }
        out
    };
    let ps = prefix(&sum_p);
    let sum: Vec<f64> = (0..kernel).map(|tau| ps[tau + samples] - ps[tau]).collect();
    let mut gram = vec![0f64; kernel * kernel];
    for d in 0..kernel {
        let pd = prefix(&lagged[d * len..(d + 1) * len]);
        for tau in 0..kernel - d {
            let v = pd[tau + samples] - pd[tau];
            gram[tau * kernel + tau + d] = v;
            gram[(tau + d) * kernel + tau] = v;
        }
    }
    WindowMoments { sum, gram }
}

/// Averages the moments of the windows `members` of `all` over (window, channel, time).
pub fn batch_moments(
    all: &[WindowMoments],
    members: &[usize],
    channels: usize,
    samples: usize,
) -> Moments {
    let k = all[members[0]].sum.len();
    let mut mean = vec![0f64; k];
    let mut gram = vec![0f64; k * k];
    for &i in members {
        for (m, s) in mean.iter_mut().zip(&all[i].sum) {
            *m += s;
        }
        for (g, s) in gram.iter_mut().zip(&all[i].gram) {
            *g += s;
        }
    }
    let n = (members.len() * channels * samples) as f64;
    mean.iter_mut().for_each(|v| *v /= n);
    gram.iter_mut().for_each(|v| *v /= n);
    Moments { mean, gram }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_match_a_direct_sum() {
        let (c, t, k) = (3, 20, 5);
        let w: Vec<f32> = (0..c * t)
            .map(|i| ((i * 37 % 11) as f32 - 5.0) / 3.0)
            .collect();
        let m = window_moments(&w, c, t, k);
        let pad = k / 2;
        let at = |ch: usize, i: isize| -> f64 {
            if i < 0 || i >= t as isize {
                0.0
            } else {
                f64::from(w[ch * t + i as usize])
            }
        };
        for a in 0..k {
            let direct: f64 = (0..c)
                .flat_map(|ch| (0..t).map(move |tt| (ch, tt)))
                .map(|(ch, tt)| at(ch, (tt + a) as isize - pad as isize))
                .sum();
            assert!((m.sum[a] - direct).abs() < 1e-9);
            for b in 0..k {
                let direct: f64 = (0..c)
                    .flat_map(|ch| (0..t).map(move |tt| (ch, tt)))
                    .map(|(ch, tt)| {
                        at(ch, (tt + a) as isize - pad as isize)
                            * at(ch, (tt + b) as isize - pad as isize)
                    })
                    .sum();
                assert!((m.gram[a * k + b] - direct).abs() < 1e-9, "{a} {b}");
            }
        }
    }
}
