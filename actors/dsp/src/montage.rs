//! Laplacian neighbour sets, derived from the electrode positions of [`aibmi_proto::montage`].

use crate::config::LaplacianRing;
use aibmi_proto::montage::{GRID_DEG, position};

/// Azimuthal-equidistant projection around Cz, degrees: x right, y towards the nose.
fn projected(p: [f64; 3]) -> [f64; 2] {
    let polar = p[2].clamp(-1.0, 1.0).acos().to_degrees();
    let az = p[0].atan2(p[1]);
    [polar * az.sin(), polar * az.cos()]
}

/// Laplacian neighbours of each channel (indices into `labels`), derived from positions: in each of the
/// four directions (front, right, back, left) the channel closest to `ring` grid steps away, if one lies
/// within half a step of it. Channels without a position get no neighbours.
pub fn laplacian_neighbours(labels: &[String], ring: LaplacianRing) -> Vec<Vec<usize>> {
    let steps = match ring {
        LaplacianRing::Nearest => 1.0,
        LaplacianRing::NextNearest => 2.0,
    };
    let target = steps * GRID_DEG;
    let points: Vec<Option<[f64; 2]>> = labels.iter().map(|l| position(l).map(projected)).collect();
    (0..labels.len())
        .map(|i| {
            let Some(pi) = points[i] else {
                return Vec::new();
            };
            let mut best: [Option<(f64, usize)>; 4] = [None; 4];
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
                // 0 = front, 1 = right, 2 = back, 3 = left.
                let angle = dx.atan2(dy).to_degrees().rem_euclid(360.0);
                let quadrant = (((angle + 45.0) / 90.0) as usize) % 4;
                if best[quadrant].is_none_or(|(m, _)| miss < m) {
                    best[quadrant] = Some((miss, j));
                }
            }
            let mut n: Vec<usize> = best.iter().flatten().map(|&(_, j)| j).collect();
            n.sort_unstable();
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
}
