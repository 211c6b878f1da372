//! Session folders under a state directory, and the `latest` link.
//!
//! Layout:
//!
//! ```text
//! <root>/
//!   20261213T101233Z/      one folder per session (UTC start time; "-2", "-3"... on a clash)
//!     acc.txt  gyr.txt     the recording (IMUCalibDumper format)
//!     acc.txt.params  gyr.txt.params  acc.txt.params.json  acc_norm.svg ...
//!   latest -> 20261213T101233Z
//! ```
//!
//! Invariants:
//! - `latest` only ever names a session whose calibration files were all written (each of them
//!   durably, by the output writer) before the switch.
//! - The switch is one `rename` of a fresh symlink over `latest`, then an fsync of `<root>`: a
//!   reader of `latest/...` sees the old session or the new one, never a mix or a missing link
//!   (once a first session exists).
//! - The link is relative, so the tree can be copied or mounted elsewhere.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::io::durable::{self, DurableError};

/// The name of the link to the newest calibrated session.
pub const LATEST: &str = "latest";
/// File names inside a session folder.
pub const ACC_FILE: &str = "acc.txt";
pub const GYR_FILE: &str = "gyr.txt";
/// The magnetometer's, written only when readings arrived.
pub const MAG_FILE: &str = "mag.txt";

/// Civil UTC date and time of a Unix time: (year, month, day, hour, minute, second).
///
/// Days-to-civil on the proleptic Gregorian calendar (Howard Hinnant's algorithm), so no time
/// zone database is needed.
pub fn civil_utc(unix_s: i64) -> (i64, u32, u32, u32, u32, u32) {
    let (days, rem) = (unix_s.div_euclid(86_400), unix_s.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    // Every value below is in range by construction (rem < 86400, 1 <= m <= 12, 1 <= d <= 31).
    (
        y,
        m as u32,
        d as u32,
        (rem / 3600) as u32,
        ((rem / 60) % 60) as u32,
        (rem % 60) as u32,
    )
}

/// `20261213T101233Z`: sorts by time, and is a valid file name everywhere.
pub fn session_name(unix_s: i64) -> String {
    let (y, mo, d, h, mi, s) = civil_utc(unix_s);
    format!("{y:04}{mo:02}{d:02}T{h:02}{mi:02}{s:02}Z")
}

/// Create a new, empty session folder under `root` (created if needed) named for `unix_s`.
pub fn create_session(root: &Path, unix_s: i64) -> Result<PathBuf, DurableError> {
    durable::create_dir_all_durable(root)?;
    let base = session_name(unix_s);
    for n in 1..1000 {
        let name = if n == 1 {
            base.clone()
        } else {
            format!("{base}-{n}")
        };
        let dir = root.join(&name);
        match fs::create_dir(&dir) {
            Ok(()) => {
                durable::fsync_dir(root)?;
                return Ok(dir);
            }
            // Two starts within a second (a quick restart): take the next suffix.
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(DurableError::Io {
                    step: durable::Step::CreateFolder,
                    path: dir,
                    source: e,
                })
            }
        }
    }
    Err(DurableError::Io {
        step: durable::Step::CreateFolder,
        path: root.join(base),
        source: io::Error::new(io::ErrorKind::AlreadyExists, "999 sessions in one second"),
    })
}

/// Point `<root>/latest` at `session` (a folder directly under `root`), atomically.
pub fn point_latest(root: &Path, session: &Path) -> Result<(), DurableError> {
    let name = session.file_name().ok_or_else(|| DurableError::Io {
        step: durable::Step::Place,
        path: session.to_path_buf(),
        source: io::Error::new(io::ErrorKind::InvalidInput, "not a session folder"),
    })?;
    let tmp = root.join(format!(".{LATEST}.{}", std::process::id()));
    let io_err = |step, path: &Path| {
        let path = path.to_path_buf();
        move |source| DurableError::Io { step, path, source }
    };
    // A leftover from a crash between the two steps below.
    let _ = fs::remove_file(&tmp);
    std::os::unix::fs::symlink(name, &tmp).map_err(io_err(durable::Step::CreateTemp, &tmp))?;
    let target = root.join(LATEST);
    fs::rename(&tmp, &target).map_err(io_err(durable::Step::Place, &target))?;
    durable::fsync_dir(root)
}

/// The session `latest` names, if any.
pub fn latest(root: &Path) -> Option<PathBuf> {
    fs::read_link(root.join(LATEST)).ok().map(|t| root.join(t))
}

/// Session folders under `root` holding the crash journal of an interrupted recording.
pub fn interrupted_sessions(root: &Path) -> Vec<PathBuf> {
    let Ok(entries) = fs::read_dir(root) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .map(|e| e.path())
        .filter(|d| crate::io::journal::find_journal(&d.join(ACC_FILE)).is_some())
        .collect();
    found.sort();
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates_match_known_instants() {
        assert_eq!(civil_utc(0), (1970, 1, 1, 0, 0, 0));
        // 2000-02-29 (a leap day in a century leap year) 12:34:56.
        assert_eq!(civil_utc(951_827_696), (2000, 2, 29, 12, 34, 56));
        // 2026-12-13T10:12:33Z.
        assert_eq!(session_name(1_797_156_753), "20261213T101233Z");
        // Before the epoch.
        assert_eq!(civil_utc(-1), (1969, 12, 31, 23, 59, 59));
    }

    #[test]
    fn sessions_in_the_same_second_get_suffixes() {
        let d = tempfile::tempdir().unwrap();
        let root = d.path().join("state");
        let a = create_session(&root, 1_797_156_753).unwrap();
        let b = create_session(&root, 1_797_156_753).unwrap();
        assert_eq!(a.file_name().unwrap(), "20261213T101233Z");
        assert_eq!(b.file_name().unwrap(), "20261213T101233Z-2");
        assert!(a.is_dir() && b.is_dir());
    }

    #[test]
    fn latest_switches_atomically_to_a_relative_link() {
        let d = tempfile::tempdir().unwrap();
        let root = d.path();
        assert_eq!(latest(root), None);
        let a = create_session(root, 100).unwrap();
        fs::write(a.join("acc.txt.params"), "a").unwrap();
        point_latest(root, &a).unwrap();
        let b = create_session(root, 200).unwrap();
        fs::write(b.join("acc.txt.params"), "b").unwrap();
        point_latest(root, &b).unwrap();
        assert_eq!(
            fs::read_link(root.join(LATEST)).unwrap(),
            PathBuf::from(b.file_name().unwrap())
        );
        assert_eq!(
            fs::read_to_string(root.join("latest/acc.txt.params")).unwrap(),
            "b"
        );
        assert_eq!(latest(root), Some(b));
        // No temporary link is left behind.
        let names: Vec<_> = fs::read_dir(root)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 3, "{names:?}");
    }
}
