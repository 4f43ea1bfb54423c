//! The newest N resampled frames, from which each decoder window is cut.

/// A fixed-capacity ring of frame-major frames, written twice so the newest `capacity` frames are always
/// one contiguous slice.
#[derive(Debug, Clone)]
pub struct WindowRing {
    n_channels: usize,
    capacity: usize,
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

    /// Appends frames.
    pub fn push(&mut self, frames: &[f64]) {
        let c = self.n_channels;
        for frame in frames.chunks_exact(c) {
            let (a, b) = (self.pos * c, (self.pos + self.capacity) * c);
            self.data[a..a + c].copy_from_slice(frame);
            self.data[b..b + c].copy_from_slice(frame);
            self.pos = (self.pos + 1) % self.capacity;
            self.filled += 1;
        }
    }

    /// The newest `capacity` frames transposed to channel-major (`out[ch * capacity + t]`), or `None` until
    /// the ring is full.
    pub fn window_channel_major(&self) -> Option<Vec<f32>> {
        if self.filled < self.capacity as u64 {
            return None;
        }
        let (c, t) = (self.n_channels, self.capacity);
        let frames = &self.data[self.pos * c..(self.pos + t) * c];
        let mut out = vec![0f32; c * t];
        for (ti, frame) in frames.chunks_exact(c).enumerate() {
            for (ch, v) in frame.iter().enumerate() {
                out[ch * t + ti] = *v as f32;
            }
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
