//! The names and the content of lock files: where they live ([`DEFAULT_LOCK_DIR`],
//! [`FALLBACK_LOCK_DIR`], [`default_lock_dir`]), what a device's lock file is called
//! ([`lock_file_name`], `LCK..` and the device path) and what it holds (the HDB PID,
//! [`hdb_content`], [`parse_hdb`]). Pure functions of their input (except for the folder check
//! of [`default_lock_dir`]); no file is created or read here.

use std::ffi::OsString;
use std::os::unix::ffi::{OsStrExt, OsStringExt};
use std::path::{Path, PathBuf};

/// The lock folder of the Filesystem Hierarchy Standard 3.0, where minicom, picocom and screen
/// look.
pub const DEFAULT_LOCK_DIR: &str = "/run/lock";
/// The older name, used where [`DEFAULT_LOCK_DIR`] does not exist.
pub const FALLBACK_LOCK_DIR: &str = "/var/lock";
/// The prefix of every UUCP lock file name.
pub const LOCK_PREFIX: &str = "LCK..";
/// The prefix of the temporary files a lock is built in before it is published.
pub(super) const TEMP_PREFIX: &str = "LTMP.";

/// [`DEFAULT_LOCK_DIR`] when it is a folder, else [`FALLBACK_LOCK_DIR`].
pub fn default_lock_dir() -> PathBuf {
    let run = Path::new(DEFAULT_LOCK_DIR);
    if run.is_dir() {
        run.to_path_buf()
    } else {
        PathBuf::from(FALLBACK_LOCK_DIR)
    }
}

/// The lock file name of a device path (symlinks already resolved): `LCK..` and the path
/// without `/dev/` (or, outside `/dev`, without its leading `/`), each further `/` as `_`.
/// `None` for a path that leaves no name (`/dev/`, `/`, empty).
pub fn lock_file_name(device: &Path) -> Option<OsString> {
    let bytes = device.as_os_str().as_bytes();
    let rest = bytes
        .strip_prefix(b"/dev/")
        .or_else(|| bytes.strip_prefix(b"/"))
        .unwrap_or(bytes);
    let rest: &[u8] = {
        let mut r = rest;
        while let Some(s) = r.strip_suffix(b"/") {
            r = s;
        }
        r
    };
    if rest.is_empty() || rest == b"." || rest == b".." {
        return None;
    }
    let mut name = LOCK_PREFIX.as_bytes().to_vec();
    name.extend(rest.iter().map(|&b| if b == b'/' { b'_' } else { b }));
    Some(OsString::from_vec(name))
}

/// The HDB content for `pid`: `printf("%10d\n", pid)`.
pub fn hdb_content(pid: u32) -> String {
    format!("{pid:>10}\n")
}

/// The PID a lock file holds: a decimal number with optional white space around it (HDB's
/// `%10d\n`, picocom's `%04d\n`), or exactly four bytes of a binary `int` (the old convention;
/// four bytes of text are text).
/// `None` for anything else, and for PIDs <= 0 or above `i32::MAX`, which no process has.
pub fn parse_hdb(content: &[u8]) -> Option<u32> {
    let text = content.trim_ascii();
    if !text.is_empty() && text.iter().all(u8::is_ascii_digit) {
        return std::str::from_utf8(text)
            .ok()?
            .parse::<u32>()
            .ok()
            .filter(|&p| p > 0 && i32::try_from(p).is_ok());
    }
    // Four bytes of text ("   \n", "abc\n") are text, not a binary PID.
    let text_like = |b: &u8| b.is_ascii_graphic() || b.is_ascii_whitespace();
    if content.iter().all(text_like) {
        return None;
    }
    let raw: [u8; 4] = content.try_into().ok()?;
    u32::try_from(i32::from_ne_bytes(raw))
        .ok()
        .filter(|&p| p > 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_picocom() {
        let n = |p: &str| lock_file_name(Path::new(p)).map(|s| s.to_string_lossy().into_owned());
        assert_eq!(n("/dev/ttyUSB0").as_deref(), Some("LCK..ttyUSB0"));
        assert_eq!(n("/dev/ttyACM3").as_deref(), Some("LCK..ttyACM3"));
        assert_eq!(n("/dev/pts/3").as_deref(), Some("LCK..pts_3"));
        assert_eq!(
            n("/dev/serial/by-id/usb-X-if00").as_deref(),
            Some("LCK..serial_by-id_usb-X-if00")
        );
        assert_eq!(n("/tmp/x/fake").as_deref(), Some("LCK..tmp_x_fake"));
        assert_eq!(n("/dev/ttyS1/").as_deref(), Some("LCK..ttyS1"));
        for none in ["/dev/", "/", "", "/dev/.."] {
            assert_eq!(n(none), None, "{none:?}");
        }
    }

    #[test]
    fn hdb_is_ten_columns_and_a_newline() {
        assert_eq!(hdb_content(1234), "      1234\n");
        assert_eq!(hdb_content(1234).len(), 11);
        assert_eq!(hdb_content(4_194_304), "   4194304\n");
    }

    #[test]
    fn hdb_parsing() {
        assert_eq!(parse_hdb(b"      1234\n"), Some(1234));
        assert_eq!(parse_hdb(hdb_content(77).as_bytes()), Some(77));
        assert_eq!(parse_hdb(b"0042\n"), Some(42), "picocom's %04d");
        assert_eq!(parse_hdb(b"99"), Some(99));
        assert_eq!(parse_hdb(&1234i32.to_ne_bytes()), Some(1234), "binary");
        for garbage in [
            &b""[..],
            b"\n",
            b"   \n",
            b"not a pid\n",
            b"12ab\n",
            b"-5\n",
            b"+5\n",
            b"0\n",
            b"          0\n",
            b"2147483648\n",
            b"99999999999999999999\n",
            b"12 34\n",
            b"abc\n",
            b"    ",
        ] {
            assert_eq!(
                parse_hdb(garbage),
                None,
                "{:?}",
                String::from_utf8_lossy(garbage)
            );
        }
        assert_eq!(parse_hdb(&(-7i32).to_ne_bytes()), None);
        assert_eq!(parse_hdb(&0i32.to_ne_bytes()), None);
    }
}
