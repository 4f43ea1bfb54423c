//! Steering around what must not be touched: a participant who knows that the vision copilot acts on
//! any cube or cross the hand comes near heads for a point beside such an object when the straight
//! way to the goal passes too close to it.

/// The point to head for from `p` on the way to `goal`, keeping `clearance` from each of `avoid`
/// (all in screen units): the goal itself when the straight way keeps clear; otherwise a point
/// `clearance` beyond the side of the first object in the way, on the side the way passes it.
/// An object within `clearance` of the goal is not steered around (the hand must come close to
/// it anyway), nor is one behind the hand.
pub fn aim(p: [f64; 2], goal: [f64; 2], avoid: &[[f64; 2]], clearance: f64) -> [f64; 2] {
    let d = [goal[0] - p[0], goal[1] - p[1]];
    let len = d[0].hypot(d[1]);
    if clearance <= 0.0 || len < 1e-9 {
        return goal;
    }
    let u = [d[0] / len, d[1] / len];
    let in_the_way = avoid
        .iter()
        .filter(|o| (o[0] - goal[0]).hypot(o[1] - goal[1]) >= clearance)
        .filter_map(|o| {
            let r = [o[0] - p[0], o[1] - p[1]];
            let along = r[0] * u[0] + r[1] * u[1];
            // signed distance of the object to the left of the way
            let side = u[0] * r[1] - u[1] * r[0];
            (along > 0.0 && along < len && side.abs() < clearance).then_some((along, side, *o))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let Some((_, side, o)) = in_the_way else {
        return goal;
    };
    // pass on the side the way already lies (to the right of an object on the left); a point just
    // beyond the clearance, so the hand heads past the object rather than grazing it
    let s = if side > 0.0 { -1.0 } else { 1.0 };
    let normal = [-u[1] * s, u[0] * s];
    let reach = 1.25 * clearance;
    [o[0] + normal[0] * reach, o[1] + normal[1] * reach]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    /// Follows `aim` at `step` per tick from `start` to `goal`; the closest approach to `o` and
    /// whether the goal was reached.
    fn follow(start: [f64; 2], goal: [f64; 2], avoid: &[[f64; 2]], clearance: f64) -> (f64, bool) {
        let step = 0.005;
        let mut p = start;
        let mut closest = f64::INFINITY;
        for _ in 0..2000 {
            if dist(p, goal) < step {
                return (closest, true);
            }
            let a = aim(p, goal, avoid, clearance);
            let n = dist(a, p);
            p = [
                p[0] + (a[0] - p[0]) / n * step,
                p[1] + (a[1] - p[1]) / n * step,
            ];
            closest = avoid.iter().map(|&o| dist(o, p)).fold(closest, f64::min);
        }
        (closest, false)
    }

    #[test]
    fn a_clear_way_heads_for_the_goal() {
        let g = [0.5, 0.0];
        assert_eq!(aim([0.0, 0.0], g, &[], 0.15), g);
        // beside the way, behind the hand, beyond the goal, or next to the goal: straight on
        let beside = [[0.25, 0.2], [-0.2, 0.0], [0.8, 0.0], [0.45, 0.05]];
        assert_eq!(aim([0.0, 0.0], g, &beside, 0.15), g);
        assert_eq!(aim([0.0, 0.0], g, &[[0.25, 0.0]], 0.0), g, "no clearance");
    }

    #[test]
    fn an_object_in_the_way_is_passed_on_the_side_the_way_lies() {
        let g = [0.6, 0.0];
        // the object a little above the way: pass below it
        let a = aim([0.0, 0.0], g, &[[0.3, 0.02]], 0.15);
        assert!(a[1] < 0.02 - 0.15, "{a:?}");
        let b = aim([0.0, 0.0], g, &[[0.3, -0.02]], 0.15);
        assert!(b[1] > -0.02 + 0.15, "{b:?}");
        // the first of two in the way
        let c = aim([0.0, 0.0], g, &[[0.45, 0.01], [0.2, 0.01]], 0.1);
        assert!((c[0] - 0.2).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn following_the_aim_keeps_clear_of_every_object_and_reaches_the_goal() {
        let clearance = 0.15;
        for (start, goal, avoid) in [
            ([0.0, 0.0], [0.6, 0.0], vec![[0.3, 0.0]]),
            ([0.0, 0.0], [0.6, 0.0], vec![[0.3, 0.05]]),
            ([0.0, 0.0], [0.6, 0.6], vec![[0.3, 0.3], [0.45, 0.4]]),
            (
                [-0.5, 0.2],
                [0.5, -0.2],
                vec![[-0.2, 0.1], [0.1, -0.05], [0.3, -0.1]],
            ),
        ] {
            let (closest, reached) = follow(start, goal, &avoid, clearance);
            assert!(reached, "{start:?} -> {goal:?} around {avoid:?}");
            // the copilot acts inside half the clearance (the participant keeps twice its reach)
            assert!(
                closest > 0.5 * clearance,
                "{start:?} -> {goal:?}: {closest:.3} from {avoid:?}"
            );
            // straight at the goal instead comes within reach of the first
            assert!(follow(start, goal, &avoid, 0.0).0 < 0.5 * clearance);
        }
    }
}
