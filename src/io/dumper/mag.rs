//! The magnetometer's file of a session (`t mx my mz`, the dumper layout) read into a
//! [`MagRecording`] on the clock of the acc and gyr files.
//!
//! Invariant: the recording's stamps increase strictly. A stamp equal to the one before is a
//! repeat and is dropped (counted); a stamp that goes back is an error naming both lines.

use std::path::Path;

use super::reading::read_triad_file;
use crate::io::FormatError;
use crate::sample::MagRecording;

/// Read a magnetometer file; also returns how many repeated stamps were dropped.
pub fn read_mag_file(path: &Path) -> Result<(MagRecording, usize), FormatError> {
    let f = read_triad_file(path)?;
    let mut rec = MagRecording::default();
    let mut repeats = 0;
    for (i, (t, v)) in f.t_s.iter().zip(&f.xyz).enumerate() {
        match rec.t_s.last() {
            Some(prev) if t < prev => {
                return Err(FormatError::Unsorted {
                    path: path.to_path_buf(),
                    line: f.line_of(i),
                    prev_line: f.line_of(i - 1),
                    prev_s: *prev,
                    this_s: *t,
                })
            }
            Some(prev) if t == prev => repeats += 1,
            _ => rec.push(*t, *v),
        }
    }
    Ok((rec, repeats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeats_are_dropped_and_a_stamp_going_back_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("mag.txt");
        std::fs::write(&p, "0.00 1 2 3\n0.01 4 5 6\n0.01 4 5 6\n0.02 7 8 9\n").unwrap();
        let (m, repeats) = read_mag_file(&p).unwrap();
        assert_eq!((m.len(), repeats), (3, 1));
        assert_eq!(m.mag_raw[2], nalgebra::Vector3::new(7.0, 8.0, 9.0));
        std::fs::write(&p, "0.00 1 2 3\n0.02 4 5 6\n0.01 7 8 9\n").unwrap();
        let e = read_mag_file(&p).unwrap_err().to_string();
        assert!(e.contains("mag.txt:3") && e.contains("line 2"), "{e}");
    }
}
