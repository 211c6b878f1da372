//! What a failed write means for the person at the robot: which fault it is (a full disk, a
//! quota, a read-only or failing file system, a lost permission, a removed folder), where, and
//! how much room the files need against what is free there.
//!
//! The recorder keeps its samples in memory while it retries, so these sentences are what a
//! person reads while deciding what to free or fix; they name the folder, not just the file,
//! because that is what one cleans up.

use std::io;
use std::path::{Path, PathBuf};

/// The kind of storage fault behind an I/O error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageFault {
    /// ENOSPC.
    Full,
    /// EDQUOT.
    Quota,
    /// EROFS: mounted (or remounted after errors) read-only.
    ReadOnly,
    /// EIO: the device failed or went away.
    DeviceError,
    /// EACCES, EPERM.
    Permission,
    /// ENOENT: a folder on the way was removed.
    Missing,
    /// Anything else.
    Other,
}

impl StorageFault {
    pub fn of(e: &io::Error) -> Self {
        match e.kind() {
            io::ErrorKind::StorageFull => Self::Full,
            io::ErrorKind::QuotaExceeded => Self::Quota,
            io::ErrorKind::ReadOnlyFilesystem => Self::ReadOnly,
            io::ErrorKind::PermissionDenied => Self::Permission,
            io::ErrorKind::NotFound => Self::Missing,
            // EIO has no kind of its own.
            _ if e.raw_os_error() == Some(5) => Self::DeviceError,
            _ => Self::Other,
        }
    }
}

/// The nearest folder of `path` that exists (`path` itself when it is one): where free space
/// and permissions are decided.
pub fn existing_folder(path: &Path) -> PathBuf {
    let mut p = if path.is_dir() {
        path.to_path_buf()
    } else {
        path.parent().map(Path::to_path_buf).unwrap_or_default()
    };
    loop {
        if p.as_os_str().is_empty() {
            return PathBuf::from(".");
        }
        if p.is_dir() {
            return p;
        }
        match p.parent() {
            Some(up) => p = up.to_path_buf(),
            None => return PathBuf::from("."),
        }
    }
}

/// Bytes an unprivileged writer can still use on the file system holding `path`'s nearest
/// existing folder; `None` when the system does not say.
pub fn free_bytes(path: &Path) -> Option<u64> {
    let st = nix::sys::statvfs::statvfs(&existing_folder(path)).ok()?;
    // Both are 32-bit on 32-bit targets (armhf robot PCs), 64-bit elsewhere.
    #[allow(clippy::useless_conversion)]
    let (blocks, size) = (
        u64::from(st.blocks_available()),
        u64::from(st.fragment_size()),
    );
    blocks.checked_mul(size)
}

/// `n` bytes for a person: `512 B`, `48.3 kB`, `39.6 MB`, `2.10 GB`.
pub fn human_bytes(n: u64) -> String {
    let x = n as f64;
    if n < 1000 {
        format!("{n} B")
    } else if x < 1e6 {
        format!("{:.1} kB", x / 1e3)
    } else if x < 1e9 {
        format!("{:.1} MB", x / 1e6)
    } else {
        format!("{:.2} GB", x / 1e9)
    }
}

/// One sentence on a failed write of `path`: what is wrong, where, and for a full disk or a
/// quota how much `needed` (bytes) is against what is free. `free` is passed in (from
/// [`free_bytes`]) so that the wording is testable.
pub fn explain(e: &io::Error, path: &Path, needed: Option<u64>, free: Option<u64>) -> String {
    let folder = existing_folder(path);
    let room = match (needed, free) {
        (Some(n), Some(f)) => format!(
            ": the files need {}, {} is free there",
            human_bytes(n),
            human_bytes(f)
        ),
        (Some(n), None) => format!(": the files need {}", human_bytes(n)),
        _ => String::new(),
    };
    match StorageFault::of(e) {
        StorageFault::Full => format!(
            "no space left on the file system of {}{room}; free some space there",
            folder.display()
        ),
        StorageFault::Quota => format!(
            "disk quota exceeded in {}{room}; free some of this user's files or raise the quota",
            folder.display()
        ),
        StorageFault::ReadOnly => format!(
            "{} is on a read-only file system (mounted read-only, or remounted so after errors); \
             remount it read-write or free another place",
            folder.display()
        ),
        StorageFault::DeviceError => format!(
            "I/O error writing {} ({e}): the storage device is failing or was removed",
            path.display()
        ),
        StorageFault::Permission => format!(
            "no permission to write {} ({e}); give this user write access to {}",
            path.display(),
            folder.display()
        ),
        StorageFault::Missing => format!(
            "a folder on the way to {} is gone ({e}); it is created again on the next try",
            path.display()
        ),
        StorageFault::Other => format!("writing {} failed: {e}", path.display()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn os(code: i32) -> io::Error {
        io::Error::from_raw_os_error(code)
    }

    #[test]
    fn every_fault_is_named_with_its_place() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("session/acc.txt");
        let d = dir.path().display().to_string();
        let full = explain(&os(28), &file, Some(39_600_000), Some(1_200_000));
        assert_eq!(
            full,
            format!(
                "no space left on the file system of {d}: the files need 39.6 MB, 1.2 MB is free there; free some space there"
            )
        );
        let quota = explain(&os(122), &file, Some(2_000), None);
        assert!(
            quota.starts_with(&format!(
                "disk quota exceeded in {d}: the files need 2.0 kB;"
            )),
            "{quota}"
        );
        let ro = explain(&os(30), &file, None, None);
        assert!(
            ro.starts_with(&format!("{d} is on a read-only file system")),
            "{ro}"
        );
        let eio = explain(&os(5), &file, None, None);
        assert!(
            eio.contains("the storage device is failing or was removed"),
            "{eio}"
        );
        assert!(eio.contains(&file.display().to_string()), "{eio}");
        let perm = explain(&os(13), &file, None, None);
        assert!(
            perm.contains(&format!("give this user write access to {d}")),
            "{perm}"
        );
        let gone = explain(&os(2), &file, None, None);
        assert!(gone.contains("created again on the next try"), "{gone}");
        assert_eq!(StorageFault::of(&os(1)), StorageFault::Permission);
        assert_eq!(StorageFault::of(&os(22)), StorageFault::Other);
    }

    #[test]
    fn the_place_is_the_nearest_folder_that_exists() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(existing_folder(&dir.path().join("a/b/c.txt")), dir.path());
        assert_eq!(existing_folder(dir.path()), dir.path());
        assert_eq!(existing_folder(Path::new("no_such_dir/x")), Path::new("."));
        assert!(free_bytes(dir.path()).is_some_and(|b| b > 0));
    }

    #[test]
    fn sizes_read_as_a_person_says_them() {
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(48_300), "48.3 kB");
        assert_eq!(human_bytes(39_600_000), "39.6 MB");
        assert_eq!(human_bytes(2_100_000_000), "2.10 GB");
    }
}
