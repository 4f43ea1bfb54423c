//! The safety envelope (SPEC 9): whatever is commanded, the velocity the arm gets keeps the end
//! effector inside the workspace polygon, at or under the speed limit, and stops when no valid command
//! came for the deadman time. Non-finite commands are refused (the last valid one stays the last).

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::workspace::Polygon;
use crate::zlaw::ZLaw;

/// How far outside the polygon a position may test and still count as on its edge (m).
const EDGE_TOLERANCE_M: f64 = 1e-9;

/// The envelope's limits (SPEC 6 and 9).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvelopeConfig {
    /// Where the end effector may be (table plane, m).
    pub workspace: Polygon,
    /// Maximum 2-D speed (m/s; SPEC: 5 cm/s).
    pub max_speed: f64,
    /// Stop when no valid command arrived for this long (s; SPEC: 200 ms).
    pub deadman_s: f64,
    /// The height law.
    pub zlaw: ZLaw,
}

impl Default for EnvelopeConfig {
    fn default() -> Self {
        EnvelopeConfig {
            workspace: Polygon::spec(),
            max_speed: 0.05,
            deadman_s: 0.2,
            zlaw: ZLaw::default(),
        }
    }
}

/// What the envelope changed in a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Limit {
    /// A command with a NaN or infinite component: refused.
    NotFinite,
    /// No valid command for the deadman time: stopped.
    Deadman,
    /// Faster than the limit: scaled down.
    Speed,
    /// It would have left the workspace: held at its edge.
    Workspace,
}

/// The velocity the arm gets for the next interval and what was limited to get it.
#[derive(Debug, Clone, PartialEq)]
pub struct Limited {
    /// 2-D endpoint velocity (m/s).
    pub velocity: Vec2,
    /// The limits that acted, in the order they were applied.
    pub limits: Vec<Limit>,
}

/// The envelope: the limits and the last valid command.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Envelope {
    cfg: EnvelopeConfig,
    last: Option<(f64, Vec2)>,
}

impl Envelope {
    /// An envelope with no command yet (the arm holds still).
    pub fn new(cfg: EnvelopeConfig) -> Envelope {
        Envelope { cfg, last: None }
    }

    /// The limits.
    pub fn config(&self) -> &EnvelopeConfig {
        &self.cfg
    }

    /// A command `velocity` (m/s) that arrived at `now_s`. A non-finite one is refused: it neither
    /// moves the arm nor refreshes the deadman.
    pub fn command(&mut self, now_s: f64, velocity: Vec2) -> Result<(), Limit> {
        if !(now_s.is_finite() && velocity[0].is_finite() && velocity[1].is_finite()) {
            return Err(Limit::NotFinite);
        }
        self.last = Some((now_s, velocity));
        Ok(())
    }

    /// Forget the last command (the arm holds still until the next one).
    pub fn stop(&mut self) {
        self.last = None;
    }

    /// The velocity to apply from `now_s` for `dt` seconds with the end effector at `position`.
    pub fn velocity(&self, now_s: f64, position: Vec2, dt: f64) -> Limited {
        let (commanded, stale) = match self.last {
            Some((t, v)) if now_s - t <= self.cfg.deadman_s => (v, false),
            Some(_) => ([0.0, 0.0], true),
            None => ([0.0, 0.0], false),
        };
        let mut limited = self.limit(commanded, position, dt);
        if stale {
            limited.limits.insert(0, Limit::Deadman);
        }
        limited
    }

    /// `commanded` (m/s, finite) held to the speed limit and the workspace from `position` for `dt`
    /// seconds: the part of the envelope that needs no command history (the driver's own flights use it).
    pub fn limit(&self, commanded: Vec2, position: Vec2, dt: f64) -> Limited {
        let mut limits = Vec::new();
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 1e-3 };
        let commanded = if commanded[0].is_finite() && commanded[1].is_finite() {
            commanded
        } else {
            limits.push(Limit::NotFinite);
            [0.0, 0.0]
        };
        let ws = &self.cfg.workspace;
        let max = self.cfg.max_speed.max(0.0);
        let inside = ws.clamp(position);
        // a point the clamp put on a slanted edge may test outside by rounding (1e-17 m): it is on
        // the edge, not outside, or the hand would stay pinned there whatever is commanded
        let outside = (inside[0] - position[0]).hypot(inside[1] - position[1]) > EDGE_TOLERANCE_M;
        let mut v = if outside {
            // outside (a real arm switched on elsewhere): back to the nearest edge point, whatever
            // was commanded
            limits.push(Limit::Workspace);
            [
                (inside[0] - position[0]) / dt,
                (inside[1] - position[1]) / dt,
            ]
        } else {
            commanded
        };
        let speed = v[0].hypot(v[1]);
        if speed > max {
            if !outside {
                limits.push(Limit::Speed);
            }
            v = [v[0] * max / speed, v[1] * max / speed];
        }
        if !outside {
            let next = [position[0] + v[0] * dt, position[1] + v[1] * dt];
            let held = ws.clamp(next);
            if (held[0] - next[0]).hypot(held[1] - next[1]) > EDGE_TOLERANCE_M {
                limits.push(Limit::Workspace);
                // the projection onto a convex set moves no farther than the step: still under the limit
                v = [(held[0] - position[0]) / dt, (held[1] - position[1]) / dt];
            }
        }
        Limited {
            velocity: v,
            limits,
        }
    }

    /// The height the law gives at `position` with these eligible objects (m).
    pub fn z_at(&self, position: Vec2, objects: &[Vec2]) -> f64 {
        self.cfg.zlaw.z_at(position, objects)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env() -> Envelope {
        Envelope::new(EnvelopeConfig::default())
    }

    #[test]
    fn a_hand_on_a_slanted_edge_moves_off_it_when_told() {
        let e = env();
        let ws = &e.config().workspace;
        // the clamp puts this on the (0.75, 0.15) - (0.6, 0.31) edge, where rounding may test it outside
        let on_edge = ws.clamp([0.8, 0.3]);
        let inward = e.limit([-0.05, -0.02], on_edge, 0.05);
        assert!(
            inward.velocity[0] < -0.04 && inward.velocity[1] < -0.01,
            "pinned to the edge: {inward:?}"
        );
        assert!(!inward.limits.contains(&Limit::Workspace), "{inward:?}");
        // outward it slides along the edge, still inside
        let out = e.limit([0.05, 0.05], on_edge, 0.05);
        let next = [
            on_edge[0] + out.velocity[0] * 0.05,
            on_edge[1] + out.velocity[1] * 0.05,
        ];
        assert!(ws.contains(next, 1e-9), "{next:?}");
    }

    #[test]
    fn fast_commands_are_scaled_to_five_centimetres_per_second() {
        let mut e = env();
        e.command(0.0, [3.0, 4.0]).unwrap();
        let l = e.velocity(0.0, [0.45, 0.0], 0.001);
        assert!((l.velocity[0] - 0.03).abs() < 1e-12 && (l.velocity[1] - 0.04).abs() < 1e-12);
        assert_eq!(l.limits, vec![Limit::Speed]);
        e.command(0.0, [0.01, 0.0]).unwrap();
        assert_eq!(e.velocity(0.0, [0.45, 0.0], 0.001).velocity, [0.01, 0.0]);
    }

    #[test]
    fn the_deadman_stops_after_200_ms_and_nan_does_not_refresh_it() {
        let mut e = env();
        assert_eq!(e.velocity(0.0, [0.45, 0.0], 0.001).velocity, [0.0, 0.0]);
        e.command(1.0, [0.02, 0.0]).unwrap();
        assert_eq!(e.velocity(1.2, [0.45, 0.0], 0.001).velocity, [0.02, 0.0]);
        assert_eq!(e.command(1.15, [f64::NAN, 0.0]), Err(Limit::NotFinite));
        assert_eq!(e.command(1.15, [0.0, f64::INFINITY]), Err(Limit::NotFinite));
        let l = e.velocity(1.2001, [0.45, 0.0], 0.001);
        assert_eq!(l.velocity, [0.0, 0.0]);
        assert_eq!(l.limits, vec![Limit::Deadman]);
    }

    #[test]
    fn the_edge_holds_and_an_arm_outside_comes_back() {
        let mut e = env();
        e.command(0.0, [0.0, -0.05]).unwrap();
        // 1 mm from the lower edge, a 100 ms step would go 5 mm: only the 1 mm is allowed
        let l = e.velocity(0.0, [0.45, -0.309], 0.1);
        assert!((l.velocity[1] + 0.01).abs() < 1e-9, "{l:?}");
        assert!(l.limits.contains(&Limit::Workspace));
        // outside by 10 cm: back toward the edge at the speed limit, whatever was commanded
        e.command(0.0, [0.0, -0.05]).unwrap();
        let l = e.velocity(0.0, [0.45, -0.41], 0.01);
        assert!(
            (l.velocity[1] - 0.05).abs() < 1e-12 && l.velocity[0].abs() < 1e-12,
            "{l:?}"
        );
    }
}
