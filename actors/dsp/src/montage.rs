//! Laplacian neighbour sets, derived from the electrode positions of [`aibmi_proto::montage`].

use crate::config::LaplacianRing;
use aibmi_proto::montage::{GRID_DEG, grid, position};

/// Azimuthal-equidistant projection around Cz, degrees: x right, y towards the nose.
fn projected(p: [f64; 3]) -> [f64; 2] {
    let polar = p[2].clamp(-1.0, 1.0).acos().to_degrees();
    let az = p[0].atan2(p[1]);
    [polar * az.sin(), polar * az.cos()]
}

/// Laplacian neighbours of each channel (indices into `labels`). In each of the four directions (front,
/// right, back, left) the neighbour is the channel `ring` steps away on the 10-10 grid (`C3` -> `F3`,
/// `Cz`, `P3`, `T7` for the next-nearest ring); where the grid has no such channel in the montage, the
/// channel closest to `ring` steps of arc in that direction, if one lies within half a step of it.
/// Channels without a position get no neighbours.
pub fn laplacian_neighbours(labels: &[String], ring: LaplacianRing) -> Vec<Vec<usize>> {
    let steps: i32 = match ring {
        LaplacianRing::Nearest => 1,
        LaplacianRing::NextNearest => 2,
    };
    let target = steps as f64 * GRID_DEG;
    let points: Vec<Option<[f64; 2]>> = labels.iter().map(|l| position(l).map(projected)).collect();
    let cells: Vec<Option<(i32, i32)>> = labels.iter().map(|l| grid(l)).collect();
    (0..labels.len())
        .map(|i| {
            let Some(pi) = points[i] else {
                return Vec::new();
            };
            // 0 = front, 1 = right, 2 = back, 3 = left.
            let mut best: [Option<(f64, usize)>; 4] = [None; 4];
            if let Some((r, c)) = cells[i] {
                let wanted = [
                    (r + steps, c),
                    (r, c + steps),
                    (r - steps, c),
                    (r, c - steps),
                ];
                for (q, cell) in wanted.iter().enumerate() {
                    best[q] = cells
                        .iter()
                        .position(|x| x.as_ref() == Some(cell))
                        .map(|j| (0.0, j));
                }
            }
            for (j, pj) in points.iter().enumerate() {
                let Some(pj) = pj else { continue };
                if i == j {
                    continue;
                }
                let (dx, dy) = (pj[0] - pi[0], pj[1] - pi[1]);
                let miss = ((dx * dx + dy * dy).sqrt() - target).abs();
                if miss > GRID_DEG / 2.0 {
                    continue;
                }
                let angle = dx.atan2(dy).to_degrees().rem_euclid(360.0);
                let quadrant = (((angle + 45.0) / 90.0) as usize) % 4;
                if best[quadrant].is_none_or(|(m, _)| miss < m) {
                    best[quadrant] = Some((miss, j));
                }
            }
            let mut n: Vec<usize> = best.iter().flatten().map(|&(_, j)| j).collect();
            n.sort_unstable();
            n.dedup();
            n
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_laplacian_of_c3_is_the_textbook_one() {
        let labels: Vec<String> = ["C3", "C1", "C5", "Cz", "T7", "FC3", "F3", "CP3", "P3", "C4"]
            .map(String::from)
            .to_vec();
        let n = laplacian_neighbours(&labels, LaplacianRing::NextNearest);
        let names: Vec<&str> = n[0].iter().map(|&j| labels[j].as_str()).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(sorted, vec!["Cz", "F3", "P3", "T7"]);
        let small = laplacian_neighbours(&labels, LaplacianRing::Nearest);
        let mut names: Vec<&str> = small[0].iter().map(|&j| labels[j].as_str()).collect();
        names.sort();
        assert_eq!(names, vec!["C1", "C5", "CP3", "FC3"]);
    }

    fn names(labels: &[String], n: &[usize]) -> Vec<String> {
        let mut v: Vec<String> = n.iter().map(|&j| labels[j].clone()).collect();
        v.sort();
        v
    }

    #[test]
    fn next_nearest_rings_on_the_study_cap_follow_the_grid() {
        let drop = ["Fp1", "Fpz", "Fp2", "M1", "M2"];
        let labels: Vec<String> = aibmi_proto::montage::WAVEGUARD_64
            .iter()
            .filter(|l| !drop.contains(l))
            .map(|l| l.to_string())
            .collect();
        assert_eq!(labels.len(), 58);
        let n = laplacian_neighbours(&labels, LaplacianRing::NextNearest);
        let of = |l: &str| names(&labels, &n[labels.iter().position(|x| x == l).unwrap()]);
        assert_eq!(of("Pz"), ["Cz", "Oz", "P3", "P4"]);
        assert_eq!(of("Cz"), ["C3", "C4", "Fz", "Pz"]);
        assert_eq!(of("C4"), ["Cz", "F4", "P4", "T8"]);
        // AFz and CPz (the reference) are not on the cap: the arc rule fills those directions
        let fcz = of("FCz");
        assert!(
            fcz.contains(&"FC3".to_string()) && fcz.contains(&"FC4".to_string()) && fcz.len() >= 3,
            "{fcz:?}"
        );
        for (i, set) in n.iter().enumerate() {
            assert!(
                set.len() >= 2,
                "{} has neighbours {:?}",
                labels[i],
                names(&labels, set)
            );
            assert!(!set.contains(&i));
        }
    }
}
