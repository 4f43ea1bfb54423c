//! The workspace polygon (SPEC 6): where the end effector may be, in the table plane.

use serde::{Deserialize, Serialize};

use crate::Vec2;

/// A convex polygon, vertices counter-clockwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<Vec2>", into = "Vec<Vec2>")]
pub struct Polygon {
    vertices: Vec<Vec2>,
}

/// Why a list of points is no workspace.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolygonError {
    /// Fewer than 3 vertices.
    #[error("a workspace polygon needs at least 3 vertices, got {0}")]
    TooFew(usize),
    /// A coordinate is NaN or infinite.
    #[error("vertex {0} is not finite")]
    NotFinite(usize),
    /// Not convex and counter-clockwise.
    #[error(
        "the workspace polygon must be convex with its vertices counter-clockwise (turn at vertex {0})"
    )]
    NotConvex(usize),
}

fn cross(o: Vec2, a: Vec2, b: Vec2) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

impl Polygon {
    /// A polygon from counter-clockwise vertices of a convex shape.
    pub fn new(vertices: Vec<Vec2>) -> Result<Polygon, PolygonError> {
        let n = vertices.len();
        if n < 3 {
            return Err(PolygonError::TooFew(n));
        }
        if let Some(i) = vertices
            .iter()
            .position(|v| !v[0].is_finite() || !v[1].is_finite())
        {
            return Err(PolygonError::NotFinite(i));
        }
        for i in 0..n {
            if cross(vertices[i], vertices[(i + 1) % n], vertices[(i + 2) % n]) <= 0.0 {
                return Err(PolygonError::NotConvex((i + 1) % n));
            }
        }
        Ok(Polygon { vertices })
    }

    /// SPEC 6's workspace: (0.3,-0.31), (0.6,-0.31), (0.75,-0.15), (0.75,0.15), (0.6,0.31), (0.3,0.31).
    pub fn spec() -> Polygon {
        Polygon::new(vec![
            [0.3, -0.31],
            [0.6, -0.31],
            [0.75, -0.15],
            [0.75, 0.15],
            [0.6, 0.31],
            [0.3, 0.31],
        ])
        .expect("SPEC 6's polygon is convex")
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// `p` is inside or on the boundary (within `tol` m).
    pub fn contains(&self, p: Vec2, tol: f64) -> bool {
        let n = self.vertices.len();
        (0..n).all(|i| {
            let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            cross(a, b, p) / len >= -tol
        })
    }

    /// The smallest and largest corner coordinates (the bounding box).
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let v = &self.vertices;
        let fold =
            |f: fn(f64, f64) -> f64, i: usize, init: f64| v.iter().map(|p| p[i]).fold(init, f);
        (
            [fold(f64::min, 0, f64::MAX), fold(f64::min, 1, f64::MAX)],
            [fold(f64::max, 0, f64::MIN), fold(f64::max, 1, f64::MIN)],
        )
    }

    /// Distance from `p` to the nearest point of the boundary (m).
    pub fn edge_distance(&self, p: Vec2) -> f64 {
        let q = self.nearest_on_boundary(p);
        (p[0] - q[0]).hypot(p[1] - q[1])
    }

    /// The point of the polygon nearest to `p` (`p` itself when inside).
    pub fn clamp(&self, p: Vec2) -> Vec2 {
        if self.contains(p, 0.0) {
            return p;
        }
        self.nearest_on_boundary(p)
    }

    fn nearest_on_boundary(&self, p: Vec2) -> Vec2 {
        let n = self.vertices.len();
        let mut best = self.vertices[0];
        let mut best_d = f64::INFINITY;
        for i in 0..n {
            let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
            let ab = [b[0] - a[0], b[1] - a[1]];
            let t = (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1])
                / (ab[0] * ab[0] + ab[1] * ab[1]))
                .clamp(0.0, 1.0);
            let q = [a[0] + t * ab[0], a[1] + t * ab[1]];
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            if d < best_d {
                best_d = d;
                best = q;
            }
        }
        best
    }
}

impl TryFrom<Vec<Vec2>> for Polygon {
    type Error = PolygonError;
    fn try_from(v: Vec<Vec2>) -> Result<Self, Self::Error> {
        Polygon::new(v)
    }
}

impl From<Polygon> for Vec<Vec2> {
    fn from(p: Polygon) -> Self {
        p.vertices
    }
}

impl Default for Polygon {
    fn default() -> Self {
        Polygon::spec()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spec_polygon_holds_its_inside_and_clamps_the_outside_to_its_edges() {
        let w = Polygon::spec();
        assert!(w.contains([0.5, 0.0], 0.0));
        assert!(w.contains([0.3, 0.31], 1e-12));
        assert!(!w.contains([0.74, 0.3], 0.0)); // the cut corner
        assert!(!w.contains([0.2, 0.0], 0.0));
        assert_eq!(w.clamp([0.5, 0.1]), [0.5, 0.1]);
        assert_eq!(w.clamp([0.1, 0.0]), [0.3, 0.0]);
        assert_eq!(w.clamp([0.0, -1.0]), [0.3, -0.31]);
        let c = w.clamp([0.8, 0.3]);
        assert!(w.contains(c, 1e-12), "{c:?}");
        // on the diagonal edge from (0.75, 0.15) to (0.6, 0.31)
        assert!((cross([0.75, 0.15], [0.6, 0.31], c)).abs() < 1e-12, "{c:?}");
    }

    #[test]
    fn bad_polygons_are_refused_with_the_reason() {
        assert_eq!(
            Polygon::new(vec![[0.0, 0.0], [1.0, 0.0]]),
            Err(PolygonError::TooFew(2))
        );
        let cw = vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
        assert!(matches!(Polygon::new(cw), Err(PolygonError::NotConvex(_))));
        let nan = vec![[0.0, 0.0], [1.0, f64::NAN], [1.0, 1.0]];
        assert_eq!(Polygon::new(nan), Err(PolygonError::NotFinite(1)));
        let parsed: Result<Polygon, _> =
            toml::from_str::<toml::Value>("p = [[0.0, 0.0], [1.0, 0.0]]").unwrap()["p"]
                .clone()
                .try_into();
        assert!(parsed.is_err());
    }
}
