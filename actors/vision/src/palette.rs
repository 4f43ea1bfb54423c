//! The objects' colours and shapes (SPEC 6): four cubes (green, blue, yellow, red) and four crosses
//! (yellow, orange, pink, blue). Each colour has the colour the camera renders and the hue band the
//! detector looks for; a colour shared by a cube and a cross is told apart by shape.

use serde::{Deserialize, Serialize};

/// An object's shape class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    /// A 2.9 cm cube (a block to pick).
    Cube,
    /// A 5.4 cm cross on the table (a place to put a block).
    Cross,
}

/// An object's colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Colour {
    /// Green.
    Green,
    /// Blue.
    Blue,
    /// Yellow.
    Yellow,
    /// Red.
    Red,
    /// Orange.
    Orange,
    /// Pink.
    Pink,
}

impl Colour {
    /// Every colour, in a fixed order.
    pub const ALL: [Colour; 6] = [
        Colour::Green,
        Colour::Blue,
        Colour::Yellow,
        Colour::Red,
        Colour::Orange,
        Colour::Pink,
    ];

    /// Its name (as in SPEC 6 and the JSON output).
    pub fn name(self) -> &'static str {
        match self {
            Colour::Green => "green",
            Colour::Blue => "blue",
            Colour::Yellow => "yellow",
            Colour::Red => "red",
            Colour::Orange => "orange",
            Colour::Pink => "pink",
        }
    }

    /// The colour as rendered (RGB, 0-255).
    pub fn rgb(self) -> [u8; 3] {
        match self {
            Colour::Green => [20, 170, 40],
            Colour::Blue => [20, 80, 220],
            Colour::Yellow => [225, 215, 20],
            Colour::Red => [210, 25, 25],
            Colour::Orange => [245, 130, 10],
            Colour::Pink => [240, 70, 190],
        }
    }

    /// OpenCV hue bands (0-180) the detector takes for this colour: one band, or two for red, which
    /// wraps around 0.
    pub fn hue_bands(self) -> &'static [(u8, u8)] {
        match self {
            Colour::Green => &[(45, 80)],
            Colour::Blue => &[(98, 125)],
            Colour::Yellow => &[(23, 38)],
            Colour::Red => &[(0, 5), (173, 180)],
            Colour::Orange => &[(9, 19)],
            Colour::Pink => &[(148, 168)],
        }
    }
}

/// The cube colours of SPEC 6, in its order.
pub const CUBE_COLOURS: [Colour; 4] = [Colour::Green, Colour::Blue, Colour::Yellow, Colour::Red];

/// The cross colours of SPEC 6, in its order.
pub const CROSS_COLOURS: [Colour; 4] = [Colour::Yellow, Colour::Orange, Colour::Pink, Colour::Blue];

#[cfg(test)]
mod tests {
    use super::*;

    /// OpenCV's hue (0-180) of an RGB colour.
    fn hue(rgb: [u8; 3]) -> f64 {
        let [r, g, b] = rgb.map(|c| c as f64);
        let max = r.max(g).max(b);
        let min = r.min(g).min(b);
        let d = max - min;
        let h = if max == r {
            60.0 * ((g - b) / d)
        } else if max == g {
            60.0 * ((b - r) / d) + 120.0
        } else {
            60.0 * ((r - g) / d) + 240.0
        };
        (if h < 0.0 { h + 360.0 } else { h }) / 2.0
    }

    #[test]
    fn each_rendered_colour_falls_in_its_own_band_only() {
        for c in Colour::ALL {
            let h = hue(c.rgb());
            for other in Colour::ALL {
                let inside = other
                    .hue_bands()
                    .iter()
                    .any(|&(lo, hi)| h >= lo as f64 && h <= hi as f64);
                assert_eq!(inside, c == other, "{c:?} (hue {h:.1}) in {other:?}'s band");
            }
        }
    }
}
