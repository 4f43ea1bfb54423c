//! The newest N resampled frames, from which each decoder window is cut.

/// A fixed-capacity ring of frames kept channel-major: each channel has its own ring, written twice (at
/// `pos` and `pos + capacity`) so its newest `capacity` values are always one contiguous slice, and a
/// window is a plain copy per channel.
#[derive(Debug, Clone)]
pub struct WindowRing {
    n_channels: usize,
    capacity: usize,
    /// `data[ch * 2 * capacity + i]`.
    data: Vec<f64>,
    pos: usize,
    filled: u64,
}

impl WindowRing {
    /// A ring holding `capacity` frames of `n_channels`.
    pub fn new(n_channels: usize, capacity: usize) -> WindowRing {
        WindowRing {
            n_channels,
            capacity,
            data: vec![0.0; 2 * capacity * n_channels],
            pos: 0,
            filled: 0,
        }
    }

    /// Frames pushed since creation or the last reset.
    pub fn filled(&self) -> u64 {
        self.filled
    }

    /// Forgets everything (after a gap).
    pub fn reset(&mut self) {
        self.filled = 0;
        self.pos = 0;
    }

    /// Appends frames (frame-major).
    pub fn push(&mut self, frames: &[f64]) {
        let (c, cap) = (self.n_channels, self.capacity);
        for frame in frames.chunks_exact(c) {
            for (ch, v) in frame.iter().enumerate() {
                let base = ch * 2 * cap;
                self.data[base + self.pos] = *v;
                self.data[base + self.pos + cap] = *v;
            }
            self.pos = (self.pos + 1) % cap;
            self.filled += 1;
        }
    }

    /// The newest `capacity` frames, channel-major (`out[ch * capacity + t]`), or `None` until the ring is
    /// full.
    pub fn window_channel_major(&self) -> Option<Vec<f32>> {
        if self.filled < self.capacity as u64 {
            return None;
        }
        let cap = self.capacity;
        let mut out = Vec::with_capacity(self.n_channels * cap);
        for ch in 0..self.n_channels {
            let start = ch * 2 * cap + self.pos;
            out.extend(self.data[start..start + cap].iter().map(|v| *v as f32));
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_newest_frames_in_order() {
        let mut r = WindowRing::new(2, 3);
        r.push(&[1.0, 10.0, 2.0, 20.0]);
        assert!(r.window_channel_major().is_none());
        r.push(&[3.0, 30.0, 4.0, 40.0, 5.0, 50.0]);
        assert_eq!(
            r.window_channel_major().unwrap(),
            vec![3.0, 4.0, 5.0, 30.0, 40.0, 50.0]
        );
    }
}
