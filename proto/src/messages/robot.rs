//! The robot arm and the camera (SPEC 6, 9): what the robot referee asks of the arm, what the arm
//! reports, the simulation's truth for the rendered camera, and what vision sees. Positions are metres
//! in the robot base frame; colours and classes are indices into [`COLOURS`] and [`CLASSES`].

use crate::{InvalidMessage, Kind, Message, Pixels, Table};
use serde::{Deserialize, Serialize};

/// Colour names, by index (the `colour` fields).
pub const COLOURS: [&str; 6] = ["green", "blue", "yellow", "red", "orange", "pink"];
/// Object class names, by index (the `class` fields).
pub const CLASSES: [&str; 2] = ["cube", "cross"];

/// What the arm should do besides moving.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ArmAction {
    /// Nothing: just the velocity.
    None,
    /// Fly to this spot and pick (lower, close, rise).
    Pick(Table),
    /// Fly to this spot and place (lower, open, rise).
    Place(Table),
    /// Go to the reset position; a simulated table also puts its cubes here (a real one is reset by
    /// the operator).
    Reset {
        /// End-effector reset position.
        home: [f64; 3],
        /// The cubes' positions, in colour order of the layout.
        cubes: Vec<Table>,
        /// The crosses' positions.
        crosses: Vec<Table>,
    },
}

/// One command to the arm driver per tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmCommand {
    /// Raw sample index of the tick.
    pub end_sample: u64,
    /// 2-D endpoint velocity: the driver limits it whatever it is.
    pub velocity: Table,
    /// A pick, place or reset to start this tick.
    pub action: ArmAction,
    /// The objects the z law lowers the hand toward.
    pub eligible: Vec<Table>,
}

impl Message for ArmCommand {
    const KIND: Kind = Kind::ArmCommand;
    // Non-finite velocities are not rejected here: the driver's envelope refuses them and reports it,
    // so that a bad command is also a deadman stop, visible in the arm's status.
}

/// The arm after one tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmStatus {
    /// Raw sample index of the command it answers.
    pub end_sample: u64,
    /// End-effector position (m).
    pub position: [f64; 3],
    /// The velocity the envelope let through.
    pub velocity: Table,
    /// The gripper is closed.
    pub gripper_closed: bool,
    /// The gripper holds a block (it closed on one).
    pub holding: bool,
    /// A pick, place or reset is running.
    pub busy: bool,
    /// Which limits acted this tick: bit 0 non-finite command, 1 deadman, 2 speed, 3 workspace.
    pub limits: u8,
    /// Why the tick's action was refused, if it was.
    pub refused: Option<String>,
}

impl Message for ArmStatus {
    const KIND: Kind = Kind::ArmStatus;
    fn validate(&self) -> Result<(), InvalidMessage> {
        finite(self.position.iter().chain(&self.velocity), "arm status")
    }
}

/// An object of the simulated table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WorldObject {
    /// Index into [`CLASSES`].
    pub class: u8,
    /// Index into [`COLOURS`].
    pub colour: u8,
    /// Centre.
    pub position: Table,
    /// Height of its bottom above the table (m): more than 0 while carried.
    pub lift: f64,
}

/// The simulated table's truth after a tick: what the rendered camera draws (a real rig has none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimWorld {
    /// Raw sample index of the tick.
    pub end_sample: u64,
    /// Every cube and cross.
    pub objects: Vec<WorldObject>,
    /// End-effector position (m).
    pub ee: [f64; 3],
    /// The gripper is closed.
    pub gripper_closed: bool,
}

impl Message for SimWorld {
    const KIND: Kind = Kind::SimWorld;
    fn validate(&self) -> Result<(), InvalidMessage> {
        check_objects(self.objects.iter().map(|o| (o.class, o.colour)))?;
        let xs = self
            .objects
            .iter()
            .flat_map(|o| [o.position[0], o.position[1], o.lift]);
        finite(
            self.ee.iter().copied().chain(xs).collect::<Vec<_>>().iter(),
            "world",
        )
    }
}

/// A tracked object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackedObject {
    /// Index into [`CLASSES`].
    pub class: u8,
    /// Index into [`COLOURS`].
    pub colour: u8,
    /// Where it is: last seen, or in the hand while held.
    pub position: Table,
    /// It was detected in the newest frame.
    pub seen: bool,
    /// A cube in the gripper.
    pub held: bool,
    /// Where a held cube was picked from.
    pub origin: Option<Table>,
    /// For a cube: the index (in this list) of the cross it lies on; for a cross: of the cube on it.
    pub on: Option<u8>,
}

/// What vision knows after a tick: every tracked object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detections {
    /// Raw sample index of the tick.
    pub end_sample: u64,
    /// A new frame was detected this tick (otherwise only the tracking moved on).
    pub fresh: bool,
    /// The detector's name.
    pub detector: String,
    /// Tracked objects.
    pub objects: Vec<TrackedObject>,
    /// The detection boxes of the newest frame: centre and size (px), with class and colour.
    pub boxes: Vec<DetectionBox>,
    /// Detection time of the newest frame (ms).
    pub detect_ms: f32,
}

/// One detection in the image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetectionBox {
    /// Index into [`CLASSES`].
    pub class: u8,
    /// Index into [`COLOURS`].
    pub colour: u8,
    /// Centre.
    pub centre: Pixels,
    /// Width and height.
    pub size: Pixels,
}

impl Message for Detections {
    const KIND: Kind = Kind::Detections;
    fn validate(&self) -> Result<(), InvalidMessage> {
        check_objects(self.objects.iter().map(|o| (o.class, o.colour)))?;
        check_objects(self.boxes.iter().map(|o| (o.class, o.colour)))?;
        let n = self.objects.len();
        if self
            .objects
            .iter()
            .any(|o| o.on.is_some_and(|i| i as usize >= n))
        {
            return Err("an object on another that is not in the list".into());
        }
        let xs: Vec<f64> = self
            .objects
            .iter()
            .flat_map(|o| o.position.into_iter().chain(o.origin.into_iter().flatten()))
            .collect();
        finite(xs.iter(), "tracked object")
    }
}

/// A camera frame for the viewer (JPEG), published at a low rate and not recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraFrame {
    /// Raw sample index of the tick it was taken at.
    pub end_sample: u64,
    /// Width (px) of the frame the detections refer to.
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// The image, JPEG-encoded (possibly smaller than width x height: scale it up).
    pub jpeg: Vec<u8>,
}

impl Message for CameraFrame {
    const KIND: Kind = Kind::CameraFrame;
    fn validate(&self) -> Result<(), InvalidMessage> {
        if self.jpeg.len() < 4 || self.jpeg[..2] != [0xff, 0xd8] {
            return Err("camera frame is not a JPEG".into());
        }
        Ok(())
    }
}

fn check_objects(ids: impl Iterator<Item = (u8, u8)>) -> Result<(), InvalidMessage> {
    for (class, colour) in ids {
        if class as usize >= CLASSES.len() || colour as usize >= COLOURS.len() {
            return Err(InvalidMessage(format!(
                "unknown class {class} or colour {colour}"
            )));
        }
    }
    Ok(())
}

fn finite<'a>(mut xs: impl Iterator<Item = &'a f64>, what: &str) -> Result<(), InvalidMessage> {
    if xs.any(|v| !v.is_finite()) {
        return Err(InvalidMessage(format!("non-finite {what}")));
    }
    Ok(())
}
