//! [`PortLock`] and the protocol behind it: taking a lock (a temporary file with the PID and an
//! exclusive `flock`, published with `link()`), judging a file that is there and replacing a
//! stale one (`rename()` while holding its `flock`), and releasing (removing the name while the
//! `flock` is still held). The only code that creates, replaces or removes lock files; the races
//! it guards against are described in the [module docs](super).

use std::fs::{self, File, OpenOptions, TryLockError};
use std::io::{self, Read, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime};

use super::error::{io_err, LockError};
use super::holder::{judge, process_alive, Holder, Stale, Verdict};
use super::names::{hdb_content, lock_file_name, parse_hdb, TEMP_PREFIX};

/// How long [`PortLock::acquire`] waits for a lock in flux (being written, taken over or
/// released by someone else) to settle before it reports the port busy.
pub const SETTLE_TIMEOUT: Duration = Duration::from_secs(2);
/// Pause between two looks at a lock in flux.
const RETRY_PAUSE: Duration = Duration::from_millis(25);
/// Longest content read from a lock file (a PID is 11 bytes).
const MAX_CONTENT: u64 = 64;

/// A temporary file holding this process's PID and its `flock`, removed when dropped unless it
/// was published under the lock name.
struct Temp {
    path: PathBuf,
    file: Option<File>,
    /// The name is gone already (renamed over the lock name).
    renamed: bool,
}

impl Temp {
    fn create(dir: &Path) -> Result<Temp, LockError> {
        static SEQ: AtomicU64 = AtomicU64::new(0);
        let pid = std::process::id();
        loop {
            let n = SEQ.fetch_add(1, Ordering::Relaxed);
            let path = dir.join(format!("{TEMP_PREFIX}{pid}.{n}"));
            let opened = OpenOptions::new()
                .write(true)
                .create_new(true)
                .mode(0o644)
                .custom_flags(nix::libc::O_NOFOLLOW)
                .open(&path);
            let file = match opened {
                Ok(f) => f,
                // A leftover of a killed process with our PID: take the next number.
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && n < u64::from(u16::MAX) => {
                    continue
                }
                Err(source)
                    if matches!(
                        source.kind(),
                        io::ErrorKind::PermissionDenied | io::ErrorKind::ReadOnlyFilesystem
                    ) =>
                {
                    return Err(LockError::LockDir {
                        dir: dir.to_path_buf(),
                        source,
                    })
                }
                Err(source) => return Err(io_err(&path, "creating a temporary lock file")(source)),
            };
            // From here on the file is removed on every error.
            let mut temp = Temp {
                path,
                file: Some(file),
                renamed: false,
            };
            temp.fill(pid)?;
            return Ok(temp);
        }
    }

    fn fill(&mut self, pid: u32) -> Result<(), LockError> {
        let path = self.path.clone();
        let file = self.file.as_mut().ok_or_else(|| LockError::Io {
            lock_file: path.clone(),
            action: "filling the temporary lock file",
            source: io::Error::other("already published"),
        })?;
        // Readable by every tool whatever the umask (the service's is 0027).
        file.set_permissions(fs::Permissions::from_mode(0o644))
            .map_err(io_err(&path, "setting the mode of the temporary lock file"))?;
        file.write_all(hdb_content(pid).as_bytes())
            .map_err(io_err(&path, "writing the temporary lock file"))?;
        match file.try_lock() {
            Ok(()) => Ok(()),
            Err(TryLockError::WouldBlock) => Err(LockError::Io {
                lock_file: path,
                action: "locking the new temporary lock file",
                source: io::Error::from(io::ErrorKind::WouldBlock),
            }),
            Err(TryLockError::Error(e)) => Err(io_err(&path, "locking the temporary lock file")(e)),
        }
    }

    /// The file, for the lock to keep; the name is removed on drop unless renamed.
    fn take_file(&mut self) -> Option<File> {
        self.file.take()
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if !self.renamed {
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// What is at the lock name right now.
enum Seen {
    Absent,
    Present(File, fs::Metadata),
}

/// Opens the file at `lock_file` for reading, without following a symlink or blocking on a
/// FIFO; anything but a regular file is an error.
fn look(lock_file: &Path) -> Result<Seen, LockError> {
    match fs::symlink_metadata(lock_file) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Seen::Absent),
        Err(e) => return Err(io_err(lock_file, "reading the lock file's metadata")(e)),
        Ok(m) if !m.file_type().is_file() => {
            let what = if m.file_type().is_symlink() {
                "a symlink"
            } else if m.is_dir() {
                "a folder"
            } else {
                "a special file"
            };
            return Err(LockError::NotALockFile {
                lock_file: lock_file.to_path_buf(),
                what: what.to_owned(),
            });
        }
        Ok(_) => {}
    }
    let opened = OpenOptions::new()
        .read(true)
        .custom_flags(nix::libc::O_NOFOLLOW | nix::libc::O_NONBLOCK)
        .open(lock_file);
    match opened {
        // Removed between the two looks: look again.
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Seen::Absent),
        Err(e) => Err(io_err(lock_file, "opening the lock file")(e)),
        Ok(f) => {
            let m = f
                .metadata()
                .map_err(io_err(lock_file, "reading the lock file's metadata"))?;
            if !m.file_type().is_file() {
                return Err(LockError::NotALockFile {
                    lock_file: lock_file.to_path_buf(),
                    what: "not a regular file".to_owned(),
                });
            }
            Ok(Seen::Present(f, m))
        }
    }
}

/// Whether the name still refers to the inode of `held`.
fn still_at_name(lock_file: &Path, held: &fs::Metadata) -> Result<bool, LockError> {
    match fs::symlink_metadata(lock_file) {
        Ok(m) => Ok(m.dev() == held.dev() && m.ino() == held.ino()),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(io_err(lock_file, "reading the lock file's metadata")(e)),
    }
}

fn read_content(file: &File, lock_file: &Path) -> Result<Vec<u8>, LockError> {
    let mut buf = Vec::new();
    // A fresh descriptor reads from the start.
    file.take(MAX_CONTENT)
        .read_to_end(&mut buf)
        .map_err(io_err(lock_file, "reading the lock file"))?;
    Ok(buf)
}

/// The lock folder must be an existing folder.
fn check_dir(lock_dir: &Path) -> Result<(), LockError> {
    match fs::metadata(lock_dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(LockError::NoLockDir {
            dir: lock_dir.to_path_buf(),
        }),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Err(LockError::NoLockDir {
            dir: lock_dir.to_path_buf(),
        }),
        Err(source) => Err(LockError::LockDir {
            dir: lock_dir.to_path_buf(),
            source,
        }),
    }
}

/// The outcome of one look at the lock name.
enum Step {
    /// This process holds the lock now (the file, with its `flock`), having replaced a stale
    /// one or not.
    Locked(File, Option<Stale>),
    /// A live process holds it.
    Busy(u32),
    /// In flux (being written, taken over, released, or gone meanwhile): look again. The PID
    /// the file showed, if any.
    Again(Option<u32>),
}

/// The temporary file, created on first need (and kept across attempts).
fn temp_in<'a>(temp: &'a mut Option<Temp>, dir: &Path) -> Result<&'a mut Temp, LockError> {
    match temp {
        Some(t) => Ok(t),
        None => Ok(temp.insert(Temp::create(dir)?)),
    }
}

/// The published temporary file's descriptor, which holds the `flock`.
fn published(t: &mut Temp, lock_file: &Path) -> Result<File, LockError> {
    t.take_file().ok_or_else(|| LockError::Io {
        lock_file: lock_file.to_path_buf(),
        action: "publishing the lock file",
        source: io::Error::other("the temporary file was already used"),
    })
}

/// One look at the lock name: create the lock if there is none, else judge the file there if
/// nobody `flock`s it (and it is still the file at the name), replacing it if stale.
fn attempt(
    lock_file: &Path,
    lock_dir: &Path,
    own: u32,
    temp: &mut Option<Temp>,
) -> Result<Step, LockError> {
    let (file, meta) = match look(lock_file)? {
        Seen::Absent => {
            let t = temp_in(temp, lock_dir)?;
            return match fs::hard_link(&t.path, lock_file) {
                // The temporary name goes when `temp` is dropped; the inode stays, locked.
                Ok(()) => Ok(Step::Locked(published(t, lock_file)?, None)),
                // Someone was faster: look at theirs.
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Ok(Step::Again(None)),
                Err(e) => Err(io_err(lock_file, "creating the lock file")(e)),
            };
        }
        Seen::Present(file, meta) => (file, meta),
    };
    match file.try_lock() {
        Ok(()) => {}
        // A live instance holds it; only its content may still be in flux (a takeover in
        // progress shows the stale PID for an instant).
        Err(TryLockError::WouldBlock) => {
            let pid = parse_hdb(&read_content(&file, lock_file)?);
            return Ok(match pid.filter(|p| process_alive(*p)) {
                Some(pid) => Step::Busy(pid),
                None => Step::Again(pid),
            });
        }
        Err(TryLockError::Error(e)) => return Err(io_err(lock_file, "locking the lock file")(e)),
    }
    // Ours to judge, if it is still the file at the name.
    if !still_at_name(lock_file, &meta)? {
        return Ok(Step::Again(None));
    }
    let content = read_content(&file, lock_file)?;
    let age = meta
        .modified()
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok());
    let why = match judge(&content, age, own, process_alive) {
        Verdict::Busy(pid) => return Ok(Step::Busy(pid)),
        Verdict::Settling => return Ok(Step::Again(None)),
        Verdict::Stale(why) => why,
    };
    // Replaced while `file` still holds the old inode's flock: nobody else can judge it now.
    let t = temp_in(temp, lock_dir)?;
    if let Err(source) = fs::rename(&t.path, lock_file) {
        return Err(if source.kind() == io::ErrorKind::PermissionDenied {
            LockError::StaleNotReplaceable {
                lock_file: lock_file.to_path_buf(),
                why,
                source,
            }
        } else {
            io_err(lock_file, "replacing the stale lock file")(source)
        });
    }
    t.renamed = true;
    let new = published(t, lock_file)?;
    drop(file);
    Ok(Step::Locked(new, Some(why)))
}

/// The session lock of one serial device; see the module docs. Released when dropped.
#[derive(Debug)]
pub struct PortLock {
    /// The lock file, with this process's exclusive `flock`; `None` once released.
    file: Option<File>,
    lock_file: PathBuf,
    port: PathBuf,
    device: PathBuf,
    took_over: Option<Stale>,
}

impl PortLock {
    /// Locks the device `port` resolves to (every symlink followed), in `lock_dir`.
    ///
    /// # Errors
    ///
    /// [`LockError::Busy`] when a live process holds the lock (within about
    /// [`SETTLE_TIMEOUT`]: never waits for it to go); [`LockError::Unresolved`] when the path
    /// does not resolve; folder and file-system errors naming the folder or file.
    pub fn acquire(port: &Path, lock_dir: &Path) -> Result<PortLock, LockError> {
        let device = fs::canonicalize(port).map_err(|source| LockError::Unresolved {
            port: port.to_path_buf(),
            source,
        })?;
        Self::acquire_device(port, &device, lock_dir)
    }

    /// Locks `device` (a path already resolved: it names the lock file) for the port `port`
    /// (the path as given, for messages).
    ///
    /// # Errors
    ///
    /// As [`acquire`](Self::acquire), without resolving.
    pub fn acquire_device(
        port: &Path,
        device: &Path,
        lock_dir: &Path,
    ) -> Result<PortLock, LockError> {
        let name = lock_file_name(device).ok_or_else(|| LockError::InvalidDevice {
            port: port.to_path_buf(),
            device: device.to_path_buf(),
        })?;
        check_dir(lock_dir)?;
        let lock_file = lock_dir.join(name);
        let own = std::process::id();
        let busy = |pid: Option<u32>| LockError::Busy {
            port: port.to_path_buf(),
            device: device.to_path_buf(),
            lock_file: lock_file.clone(),
            holder: pid.map(|pid| Box::new(Holder::of(pid))),
        };
        let mut temp: Option<Temp> = None;
        let deadline = Instant::now() + SETTLE_TIMEOUT;
        loop {
            let seen = match attempt(&lock_file, lock_dir, own, &mut temp)? {
                Step::Locked(file, took_over) => {
                    return Ok(PortLock {
                        file: Some(file),
                        lock_file,
                        port: port.to_path_buf(),
                        device: device.to_path_buf(),
                        took_over,
                    })
                }
                Step::Busy(pid) => return Err(busy(Some(pid))),
                Step::Again(pid) => pid,
            };
            if Instant::now() >= deadline {
                return Err(busy(seen));
            }
            std::thread::sleep(RETRY_PAUSE);
        }
    }

    /// The lock file.
    pub fn lock_file(&self) -> &Path {
        &self.lock_file
    }

    /// The port as given.
    pub fn port(&self) -> &Path {
        &self.port
    }

    /// The device the lock is on (the port with its symlinks resolved).
    pub fn device(&self) -> &Path {
        &self.device
    }

    /// The stale lock this one replaced, if any.
    pub fn took_over(&self) -> Option<&Stale> {
        self.took_over.as_ref()
    }

    /// Removes the lock file (if it is still this lock's) and drops the `flock`.
    ///
    /// # Errors
    ///
    /// [`LockError::Io`] when the file cannot be looked at or removed; the `flock` is dropped
    /// anyway.
    pub fn release(mut self) -> Result<(), LockError> {
        self.release_inner()
    }

    fn release_inner(&mut self) -> Result<(), LockError> {
        let Some(file) = self.file.take() else {
            return Ok(());
        };
        let held = file
            .metadata()
            .map_err(io_err(&self.lock_file, "reading the lock file's metadata"))?;
        let r = if still_at_name(&self.lock_file, &held)? {
            // Removed while the flock is still held, so nobody judges it in between.
            match fs::remove_file(&self.lock_file) {
                Err(e) if e.kind() != io::ErrorKind::NotFound => {
                    Err(io_err(&self.lock_file, "removing the lock file")(e))
                }
                _ => Ok(()),
            }
        } else {
            tracing::warn!(
                "{}: the lock file was removed or replaced by another program during the session; \
                 left as it is",
                self.lock_file.display()
            );
            Ok(())
        };
        drop(file);
        r
    }
}

impl Drop for PortLock {
    fn drop(&mut self) {
        if let Err(e) = self.release_inner() {
            tracing::warn!("releasing the port lock: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::holder::GARBAGE_GRACE;
    use super::*;
    use std::sync::{Arc, Barrier};

    /// A PID no process can have (Linux's pid_max is at most 2^22).
    const NO_SUCH_PID: u32 = i32::MAX as u32;

    fn lock_dir() -> tempfile::TempDir {
        tempfile::tempdir().expect("temp dir")
    }

    /// A stand-in "device": any existing file resolves and names a lock.
    fn device(dir: &Path, name: &str) -> PathBuf {
        let p = dir.join(name);
        fs::write(&p, b"").expect("device file");
        fs::canonicalize(&p).expect("canonical")
    }

    fn lock_path(locks: &Path, device: &Path) -> PathBuf {
        locks.join(lock_file_name(device).expect("a name"))
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .expect("read dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    fn age(path: &Path, by: Duration) {
        let f = File::options().write(true).open(path).expect("open");
        f.set_modified(SystemTime::now() - by).expect("set mtime");
    }

    #[test]
    fn acquire_writes_hdb_with_mode_0644_and_release_removes_it() -> Result<(), LockError> {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE0");
        let lock = PortLock::acquire(&dev, locks.path())?;
        let path = lock_path(locks.path(), &dev);
        assert_eq!(lock.lock_file(), path);
        assert_eq!(lock.device(), dev);
        assert_eq!(lock.took_over(), None);
        let content = fs::read(&path).expect("lock file");
        assert_eq!(content, hdb_content(std::process::id()).as_bytes());
        let mode = fs::metadata(&path).expect("meta").permissions().mode() & 0o777;
        assert_eq!(mode, 0o644);
        let name = lock_file_name(&dev)
            .expect("name")
            .to_string_lossy()
            .into_owned();
        assert_eq!(entries(locks.path()), [name], "no temporary file left");
        lock.release()?;
        assert!(entries(locks.path()).is_empty(), "released: removed");

        // Dropping releases too.
        let lock = PortLock::acquire(&dev, locks.path())?;
        assert!(path.exists());
        drop(lock);
        assert!(!path.exists());
        Ok(())
    }

    #[test]
    fn a_held_lock_is_busy_naming_this_pid_and_a_symlink_is_the_same_lock() -> Result<(), LockError>
    {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE1");
        let link = devs.path().join("imu0");
        std::os::unix::fs::symlink(&dev, &link).expect("symlink");
        let held = PortLock::acquire(&dev, locks.path())?;
        let start = Instant::now();
        match PortLock::acquire(&link, locks.path()) {
            Err(e @ LockError::Busy { .. }) => {
                let m = e.to_string();
                assert!(m.contains(&link.display().to_string()), "{m}");
                assert!(m.contains(&dev.display().to_string()), "{m}");
                assert!(m.contains(&format!("PID {}", std::process::id())), "{m}");
                let file = lock_path(locks.path(), &dev);
                assert!(m.contains(&file.display().to_string()), "{m}");
            }
            other => panic!("expected Busy, got {other:?}"),
        }
        assert!(
            start.elapsed() < Duration::from_secs(1),
            "busy is reported at once"
        );
        // Another device is another lock.
        let other = PortLock::acquire(&device(devs.path(), "ttyFAKE2"), locks.path())?;
        drop(held);
        let again = PortLock::acquire(&link, locks.path())?;
        assert_eq!(again.device(), dev);
        drop((other, again));
        assert!(entries(locks.path()).is_empty());
        Ok(())
    }

    #[test]
    fn stale_locks_are_taken_over() -> Result<(), LockError> {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE3");
        let path = lock_path(locks.path(), &dev);
        let own = std::process::id();
        for (content, aged, want) in [
            (hdb_content(NO_SUCH_PID), false, Stale::DeadPid(NO_SUCH_PID)),
            (hdb_content(own), false, Stale::OwnPid(own)),
            ("garbage\n".to_owned(), true, Stale::NoPid),
            (String::new(), true, Stale::NoPid),
        ] {
            fs::write(&path, &content).expect("stale file");
            if aged {
                age(&path, Duration::from_secs(10));
            }
            let lock = PortLock::acquire(&dev, locks.path())?;
            assert_eq!(lock.took_over(), Some(&want), "{content:?}");
            assert_eq!(fs::read(&path).expect("lock"), hdb_content(own).as_bytes());
            drop(lock);
            assert!(entries(locks.path()).is_empty(), "{content:?}");
        }
        Ok(())
    }

    #[test]
    fn fresh_garbage_gets_its_grace_then_is_taken_over() -> Result<(), LockError> {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE4");
        let path = lock_path(locks.path(), &dev);
        fs::write(&path, b"").expect("a file still being written");
        let start = Instant::now();
        let lock = PortLock::acquire(&dev, locks.path())?;
        let waited = start.elapsed();
        assert_eq!(lock.took_over(), Some(&Stale::NoPid));
        assert!(
            waited >= GARBAGE_GRACE - Duration::from_millis(100),
            "waited only {waited:?}"
        );
        assert!(
            waited < SETTLE_TIMEOUT + Duration::from_secs(1),
            "{waited:?}"
        );
        Ok(())
    }

    #[test]
    fn a_live_foreign_pid_is_busy_and_its_file_is_left_alone() {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE5");
        let path = lock_path(locks.path(), &dev);
        let foreign = std::os::unix::process::parent_id();
        fs::write(&path, hdb_content(foreign)).expect("foreign lock");
        match PortLock::acquire(&dev, locks.path()) {
            Err(LockError::Busy { holder, .. }) => {
                assert_eq!(holder.map(|h| h.pid), Some(foreign))
            }
            other => panic!("expected Busy, got {other:?}"),
        }
        assert_eq!(
            fs::read(&path).expect("kept"),
            hdb_content(foreign).as_bytes()
        );
        assert_eq!(entries(locks.path()).len(), 1, "no temporary file left");
    }

    #[test]
    fn a_replaced_file_is_not_removed_on_release() -> Result<(), LockError> {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE6");
        let path = lock_path(locks.path(), &dev);
        let lock = PortLock::acquire(&dev, locks.path())?;
        fs::remove_file(&path).expect("remove");
        fs::write(&path, hdb_content(1)).expect("someone else's");
        lock.release()?;
        assert_eq!(fs::read(&path).expect("kept"), hdb_content(1).as_bytes());
        Ok(())
    }

    /// The guard of both races: a lock file judged through an old descriptor is judged only if
    /// the name still refers to it.
    #[test]
    fn a_descriptor_is_at_the_name_until_the_name_is_replaced_or_removed() {
        let dir = lock_dir();
        let name = dir.path().join("LCK..x");
        fs::write(&name, hdb_content(NO_SUCH_PID)).expect("file");
        let Ok(Seen::Present(_old, old_meta)) = look(&name) else {
            panic!("the file is there")
        };
        assert!(still_at_name(&name, &old_meta).expect("stat"));
        let tmp = dir.path().join("LTMP.x");
        fs::write(&tmp, hdb_content(1)).expect("new file");
        fs::rename(&tmp, &name).expect("replace");
        assert!(!still_at_name(&name, &old_meta).expect("stat"), "replaced");
        let Ok(Seen::Present(_new, new_meta)) = look(&name) else {
            panic!("the new file is there")
        };
        assert!(still_at_name(&name, &new_meta).expect("stat"));
        fs::remove_file(&name).expect("remove");
        assert!(!still_at_name(&name, &new_meta).expect("stat"), "removed");
        assert!(matches!(look(&name), Ok(Seen::Absent)));
    }

    #[test]
    fn folder_and_name_errors() {
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE7");
        let missing = devs.path().join("no-such-folder");
        assert!(matches!(
            PortLock::acquire(&dev, &missing),
            Err(LockError::NoLockDir { .. })
        ));
        assert!(matches!(
            PortLock::acquire(&dev, &dev),
            Err(LockError::NoLockDir { .. })
        ));
        let gone = devs.path().join("unplugged");
        match PortLock::acquire(&gone, devs.path()) {
            Err(e @ LockError::Unresolved { .. }) => {
                assert!(e.to_string().contains("unplugged"), "{e}")
            }
            other => panic!("expected Unresolved, got {other:?}"),
        }
        assert!(matches!(
            PortLock::acquire_device(Path::new("/dev/"), Path::new("/dev/"), devs.path()),
            Err(LockError::InvalidDevice { .. })
        ));
        // A symlink (or anything but a regular file) at the name is not judged.
        let locks = lock_dir();
        let path = lock_path(locks.path(), &dev);
        std::os::unix::fs::symlink("/etc/passwd", &path).expect("symlink");
        assert!(matches!(
            PortLock::acquire(&dev, locks.path()),
            Err(LockError::NotALockFile { .. })
        ));
    }

    /// Many instances at once on a free device, and on one with a stale lock: exactly one gets
    /// it each round, every other one is told the port is busy by this PID.
    #[test]
    fn creation_and_takeover_races_have_one_winner() {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE8");
        let path = lock_path(locks.path(), &dev);
        let threads = 8;
        for round in 0..20 {
            let stale = round % 2 == 1;
            if stale {
                fs::write(&path, hdb_content(NO_SUCH_PID)).expect("stale file");
            }
            let barrier = Arc::new(Barrier::new(threads));
            let hold = Arc::new(Barrier::new(threads));
            let handles: Vec<_> = (0..threads)
                .map(|_| {
                    let (barrier, hold) = (Arc::clone(&barrier), Arc::clone(&hold));
                    let (dev, dir) = (dev.clone(), locks.path().to_path_buf());
                    std::thread::spawn(move || {
                        barrier.wait();
                        let r = PortLock::acquire(&dev, &dir);
                        // Every thread has its answer before the winner lets go.
                        hold.wait();
                        r.map(|l| l.took_over().cloned())
                    })
                })
                .collect();
            let results: Vec<_> = handles
                .into_iter()
                .map(|h| h.join().expect("thread"))
                .collect();
            let winners: Vec<_> = results.iter().filter_map(|r| r.as_ref().ok()).collect();
            assert_eq!(winners.len(), 1, "round {round}: {results:?}");
            let want = stale.then_some(Stale::DeadPid(NO_SUCH_PID));
            assert_eq!(winners[0], &want, "round {round}");
            for r in &results {
                if let Err(e) = r {
                    match e {
                        LockError::Busy {
                            holder: Some(h), ..
                        } => assert_eq!(h.pid, std::process::id(), "round {round}"),
                        other => panic!("round {round}: {other:?}"),
                    }
                }
            }
            assert!(
                entries(locks.path()).is_empty(),
                "round {round}: {:?}",
                entries(locks.path())
            );
        }
    }
}
