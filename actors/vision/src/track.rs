//! Tracking (SPEC 9): each cube and cross keeps one identity (its class and colour) from frame to
//! frame. A cube the gripper closes on is held and moves with the hand until the gripper opens; it is
//! then where it was dropped, until the camera sees it again. A cube lying within a cross's reach is on
//! that cross, and that cross is occupied.

use serde::{Deserialize, Serialize};

use crate::detect::Detection;
use crate::palette::{Class, Colour};
use crate::scene::{CROSS_BAR, CROSS_SIZE, CUBE_SIZE, dist};

/// Tracking settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackConfig {
    /// A cube this close to the hand (m) when the gripper starts holding is the one it holds.
    pub grasp_radius: f64,
    /// A cube this close to a cross's centre (m) lies on it (half the cross's span).
    pub on_radius: f64,
    /// A detection further than this (m) from a tracked object of its identity that is not held is a
    /// jump: taken only if it persists for `confirm_frames` frames.
    pub jump_m: f64,
    /// Frames a jumped position must be seen before the track moves there.
    pub confirm_frames: u32,
    /// A detection moves its track only when it shows at least this share of the largest area the
    /// object was seen with: a part peeking out from under the arm has its centre elsewhere.
    pub min_area_frac: f64,
    /// A detection this close (m) to the hand does not move its track: the hand hides part of it.
    pub occluded_m: f64,
    /// A cube's area seen whole from above (cm2; SPEC 6's 2.9 cm cube). A jump must show at least
    /// `min_area_frac` of it: a corner of a cube peeking from under the gripper is not a cube elsewhere.
    pub cube_area_cm2: f64,
    /// A cross's area seen whole (cm2; SPEC 6's 5.4 cm cross, 1.4 cm bars): as `cube_area_cm2`, so
    /// a fragment of a cube under the gripper is not taken for a cross (whose own is hidden).
    pub cross_area_cm2: f64,
}

impl Default for TrackConfig {
    fn default() -> Self {
        TrackConfig {
            grasp_radius: 0.03,
            on_radius: 0.027,
            jump_m: 0.05,
            confirm_frames: 2,
            min_area_frac: 0.7,
            occluded_m: 0.05,
            cube_area_cm2: CUBE_SIZE * CUBE_SIZE * 1e4,
            cross_area_cm2: (2.0 * CROSS_SIZE - CROSS_BAR) * CROSS_BAR * 1e4,
        }
    }
}

/// One tracked object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Cube or cross.
    pub class: Class,
    /// Its colour.
    pub colour: Colour,
    /// Where it is (m).
    pub position: [f64; 2],
    /// Seen in the newest frame.
    pub seen: bool,
    /// In the gripper.
    pub held: bool,
    /// Where a held cube was picked from.
    pub origin: Option<[f64; 2]>,
    /// Cube: index of the cross it lies on; cross: index of the cube on it.
    pub on: Option<usize>,
    /// The largest area it was seen with (cm^2).
    pub full_area_cm2: f64,
    jump: Option<([f64; 2], u32)>,
    /// First seen under the hand (a cube beside the parked arm), perhaps partly hidden: its position
    /// follows its fullest view until one is seen with the hand away.
    #[serde(default)]
    provisional: bool,
}

/// The arm as tracking needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hand {
    /// End effector (m).
    pub position: [f64; 2],
    /// The gripper holds a block (it closed on one; a grasp over nothing holds nothing).
    pub holding: bool,
}

/// The tracker.
#[derive(Debug, Clone)]
pub struct Tracker {
    cfg: TrackConfig,
    tracks: Vec<Track>,
    was_holding: bool,
}

impl Tracker {
    /// An empty tracker.
    pub fn new(cfg: TrackConfig) -> Tracker {
        Tracker {
            cfg,
            tracks: Vec::new(),
            was_holding: false,
        }
    }

    /// Forgets everything (a new trial on a reset table).
    pub fn clear(&mut self) {
        self.tracks.clear();
        self.was_holding = false;
    }

    /// The tracked objects: crosses and cubes in the order first seen.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The hand moved (every tick); `frame` holds the detections when a new frame was detected.
    pub fn update(&mut self, hand: Hand, frame: Option<&[Detection]>) {
        if let Some(dets) = frame {
            self.see(dets, hand);
        }
        let closing = hand.holding && !self.was_holding;
        let opening = !hand.holding && self.was_holding;
        self.was_holding = hand.holding;
        if closing {
            let near = self
                .tracks
                .iter()
                .enumerate()
                .filter(|(_, t)| t.class == Class::Cube)
                .map(|(i, t)| (i, dist(t.position, hand.position)))
                .filter(|&(_, d)| d <= self.cfg.grasp_radius)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, _)) = near {
                let t = &mut self.tracks[i];
                t.held = true;
                t.origin = Some(t.position);
            }
        }
        for t in self.tracks.iter_mut().filter(|t| t.held) {
            t.position = hand.position;
            if opening {
                t.held = false;
                t.jump = None;
            }
        }
        self.settle();
    }

    fn see(&mut self, dets: &[Detection], hand: Hand) {
        for t in &mut self.tracks {
            t.seen = false;
        }
        // one detection per identity: the largest
        let mut best: Vec<&Detection> = Vec::new();
        for d in dets {
            match best
                .iter_mut()
                .find(|b| b.class == d.class && b.colour == d.colour)
            {
                Some(b) if b.area_cm2 < d.area_cm2 => *b = d,
                Some(_) => {}
                None => best.push(d),
            }
        }
        for d in best {
            let found = self
                .tracks
                .iter_mut()
                .find(|t| t.class == d.class && t.colour == d.colour);
            let Some(t) = found else {
                self.tracks.push(Track {
                    class: d.class,
                    colour: d.colour,
                    position: d.table,
                    seen: true,
                    held: false,
                    origin: None,
                    on: None,
                    full_area_cm2: d.area_cm2,
                    jump: None,
                    provisional: dist(hand.position, d.table) <= self.cfg.occluded_m,
                });
                continue;
            };
            t.seen = true;
            if t.held {
                continue; // it moves with the hand; the camera sees it in the gripper, higher up
            }
            if t.provisional {
                let near_hand = dist(hand.position, d.table) <= self.cfg.occluded_m;
                if !near_hand || d.area_cm2 >= t.full_area_cm2 {
                    t.position = d.table;
                }
                t.full_area_cm2 = t.full_area_cm2.max(d.area_cm2);
                t.provisional = near_hand;
                continue;
            }
            let far = dist(t.position, d.table) > self.cfg.jump_m;
            let whole = match t.class {
                Class::Cube => self.cfg.cube_area_cm2,
                Class::Cross => self.cfg.cross_area_cm2,
            };
            if far && d.area_cm2 < self.cfg.min_area_frac * whole {
                continue; // a fragment: no reason to think the object moved
            }
            if !far {
                t.full_area_cm2 = t.full_area_cm2.max(d.area_cm2);
                if d.area_cm2 < self.cfg.min_area_frac * t.full_area_cm2 {
                    continue; // partly hidden: its centre would be off
                }
            }
            let near_hand = dist(hand.position, d.table) <= self.cfg.occluded_m;
            if near_hand
                && (t.class == Class::Cross || dist(t.position, d.table) <= self.cfg.jump_m)
            {
                // under the hand what shows is off-centre (and a cross never moves with it)
                continue;
            }
            if !far {
                t.position = d.table;
                t.jump = None;
            } else if near_hand {
                t.position = d.table;
                t.full_area_cm2 = d.area_cm2;
                t.jump = None;
            } else {
                let n = match t.jump {
                    Some((p, n)) if dist(p, d.table) <= self.cfg.jump_m => n + 1,
                    _ => 1,
                };
                t.jump = Some((d.table, n));
                if n >= self.cfg.confirm_frames {
                    // moved (the table was reset, or it was dropped there): its size there is new
                    t.position = d.table;
                    t.full_area_cm2 = d.area_cm2;
                    t.jump = None;
                }
            }
        }
    }

    /// Which cube lies on which cross.
    fn settle(&mut self) {
        for t in &mut self.tracks {
            t.on = None;
        }
        let crosses: Vec<(usize, [f64; 2])> = self
            .tracks
            .iter()
            .enumerate()
            .filter(|(_, t)| t.class == Class::Cross)
            .map(|(i, t)| (i, t.position))
            .collect();
        for i in 0..self.tracks.len() {
            let t = self.tracks[i];
            if t.class != Class::Cube || t.held {
                continue;
            }
            let on = crosses
                .iter()
                .filter(|(c, _)| self.tracks[*c].on.is_none())
                .map(|&(c, p)| (c, dist(p, t.position)))
                .filter(|&(_, d)| d <= self.cfg.on_radius)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((c, _)) = on {
                self.tracks[i].on = Some(c);
                self.tracks[c].on = Some(i);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(class: Class, colour: Colour, at: [f64; 2]) -> Detection {
        Detection {
            class,
            colour,
            table: at,
            pixel: [0.0; 2],
            size_px: [10.0; 2],
            area_cm2: match class {
                Class::Cube => 8.0,
                Class::Cross => 13.0,
            },
            score: 1.0,
        }
    }

    /// An open hand at `p`.
    fn open_at(p: [f64; 2]) -> Hand {
        Hand {
            position: p,
            holding: false,
        }
    }

    /// A cube of `colour` detected at `at` with `area_cm2`.
    fn cube_seen(colour: Colour, at: [f64; 2], area_cm2: f64) -> Detection {
        Detection {
            area_cm2,
            ..det(Class::Cube, colour, at)
        }
    }

    #[test]
    fn a_cube_is_held_carried_dropped_and_found_on_a_cross() {
        let mut tr = Tracker::new(TrackConfig::default());
        let cube = det(Class::Cube, Colour::Red, [0.6, 0.1]);
        let cross = det(Class::Cross, Colour::Pink, [0.4, -0.1]);
        let open = |p| Hand {
            position: p,
            holding: false,
        };
        let closed = |p| Hand {
            position: p,
            holding: true,
        };
        tr.update(open([0.3, 0.0]), Some(&[cube, cross]));
        assert_eq!(tr.tracks().len(), 2);
        // the gripper closes over the cube: held, from there
        tr.update(closed([0.605, 0.1]), None);
        let t = tr.tracks()[0];
        assert!(t.held && t.origin == Some([0.6, 0.1]));
        // carried: the cube is where the hand is, though the camera sees it elsewhere (higher up)
        tr.update(
            closed([0.45, 0.0]),
            Some(&[det(Class::Cube, Colour::Red, [0.46, 0.01]), cross]),
        );
        assert_eq!(tr.tracks()[0].position, [0.45, 0.0]);
        // released over the cross: on it, the cross occupied
        tr.update(open([0.41, -0.09]), None);
        let (c, x) = (tr.tracks()[0], tr.tracks()[1]);
        assert!(!c.held && c.on == Some(1) && x.on == Some(0), "{c:?} {x:?}");
        // a single far-away detection is not trusted; two in a row are
        let far = [det(Class::Cube, Colour::Red, [0.7, 0.25]), cross];
        tr.update(open([0.3, 0.0]), Some(&far));
        assert_eq!(tr.tracks()[0].position, [0.41, -0.09]);
        tr.update(open([0.3, 0.0]), Some(&far));
        assert_eq!(tr.tracks()[0].position, [0.7, 0.25]);
        assert_eq!(tr.tracks()[1].on, None);
    }

    #[test]
    fn a_cube_first_seen_under_the_hand_takes_its_fullest_view() {
        let mut tr = Tracker::new(TrackConfig::default());
        let hand = open_at([0.3, -0.021]);
        let seen = |at, area_cm2| cube_seen(Colour::Green, at, area_cm2);
        // the parked arm hides half of a cube 4.3 cm away: its centre shows 0.6 cm further off
        tr.update(hand, Some(&[seen([0.349, -0.017], 4.0)]));
        assert_eq!(tr.tracks()[0].position, [0.349, -0.017]);
        // the hand moves a little: the whole cube shows, the hand still within 5 cm
        let moved = open_at([0.31, 0.0]);
        tr.update(moved, Some(&[seen([0.343, -0.017], 8.4)]));
        assert_eq!(tr.tracks()[0].position, [0.343, -0.017]);
        // a smaller view under the hand again does not move it
        tr.update(hand, Some(&[seen([0.349, -0.016], 5.0)]));
        assert_eq!(tr.tracks()[0].position, [0.343, -0.017]);
        // seen with the hand away, it is tracked as any other
        let away = open_at([0.5, 0.1]);
        tr.update(away, Some(&[seen([0.344, -0.017], 8.4)]));
        tr.update(hand, Some(&[seen([0.347, -0.017], 8.4)]));
        assert_eq!(
            tr.tracks()[0].position,
            [0.344, -0.017],
            "frozen under the hand"
        );
    }

    #[test]
    fn a_cube_seen_once_bigger_than_it_is_still_follows_a_reset_table() {
        // a cube on a cross of its own colour shows as one bigger blob; then the table is reset
        let mut tr = Tracker::new(TrackConfig::default());
        let away = open_at([0.3, -0.021]);
        let seen = |at, area_cm2| cube_seen(Colour::Blue, at, area_cm2);
        tr.update(away, Some(&[seen([0.6, 0.0], 9.6)]));
        tr.update(away, Some(&[seen([0.45, 0.05], 21.0)]));
        tr.update(away, Some(&[seen([0.45, 0.05], 21.0)]));
        assert_eq!(tr.tracks()[0].position, [0.45, 0.05]);
        // the reset table: the cube elsewhere, its usual size
        tr.update(away, Some(&[seen([0.49, 0.123], 9.6)]));
        tr.update(away, Some(&[seen([0.49, 0.123], 9.6)]));
        assert_eq!(tr.tracks()[0].position, [0.49, 0.123]);
        // and a partial view where it lies still does not move it
        tr.update(away, Some(&[seen([0.495, 0.125], 4.0)]));
        assert_eq!(tr.tracks()[0].position, [0.49, 0.123]);
    }

    #[test]
    fn a_fragment_of_its_colour_elsewhere_does_not_move_a_hidden_cross() {
        // a blue cross under a green cube, and the blue cube under the gripper 5.2 cm from the hand:
        // the corner that shows reads as a small blue cross (as in an 8-trial sequence run)
        let mut tr = Tracker::new(TrackConfig::default());
        let away = open_at([0.3, -0.021]);
        let cross = |at, area_cm2| Detection {
            area_cm2,
            ..det(Class::Cross, Colour::Blue, at)
        };
        tr.update(away, Some(&[cross([0.542, 0.154], 13.2)]));
        let gripper = open_at([0.65, -0.15]);
        for _ in 0..5 {
            tr.update(gripper, Some(&[cross([0.699, -0.132], 3.2)]));
        }
        assert_eq!(tr.tracks()[0].position, [0.542, 0.154]);
        // the table reset: the whole cross elsewhere moves it
        tr.update(away, Some(&[cross([0.68, 0.06], 12.9)]));
        tr.update(away, Some(&[cross([0.68, 0.06], 12.9)]));
        assert_eq!(tr.tracks()[0].position, [0.68, 0.06]);
    }

    #[test]
    fn closing_over_nothing_holds_nothing() {
        let mut tr = Tracker::new(TrackConfig::default());
        tr.update(
            Hand {
                position: [0.3, 0.0],
                holding: false,
            },
            Some(&[det(Class::Cube, Colour::Green, [0.6, 0.1])]),
        );
        tr.update(
            Hand {
                position: [0.5, 0.0],
                holding: true,
            },
            None,
        );
        assert!(!tr.tracks()[0].held);
    }
}
