//! The three frames a 2-D value crosses crates in, as types: the task screen (a.u.), the robot's table
//! (metres in the robot base frame) and the camera image (pixels). A value of one frame cannot be passed
//! where another is expected; converting is explicit (`Screen::from(xy)`, `*table`).
//!
//! Each is a point or a velocity: the field's doc says which. On the wire each is its two numbers
//! (`serde(transparent)`), so a frame type changes no byte and no schema.

use serde::{Deserialize, Serialize};
use std::ops::{Deref, DerefMut};

macro_rules! frame {
    ($(#[$doc:meta])* $name:ident, $t:ty) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub [$t; 2]);

        impl $name {
            /// The value with components `x` and `y`.
            pub const fn new(x: $t, y: $t) -> $name {
                $name([x, y])
            }
        }

        impl Deref for $name {
            type Target = [$t; 2];
            fn deref(&self) -> &[$t; 2] {
                &self.0
            }
        }

        impl DerefMut for $name {
            fn deref_mut(&mut self) -> &mut [$t; 2] {
                &mut self.0
            }
        }

        impl From<[$t; 2]> for $name {
            fn from(xy: [$t; 2]) -> $name {
                $name(xy)
            }
        }

        impl From<$name> for [$t; 2] {
            fn from(v: $name) -> [$t; 2] {
                v.0
            }
        }

        impl PartialEq<[$t; 2]> for $name {
            fn eq(&self, other: &[$t; 2]) -> bool {
                self.0 == *other
            }
        }

        impl IntoIterator for $name {
            type Item = $t;
            type IntoIter = std::array::IntoIter<$t, 2>;
            fn into_iter(self) -> Self::IntoIter {
                self.0.into_iter()
            }
        }

        impl<'a> IntoIterator for &'a $name {
            type Item = &'a $t;
            type IntoIter = std::slice::Iter<'a, $t>;
            fn into_iter(self) -> Self::IntoIter {
                self.0.iter()
            }
        }
    };
}

frame!(
    /// A point or a velocity on the task screen, in arbitrary units: the workspace spans -1..1 on both
    /// axes, +x right and +y up (a.u., a.u./s).
    Screen,
    f64
);
frame!(
    /// A point or a velocity on the robot's table, in metres in the robot base frame (m, m/s).
    Table,
    f64
);
frame!(
    /// A point or a size in the camera image, in pixels from its top-left corner.
    Pixels,
    f32
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_value_is_its_two_numbers_on_the_wire() {
        let v = Screen::new(0.25, -0.5);
        assert_eq!(serde_json::to_string(&v).unwrap(), "[0.25,-0.5]");
        let back: Table = serde_json::from_str("[1.0,2.0]").unwrap();
        assert_eq!(back, Table::new(1.0, 2.0));
        assert_eq!(v[1], -0.5);
        assert_eq!(<[f64; 2]>::from(v), [0.25, -0.5]);
    }
}
