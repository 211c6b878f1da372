//! The serial reader over real pseudo-terminals (`serialport::TTYPort::pair()`): bytes in order
//! and unchanged, a prompt stop, a disconnect when the master closes, a reconnect when the
//! port's path (a symlink in a temporary folder, since a `/dev/pts/N` never comes back) is
//! re-pointed at a new pty, and a file source read to its end.
//!
//! Test hygiene: every reader opens its pty through a symlink that the test removes before it
//! closes the master, so no reader ever retries a bare `/dev/pts/N` that a parallel test may
//! have been given since.
#![cfg(unix)]

use std::error::Error;
use std::fs;
use std::io::{self, Write};
use std::os::unix::fs::symlink;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use imu_dumper::serial::{
    open_port, spawn_reader, ByteSource, PortSettings, ReadSource, ReaderEvent, ReaderExit,
    SerialSource, READ_TIMEOUT,
};
use serialport::{SerialPort, TTYPort};

type TestResult = Result<(), Box<dyn Error>>;

/// A pty pair whose slave is reachable through `link`, a symlink in a temporary folder.
struct Pty {
    master: TTYPort,
    /// Held open for the pair's lifetime; the reader opens the slave again by path.
    _slave: TTYPort,
}

fn pty_pair() -> Result<(Pty, PathBuf), Box<dyn Error>> {
    let (master, slave) = TTYPort::pair()?;
    let name = slave.name().ok_or("the pty slave has no name")?;
    Ok((
        Pty {
            master,
            _slave: slave,
        },
        PathBuf::from(name),
    ))
}

/// Points `link` at `target`, replacing any old link atomically (rename over it).
fn point_link(link: &Path, target: &Path) -> io::Result<()> {
    let tmp = link.with_extension("new");
    let _ = fs::remove_file(&tmp);
    symlink(target, &tmp)?;
    fs::rename(&tmp, link)
}

/// Writes everything to the master, in pieces of varying size, waiting while the slave's input
/// buffer is full (the master's writes time out after 100 ms then).
fn write_all(master: &mut TTYPort, mut data: &[u8]) -> io::Result<()> {
    let sizes = [1usize, 7, 255, 4096, 3, 1024, 17];
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut i = 0;
    while !data.is_empty() {
        let piece = sizes[i % sizes.len()].min(data.len());
        match master.write(&data[..piece]) {
            Ok(n) => {
                data = &data[n..];
                i += 1;
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::Interrupted
                ) && Instant::now() < deadline => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Every byte value, then pseudo-random bytes (xorshift, fixed seed): `len` bytes.
fn pattern(len: usize, seed: u32) -> Vec<u8> {
    let mut x = seed.max(1);
    (0..=255u8)
        .chain(std::iter::repeat_with(move || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 24) as u8
        }))
        .take(len)
        .collect()
}

/// A running reader with its events on a channel.
struct Running {
    handle: JoinHandle<ReaderExit>,
    stop: Arc<AtomicBool>,
    events: Receiver<ReaderEvent>,
    /// Stream offset the next chunk must start at.
    next_offset: u64,
}

fn start(source: impl ByteSource + 'static) -> Running {
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, events) = mpsc::channel();
    let handle = spawn_reader(source, Arc::clone(&stop), move |event| {
        let _ = tx.send(event);
    });
    Running {
        handle,
        stop,
        events,
        next_offset: 0,
    }
}

impl Running {
    /// Receives chunks until `len` bytes came, checking that offsets are contiguous; any other
    /// event is an error.
    fn bytes(&mut self, len: usize, timeout: Duration) -> Result<Vec<u8>, String> {
        let deadline = Instant::now() + timeout;
        let mut got = Vec::with_capacity(len);
        while got.len() < len {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.events.recv_timeout(left) {
                Ok(ReaderEvent::Bytes(chunk)) => {
                    if chunk.offset != self.next_offset {
                        return Err(format!(
                            "chunk at offset {}, expected {}",
                            chunk.offset, self.next_offset
                        ));
                    }
                    self.next_offset += chunk.data.len() as u64;
                    got.extend_from_slice(&chunk.data);
                }
                Ok(other) => return Err(format!("unexpected {other:?}")),
                Err(RecvTimeoutError::Timeout) => {
                    return Err(format!("only {} of {len} bytes in {timeout:?}", got.len()))
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(format!("reader ended after {} of {len} bytes", got.len()))
                }
            }
        }
        Ok(got)
    }

    /// Waits for the first event `want` accepts, returning it and the events before it.
    fn wait_for(
        &self,
        what: &str,
        timeout: Duration,
        want: impl Fn(&ReaderEvent) -> bool,
    ) -> Result<(ReaderEvent, Vec<ReaderEvent>), String> {
        let deadline = Instant::now() + timeout;
        let mut before = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.events.recv_timeout(left) {
                Ok(event) if want(&event) => return Ok((event, before)),
                Ok(event) => before.push(event),
                Err(_) => return Err(format!("no {what} in {timeout:?}; saw {before:?}")),
            }
        }
    }

    /// Sets the stop flag and joins, returning the exit and how long the thread took to end.
    fn stop(self) -> Result<(ReaderExit, Duration, Vec<ReaderEvent>), String> {
        let t = Instant::now();
        self.stop.store(true, Ordering::Relaxed);
        let exit = self
            .handle
            .join()
            .map_err(|_| "the reader thread panicked".to_owned())?;
        let took = t.elapsed();
        Ok((exit, took, self.events.try_iter().collect()))
    }
}

#[test]
fn open_port_has_a_short_read_timeout_and_is_not_exclusive() -> TestResult {
    let (_pty, slave) = pty_pair()?;
    let settings = PortSettings::new(&slave);
    let first = open_port(&settings)?;
    let timeout = first.timeout();
    assert!(
        (Duration::from_millis(50)..=Duration::from_millis(100)).contains(&timeout),
        "read timeout {timeout:?}"
    );
    assert_eq!(timeout, READ_TIMEOUT);
    // Shared access: a second open of the same path works while the first is open.
    let second = open_port(&settings)?;
    drop((first, second));
    Ok(())
}

#[test]
fn every_byte_value_arrives_in_order_and_unchanged() -> TestResult {
    let dir = tempfile::tempdir()?;
    let link = dir.path().join("imu");
    let (mut pty, slave) = pty_pair()?;
    point_link(&link, &slave)?;
    let mut reader = start(SerialSource::open(PortSettings::new(&link))?);

    let data = pattern(256 * 1024, 7);
    let t = Instant::now();
    let writer = std::thread::spawn(move || {
        let result = write_all(&mut pty.master, &data);
        (pty, data, result)
    });
    let got = reader.bytes(256 * 1024, Duration::from_secs(20))?;
    let (pty, data, written) = writer.join().map_err(|_| "writer panicked")?;
    written?;
    eprintln!("256 KiB through the pty in {:?}", t.elapsed());
    assert!(got == data, "bytes differ from what was written");
    // The raw slave passed 0x11/0x13 (XON/XOFF), CR, LF, 0x03 (^C), 0x04 (^D), 0x7f, 0xff.
    assert_eq!(&got[..256], (0..=255u8).collect::<Vec<u8>>());

    fs::remove_file(&link)?;
    let (exit, _, rest) = reader.stop()?;
    assert_eq!(exit, ReaderExit::Stopped);
    match rest.last() {
        Some(ReaderEvent::Ended { exit, stats }) => {
            assert_eq!(*exit, ReaderExit::Stopped);
            assert_eq!(stats.bytes, 256 * 1024);
            assert_eq!(stats.disconnects, 0);
        }
        other => panic!("last event {other:?}"),
    }
    drop(pty);
    Ok(())
}

#[test]
fn setting_stop_ends_an_idle_reader_within_500_ms() -> TestResult {
    let dir = tempfile::tempdir()?;
    let link = dir.path().join("imu");
    let (pty, slave) = pty_pair()?;
    point_link(&link, &slave)?;
    let reader = start(SerialSource::open(PortSettings::new(&link))?);
    std::thread::sleep(Duration::from_millis(150));
    fs::remove_file(&link)?;
    let (exit, took, rest) = reader.stop()?;
    eprintln!("idle reader stopped in {took:?}");
    assert_eq!(exit, ReaderExit::Stopped);
    assert!(took < Duration::from_millis(500), "stop took {took:?}");
    assert_eq!(
        rest.len(),
        1,
        "an idle port sends nothing but Ended: {rest:?}"
    );
    drop(pty);
    Ok(())
}

#[test]
fn closing_the_master_reports_disconnected_and_stop_still_works() -> TestResult {
    let dir = tempfile::tempdir()?;
    let link = dir.path().join("imu");
    let (mut pty, slave) = pty_pair()?;
    point_link(&link, &slave)?;
    let mut reader = start(SerialSource::open(PortSettings::new(&link))?);
    write_all(&mut pty.master, b"before")?;
    assert_eq!(reader.bytes(6, Duration::from_secs(5))?, b"before");

    // The device goes away: its path first (so retries cannot reach a recycled pts number),
    // then the master. The slave then reads EIO / polls HUP, which is Linux's hang-up.
    fs::remove_file(&link)?;
    let t = Instant::now();
    drop(pty);
    let (event, before) = reader.wait_for("Disconnected", Duration::from_secs(2), |e| {
        matches!(e, ReaderEvent::Disconnected { .. })
    })?;
    eprintln!("disconnect seen after {:?}: {event:?}", t.elapsed());
    assert!(before.is_empty(), "{before:?}");
    // The path is gone, so reopening fails and is retried.
    let (failed, _) = reader.wait_for("ReconnectFailed", Duration::from_secs(2), |e| {
        matches!(e, ReaderEvent::ReconnectFailed { .. })
    })?;
    match failed {
        ReaderEvent::ReconnectFailed { error, .. } => {
            assert!(error.contains("does not exist"), "{error}")
        }
        other => panic!("{other:?}"),
    }

    let (exit, took, rest) = reader.stop()?;
    assert_eq!(exit, ReaderExit::Stopped);
    assert!(
        took < Duration::from_millis(500),
        "stop while reconnecting took {took:?}"
    );
    match rest.last() {
        Some(ReaderEvent::Ended { stats, .. }) => {
            assert_eq!(stats.disconnects, 1);
            assert_eq!(stats.reconnects, 0);
            assert_eq!(stats.bytes, 6);
        }
        other => panic!("last event {other:?}"),
    }
    Ok(())
}

#[test]
fn a_symlink_re_pointed_at_a_new_pty_reconnects_and_delivers() -> TestResult {
    let dir = tempfile::tempdir()?;
    let link = dir.path().join("imu");
    let (mut first, first_slave) = pty_pair()?;
    point_link(&link, &first_slave)?;
    let mut reader = start(SerialSource::open(PortSettings::new(&link))?);
    let before = pattern(5000, 1);
    write_all(&mut first.master, &before)?;
    assert!(reader.bytes(before.len(), Duration::from_secs(5))? == before);

    fs::remove_file(&link)?;
    drop(first);
    reader.wait_for("Disconnected", Duration::from_secs(2), |e| {
        matches!(e, ReaderEvent::Disconnected { .. })
    })?;
    // Let at least one reopen fail, then the device "comes back" at the same path.
    reader.wait_for("ReconnectFailed", Duration::from_secs(2), |e| {
        matches!(e, ReaderEvent::ReconnectFailed { .. })
    })?;
    let (mut second, second_slave) = pty_pair()?;
    point_link(&link, &second_slave)?;
    let t = Instant::now();
    let (event, _) = reader.wait_for("Reconnected", Duration::from_secs(4), |e| {
        matches!(e, ReaderEvent::Reconnected { .. })
    })?;
    eprintln!(
        "reconnected {:?} after the link moved: {event:?}",
        t.elapsed()
    );

    let after = pattern(70_000, 2);
    write_all(&mut second.master, &after)?;
    // Offsets continue across the reconnect (checked in `bytes`).
    assert!(reader.bytes(after.len(), Duration::from_secs(10))? == after);

    fs::remove_file(&link)?;
    let (exit, _, rest) = reader.stop()?;
    assert_eq!(exit, ReaderExit::Stopped);
    match rest.last() {
        Some(ReaderEvent::Ended { stats, .. }) => {
            assert_eq!(stats.bytes, (before.len() + after.len()) as u64);
            assert_eq!((stats.disconnects, stats.reconnects), (1, 1));
        }
        other => panic!("last event {other:?}"),
    }
    drop(second);
    Ok(())
}

#[test]
fn a_file_source_ends_with_end_of_stream_after_every_byte() -> TestResult {
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("session.bin");
    let data = pattern(300_000, 3);
    fs::write(&path, &data)?;
    let mut reader = start(ReadSource::new(fs::File::open(&path)?, "session.bin"));
    assert!(reader.bytes(data.len(), Duration::from_secs(10))? == data);
    let (event, before) = reader.wait_for("Ended", Duration::from_secs(2), |e| {
        matches!(e, ReaderEvent::Ended { .. })
    })?;
    assert!(before.is_empty(), "{before:?}");
    match event {
        ReaderEvent::Ended { exit, stats } => {
            assert_eq!(exit, ReaderExit::EndOfStream);
            assert_eq!(stats.bytes, data.len() as u64);
            assert_eq!(stats.disconnects, 0);
        }
        other => panic!("{other:?}"),
    }
    let exit = reader.handle.join().map_err(|_| "reader panicked")?;
    assert_eq!(exit, ReaderExit::EndOfStream);
    Ok(())
}
