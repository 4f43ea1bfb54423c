//! The candidate goals a copilot scores: one action per candidate, in a documented order.
//!
//! For center-out 8 the candidates are the 8 radial targets and the centre, sorted by (x, y) as the
//! authors' environment sorts them (SPEC 8): at radius r, with s = r / sqrt(2),
//! `(-r,0), (-s,-s), (-s,s), (0,-r), (0,0), (0,r), (s,-s), (s,s), (r,0)`. Action `i` of a policy is the
//! charge of candidate `i`. Any other goal set (e.g. from computer vision) is a list of points.

/// A point on the screen (a.u.).
pub type Vec2 = [f64; 2];

/// Number of candidates of center-out 8 (8 radial targets and the centre).
pub const CENTER_OUT_CANDIDATES: usize = 9;

/// The 9 center-out candidates at `radius`, sorted by (x, y).
pub fn center_out(radius: f64) -> Vec<Vec2> {
    let mut goals: Vec<Vec2> = (0..8)
        .map(|k| {
            let a = (45.0 * k as f64).to_radians();
            // exact zeros on the axes, so that the sort is by the intended coordinates
            [snap(radius * a.cos()), snap(radius * a.sin())]
        })
        .chain(std::iter::once([0.0, 0.0]))
        .collect();
    goals.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    goals
}

fn snap(v: f64) -> f64 {
    if v.abs() < 1e-12 { 0.0 } else { v }
}

/// Index of the candidate nearest to `point` (`None` for an empty list).
pub fn nearest(goals: &[Vec2], point: Vec2) -> Option<usize> {
    (0..goals.len()).min_by(|&a, &b| {
        let d = |g: Vec2| (g[0] - point[0]).powi(2) + (g[1] - point[1]).powi(2);
        d(goals[a]).total_cmp(&d(goals[b]))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_order_is_the_authors() {
        let g = center_out(0.8);
        let s = 0.8 / 2f64.sqrt();
        let expected = [
            [-0.8, 0.0],
            [-s, -s],
            [-s, s],
            [0.0, -0.8],
            [0.0, 0.0],
            [0.0, 0.8],
            [s, -s],
            [s, s],
            [0.8, 0.0],
        ];
        for (a, b) in g.iter().zip(expected) {
            assert!(
                (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12,
                "{a:?} vs {b:?}"
            );
        }
        assert_eq!(nearest(&g, [0.5, 0.45]), Some(7));
        assert_eq!(nearest(&g, [0.01, -0.02]), Some(4));
    }
}
