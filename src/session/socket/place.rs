//! Where sessions publish their watch sockets, and how `watch` finds them.
//!
//! A session's socket is `<folder>/watch.sock`, and the folder's name is the session's
//! instance name:
//! - under systemd, the unit's runtime directory (`$RUNTIME_DIRECTORY`, set by
//!   `RuntimeDirectory=imu-dumper/%i`: `/run/imu-dumper/imu0` for `imu-dumper@imu0`), one per
//!   instance so that one instance stopping does not remove another's socket;
//! - run by hand, `<root>/<device name>` (`ttyUSB0`), where the root is
//!   `$IMU_DUMPER_RUNTIME_DIR` when set, else `$XDG_RUNTIME_DIR/imu-dumper` (the user's
//!   runtime folder: that user and root can connect), else `/tmp/imu-dumper-<uid>`.
//!
//! Folders this module creates are mode 0700 and must be the user's own: a folder someone
//! else made (in `/tmp`, say) is refused, never used.
//!
//! `watch` looks in `$IMU_DUMPER_RUNTIME_DIR` alone when it is set; otherwise in
//! `/run/imu-dumper`, the user's roots above and, for root, every user's.

use std::io;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// The socket's file name in a session's folder.
pub const SOCKET: &str = "watch.sock";
/// The services' runtime directories are below this.
pub const SERVICE_ROOT: &str = "/run/imu-dumper";

fn uid() -> u32 {
    nix::unistd::getuid().as_raw()
}

fn env_dir(name: &str) -> Option<PathBuf> {
    std::env::var_os(name)
        .and_then(|v| std::env::split_paths(&v).next())
        .filter(|p| p.is_absolute())
}

/// The root of the folders of sessions run by hand.
pub fn user_root() -> PathBuf {
    if let Some(d) = env_dir("IMU_DUMPER_RUNTIME_DIR") {
        return d;
    }
    match env_dir("XDG_RUNTIME_DIR") {
        Some(d) => d.join("imu-dumper"),
        None => std::env::temp_dir().join(format!("imu-dumper-{}", uid())),
    }
}

/// The folder a session on `port` publishes in, and its instance name.
pub fn session_folder(port: &Path) -> (PathBuf, String) {
    if let Some(d) = env_dir("RUNTIME_DIRECTORY") {
        let name = d.file_name().map_or_else(
            || "imu-dumper".to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        return (d, name);
    }
    let name = port
        .file_name()
        .map_or_else(|| "imu".to_string(), |n| n.to_string_lossy().into_owned());
    (user_root().join(&name), name)
}

/// Make `dir` (and the root above it) for our own use: created 0700 when missing; one that
/// exists must be a folder of ours (not a symbolic link), else it is refused. The service's
/// runtime directory is systemd's and used as it is.
pub fn prepare(dir: &Path) -> io::Result<()> {
    if env_dir("RUNTIME_DIRECTORY").as_deref() == Some(dir) {
        return Ok(());
    }
    let own = |p: &Path| -> io::Result<()> {
        match std::fs::symlink_metadata(p) {
            Ok(m) if m.file_type().is_dir() && m.uid() == uid() => Ok(()),
            Ok(m) if m.file_type().is_dir() => Err(io::Error::new(
                io::ErrorKind::PermissionDenied,
                format!(
                    "{} belongs to user {}, not to us: not publishing there",
                    p.display(),
                    m.uid()
                ),
            )),
            Ok(_) => Err(io::Error::new(
                io::ErrorKind::AlreadyExists,
                format!("{} is not a folder", p.display()),
            )),
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                std::fs::DirBuilder::new().mode(0o700).create(p)?;
                std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o700))
            }
            Err(e) => Err(e),
        }
    };
    if let Some(root) = dir.parent() {
        if !root.exists() {
            std::fs::DirBuilder::new()
                .recursive(true)
                .mode(0o700)
                .create(root)?;
        }
    }
    own(dir)
}

/// A session folder `watch` found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    pub instance: String,
    pub socket: PathBuf,
}

/// What a search of the roots gave.
#[derive(Debug, Default)]
pub struct Search {
    /// Folders with a socket in them (live or left by a crash: connecting tells).
    pub found: Vec<Found>,
    /// Folders that exist but cannot be looked into (another user's, a group we are not in).
    pub denied: Vec<PathBuf>,
    /// The roots looked in.
    pub roots: Vec<PathBuf>,
}

/// The roots `watch` looks in.
pub fn roots() -> Vec<PathBuf> {
    if let Some(d) = env_dir("IMU_DUMPER_RUNTIME_DIR") {
        return vec![d];
    }
    let mut roots = vec![PathBuf::from(SERVICE_ROOT)];
    if let Some(d) = env_dir("XDG_RUNTIME_DIR") {
        roots.push(d.join("imu-dumper"));
    }
    roots.push(std::env::temp_dir().join(format!("imu-dumper-{}", uid())));
    if uid() == 0 {
        if let Ok(users) = std::fs::read_dir("/run/user") {
            let mut more: Vec<PathBuf> = users
                .flatten()
                .map(|u| u.path().join("imu-dumper"))
                .collect();
            more.sort();
            roots.extend(more);
        }
        if let Ok(tmp) = std::fs::read_dir(std::env::temp_dir()) {
            let mut more: Vec<PathBuf> = tmp
                .flatten()
                .filter(|e| {
                    e.file_name()
                        .to_str()
                        .is_some_and(|n| n.starts_with("imu-dumper-") && n != "imu-dumper-0")
                })
                .map(|e| e.path())
                .collect();
            more.sort();
            roots.extend(more);
        }
    }
    let mut seen = Vec::new();
    roots.retain(|r| {
        let new = !seen.contains(r);
        seen.push(r.clone());
        new
    });
    roots
}

/// Every session folder with a socket in `roots`.
pub fn search(roots: &[PathBuf]) -> Search {
    let mut s = Search {
        roots: roots.to_vec(),
        ..Search::default()
    };
    for root in roots {
        let entries = match std::fs::read_dir(root) {
            Ok(e) => e,
            Err(e) if e.kind() == io::ErrorKind::PermissionDenied => {
                s.denied.push(root.clone());
                continue;
            }
            Err(_) => continue,
        };
        let mut here: Vec<Found> = Vec::new();
        for e in entries.flatten() {
            let dir = e.path();
            let socket = dir.join(SOCKET);
            match std::fs::symlink_metadata(&socket) {
                Ok(_) => here.push(Found {
                    instance: e.file_name().to_string_lossy().into_owned(),
                    socket,
                }),
                Err(err) if err.kind() == io::ErrorKind::PermissionDenied => {
                    s.denied.push(dir);
                }
                Err(_) => {}
            }
        }
        here.sort_by(|a, b| a.instance.cmp(&b.instance));
        s.found.extend(here);
    }
    s
}

/// The name of group `gid` (from /etc/group), or the number.
pub fn group_name(gid: u32) -> String {
    name_in("/etc/group", gid).unwrap_or_else(|| gid.to_string())
}

/// The name of the entry with number `id` in `file`, a passwd(5) or group(5) file: `name`,
/// a password field, then the number.
pub fn name_in(file: &str, id: u32) -> Option<String> {
    std::fs::read_to_string(file).ok()?.lines().find_map(|l| {
        let mut f = l.split(':');
        let name = f.next()?;
        let n = f.nth(1)?.parse::<u32>().ok()?;
        (n == id).then(|| name.to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_search_finds_the_folders_with_a_socket_in_them() {
        let root = tempfile::tempdir().expect("tempdir");
        for (name, socket) in [("imu1", true), ("imu0", true), ("empty", false)] {
            let d = root.path().join(name);
            std::fs::create_dir(&d).expect("mkdir");
            if socket {
                std::fs::write(d.join(SOCKET), b"").expect("file");
            }
        }
        let s = search(&[root.path().to_path_buf(), root.path().join("missing")]);
        let names: Vec<&str> = s.found.iter().map(|f| f.instance.as_str()).collect();
        assert_eq!(names, ["imu0", "imu1"]);
        assert!(s.denied.is_empty());
    }

    #[test]
    fn a_folder_of_someone_else_is_refused() {
        let root = tempfile::tempdir().expect("tempdir");
        let mine = root.path().join("mine");
        prepare(&mine).expect("create");
        let m = std::fs::metadata(&mine).expect("meta");
        assert_eq!(m.permissions().mode() & 0o777, 0o700);
        // A file where the folder should be is not taken for one.
        let file = root.path().join("file");
        std::fs::write(&file, b"").expect("file");
        assert!(prepare(&file).is_err());
        // A symbolic link is not followed.
        let link = root.path().join("link");
        std::os::unix::fs::symlink(&mine, &link).expect("symlink");
        assert!(prepare(&link).is_err());
    }
}
