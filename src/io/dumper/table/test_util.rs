//! Test-only helpers shared by the table tests: a log written to a fresh folder, read, or the
//! error reading it gives.

use std::path::PathBuf;

use nalgebra::Vector3;

use super::{read_imu_file, ImuFile, TableOptions};
use crate::io::FormatError;

/// `text` written to `name` in a fresh folder (kept alive by the returned guard).
pub(super) fn file(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    (dir, p)
}

pub(super) fn read(text: &str, opts: &TableOptions) -> Result<ImuFile, FormatError> {
    let (_d, p) = file("imu.csv", text);
    read_imu_file(&p, opts)
}

/// The error reading `text` gives, with the file named `imu.csv` (no folder).
pub(super) fn err(text: &str, opts: &TableOptions) -> String {
    let (d, p) = file("imu.csv", text);
    match read_imu_file(&p, opts) {
        Ok(f) => panic!("expected an error, read {} samples", f.acc.len()),
        Err(e) => e
            .to_string()
            .replace(&format!("{}/", d.path().display()), ""),
    }
}

pub(super) fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

pub(super) fn no_opts() -> TableOptions {
    TableOptions::default()
}
