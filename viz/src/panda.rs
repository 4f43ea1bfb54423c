//! The Franka Panda's kinematics, pure: forward kinematics from Franka's published (Craig's modified) DH
//! parameters and a damped-least-squares inverse kinematics that puts the fingertip (TCP) on a point
//! with the gripper pointing straight down (the yaw about the vertical is left free). Metres and
//! radians, in the robot's base frame (z up), which is also `aibmi_arm`'s frame: its table heights
//! (-0.045 to 0.081 m) are reachable with the gripper down over the whole workspace polygon, so no
//! offset between the two is needed.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

/// Lower joint limits (rad).
pub const Q_MIN: [f64; 7] = [
    -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
];
/// Upper joint limits (rad).
pub const Q_MAX: [f64; 7] = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];
/// Franka's "ready" pose: the default seed and the posture the redundancy is pulled towards.
pub const READY: [f64; 7] = [
    0.0,
    -FRAC_PI_4,
    0.0,
    -3.0 * FRAC_PI_4,
    0.0,
    FRAC_PI_2,
    FRAC_PI_4,
];
/// Flange to fingertip (TCP) of the Franka Hand (m).
pub const HAND_LENGTH: f64 = 0.1034;

/// Per joint (Craig's convention, joint i's row): a_{i-1}, d_i, alpha_{i-1}; then the flange.
const A: [f64; 8] = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088, 0.0];
const D: [f64; 8] = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0, 0.107];
const ALPHA: [f64; 8] = [
    0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, 0.0,
];

/// A homogeneous transform, row major.
type Mat4 = [[f64; 4]; 4];
type Vec3 = [f64; 3];

const DOWN: Vec3 = [0.0, 0.0, -1.0];
const MAX_ITERATIONS: usize = 200;
/// Converged when the TCP is this close to the target (m) ...
const POS_TOL: f64 = 1e-5;
/// ... and its z axis this close to straight down (rad).
const ANGLE_TOL: f64 = 1e-4;
/// Damping of the least squares (m or rad).
const DAMPING: f64 = 0.02;
/// Largest error corrected in one step (m, rad): keeps far seeds stable.
const MAX_STEP: f64 = 0.1;
/// Gain of the pull towards [`READY`] in the task's null space ...
const POSTURE_GAIN: f64 = 0.05;
/// ... faded out below this task error (m or rad): the damped projector is not exact, so a full pull
/// would leave a residual.
const POSTURE_FADE: f64 = 0.01;

/// `RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`.
fn dh(a: f64, alpha: f64, d: f64, theta: f64) -> Mat4 {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    [
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -sa * d],
        [st * sa, ct * sa, ca, ca * d],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn mul(x: &Mat4, y: &Mat4) -> Mat4 {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..4).map(|k| x[i][k] * y[k][j]).sum();
        }
    }
    m
}

fn origin(m: &Mat4) -> Vec3 {
    [m[0][3], m[1][3], m[2][3]]
}

fn z_axis(m: &Mat4) -> Vec3 {
    [m[0][2], m[1][2], m[2][2]]
}

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Base-frame transforms of frames 1 to 7, the flange and the TCP.
fn frames(q: &[f64; 7]) -> [Mat4; 9] {
    let mut out = [[[0.0; 4]; 4]; 9];
    let mut t = dh(0.0, 0.0, 0.0, 0.0);
    for i in 0..8 {
        let theta = if i < 7 { q[i] } else { 0.0 };
        t = mul(&t, &dh(A[i], ALPHA[i], D[i], theta));
        out[i] = t;
    }
    out[8] = mul(&t, &dh(0.0, 0.0, HAND_LENGTH, -FRAC_PI_4));
    out
}

/// Positions (m, base frame) along the chain at joint angles `q`: `[0]` the base, `[1]` the shoulder
/// (the origin of frames 1 and 2, which always coincide), `[2..=6]` the origins of frames 3 to 7,
/// `[7]` the flange and `[8]` the fingertip (TCP) of the Franka Hand.
pub fn forward(q: &[f64; 7]) -> [[f64; 3]; 9] {
    let f = frames(q);
    let mut p = [[0.0; 3]; 9];
    p[1] = origin(&f[0]);
    for (k, m) in f[2..].iter().enumerate() {
        p[k + 2] = origin(m);
    }
    p
}

/// The TCP's z axis (the direction the gripper points) at joint angles `q`.
pub fn tcp_axis(q: &[f64; 7]) -> [f64; 3] {
    z_axis(&frames(q)[8])
}

/// Joint angles within the limits that put the TCP on `target` (m, base frame) with the gripper
/// pointing straight down, starting from `seed` (warm start: the previous solution); retried from
/// [`READY`] if that fails. `None` if neither converges (out of reach).
pub fn solve(target: [f64; 3], seed: &[f64; 7]) -> Option<[f64; 7]> {
    descend(target, seed).or_else(|| (seed != &READY).then(|| descend(target, &READY)).flatten())
}

/// Task error: TCP position (3) and the rotation taking the TCP's z axis onto [`DOWN`] (3).
fn task_error(f: &[Mat4; 9], target: Vec3) -> [f64; 6] {
    let p = origin(&f[8]);
    let w = cross(z_axis(&f[8]), DOWN);
    [
        target[0] - p[0],
        target[1] - p[1],
        target[2] - p[2],
        w[0],
        w[1],
        w[2],
    ]
}

/// Geometric Jacobian of the TCP (rows: linear, angular) with the angular rows projected off the
/// TCP's z axis (the free yaw).
fn jacobian(f: &[Mat4; 9]) -> [[f64; 7]; 6] {
    let tcp = origin(&f[8]);
    let zt = z_axis(&f[8]);
    let mut j = [[0.0; 7]; 6];
    for i in 0..7 {
        let (z, o) = (z_axis(&f[i]), origin(&f[i]));
        let v = cross(z, [tcp[0] - o[0], tcp[1] - o[1], tcp[2] - o[2]]);
        let along = z[0] * zt[0] + z[1] * zt[1] + z[2] * zt[2];
        for r in 0..3 {
            j[r][i] = v[r];
            j[r + 3][i] = z[r] - along * zt[r];
        }
    }
    j
}

/// Inverse of a symmetric positive definite 6x6 matrix (Gauss-Jordan; damping keeps it regular).
fn inverse6(mut a: [[f64; 6]; 6]) -> [[f64; 6]; 6] {
    let mut inv = [[0.0; 6]; 6];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for c in 0..6 {
        let p = a[c][c];
        for k in 0..6 {
            a[c][k] /= p;
            inv[c][k] /= p;
        }
        for r in (0..6).filter(|&r| r != c) {
            let f = a[r][c];
            for k in 0..6 {
                a[r][k] -= f * a[c][k];
                inv[r][k] -= f * inv[c][k];
            }
        }
    }
    inv
}

fn descend(target: Vec3, seed: &[f64; 7]) -> Option<[f64; 7]> {
    let mut q = *seed;
    for (v, (lo, hi)) in q.iter_mut().zip(Q_MIN.iter().zip(Q_MAX)) {
        *v = v.clamp(*lo, hi);
    }
    for _ in 0..MAX_ITERATIONS {
        let f = frames(&q);
        let mut e = task_error(&f, target);
        let z = z_axis(&f[8]);
        let angle = norm(&e[3..]).atan2(z[0] * DOWN[0] + z[1] * DOWN[1] + z[2] * DOWN[2]);
        if norm(&e[..3]) < POS_TOL && angle < ANGLE_TOL {
            return Some(q);
        }
        for part in e.chunks_mut(3) {
            let n = norm(part);
            if n > MAX_STEP {
                part.iter_mut().for_each(|x| *x *= MAX_STEP / n);
            }
        }
        let j = jacobian(&f);
        // A = J J^T + damping^2 I; dq = J^T A^-1 e + (I - J^T A^-1 J) k (READY - q).
        let mut a = [[0.0; 6]; 6];
        for r in 0..6 {
            for c in 0..6 {
                a[r][c] = (0..7).map(|k| j[r][k] * j[c][k]).sum();
            }
            a[r][r] += DAMPING * DAMPING;
        }
        let inv = inverse6(a);
        let gain = POSTURE_GAIN * (norm(&e) / POSTURE_FADE).min(1.0);
        let posture: [f64; 7] = std::array::from_fn(|k| gain * (READY[k] - q[k]));
        // The task's residual after the posture move: e - J posture.
        let residual: [f64; 6] =
            std::array::from_fn(|r| e[r] - (0..7).map(|k| j[r][k] * posture[k]).sum::<f64>());
        let y: [f64; 6] = std::array::from_fn(|r| (0..6).map(|c| inv[r][c] * residual[c]).sum());
        for k in 0..7 {
            let dq = posture[k] + (0..6).map(|r| j[r][k] * y[r]).sum::<f64>();
            q[k] = (q[k] + dq).clamp(Q_MIN[k], Q_MAX[k]);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_near(got: [f64; 3], want: [f64; 3], tol: f64) {
        let d = norm(&[got[0] - want[0], got[1] - want[1], got[2] - want[2]]);
        assert!(d < tol, "{got:?} vs {want:?} ({d} m)");
    }

    /// The ready pose in the x-z plane, by hand: the upper arm leans back 45 deg (q2), the forearm is
    /// horizontal (q2 - q4 = pi/2), the wrist turns the hand down (q6).
    #[test]
    fn ready_pose_matches_a_planar_derivation() {
        let s = FRAC_PI_4.sin();
        let shoulder = [0.0, 0.0, 0.333];
        let f3 = [-0.316 * s, 0.0, 0.333 + 0.316 * s];
        let f4 = [f3[0] + 0.0825 * s, 0.0, f3[2] + 0.0825 * s];
        let f5 = [f4[0] + 0.384, 0.0, f4[2] + 0.0825];
        let f7 = [f5[0] + 0.088, 0.0, f5[2]];
        let flange = [f7[0], 0.0, f7[2] - 0.107];
        let tcp = [f7[0], 0.0, flange[2] - HAND_LENGTH];
        let want = [[0.0; 3], shoulder, f3, f4, f5, f5, f7, flange, tcp];
        let got = forward(&READY);
        for (g, w) in got.iter().zip(want) {
            assert_near(*g, w, 1e-9);
        }
        // Franka's documented ready pose: flange at (0.307, 0, 0.590), TCP 0.1034 m lower.
        assert_near(got[7], [0.30689, 0.0, 0.59028], 1e-4);
        assert_near(got[8], [0.30689, 0.0, 0.48688], 1e-4);
        assert_near(tcp_axis(&READY), DOWN, 1e-12);
        // All zeros: the arm upright, the flange 0.088 m forward of the base's axis at 0.926 m.
        assert_near(forward(&[0.0; 7])[7], [0.088, 0.0, 0.926], 1e-12);
    }

    #[test]
    fn the_first_joint_turns_the_arm_about_the_vertical() {
        let mut q = READY;
        q[0] = 0.5;
        let (c, s) = (0.5f64.cos(), 0.5f64.sin());
        for (g, r) in forward(&q).iter().zip(forward(&READY)) {
            assert_near(*g, [c * r[0] - s * r[1], s * r[0] + c * r[1], r[2]], 1e-12);
        }
    }

    #[test]
    fn the_jacobian_matches_finite_differences() {
        let q = [0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.4];
        let j = jacobian(&frames(&q));
        let h = 1e-7;
        for k in 0..7 {
            let mut qh = q;
            qh[k] += h;
            let (a, b) = (forward(&qh)[8], forward(&q)[8]);
            for r in 0..3 {
                let fd = (a[r] - b[r]) / h;
                assert!(
                    (fd - j[r][k]).abs() < 1e-5,
                    "joint {k} row {r}: {fd} vs {}",
                    j[r][k]
                );
            }
        }
    }

    /// Points of SPEC 6's workspace polygon on a grid, at heights -0.045 to 0.081 m (table frame).
    fn workspace_grid() -> Vec<[f64; 3]> {
        let ws = aibmi_table::Polygon::spec();
        let inside = |p: [f64; 2]| ws.contains(p, 1e-9);
        let mut grid = Vec::new();
        for z in [-0.045, 0.0, 0.04, 0.081] {
            for i in 0..=9 {
                // a snake, so that each point is near the previous one (warm starts)
                let ys: Vec<f64> = (0..=10).map(|k| -0.31 + 0.062 * k as f64).collect();
                let ys: Vec<f64> = if i % 2 == 0 {
                    ys
                } else {
                    ys.into_iter().rev().collect()
                };
                for y in ys {
                    let p = [0.3 + 0.05 * i as f64, y];
                    if inside(p) {
                        grid.push([p[0], p[1], z]);
                    }
                }
            }
        }
        grid
    }

    fn check(target: [f64; 3], q: &[f64; 7]) -> f64 {
        for k in 0..7 {
            assert!(
                Q_MIN[k] <= q[k] && q[k] <= Q_MAX[k],
                "joint {k} out of limits: {q:?}"
            );
        }
        let axis = tcp_axis(q);
        assert!(
            axis[2] < -(1.0 - 1e-6),
            "gripper not down at {target:?}: {axis:?}"
        );
        let p = forward(q)[8];
        norm(&[p[0] - target[0], p[1] - target[1], p[2] - target[2]])
    }

    #[test]
    fn inverse_kinematics_round_trips_over_the_workspace() {
        let grid = workspace_grid();
        assert!(grid.len() > 300, "{}", grid.len());
        let mut worst: f64 = 0.0;
        let start = std::time::Instant::now();
        for &p in &grid {
            let q = solve(p, &READY).unwrap_or_else(|| panic!("no solution for {p:?} from READY"));
            worst = worst.max(check(p, &q));
        }
        let cold = start.elapsed().as_secs_f64() / grid.len() as f64;
        let (mut seed, mut jump, mut previous) = (READY, 0.0f64, [f64::INFINITY; 3]);
        let start = std::time::Instant::now();
        for &p in &grid {
            let q = solve(p, &seed).unwrap_or_else(|| panic!("no warm solution for {p:?}"));
            worst = worst.max(check(p, &q));
            if norm(&[p[0] - previous[0], p[1] - previous[1], p[2] - previous[2]]) < 0.07 {
                jump = jump.max((0..7).map(|k| (q[k] - seed[k]).abs()).fold(0.0, f64::max));
            }
            (seed, previous) = (q, p);
        }
        let warm = start.elapsed().as_secs_f64() / grid.len() as f64;
        eprintln!(
            "{} points: worst error {worst:.2e} m, {:.1} us cold, {:.1} us warm per solve, \
             largest joint step {jump:.3} rad",
            grid.len(),
            cold * 1e6,
            warm * 1e6
        );
        assert!(worst < 1e-4, "{worst}");
        // warm starts follow the arm: no flips between neighbouring points (<= 6.2 cm apart)
        assert!(jump < 0.5, "{jump} rad");
        assert!(warm < 1e-3, "{warm} s per warm solve");
    }

    #[test]
    fn out_of_reach_has_no_solution() {
        assert_eq!(solve([1.2, 0.0, 0.3], &READY), None);
        assert_eq!(solve([0.0, 0.0, 1.5], &READY), None);
    }
}
