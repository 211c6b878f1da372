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
//!
//! With a magnetometer, [`field_line`] counts the field's directions the same way
//! (`field: +X [3] -X [1] ...`, in the board's axes): the line goes below line 1.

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

/// `label` and the six faces' marks: ` +X [2] -X [ ] ...`.
fn faces_line(label: &str, faces: &[usize; 6], target_face: Option<usize>) -> String {
    let mut line = String::from(label);
    for (i, name) in FACES.iter().enumerate() {
        let m = match mark(faces[i], target_face == Some(i)) {
            '.' => ' ',
            c => c,
        };
        line.push_str(&format!(" {name} [{m}]"));
    }
    line
}

/// The line of the field directions (body frame; zero or non-finite ones left out), each
/// counted for its nearest face.
pub fn field_line(field: &[Vector3<f64>]) -> String {
    let mut faces = [0usize; 6];
    for u in field.iter().filter(|u| usable(u)) {
        faces[face_of(u)] += 1;
    }
    faces_line("field:", &faces, None)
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
    let target_cell = target.map(cell_of);
    let line1 = faces_line("up:", &faces, target.map(face_of));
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

    #[test]
    fn the_field_line_counts_faces_as_the_up_line() {
        let mut field = vec![Vector3::new(0.2, 0.3, -0.9); 11];
        field.push(Vector3::new(-0.5, 0.4, 0.1));
        field.push(Vector3::new(0.0, -0.7, 0.69));
        field.push(Vector3::zeros());
        assert_eq!(
            field_line(&field),
            "field: +X [ ] -X [1] +Y [ ] -Y [1] +Z [ ] -Z [*]"
        );
        assert_eq!(
            field_line(&[]),
            "field: +X [ ] -X [ ] +Y [ ] -Y [ ] +Z [ ] -Z [ ]"
        );
    }
}
