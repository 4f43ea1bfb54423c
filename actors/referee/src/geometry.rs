//! Screen geometry: targets on a circle, rotations and projections, all in workspace units (a.u.).

/// A 2-D point or vector (a.u.).
pub type Vec2 = [f64; 2];

/// The point at `angle_deg` on a circle of `radius` around the centre (0 deg = right, counter-clockwise).
pub fn on_circle(radius: f64, angle_deg: f64) -> Vec2 {
    let a = angle_deg.to_radians();
    [radius * a.cos(), radius * a.sin()]
}

/// Euclidean length.
pub fn norm(v: Vec2) -> f64 {
    v[0].hypot(v[1])
}

/// Distance between two points.
pub fn distance(a: Vec2, b: Vec2) -> f64 {
    norm([a[0] - b[0], a[1] - b[1]])
}

/// `v` rotated counter-clockwise by `angle_rad`.
pub fn rotate(v: Vec2, angle_rad: f64) -> Vec2 {
    let (s, c) = angle_rad.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Dot product.
pub fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Direction angle of `v` (rad).
pub fn angle(v: Vec2) -> f64 {
    v[1].atan2(v[0])
}

/// `p` clamped to the square [-bound, bound]^2.
pub fn clamp_square(p: Vec2, bound: f64) -> Vec2 {
    [p[0].clamp(-bound, bound), p[1].clamp(-bound, bound)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_points_and_rotations() {
        let p = on_circle(0.7, 90.0);
        assert!(p[0].abs() < 1e-12 && (p[1] - 0.7).abs() < 1e-12);
        let r = rotate([1.0, 0.0], std::f64::consts::FRAC_PI_2);
        assert!(r[0].abs() < 1e-12 && (r[1] - 1.0).abs() < 1e-12);
        assert!((distance([0.0, 0.0], [0.3, 0.4]) - 0.5).abs() < 1e-12);
        assert_eq!(clamp_square([1.5, -2.0], 1.0), [1.0, -1.0]);
        assert!((angle([0.0, -1.0]) + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
