//! Electrode positions derived from 10-10 labels, and the Laplacian neighbour sets derived from them.
//!
//! Positions are not typed in: they follow from the 10-10 naming rule. The row prefix (`Fp`, `AF`, `F`,
//! `FC`/`FT`, `C`/`T`, `CP`/`TP`, `P`, `PO`, `O`, `I`) gives the distance from Cz along the midline in 10 %
//! steps of the nasion-inion arc (18 degrees each); the number gives the column (odd left, even right, `z`
//! midline); columns run in equal steps along the row's arc from its midline point to the circumference
//! (polar angle 72 degrees, at azimuth 90 - 18 * row degrees from the nose), which columns 7/8 reach.

use crate::config::LaplacianRing;

/// Grid spacing of the 10-10 system on the unit sphere, degrees of arc.
pub const GRID_DEG: f64 = 18.0;

/// Normalises a label as files write it (`Fc5.`, `C3..`, ` CZ`) to 10-10 capitalisation (`FC5`, `C3`, `Cz`).
pub fn normalize_label(label: &str) -> String {
    let trimmed = label.trim().trim_end_matches('.');
    let upper = trimmed.to_ascii_uppercase();
    let split = upper.find(|c: char| c.is_ascii_digit() || c == 'Z').unwrap_or(upper.len());
    let (prefix, rest) = upper.split_at(split);
    let prefix = match prefix {
        "FP" => "Fp".to_string(),
        other => other.to_string(),
    };
    format!("{prefix}{}", rest.replace('Z', "z"))
}

/// Row of a prefix: 10 % steps anterior (+) or posterior (-) of Cz.
fn row_of(prefix: &str) -> Option<i32> {
    Some(match prefix {
        "FP" => 4,
        "AF" => 3,
        "F" => 2,
        "FC" | "FT" => 1,
        "C" | "T" => 0,
        "CP" | "TP" => -1,
        "P" => -2,
        "PO" => -3,
        "O" => -4,
        "I" => -5,
        _ => return None,
    })
}

fn unit(polar_deg: f64, azimuth_deg: f64) -> [f64; 3] {
    let (t, p) = (polar_deg.to_radians(), azimuth_deg.to_radians());
    [t.sin() * p.sin(), t.sin() * p.cos(), t.cos()]
}

fn slerp(a: [f64; 3], b: [f64; 3], f: f64) -> [f64; 3] {
    let dot = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0);
    let omega = dot.acos();
    if omega < 1e-12 {
        return a;
    }
    let (wa, wb) = (((1.0 - f) * omega).sin() / omega.sin(), (f * omega).sin() / omega.sin());
    [wa * a[0] + wb * b[0], wa * a[1] + wb * b[1], wa * a[2] + wb * b[2]]
}

/// Position of a 10-10 electrode on the unit sphere (x right, y nose, z up through Cz), or `None` if the
/// label is not a 10-10 scalp site.
pub fn position(label: &str) -> Option<[f64; 3]> {
    let upper = normalize_label(label).to_ascii_uppercase();
    let split = upper.find(|c: char| c.is_ascii_digit() || c == 'Z')?;
    let (prefix, column) = upper.split_at(split);
    let row = row_of(prefix)?;
    let (side, k) = match column {
        "Z" => (1.0, 0),
        digits => {
            let n: i32 = digits.parse().ok().filter(|n| (1..=10).contains(n))?;
            (if n % 2 == 1 { -1.0 } else { 1.0 }, (n + 1) / 2)
        }
    };
    let midline_polar = (row.abs() as f64 * GRID_DEG).min(90.0);
    let midline = unit(midline_polar, if row >= 0 { 0.0 } else { 180.0 });
    if row.abs() >= 5 {
        // Inion row: along the 90-degree circle, one grid step per column.
        return Some(unit(90.0, side * (180.0 - k as f64 * GRID_DEG)));
    }
    let steps = if row.abs() == 4 { 1.0 } else { 4.0 };
    let outer = unit(72.0, side * (90.0 - row as f64 * GRID_DEG));
    Some(slerp(midline, outer, k as f64 / steps))
}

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
            let Some(pi) = points[i] else { return Vec::new() };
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

    fn angle(a: &str, b: &str) -> f64 {
        let (p, q) = (position(a).unwrap(), position(b).unwrap());
        (p[0] * q[0] + p[1] * q[1] + p[2] * q[2]).clamp(-1.0, 1.0).acos().to_degrees()
    }

    #[test]
    fn labels_are_normalised() {
        assert_eq!(normalize_label("Fc5."), "FC5");
        assert_eq!(normalize_label("C3.."), "C3");
        assert_eq!(normalize_label("Fpz."), "Fpz");
        assert_eq!(normalize_label("CZ"), "Cz");
        assert_eq!(normalize_label("Afz."), "AFz");
    }

    #[test]
    fn positions_follow_the_ten_ten_geometry() {
        assert!(angle("Cz", "C3") - 36.0 < 1e-9 && angle("Cz", "C3") > 35.99);
        assert!((angle("Cz", "Fz") - 36.0).abs() < 1e-9);
        assert!((angle("Cz", "T7") - 72.0).abs() < 1e-9);
        assert!((angle("Cz", "Fpz") - 72.0).abs() < 1e-9);
        // Fpz and Fp1 lie 18 degrees of azimuth apart on the circle at 72 degrees from Cz
        let chord = 2.0 * (72f64.to_radians().sin() * 9f64.to_radians().sin()).asin().to_degrees();
        assert!((angle("Fpz", "Fp1") - chord).abs() < 1e-9);
        assert!((angle("T7", "T8") - 144.0).abs() < 1e-9);
        // left/right mirror
        let (l, r) = (position("C3").unwrap(), position("C4").unwrap());
        assert!((l[0] + r[0]).abs() < 1e-12 && (l[1] - r[1]).abs() < 1e-12);
        assert!(l[0] < 0.0, "odd numbers are on the left");
        assert!(position("EOG").is_none() && position("M1").is_none() && position("X11").is_none());
    }

    #[test]
    fn large_laplacian_of_c3_is_the_textbook_one() {
        let labels: Vec<String> =
            ["C3", "C1", "C5", "Cz", "T7", "FC3", "F3", "CP3", "P3", "C4"].map(String::from).to_vec();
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
