//! What vision tracks ([`aibmi_proto::Detections`]), asked the way the task rules ask: where a cube of
//! a colour is, which is held, whether a cross is free.

use aibmi_proto::{Detections, TrackedObject};

/// aibmi_proto's class index of a cube.
pub const CUBE: u8 = 0;
/// Of a cross.
pub const CROSS: u8 = 1;

/// The tracked table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Seen {
    objects: Vec<TrackedObject>,
}

impl Seen {
    /// From vision's message.
    pub fn new(d: &Detections) -> Seen {
        Seen {
            objects: d.objects.clone(),
        }
    }

    /// Every tracked object.
    pub fn objects(&self) -> &[TrackedObject] {
        &self.objects
    }

    fn find(&self, class: u8, colour: u8) -> Option<(usize, &TrackedObject)> {
        self.objects
            .iter()
            .enumerate()
            .find(|(_, o)| o.class == class && o.colour == colour)
    }

    /// The cube of this colour.
    pub fn cube(&self, colour: u8) -> Option<&TrackedObject> {
        self.find(CUBE, colour).map(|(_, o)| o)
    }

    /// The cross of this colour.
    pub fn cross(&self, colour: u8) -> Option<&TrackedObject> {
        self.find(CROSS, colour).map(|(_, o)| o)
    }

    /// The colour of the held cube.
    pub fn held(&self) -> Option<u8> {
        self.objects
            .iter()
            .find(|o| o.class == CUBE && o.held)
            .map(|o| o.colour)
    }

    /// The colour of the cross the cube of `colour` lies on.
    pub fn on_cross(&self, colour: u8) -> Option<u8> {
        let (_, cube) = self.find(CUBE, colour)?;
        let cross = self.objects.get(cube.on? as usize)?;
        (cross.class == CROSS).then_some(cross.colour)
    }

    /// Cubes not held (what a pick may take).
    pub fn free_cubes(&self) -> impl Iterator<Item = &TrackedObject> {
        self.objects.iter().filter(|o| o.class == CUBE && !o.held)
    }

    /// Cubes lying on a cross (placed).
    pub fn settled_cubes(&self) -> impl Iterator<Item = &TrackedObject> {
        self.objects
            .iter()
            .filter(|o| o.class == CUBE && !o.held && o.on.is_some())
    }

    /// Crosses no cube lies on (where a place may go).
    pub fn free_crosses(&self) -> impl Iterator<Item = &TrackedObject> {
        self.objects
            .iter()
            .filter(|o| o.class == CROSS && o.on.is_none())
    }
}
