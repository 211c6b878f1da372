//! The magnetometer's parameter file (`<mag_file>.<suffix>`), beside the IMU-TK files of the
//! accelerometer and gyroscope and in their style.
//!
//! ```text
//! s00 s01 s02        soft iron S: symmetric, det 1, in the magnetometer's frame; three rows
//! s10 s11 s12
//! s20 s21 s22
//!
//! r00 r01 r02        rotation R from the magnetometer's frame to the accelerometer's, det +1
//! r10 r11 r12
//! r20 r21 r22
//!
//! ox                 hard iron o, raw units, one value a line
//! oy
//! oz
//!
//! n                  the field's norm after S, raw units
//! dip                the field's dip below the horizontal, degrees
//! ```
//!
//! The calibrated field in the accelerometer's frame is `h = R S (m - o)`, of norm about `n`.
//! Values are written as in the IMU-TK files (shortest round-trip scientific form), so a file
//! reads back bit for bit. The reader skips blank lines and wants exactly this shape: every
//! row 3 finite numbers, every other line 1; `S` symmetric with det 1 and `R` a proper
//! rotation (both within [`TOLERANCE`], as a file rounded to 10 digits still is); each error
//! names the file and line.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use super::params::{exact, push_matrix};
use super::FormatError;
use crate::calib::mag::MagParams;
use crate::calib::model::from_rows;

/// How far `S` may be from symmetric with det 1, and `R` from a proper rotation.
pub const TOLERANCE: f64 = 1e-6;

/// The file's text.
pub fn text(p: &MagParams) -> Result<String, FormatError> {
    if !p.is_finite() {
        return Err(FormatError::Write {
            what: "the magnetometer parameters",
            source: std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "a magnetometer parameter is NaN or infinite",
            ),
        });
    }
    let mut s = String::with_capacity(512);
    push_matrix(&mut s, &p.soft_iron);
    s.push('\n');
    push_matrix(&mut s, &p.rotation);
    s.push('\n');
    for v in p.hard_iron.iter() {
        s.push_str(&exact(*v));
        s.push('\n');
    }
    s.push('\n');
    s.push_str(&exact(p.field_norm));
    s.push('\n');
    s.push_str(&exact(p.dip_rad.to_degrees()));
    s.push('\n');
    Ok(s)
}

/// What the reader expects on each of the file's 11 value lines.
fn describe(i: usize) -> String {
    let nth = |k: usize| ["1st", "2nd", "3rd"][k];
    match i {
        0..=2 => format!("the {} row of the soft iron S", nth(i)),
        3..=5 => format!("the {} row of the rotation R", nth(i - 3)),
        6..=8 => format!("the {} hard-iron value", nth(i - 6)),
        9 => "the field's norm".to_owned(),
        _ => "the dip in degrees".to_owned(),
    }
}

/// Parse a magnetometer parameter file.
pub fn parse(text: &str, path: &Path) -> Result<MagParams, FormatError> {
    let err = |line: usize, msg: String| FormatError::Params {
        path: path.to_path_buf(),
        line,
        msg,
    };
    let last_line = text.lines().count().max(1);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());
    let mut values: Vec<(usize, Vec<f64>)> = Vec::with_capacity(11);
    for i in 0..11 {
        let width = if i < 6 { 3 } else { 1 };
        let Some((no, line)) = lines.next() else {
            return Err(err(
                last_line,
                format!(
                    "the file ends where {} was expected (layout: 3 rows of S, 3 rows of R, 3 hard-iron lines, the norm, the dip)",
                    describe(i)
                ),
            ));
        };
        let tokens: Vec<&str> = line.split_whitespace().collect();
        if tokens.len() != width {
            return Err(err(
                no,
                format!(
                    "expected {} with {width} number{}, found {} value{}: `{}`",
                    describe(i),
                    if width == 1 { "" } else { "s" },
                    tokens.len(),
                    if tokens.len() == 1 { "" } else { "s" },
                    line.trim()
                ),
            ));
        }
        let mut row = Vec::with_capacity(width);
        for tok in tokens {
            match tok.parse::<f64>() {
                Ok(v) if v.is_finite() => row.push(v),
                _ => {
                    return Err(err(
                        no,
                        format!("{}: expected a finite number, found `{tok}`", describe(i)),
                    ))
                }
            }
        }
        values.push((no, row));
    }
    if let Some((no, line)) = lines.next() {
        return Err(err(
            no,
            format!(
                "unexpected `{}` after the dip (a magnetometer parameter file ends there)",
                line.trim()
            ),
        ));
    }
    let matrix = |first: usize| {
        let r = |k: usize| [values[k].1[0], values[k].1[1], values[k].1[2]];
        from_rows(&[r(first), r(first + 1), r(first + 2)])
    };
    let (s, r) = (matrix(0), matrix(3));
    if (s - s.transpose()).amax() > TOLERANCE || (s.determinant() - 1.0).abs() > TOLERANCE {
        return Err(err(
            values[0].0,
            format!(
                "the soft iron S must be symmetric with det 1 (found det {:.9}, largest asymmetry {:.2e})",
                s.determinant(),
                (s - s.transpose()).amax()
            ),
        ));
    }
    if (r * r.transpose() - Matrix3::identity()).amax() > TOLERANCE
        || (r.determinant() - 1.0).abs() > TOLERANCE
    {
        return Err(err(
            values[3].0,
            format!(
                "the rotation R must be a proper rotation (R R^T = I, det +1; found det {:.9})",
                r.determinant()
            ),
        ));
    }
    let norm = values[9].1[0];
    if norm <= 0.0 {
        return Err(err(
            values[9].0,
            format!("the field's norm must be positive, found {norm}"),
        ));
    }
    let dip = values[10].1[0];
    if dip.abs() > 90.0 {
        return Err(err(
            values[10].0,
            format!("the dip must be within -90..90 degrees, found {dip}"),
        ));
    }
    Ok(MagParams {
        hard_iron: Vector3::new(values[6].1[0], values[7].1[0], values[8].1[0]),
        soft_iron: s,
        rotation: r,
        field_norm: norm,
        dip_rad: dip.to_radians(),
    })
}

/// Load a magnetometer parameter file.
pub fn load(path: &Path) -> Result<MagParams, FormatError> {
    let text = std::fs::read_to_string(path).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn sample() -> MagParams {
        let m = Rotation3::from_euler_angles(0.1, -0.2, 2.0).into_inner()
            * Matrix3::new(1.02, 0.01, 0.0, 0.01, 0.97, -0.02, 0.0, -0.02, 1.01)
            / 300.0;
        MagParams::from_correction(&m, Vector3::new(512.5, -33.25, 700.0), 1.0, 1.05)
            .expect("valid")
    }

    #[test]
    fn reads_back_bit_for_bit() {
        let p = sample();
        let t = text(&p).unwrap();
        let back = parse(&t, Path::new("mag.txt.calib")).unwrap();
        assert_eq!(back.soft_iron, p.soft_iron);
        assert_eq!(back.rotation, p.rotation);
        assert_eq!(back.hard_iron, p.hard_iron);
        assert_eq!(back.field_norm, p.field_norm);
        assert!((back.dip_rad - p.dip_rad).abs() < 1e-15);
    }

    #[test]
    fn errors_name_the_line_and_what_was_expected() {
        let t = text(&sample()).unwrap();
        let path = Path::new("m.calib");
        let msg = |t: &str| parse(t, path).unwrap_err().to_string();
        let lines: Vec<&str> = t.lines().collect();
        // A row of R cut to two numbers (line 6).
        let mut bad = lines.clone();
        let short = bad[5].rsplit_once(' ').unwrap().0.to_owned();
        bad[5] = &short;
        let m = msg(&bad.join("\n"));
        assert!(
            m.contains("m.calib:6") && m.contains("the 2nd row of the rotation R"),
            "{m}"
        );
        // An improper rotation (a mirrored first row).
        let mut bad = lines.clone();
        let mirrored: String = bad[4]
            .split(' ')
            .map(|v| format!("{:e}", -v.parse::<f64>().unwrap()))
            .collect::<Vec<_>>()
            .join(" ");
        bad[4] = &mirrored;
        let m = msg(&bad.join("\n"));
        assert!(
            m.contains("m.calib:5") && m.contains("proper rotation"),
            "{m}"
        );
        // The file ends before the dip.
        let m = msg(&lines[..lines.len() - 1].join("\n"));
        assert!(m.contains("the dip in degrees"), "{m}");
        let m = msg(&format!("{t}1\n"));
        assert!(m.contains("after the dip"), "{m}");
    }
}
