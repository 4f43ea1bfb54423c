//! The operator's top-down view of the table (SPEC 6): the end effector is the cursor. The view may be
//! rotated (the table's +x up, or to the left) and the velocity mapping rotates with it, so "up" on the
//! screen always moves the arm up the screen.

use aibmi_proto::{Screen, Table};
use serde::{Deserialize, Serialize};

/// Which way the table's +x (away from the robot) points on the screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Rotation {
    /// +x up, +y left.
    #[default]
    Up,
    /// +x left, +y down.
    Left,
}

/// The view.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewConfig {
    /// The table point at the screen's centre (m).
    pub centre: [f64; 2],
    /// Metres of table per screen unit (a.u.).
    pub m_per_au: f64,
    /// The velocity gain: metres per second of arm per a.u./s of decoded velocity. The driver caps
    /// the arm at 5 cm/s whatever this is, so a high gain turns the decoded velocity into a
    /// direction only, and the ticks where noise dominates move the arm as fast as those where
    /// intent does.
    pub gain_m_per_au: f64,
    /// The view's rotation.
    pub rotation: Rotation,
}

impl Default for ViewConfig {
    fn default() -> Self {
        ViewConfig {
            centre: [0.525, 0.0],
            m_per_au: 0.35,
            gain_m_per_au: 0.35,
            rotation: Rotation::Up,
        }
    }
}

impl ViewConfig {
    /// A table point's screen position: the one way a table point becomes a screen point.
    pub fn screen(&self, p: Table) -> Screen {
        let d = [
            (p[0] - self.centre[0]) / self.m_per_au,
            (p[1] - self.centre[1]) / self.m_per_au,
        ];
        Screen(self.rotate(d))
    }

    /// A decoded screen velocity as a table velocity: the one way a screen velocity becomes an arm's.
    pub fn velocity(&self, v: Screen) -> Table {
        let d = self.unrotate(*v);
        Table([d[0] * self.gain_m_per_au, d[1] * self.gain_m_per_au])
    }

    /// Table direction -> screen direction.
    fn rotate(&self, d: [f64; 2]) -> [f64; 2] {
        match self.rotation {
            Rotation::Up => [-d[1], d[0]],
            Rotation::Left => [-d[0], -d[1]],
        }
    }

    /// Screen direction -> table direction (the inverse rotation).
    fn unrotate(&self, s: [f64; 2]) -> [f64; 2] {
        match self.rotation {
            Rotation::Up => [s[1], -s[0]],
            Rotation::Left => [-s[0], -s[1]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_up_the_screen_moves_up_the_screen_in_every_rotation() {
        for rotation in [Rotation::Up, Rotation::Left] {
            let v = ViewConfig {
                rotation,
                ..ViewConfig::default()
            };
            let p = Table::new(0.5, 0.1);
            for dir in [[0.0, 1.0], [1.0, 0.0], [-0.6, 0.8]] {
                let m = v.velocity(Screen(dir));
                let q = Table::new(p[0] + m[0], p[1] + m[1]);
                let (a, b) = (v.screen(p), v.screen(q));
                assert!(
                    (b[0] - a[0] - dir[0]).abs() < 1e-12 && (b[1] - a[1] - dir[1]).abs() < 1e-12
                );
            }
        }
        let up = ViewConfig::default();
        // away from the robot is up, the robot's left is left
        assert_eq!(up.velocity(Screen::new(0.0, 1.0)), Table::new(0.35, 0.0));
        assert_eq!(up.velocity(Screen::new(-1.0, 0.0)), Table::new(0.0, 0.35));
        let left = ViewConfig {
            rotation: Rotation::Left,
            ..up
        };
        assert_eq!(left.velocity(Screen::new(-1.0, 0.0)), Table::new(0.35, 0.0));
    }
}
