//! The robot messages as the 3-D view needs them: the simulated table's truth (`sim/world`), or what
//! vision tracks on a real rig (`vision/detections`), becomes a [`RobotScene`]; camera frames and the
//! newest detection boxes become the camera panel.

use aibmi_proto::{CLASSES, COLOURS, CameraFrame, Detections, SimWorld};

use crate::robot::{Detection2D, RobotScene, SceneObject};

/// Cube edge (m, SPEC 6).
const CUBE_M: f64 = 0.029;
/// Cross span (m, SPEC 6).
const CROSS_M: f64 = 0.054;

/// RGB of an aibmi_proto colour index (as the simulated camera renders it).
pub fn rgb(colour: u8) -> [u8; 3] {
    match colour {
        0 => [20, 170, 40],
        1 => [20, 80, 220],
        2 => [225, 215, 20],
        3 => [210, 25, 25],
        4 => [245, 130, 10],
        _ => [240, 70, 190],
    }
}

fn name(class: u8, colour: u8) -> String {
    format!(
        "{} {}",
        COLOURS.get(colour as usize).unwrap_or(&"?"),
        CLASSES.get(class as usize).unwrap_or(&"?")
    )
}

/// Keeps the newest detection boxes and the camera panel's scale, and builds scenes.
#[derive(Debug, Clone)]
pub struct RobotFeed {
    /// Newest boxes, in the full frame's pixels.
    boxes: Vec<Detection2D>,
    /// JPEG pixels per frame pixel (the previews are half size).
    scale: f32,
}

impl Default for RobotFeed {
    fn default() -> Self {
        RobotFeed {
            boxes: Vec::new(),
            scale: 0.5,
        }
    }
}

impl RobotFeed {
    /// The scene of the simulated table's truth.
    pub fn scene_of_world(&self, w: &SimWorld, workspace: &[[f64; 2]]) -> RobotScene {
        let mut scene = RobotScene {
            ee: w.ee,
            gripper_closed: w.gripper_closed,
            held: None,
            blocks: Vec::new(),
            crosses: Vec::new(),
            workspace: workspace.to_vec(),
        };
        for o in &w.objects {
            let obj = SceneObject {
                label: name(o.class, o.colour),
                colour: rgb(o.colour),
                position: *o.position,
                size_m: if o.class == 0 { CUBE_M } else { CROSS_M },
            };
            if o.class == 0 {
                if o.lift > 0.0 {
                    scene.held = Some(scene.blocks.len());
                }
                scene.blocks.push(obj);
            } else {
                scene.crosses.push(obj);
            }
        }
        scene
    }

    /// A fresh frame's boxes, in the camera panel's pixels (none for a tick without a frame).
    pub fn detections(&mut self, d: &Detections) -> Option<Vec<Detection2D>> {
        if !d.fresh {
            return None;
        }
        self.boxes = d
            .boxes
            .iter()
            .map(|b| Detection2D {
                label: name(b.class, b.colour),
                colour: rgb(b.colour),
                centre_px: *b.centre,
                size_px: *b.size,
            })
            .collect();
        Some(self.scaled())
    }

    /// A camera frame arrived: its scale is learnt; the boxes again, rescaled, if it changed.
    pub fn frame(&mut self, f: &CameraFrame) -> Option<Vec<Detection2D>> {
        let jpeg_width = jpeg_width(&f.jpeg).unwrap_or(f.width);
        let scale = jpeg_width as f32 / f.width.max(1) as f32;
        let changed = (scale - self.scale).abs() > 1e-6;
        self.scale = scale;
        changed.then(|| self.scaled())
    }

    fn scaled(&self) -> Vec<Detection2D> {
        let s = self.scale;
        self.boxes
            .iter()
            .map(|b| Detection2D {
                centre_px: [b.centre_px[0] * s, b.centre_px[1] * s],
                size_px: [b.size_px[0] * s, b.size_px[1] * s],
                ..b.clone()
            })
            .collect()
    }
}

/// The width a JPEG declares in its start-of-frame segment.
fn jpeg_width(b: &[u8]) -> Option<u32> {
    let mut i = 2;
    while i + 9 < b.len() {
        if b[i] != 0xff {
            return None;
        }
        let marker = b[i + 1];
        let len = u16::from_be_bytes([b[i + 2], b[i + 3]]) as usize;
        if (0xc0..=0xc3).contains(&marker) {
            return Some(u16::from_be_bytes([b[i + 7], b[i + 8]]) as u32);
        }
        i += 2 + len;
    }
    None
}
