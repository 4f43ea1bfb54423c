//! The overhead camera's geometry: a pinhole over the table (SPEC 9's 1280 x 800), looking down with
//! the robot's +x toward the top of the image and +y toward its left. A lab's rig is never exactly
//! where it was planned: [`CameraModel::jittered`] moves and tilts it a little, which is what the
//! calibration from the marked table points is for.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::scene::TABLE_Z;

/// Image width (px).
pub const WIDTH: i32 = 1280;
/// Image height (px).
pub const HEIGHT: i32 = 800;

/// A pinhole camera: focal length and principal point (px), position (m, base frame) and the
/// rotation from the base frame to the camera frame (rows: the camera's x right, y down, z forward).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    /// Focal length (px).
    pub focal: f64,
    /// Principal point (px).
    pub centre: [f64; 2],
    /// Optical centre (m, base frame).
    pub position: [f64; 3],
    /// Base-to-camera rotation, row-major.
    pub rotation: [[f64; 3]; 3],
}

impl CameraModel {
    /// The planned rig: 1.4 m above the table over the workspace's middle, straight down.
    pub fn nominal() -> CameraModel {
        CameraModel {
            focal: 1800.0,
            centre: [WIDTH as f64 / 2.0, HEIGHT as f64 / 2.0],
            position: [0.525, 0.0, TABLE_Z + 1.4],
            rotation: [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]],
        }
    }

    /// The rig as mounted: moved by up to `shift` (m) along each axis and tilted by up to `tilt` (rad)
    /// about each axis.
    pub fn jittered(rng: &mut impl Rng, shift: f64, tilt: f64) -> CameraModel {
        let mut cam = CameraModel::nominal();
        for p in &mut cam.position {
            *p += rng.gen_range(-shift..=shift);
        }
        let [a, b, c] = [0; 3].map(|_| rng.gen_range(-tilt..=tilt));
        cam.rotation = mul(&mul(&rot_x(a), &rot_y(b)), &mul(&rot_z(c), &cam.rotation));
        cam
    }

    /// Where a point (m, base frame) falls in the image (px), or `None` behind the camera.
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        let d = [
            p[0] - self.position[0],
            p[1] - self.position[1],
            p[2] - self.position[2],
        ];
        let r = &self.rotation;
        let c = [0, 1, 2].map(|i| r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2]);
        (c[2] > 1e-6).then(|| {
            [
                self.centre[0] + self.focal * c[0] / c[2],
                self.centre[1] + self.focal * c[1] / c[2],
            ]
        })
    }

    /// Where a table point (m) falls in the image (px).
    pub fn project_table(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        self.project([p[0], p[1], TABLE_Z])
    }
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn rot_x(a: f64) -> M3 {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

fn rot_y(a: f64) -> M3 {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn rot_z(a: f64) -> M3 {
    let (s, c) = a.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_rig_sees_the_workspace_with_x_up_and_y_left() {
        let cam = CameraModel::nominal();
        let mid = cam.project_table([0.525, 0.0]).unwrap();
        assert!((mid[0] - 640.0).abs() < 1e-9 && (mid[1] - 400.0).abs() < 1e-9);
        let far = cam.project_table([0.75, 0.0]).unwrap();
        let left = cam.project_table([0.525, 0.31]).unwrap();
        assert!(far[1] < mid[1], "+x is up");
        assert!(left[0] < mid[0], "+y is left");
        // 1800 px focal length at 1.4 m: 12.9 px per cm.
        assert!((mid[1] - far[1] - 0.225 * 1800.0 / 1.4).abs() < 1e-9);
        for p in [[0.25, -0.4], [0.8, 0.4]] {
            let q = cam.project_table(p).unwrap();
            assert!(q[0] > 0.0 && q[0] < WIDTH as f64 && q[1] > 0.0 && q[1] < HEIGHT as f64);
        }
    }
}
