//! When a pick or place starts (SPEC 6). Without a copilot (hover): the end effector stays within
//! 6 cm of its running average position for 4 s, and the action happens at that average. With the
//! vision copilot: the end effector comes within 2.54 cm of a detected candidate (a cube to pick; a free
//! cross or the held cube's origin to place), and the action happens at the candidate.

use std::collections::VecDeque;

/// The hover trigger's memory: the end effector's positions over the last `hover_s`.
#[derive(Debug, Clone)]
pub struct Hover {
    radius: f64,
    ticks: usize,
    history: VecDeque<[f64; 2]>,
}

impl Hover {
    /// A trigger for `radius` (m) over `hover_s` at `tick_s` per position.
    pub fn new(radius: f64, hover_s: f64, tick_s: f64) -> Hover {
        let ticks = (hover_s / tick_s).round().max(1.0) as usize;
        Hover {
            radius,
            ticks,
            history: VecDeque::with_capacity(ticks + 1),
        }
    }

    /// Forgets the history (after an action, or while the arm is busy).
    pub fn clear(&mut self) {
        self.history.clear();
    }

    /// Adds this tick's position; the average, if every position of the last `hover_s` lies within the
    /// radius of it.
    pub fn push(&mut self, p: [f64; 2]) -> Option<[f64; 2]> {
        self.history.push_back(p);
        while self.history.len() > self.ticks {
            self.history.pop_front();
        }
        if self.history.len() < self.ticks {
            return None;
        }
        let n = self.history.len() as f64;
        let mean = [
            self.history.iter().map(|q| q[0]).sum::<f64>() / n,
            self.history.iter().map(|q| q[1]).sum::<f64>() / n,
        ];
        let within = self
            .history
            .iter()
            .all(|q| (q[0] - mean[0]).hypot(q[1] - mean[1]) <= self.radius);
        within.then_some(mean)
    }
}

/// The vision copilot's choice: the nearest candidate within `radius` of `ee`.
pub fn nearest_within(ee: [f64; 2], candidates: &[[f64; 2]], radius: f64) -> Option<[f64; 2]> {
    candidates
        .iter()
        .map(|&c| (c, (c[0] - ee[0]).hypot(c[1] - ee[1])))
        .filter(|&(_, d)| d <= radius)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(c, _)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_fires_after_4_s_within_6_cm_and_not_before() {
        let mut h = Hover::new(0.06, 4.0, 0.05);
        // 79 ticks wandering within 5 cm: not yet
        for k in 0..79 {
            let a = k as f64 * 0.3;
            assert_eq!(h.push([0.5 + 0.05 * a.cos(), 0.05 * a.sin()]), None);
        }
        let m = h.push([0.5, 0.0]).expect("80 ticks = 4 s");
        assert!((m[0] - 0.5).abs() < 0.01 && m[1].abs() < 0.01);
        // one excursion of 10 cm breaks it for the next 4 s
        h.clear();
        for _ in 0..40 {
            h.push([0.5, 0.0]);
        }
        h.push([0.6, 0.0]);
        for _ in 0..39 {
            assert_eq!(h.push([0.5, 0.0]), None);
        }
    }

    #[test]
    fn the_copilot_takes_the_nearest_candidate_inside_its_radius() {
        let c = [[0.5, 0.0], [0.52, 0.0], [0.6, 0.0]];
        assert_eq!(nearest_within([0.515, 0.0], &c, 0.0254), Some([0.52, 0.0]));
        assert_eq!(nearest_within([0.56, 0.0], &c, 0.0254), None);
    }
}
