//! The only module that logs the robot scene to rerun: the Panda (its joints solved by
//! [`crate::panda`] for the end effector's position), the gripper, blocks, crosses and the workspace
//! in 3-D, and the scene camera's image with its detections in 2-D. Metres in the arm's base frame
//! (z up). Neither call sets a time: the caller sets the recording's time first.

use rerun::{AsComponents, RecordingStream, RecordingStreamError};

use crate::panda;
use crate::paths;

/// Height of the table top (m, base frame): the arm's grasp height (-0.045 m, `aibmi_arm`'s default)
/// less half of a 2.9 cm cube (SPEC 6), as the simulated camera renders it. Blocks rest on it,
/// crosses and the workspace are drawn on it.
pub const TABLE_TOP_Z: f64 = -0.06;

const LINK: [u8; 3] = [200, 200, 200];
const JOINT: [u8; 3] = [255, 140, 0];
const OPEN: [u8; 3] = [60, 180, 75];
const CLOSED: [u8; 3] = [230, 25, 75];
const WORKSPACE: [u8; 3] = [120, 120, 160];
const LINK_RADIUS: f32 = 0.02;
const JOINT_RADIUS: f32 = 0.03;
const EE_RADIUS: f32 = 0.015;
/// Half the width of a cross's bars (m).
const CROSS_RADIUS: f32 = 0.004;
/// Crosses and the workspace float this far above the table top, so that they are not hidden in it.
const LIFT: f64 = 0.001;

/// A block or a cross on the table.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// Its name, shown next to it.
    pub label: String,
    /// Its colour (RGB).
    pub colour: [u8; 3],
    /// Its centre on the table (m, base frame).
    pub position: [f64; 2],
    /// Its edge (a block) or arm length (a cross), m.
    pub size_m: f64,
}

/// What the robot scene shows at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotScene {
    /// The end effector's (TCP's) position (m, base frame).
    pub ee: [f64; 3],
    /// Whether the gripper is closed.
    pub gripper_closed: bool,
    /// The block the gripper holds (an index into `blocks`): drawn in the gripper.
    pub held: Option<usize>,
    /// The blocks.
    pub blocks: Vec<SceneObject>,
    /// The crosses blocks are placed on.
    pub crosses: Vec<SceneObject>,
    /// The workspace polygon's vertices on the table (m, base frame).
    pub workspace: Vec<[f64; 2]>,
}

/// A detection in the camera image.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection2D {
    /// What was detected.
    pub label: String,
    /// Its box's colour (RGB).
    pub colour: [u8; 3],
    /// The box's centre (px).
    pub centre_px: [f32; 2],
    /// The box's width and height (px).
    pub size_px: [f32; 2],
}

/// Logs [`RobotScene`]s to one recording, keeping the last joint solution as the next warm start.
#[derive(Debug, Clone)]
pub struct RobotView {
    q: [f64; 7],
    reachable: bool,
    workspace: Option<Vec<[f64; 2]>>,
}

impl Default for RobotView {
    fn default() -> Self {
        RobotView::new()
    }
}

fn color([r, g, b]: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(r, g, b)
}

fn f32s([x, y, z]: [f64; 3]) -> [f32; 3] {
    [x as f32, y as f32, z as f32]
}

impl RobotView {
    /// A view with the arm in Franka's ready pose.
    pub fn new() -> RobotView {
        RobotView {
            q: panda::READY,
            reachable: true,
            workspace: None,
        }
    }

    /// The joint angles drawn last (rad).
    pub fn joints(&self) -> [f64; 7] {
        self.q
    }

    /// Whether the last end effector position had a solution (if not, the arm stays where it was).
    pub fn reachable(&self) -> bool {
        self.reachable
    }

    /// Logs `scene`: the arm, the end effector, blocks and crosses; the view coordinates and the
    /// workspace statically, the first time and whenever the workspace changes.
    pub fn log(
        &mut self,
        rec: &RecordingStream,
        scene: &RobotScene,
    ) -> Result<(), RecordingStreamError> {
        if self.workspace.as_ref() != Some(&scene.workspace) {
            rec.log_static(paths::ROBOT, &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
            rec.log_static(paths::ROBOT_WORKSPACE, &workspace(&scene.workspace))?;
            self.workspace = Some(scene.workspace.clone());
        }
        let solution = panda::solve(scene.ee, &self.q);
        self.reachable = solution.is_some();
        self.q = solution.unwrap_or(self.q);
        let chain = panda::forward(&self.q).map(f32s);
        let links = rerun::LineStrips3D::new([chain])
            .with_radii([LINK_RADIUS])
            .with_colors([color(LINK)]);
        let joints = rerun::Points3D::new(chain)
            .with_radii([JOINT_RADIUS])
            .with_colors([color(JOINT)]);
        rec.log(
            paths::ROBOT_ARM,
            &[&links as &dyn AsComponents, &joints as &dyn AsComponents],
        )?;
        rec.log(paths::ROBOT_EE, &self.ee(scene))?;
        rec.log(paths::ROBOT_BLOCKS, &blocks(scene))?;
        rec.log(paths::ROBOT_CROSSES, &crosses(&scene.crosses))
    }

    fn ee(&self, scene: &RobotScene) -> rerun::Points3D {
        let state = match (scene.gripper_closed, scene.held) {
            (false, _) => "open".to_owned(),
            (true, None) => "closed".to_owned(),
            (true, Some(i)) => match scene.blocks.get(i) {
                Some(b) => format!("holding {}", b.label),
                None => "closed".to_owned(),
            },
        };
        let label = if self.reachable {
            state
        } else {
            format!("{state} (out of reach)")
        };
        rerun::Points3D::new([f32s(scene.ee)])
            .with_radii([EE_RADIUS])
            .with_colors([color(if scene.gripper_closed { CLOSED } else { OPEN })])
            .with_labels([label])
    }
}

/// Cubes resting on the table, the held one in the gripper.
fn blocks(scene: &RobotScene) -> rerun::Boxes3D {
    let centres = scene.blocks.iter().enumerate().map(|(i, b)| {
        if scene.held == Some(i) {
            f32s(scene.ee)
        } else {
            f32s([b.position[0], b.position[1], TABLE_TOP_Z + b.size_m / 2.0])
        }
    });
    let sizes = scene.blocks.iter().map(|b| [b.size_m as f32; 3]);
    rerun::Boxes3D::from_centers_and_sizes(centres, sizes)
        .with_colors(scene.blocks.iter().map(|b| color(b.colour)))
        .with_labels(scene.blocks.iter().map(|b| b.label.clone()))
        .with_fill_mode(rerun::components::FillMode::Solid)
}

/// Flat crosses on the table, one strip each: a diagonal, back to the centre, the other diagonal.
fn crosses(crosses: &[SceneObject]) -> rerun::LineStrips3D {
    let strips = crosses.iter().map(|c| {
        let (h, z) = (c.size_m / 2.0, TABLE_TOP_Z + LIFT);
        let [x, y] = c.position;
        [[-h, -h], [h, h], [0.0, 0.0], [-h, h], [h, -h]].map(|[dx, dy]| f32s([x + dx, y + dy, z]))
    });
    rerun::LineStrips3D::new(strips)
        .with_radii([CROSS_RADIUS])
        .with_colors(crosses.iter().map(|c| color(c.colour)))
        .with_labels(crosses.iter().map(|c| c.label.clone()))
}

/// The polygon, closed, on the table.
fn workspace(vertices: &[[f64; 2]]) -> rerun::LineStrips3D {
    let ring = vertices
        .iter()
        .chain(vertices.first())
        .map(|&[x, y]| f32s([x, y, TABLE_TOP_Z + LIFT]));
    rerun::LineStrips3D::new([ring.collect::<Vec<_>>()]).with_colors([color(WORKSPACE)])
}

/// Logs a JPEG camera frame.
pub fn log_camera_jpeg(rec: &RecordingStream, jpeg: Vec<u8>) -> Result<(), RecordingStreamError> {
    rec.log(
        paths::CAMERA_IMAGE,
        &rerun::EncodedImage::new(jpeg).with_media_type(rerun::MediaType::jpeg()),
    )
}

/// Logs detection boxes on the camera image (in its pixels).
pub fn log_detections(
    rec: &RecordingStream,
    detections: &[Detection2D],
) -> Result<(), RecordingStreamError> {
    let boxes = rerun::Boxes2D::from_centers_and_sizes(
        detections.iter().map(|d| d.centre_px),
        detections.iter().map(|d| d.size_px),
    )
    .with_colors(detections.iter().map(|d| color(d.colour)))
    .with_labels(detections.iter().map(|d| d.label.clone()));
    rec.log(paths::CAMERA_DETECTIONS, &boxes)
}

/// Logs the scene camera's image (`rgb`: `width` x `height` RGB8, row major) and `detections` on it.
/// An image whose size does not match is not logged (the entity is cleared, with a warning).
pub fn log_camera(
    rec: &RecordingStream,
    rgb: &[u8],
    width: u32,
    height: u32,
    detections: &[Detection2D],
) -> Result<(), RecordingStreamError> {
    if rgb.len() == width as usize * height as usize * 3 {
        rec.log(
            paths::CAMERA_IMAGE,
            &rerun::Image::from_rgb24(rgb, [width, height]),
        )?;
    } else {
        tracing::warn!(
            "viz: camera image of {} bytes is not {width} x {height} RGB8",
            rgb.len()
        );
        rec.log(paths::CAMERA_IMAGE, &rerun::Clear::flat())?;
    }
    log_detections(rec, detections)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rrd::summarize;

    fn object(label: &str, colour: [u8; 3], position: [f64; 2], size_m: f64) -> SceneObject {
        SceneObject {
            label: label.into(),
            colour,
            position,
            size_m,
        }
    }

    fn scene() -> RobotScene {
        let colours = [[230, 25, 75], [60, 180, 75], [0, 130, 200], [255, 225, 25]];
        let at = |i: usize, x: f64| [x, -0.24 + 0.16 * i as f64];
        RobotScene {
            ee: [0.3, -0.021, 0.081],
            gripper_closed: false,
            held: None,
            blocks: (0..4)
                .map(|i| object(&format!("block {i}"), colours[i], at(i, 0.4), 0.05))
                .collect(),
            crosses: (0..4)
                .map(|i| object(&format!("cross {i}"), colours[i], at(i, 0.65), 0.06))
                .collect(),
            workspace: aibmi_table::Polygon::spec().vertices().to_vec(),
        }
    }

    fn tcp_error(view: &RobotView, ee: [f64; 3]) -> f64 {
        let p = panda::forward(&view.joints())[8];
        (0..3).map(|k| (p[k] - ee[k]).powi(2)).sum::<f64>().sqrt()
    }

    #[test]
    fn a_robot_scene_and_camera_read_back_from_an_rrd() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("robot.rrd");
        let rec = rerun::RecordingStreamBuilder::new(crate::APP_ID)
            .save(&path)
            .unwrap();
        let mut view = RobotView::new();
        let mut s = scene();
        for tick in 0..3 {
            rec.set_time_sequence(crate::logger::TIMELINE, tick);
            if tick == 1 {
                (s.ee, s.gripper_closed, s.held) = ([0.4, -0.24, -0.045], true, Some(0));
            }
            if tick == 2 {
                s.workspace[0] = [0.32, -0.3];
            }
            view.log(&rec, &s).unwrap();
            assert!(view.reachable());
            assert!(tcp_error(&view, s.ee) < 1e-3, "tick {tick}");
        }
        let (w, h) = (8u32, 6u32);
        let rgb: Vec<u8> = (0..w * h * 3).map(|i| (i % 251) as u8).collect();
        let detections = [Detection2D {
            label: "block 0".into(),
            colour: [230, 25, 75],
            centre_px: [3.0, 2.0],
            size_px: [2.0, 2.0],
        }];
        log_camera(&rec, &rgb, w, h, &detections).unwrap();
        rec.flush_blocking().unwrap();
        drop(rec);

        let summary = summarize(&path).unwrap();
        for entity in [
            paths::ROBOT_ARM,
            paths::ROBOT_EE,
            paths::ROBOT_BLOCKS,
            paths::ROBOT_CROSSES,
        ] {
            assert_eq!(summary.rows(entity), 3, "{entity}: {summary:?}");
        }
        // static: the first tick and the tick that moved a vertex
        assert_eq!(summary.rows(paths::ROBOT_WORKSPACE), 2, "{summary:?}");
        assert_eq!(summary.rows(paths::CAMERA_IMAGE), 1, "{summary:?}");
        assert_eq!(summary.rows(paths::CAMERA_DETECTIONS), 1, "{summary:?}");
    }

    #[test]
    fn an_unreachable_end_effector_leaves_the_arm_where_it_was() {
        let rec = rerun::RecordingStreamBuilder::new(crate::APP_ID)
            .buffered()
            .unwrap();
        let mut view = RobotView::new();
        let mut s = scene();
        view.log(&rec, &s).unwrap();
        let before = view.joints();
        assert!(tcp_error(&view, s.ee) < 1e-3);
        s.ee = [1.5, 0.0, 0.2];
        view.log(&rec, &s).unwrap();
        assert!(!view.reachable());
        assert_eq!(view.joints(), before);
    }
}
