//! The table as it really is (the simulation's truth): where each cube and cross lies, and where the
//! arm is. The camera renders it; the detector's benchmark scores against it.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::palette::{CROSS_COLOURS, CUBE_COLOURS, Class, Colour};
use aibmi_table::Polygon;
use aibmi_table::layout::{HOME, Layout};

/// Height of the table top in the robot base frame (m): a cube held at the driver's grasp height
/// (-0.045 m) has its centre there.
pub const TABLE_Z: f64 = -0.06;
/// Edge of a cube (m, SPEC 6).
pub const CUBE_SIZE: f64 = 0.029;
/// Span of a cross (m, SPEC 6).
pub const CROSS_SIZE: f64 = 0.054;
/// Width of a cross's bars (m).
pub const CROSS_BAR: f64 = 0.014;

/// One object on (or above) the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Object {
    /// Cube or cross.
    pub class: Class,
    /// Its colour.
    pub colour: Colour,
    /// Centre on the table plane (m, base frame).
    pub position: [f64; 2],
    /// Rotation about the vertical (rad).
    pub yaw: f64,
    /// Height of its bottom above the table (m): 0 when it lies there, more when carried.
    pub lift: f64,
}

/// The arm as the camera sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmPose {
    /// End-effector position (m, base frame).
    pub ee: [f64; 3],
    /// The gripper is closed.
    pub gripper_closed: bool,
}

/// Everything on the table.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Scene {
    /// Cubes and crosses.
    pub objects: Vec<Object>,
    /// The arm, if it is in view.
    pub arm: Option<ArmPose>,
}

impl Scene {
    /// A layout's objects, lying flat at no rotation, and no arm.
    pub fn from_layout(layout: &Layout) -> Scene {
        let crosses = CROSS_COLOURS
            .iter()
            .zip(&layout.crosses)
            .map(|(&c, &p)| (Class::Cross, c, p));
        let cubes = CUBE_COLOURS
            .iter()
            .zip(&layout.cubes)
            .map(|(&c, &p)| (Class::Cube, c, p));
        Scene {
            objects: crosses
                .chain(cubes)
                .map(|(class, colour, position)| Object {
                    class,
                    colour,
                    position,
                    yaw: 0.0,
                    lift: 0.0,
                })
                .collect(),
            arm: None,
        }
    }

    /// The paired task's layout (SPEC 6), the arm at its reset position.
    pub fn paired() -> Scene {
        let mut scene = Scene::from_layout(&Layout::paired());
        scene.arm = Some(ArmPose {
            ee: HOME,
            gripper_closed: false,
        });
        scene
    }

    /// A random layout (SPEC 6's sequence task, [`Layout::random`]) with the objects at random
    /// rotations.
    pub fn random(rng: &mut impl Rng, workspace: &Polygon, margin: f64, spacing: f64) -> Scene {
        let mut scene = Scene::from_layout(&Layout::random(rng, workspace, 4, margin, spacing));
        for o in &mut scene.objects {
            o.yaw = rng.gen_range(0.0..std::f64::consts::FRAC_PI_2);
        }
        scene
    }
}

/// Distance between two points (m).
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paired_layout_is_spec_6() {
        let s = Scene::paired();
        let green = s
            .objects
            .iter()
            .find(|o| o.class == Class::Cube && o.colour == Colour::Green);
        assert_eq!(green.unwrap().position, [0.675, -0.179]);
        let pink = s
            .objects
            .iter()
            .find(|o| o.class == Class::Cross && o.colour == Colour::Pink);
        assert_eq!(pink.unwrap().position, [0.392, 0.087]);
    }
}
