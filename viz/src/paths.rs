//! Entity paths of the AI-BMI view. The screen is in the referee's units (a.u., y up, [-1, 1]^2).

/// The screen's border (static).
pub const SCREEN_BOUNDS: &str = "screen/bounds";
/// The target (a disc of the target's diameter; cleared between targets).
pub const TARGET: &str = "screen/target";
/// The cursor.
pub const CURSOR: &str = "screen/cursor";
/// The cursor's recent path.
pub const TRAIL: &str = "screen/trail";
/// The decoder's velocity, drawn from the cursor.
pub const VELOCITY_DECODED: &str = "screen/velocity/decoded";
/// The velocity the referee applied (decoded and copilot blended; rotated and projected in the
/// decorrelated task).
pub const VELOCITY_BLENDED: &str = "screen/velocity/blended";
/// Prefix of the raw EEG channels (`eeg/C3`, ...).
pub const EEG: &str = "eeg";
/// The CNN's logits (bar chart of the newest tick).
pub const LOGITS: &str = "decoder/logits";
/// Prefix of the logits over time (`decoder/logit/left`, ...).
pub const LOGIT_SERIES: &str = "decoder/logit";
/// The CNN's hidden state, the KF observation (bar chart of the newest tick).
pub const HIDDEN: &str = "decoder/hidden";
/// Decoded velocity components over time (`decoder/velocity/x`, `.../y`).
pub const VELOCITY_SERIES: &str = "decoder/velocity";
/// Decoder compute time per tick, ms.
pub const LATENCY: &str = "decoder/latency_ms";
/// The Kalman gain K (7 x m) at the newest CLDA sync.
pub const KF_GAIN: &str = "kf/gain";
/// Norm of the gain's velocity rows over time (`kf/gain_norm/right`, `left`, `up`, `down`).
pub const KF_GAIN_NORM: &str = "kf/gain_norm";
/// Trial and block events.
pub const EVENTS: &str = "events";
/// The robot scene's root (its view coordinates: right handed, z up; metres in the arm's base frame).
pub const ROBOT: &str = "robot";
/// The Panda's kinematic chain (links as a line strip, joints as points).
pub const ROBOT_ARM: &str = "robot/arm";
/// The fingertip (TCP), labelled with the gripper's state.
pub const ROBOT_EE: &str = "robot/ee";
/// The blocks (cubes).
pub const ROBOT_BLOCKS: &str = "robot/blocks";
/// The crosses blocks are placed on (flat crosses on the table).
pub const ROBOT_CROSSES: &str = "robot/crosses";
/// The workspace polygon on the table (static; logged again when it changes).
pub const ROBOT_WORKSPACE: &str = "robot/workspace";
/// The scene camera's RGB image.
pub const CAMERA_IMAGE: &str = "robot/camera/image";
/// The detections in the camera image (pixel boxes).
pub const CAMERA_DETECTIONS: &str = "robot/camera/detections";

/// The CNN's output classes, in order (SPEC 3: the actions left, right, up, down).
pub const CLASS_NAMES: [&str; 4] = ["left", "right", "up", "down"];
