//! The gravity map: a few lines of text that show which way up the board has been held.
//!
//! ```text
//! up: +X [2] -X [ ] +Y [1] -Y [>] +Z [3] -Z [ ]
//! lon:  +X  .  +Y  .  -X  .  -Y  .
//! z+    *   .  2   .  .   .  .   .
//! z-    .   .  >   .  .   .  .   .
//! ```
//!
//! Line 1: each captured direction counts for its nearest face (a digit, `*` for ten or
//! more); `>` marks the face nearest the target. Lines 3 and 4: the upper (`z+`, up z >= 0) and
//! lower hemisphere in eight sectors of longitude (45 degrees each, centred on +X, +X+Y, +Y,
//! ... as line 2 names them), with the same marks. At most 4 lines, under 60 columns.

use nalgebra::Vector3;

/// Face names in the order of [`face_of`].
const FACES: [&str; 6] = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"];

/// The nearest face of a (non-zero) direction: 0..6 in the order +X, -X, +Y, -Y, +Z, -Z.
fn face_of(u: &Vector3<f64>) -> usize {
    let a = u.iamax();
    2 * a + usize::from(u[a] < 0.0)
}

/// Hemisphere (0 upper) and longitude sector (0..8, sector 0 centred on +X) of a direction.
fn cell_of(u: &Vector3<f64>) -> (usize, usize) {
    let lon = u.y.atan2(u.x).to_degrees().rem_euclid(360.0);
    let sector = (((lon + 22.5) / 45.0).floor() as usize) % 8;
    (usize::from(u.z < 0.0), sector)
}

fn mark(count: usize, target: bool) -> char {
    match (target, count) {
        (true, _) => '>',
        (false, 0) => '.',
        (false, n @ 1..=9) => char::from(b'0' + n as u8),
        _ => '*',
    }
}

fn usable(u: &Vector3<f64>) -> bool {
    let n = u.norm();
    n > 0.0 && n.is_finite()
}

/// The map of the captured up directions and, when given, the target (body frame; need not
/// be unit; zero or non-finite ones are left out).
pub fn gravity_map(captured: &[Vector3<f64>], target: Option<&Vector3<f64>>) -> Vec<String> {
    let target = target.filter(|t| usable(t));
    let mut faces = [0usize; 6];
    let mut cells = [[0usize; 8]; 2];
    for u in captured.iter().filter(|u| usable(u)) {
        faces[face_of(u)] += 1;
        let (h, s) = cell_of(u);
        cells[h][s] += 1;
    }
    let target_face = target.map(face_of);
    let target_cell = target.map(cell_of);
    let mut line1 = String::from("up:");
    for (i, name) in FACES.iter().enumerate() {
        let m = match mark(faces[i], target_face == Some(i)) {
            '.' => ' ',
            c => c,
        };
        line1.push_str(&format!(" {name} [{m}]"));
    }
    let mut lines = vec![line1, "lon:  +X  .  +Y  .  -X  .  -Y  .".to_string()];
    for (h, name) in ["z+", "z-"].iter().enumerate() {
        let mut l = format!("{name}  ");
        for (s, n) in cells[h].iter().enumerate() {
            let m = mark(*n, target_cell == Some((h, s)));
            l.push_str(&format!("  {m}"));
        }
        // Columns line up with line 2's names (three characters per sector).
        lines.push(l.trim_end().to_string());
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_captured_faces_and_the_target() {
        let captured = [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.1, 0.0, 0.99),
            Vector3::new(0.9, 0.1, 0.1),
            Vector3::new(0.0, 0.0, f64::NAN),
        ];
        let target = Vector3::new(0.0, -1.0, 0.2);
        let map = gravity_map(&captured, Some(&target));
        assert_eq!(map.len(), 4);
        assert_eq!(map[0], "up: +X [1] -X [ ] +Y [ ] -Y [>] +Z [2] -Z [ ]");
        assert_eq!(map[1], "lon:  +X  .  +Y  .  -X  .  -Y  .");
        assert_eq!(map[2], "z+    3  .  .  .  .  .  >  .");
        assert_eq!(map[3], "z-    .  .  .  .  .  .  .  .");
        assert!(map.iter().all(|l| l.chars().count() <= 60));
    }

    #[test]
    fn many_poses_and_no_target() {
        let captured = vec![Vector3::new(-1.0, 0.0, -0.1); 12];
        let map = gravity_map(&captured, None);
        assert_eq!(map[0], "up: +X [ ] -X [*] +Y [ ] -Y [ ] +Z [ ] -Z [ ]");
        assert_eq!(map[3], "z-    .  .  .  .  *  .  .  .");
        assert!(gravity_map(&[], None)[0].contains("+X [ ]"));
    }
}
