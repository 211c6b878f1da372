//! Words of the guide: board axes ([`BoardAxis`]), the short name of a direction in board axes
//! ([`up_label`]: "+Y", "+X-Z", "+X+Y+Z"), and the sentence of a suggestion.
//!
//! Labels name the nearest of the 26 directions a person can recognise on a box: the six
//! faces, the twelve edges between two faces and the eight corners. Every direction is within
//! about 27 degrees of one of them, so "until +X-Z points up" (the edge between +X and -Z up)
//! is always a followable stop.

use std::fmt;

use nalgebra::Vector3;

/// A board axis, the axis of a turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BoardAxis {
    X,
    Y,
    Z,
}

impl BoardAxis {
    pub const ALL: [BoardAxis; 3] = [BoardAxis::X, BoardAxis::Y, BoardAxis::Z];

    /// 0, 1, 2.
    pub fn index(self) -> usize {
        match self {
            BoardAxis::X => 0,
            BoardAxis::Y => 1,
            BoardAxis::Z => 2,
        }
    }

    /// The unit vector of the axis, board frame.
    pub fn unit(self) -> Vector3<f64> {
        let mut v = Vector3::zeros();
        v[self.index()] = 1.0;
        v
    }

    pub fn name(self) -> &'static str {
        match self {
            BoardAxis::X => "X",
            BoardAxis::Y => "Y",
            BoardAxis::Z => "Z",
        }
    }
}

impl fmt::Display for BoardAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The name of the face, edge or corner nearest to `dir` (board axes, need not be unit):
/// "+Y", "+X-Z", "-X+Y+Z". A zero or non-finite vector gives "?".
pub fn up_label(dir: &Vector3<f64>) -> String {
    let n = dir.norm();
    if !(n > 0.0 && n.is_finite()) {
        return "?".to_string();
    }
    let u = dir / n;
    // Candidates: every sign pattern over a non-empty subset of the axes (6 + 12 + 8 = 26).
    let mut best: Option<(f64, [i8; 3])> = None;
    for code in 0..27usize {
        let signs = [
            (code % 3) as i8 - 1,
            ((code / 3) % 3) as i8 - 1,
            ((code / 9) % 3) as i8 - 1,
        ];
        let v = Vector3::new(signs[0] as f64, signs[1] as f64, signs[2] as f64);
        let vn = v.norm();
        if vn == 0.0 {
            continue;
        }
        let c = u.dot(&v) / vn;
        if best.is_none_or(|(bc, _)| c > bc) {
            best = Some((c, signs));
        }
    }
    let Some((_, signs)) = best else {
        return "?".to_string();
    };
    let mut s = String::new();
    for (a, sign) in signs.iter().enumerate() {
        match sign {
            1 => s.push('+'),
            -1 => s.push('-'),
            _ => continue,
        }
        s.push_str(BoardAxis::ALL[a].name());
    }
    s
}

/// The sentence of a suggestion: "next: turn about X by about +70 deg until +Y points up"
/// (a face), "... until the +X-Z edge points up", "... until the -X+Y+Z corner points up".
/// The angle is signed by the right-hand rule about the board's axis (module docs).
pub fn sentence(axis: BoardAxis, angle_deg: f64, up_label: &str) -> String {
    let what = match up_label.chars().filter(|c| c.is_ascii_alphabetic()).count() {
        2 => format!("the {up_label} edge"),
        3 => format!("the {up_label} corner"),
        _ => up_label.to_string(),
    };
    format!("next: turn about {axis} by about {angle_deg:+.0} deg until {what} points up")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_edges_and_corners_are_named() {
        assert_eq!(up_label(&Vector3::new(0.0, 0.0, 1.0)), "+Z");
        assert_eq!(up_label(&Vector3::new(0.1, -0.98, 0.05)), "-Y");
        assert_eq!(up_label(&Vector3::new(1.0, 0.0, -1.0)), "+X-Z");
        assert_eq!(up_label(&Vector3::new(-1.0, 1.1, 0.9)), "-X+Y+Z");
        assert_eq!(up_label(&Vector3::zeros()), "?");
        assert_eq!(up_label(&Vector3::new(f64::NAN, 0.0, 1.0)), "?");
    }

    #[test]
    fn every_direction_is_near_a_label() {
        // The worst case of the 26 directions is about 27 degrees away.
        let mut worst: f64 = 0.0;
        for i in 0..40 {
            for j in 0..80 {
                let th = std::f64::consts::PI * (i as f64 + 0.5) / 40.0;
                let ph = std::f64::consts::TAU * j as f64 / 80.0;
                let u = Vector3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
                let l = up_label(&u);
                let mut v = Vector3::zeros();
                let mut sign = 1.0;
                for c in l.chars() {
                    match c {
                        '+' => sign = 1.0,
                        '-' => sign = -1.0,
                        'X' => v.x = sign,
                        'Y' => v.y = sign,
                        _ => v.z = sign,
                    }
                }
                worst = worst.max(u.angle(&v).to_degrees());
            }
        }
        assert!(worst < 28.0, "{worst}");
    }

    #[test]
    fn the_sentence_reads_with_a_signed_angle() {
        assert_eq!(
            sentence(BoardAxis::X, 70.0, "+Y"),
            "next: turn about X by about +70 deg until +Y points up"
        );
        assert_eq!(
            sentence(BoardAxis::Z, -45.0, "+X-Z"),
            "next: turn about Z by about -45 deg until the +X-Z edge points up"
        );
        assert_eq!(
            sentence(BoardAxis::Y, 85.0, "-X+Y+Z"),
            "next: turn about Y by about +85 deg until the -X+Y+Z corner points up"
        );
    }
}
