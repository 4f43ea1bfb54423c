//! Electrode names and positions: the 10-10 labels of the caps AI-BMI knows, and positions derived from
//! the labels.
//!
//! Positions are not typed in: they follow from the 10-10 naming rule. The row prefix (`Fp`, `AF`, `F`,
//! `FC`/`FT`, `C`/`T`, `CP`/`TP`, `P`, `PO`, `O`, `I`) gives the distance from Cz along the midline in 10 %
//! steps of the nasion-inion arc (18 degrees each); the number gives the column (odd left, even right, `z`
//! midline); columns run in equal steps along the row's arc from its midline point to the circumference
//! (polar angle 72 degrees, at azimuth 90 - 18 * row degrees from the nose), which columns 7/8 reach.

/// Grid spacing of the 10-10 system on the unit sphere, degrees of arc.
pub const GRID_DEG: f64 = 18.0;

/// Normalises a label as files write it (`Fc5.`, `C3..`, ` CZ`) to 10-10 capitalisation (`FC5`, `C3`, `Cz`).
pub fn normalize_label(label: &str) -> String {
    let trimmed = label.trim().trim_end_matches('.');
    let upper = trimmed.to_ascii_uppercase();
    let split = upper
        .find(|c: char| c.is_ascii_digit() || c == 'Z')
        .unwrap_or(upper.len());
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
    let (wa, wb) = (
        ((1.0 - f) * omega).sin() / omega.sin(),
        (f * omega).sin() / omega.sin(),
    );
    [
        wa * a[0] + wb * b[0],
        wa * a[1] + wb * b[1],
        wa * a[2] + wb * b[2],
    ]
}

/// Grid coordinates of a 10-10 label: `(row, column)` in 10 % steps, row positive towards the nose
/// (Cz row 0, Fz row 2, Oz row -4), column positive to the right (C4 column 2, T7 column -4).
pub fn grid(label: &str) -> Option<(i32, i32)> {
    let upper = normalize_label(label).to_ascii_uppercase();
    let split = upper.find(|c: char| c.is_ascii_digit() || c == 'Z')?;
    let (prefix, column) = upper.split_at(split);
    let row = row_of(prefix)?;
    let col = match column {
        "Z" => 0,
        digits => {
            let n: i32 = digits.parse().ok().filter(|n| (1..=10).contains(n))?;
            let k = (n + 1) / 2;
            if n % 2 == 1 { -k } else { k }
        }
    };
    Some((row, col))
}

/// Position of a 10-10 electrode on the unit sphere (x right, y nose, z up through Cz; mastoids M1/M2
/// included), or `None` if the label is not a scalp site.
pub fn position(label: &str) -> Option<[f64; 3]> {
    if let Some(p) = mastoid(&normalize_label(label)) {
        return Some(p);
    }
    let (row, col) = grid(label)?;
    let (side, k) = (if col < 0 { -1.0 } else { 1.0 }, col.abs());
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

/// The ANT Neuro waveguard 64 cap of the study (10-10), as recorded against the CPz reference: 63 scalp
/// electrodes (M1 and M2 included; they are dropped before decoding).
pub const WAVEGUARD_64: [&str; 63] = [
    "Fp1", "Fpz", "Fp2", "F7", "F3", "Fz", "F4", "F8", "FC5", "FC1", "FC2", "FC6", "M1", "T7",
    "C3", "Cz", "C4", "T8", "M2", "CP5", "CP1", "CP2", "CP6", "P7", "P3", "Pz", "P4", "P8", "POz",
    "O1", "Oz", "O2", "AF7", "AF3", "AF4", "AF8", "F5", "F1", "F2", "F6", "FC3", "FCz", "FC4",
    "C5", "C1", "C2", "C6", "CP3", "CP4", "P5", "P1", "P2", "P6", "PO5", "PO3", "PO4", "PO6",
    "FT7", "FT8", "TP7", "TP8", "PO7", "PO8",
];

/// Approximate position of a mastoid electrode (M1 left, M2 right), which the 10-10 rule does not name:
/// below T7/T8 and behind, on the unit sphere.
fn mastoid(label: &str) -> Option<[f64; 3]> {
    let side = match label {
        "M1" => -1.0,
        "M2" => 1.0,
        _ => return None,
    };
    Some(unit(110.0, side * 110.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle(a: &str, b: &str) -> f64 {
        let (p, q) = (position(a).unwrap(), position(b).unwrap());
        (p[0] * q[0] + p[1] * q[1] + p[2] * q[2])
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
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
        let chord = 2.0
            * (72f64.to_radians().sin() * 9f64.to_radians().sin())
                .asin()
                .to_degrees();
        assert!((angle("Fpz", "Fp1") - chord).abs() < 1e-9);
        assert!((angle("T7", "T8") - 144.0).abs() < 1e-9);
        // left/right mirror
        let (l, r) = (position("C3").unwrap(), position("C4").unwrap());
        assert!((l[0] + r[0]).abs() < 1e-12 && (l[1] - r[1]).abs() < 1e-12);
        assert!(l[0] < 0.0, "odd numbers are on the left");
        assert!(position("EOG").is_none() && position("X11").is_none());
        assert!(WAVEGUARD_64.iter().all(|l| position(l).is_some()));
    }
}
