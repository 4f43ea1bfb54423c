//! Where the cubes and crosses lie at the start of a trial (SPEC 6): the paired task's fixed layout, or
//! the sequence task's random one (crosses first, then cubes, each inside the workspace and apart from
//! the others).

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::workspace::Polygon;

/// SPEC 6's cube positions for the paired task (green, blue, yellow, red).
pub const PAIRED_CUBES: [Vec2; 4] = [
    [0.675, -0.179],
    [0.674, -0.058],
    [0.672, 0.075],
    [0.674, 0.207],
];
/// SPEC 6's cross positions for the paired task (yellow, orange, pink, blue).
pub const PAIRED_CROSSES: [Vec2; 4] = [
    [0.387, -0.174],
    [0.388, -0.052],
    [0.392, 0.087],
    [0.395, 0.210],
];
/// SPEC 6's end-effector reset position (m).
pub const HOME: [f64; 3] = [0.3, -0.021, 0.081];

/// A table layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    /// Cube centres, in SPEC 6's colour order (green, blue, yellow, red).
    pub cubes: Vec<Vec2>,
    /// Cross centres, in SPEC 6's colour order (yellow, orange, pink, blue).
    pub crosses: Vec<Vec2>,
}

impl Layout {
    /// The paired task's layout.
    pub fn paired() -> Layout {
        Layout {
            cubes: PAIRED_CUBES.to_vec(),
            crosses: PAIRED_CROSSES.to_vec(),
        }
    }

    /// A random layout of `n` crosses then `n` cubes inside `workspace`, at least `margin` (m) from its
    /// edge and `spacing` (m) from each other: a spot that fails is drawn again (SPEC 6: "moved to a
    /// valid spot if unreachable or within ~5 cm of another object").
    pub fn random(
        rng: &mut impl Rng,
        workspace: &Polygon,
        n: usize,
        margin: f64,
        spacing: f64,
    ) -> Layout {
        let (lo, hi) = workspace.bounds();
        let mut placed: Vec<Vec2> = Vec::with_capacity(2 * n);
        for _ in 0..2 * n {
            let p = loop {
                let p = [rng.gen_range(lo[0]..hi[0]), rng.gen_range(lo[1]..hi[1])];
                let inside = workspace.contains(p, 0.0) && workspace.edge_distance(p) >= margin;
                if inside
                    && placed
                        .iter()
                        .all(|q| (q[0] - p[0]).hypot(q[1] - p[1]) >= spacing)
                {
                    break p;
                }
            };
            placed.push(p);
        }
        let cubes = placed.split_off(n);
        Layout {
            cubes,
            crosses: placed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn random_layouts_keep_margin_and_spacing() {
        let ws = Polygon::spec();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for _ in 0..50 {
            let l = Layout::random(&mut rng, &ws, 4, 0.03, 0.07);
            assert_eq!((l.cubes.len(), l.crosses.len()), (4, 4));
            let all: Vec<Vec2> = l.cubes.iter().chain(&l.crosses).copied().collect();
            for (i, a) in all.iter().enumerate() {
                assert!(ws.contains(*a, 0.0) && ws.edge_distance(*a) >= 0.03);
                for b in &all[i + 1..] {
                    assert!((a[0] - b[0]).hypot(a[1] - b[1]) >= 0.07);
                }
            }
        }
    }
}
