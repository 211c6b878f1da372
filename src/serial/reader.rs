//! The reader thread: a blocking read loop on a plain `std` thread that hands every chunk of bytes,
//! every disconnect and every reconnect to a sink closure, and stops soon after a flag is set.
//!
//! # What the loop does
//!
//! - `TimedOut`, `Interrupted` and `WouldBlock` are normal: look at the stop flag, read again.
//! - Any other error (`BrokenPipe`, EIO, ENXIO, ENODEV, ...) or a read of 0 bytes ends the
//!   current connection. The loop asks the source to [`reopen`](ByteSource::reopen):
//!   - `None` (a file, a pipe): the thread ends, with [`ReaderExit::EndOfStream`] after 0 bytes
//!     and [`ReaderExit::Failed`] after an error.
//!   - `Some(..)` (a serial port): [`ReaderEvent::Disconnected`], then reopen attempts at once,
//!     after 100 ms, then doubling up to 2 s ([`ReaderEvent::ReconnectFailed`] after each failed
//!     one) until one succeeds ([`ReaderEvent::Reconnected`]) or the stop flag is set. A device
//!     that reopens but fails again before sending a byte does not reset the back-off, so a
//!     flapping port costs at most one attempt every 2 s.
//! - The stop flag is checked before every read and at least every 50 ms while waiting to
//!   reopen, so with a [`SerialSource`] (50 ms read timeout) the thread ends within about 50 ms
//!   of the flag being set. A [`ReadSource`] over something whose `read` blocks (an idle pipe,
//!   stdin) only sees the flag when that read returns; files never block.
//! - The last event is always [`ReaderEvent::Ended`], carrying the same [`ReaderExit`] that the
//!   thread returns and the final [`ReaderStats`].
//!
//! The loop never panics on its own: errors become events and exit values. A panic inside the
//! sink ends the thread, and `join` then returns `Err`.
//!
//! # The sink must not block
//!
//! The sink runs on the reader thread between two reads, and while it runs nobody drains the
//! port. The kernel buffers only so much behind a tty (the line discipline holds 4 KiB; what the
//! driver keeps beyond that varies), and a UART loses bytes silently once it is full. So the
//! sink must return quickly: feeding a decoder and appending to a file (page cache) are fine; a
//! bounded channel's blocking `send`, a lock a slow thread holds, or an `fsync` that may stall
//! are not. Two designs that work:
//!
//! - decode and append to the journal right in the sink (do the periodic `fdatasync` on another
//!   thread, or accept its latency knowingly);
//! - send each event through an unbounded channel (`std::sync::mpsc::channel`, tokio's
//!   `unbounded_channel`) or a large bounded one with `try_send`, counting what did not fit:
//!   [`Chunk::offset`] tells the receiver exactly how many bytes it missed.

use std::io::{self, Read};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use super::open::{open_port, SerialError};
pub use super::outbox::Outbox;
use super::ports::{identity_of, list_ports, DeviceIdentity};
use super::settings::PortSettings;
use crate::heartbeat::Beat;

/// Something the reader thread can read bytes from.
///
/// `read` follows `std::io::Read`, with a read timeout where the source has one (a serial port
/// returns `TimedOut` when no byte came within [`READ_TIMEOUT`](super::READ_TIMEOUT)).
pub trait ByteSource: Send {
    /// Reads up to `buf.len()` bytes. `Ok(0)` means the end of this connection: the end of a
    /// file, or a serial device that hung up.
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize>;
    /// Closes the current connection and opens the same device again. `None`: this source
    /// cannot be reopened (a file, a pipe), so its end is final. `Some(Err(..))`: not (yet)
    /// possible; the reader tries again later.
    fn reopen(&mut self) -> Option<io::Result<()>>;
    /// What this source is, for logs: `/dev/ttyUSB0 at 115200 baud 8N1`, `session.bin`.
    fn describe(&self) -> String;
    /// True when `read` returns within a bounded time even without data (a read timeout): only
    /// then is what is already buffered drained at a stop, since a blocking read of an idle
    /// pipe would never return.
    fn reads_time_out(&self) -> bool {
        false
    }
    /// Writes all of `bytes` to the current connection: only the MAVLink rate request talks
    /// back to the device. A source that cannot write (a file, a pipe) says `Unsupported`.
    fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        let _ = bytes;
        Err(io::ErrorKind::Unsupported.into())
    }
}

impl<S: ByteSource + ?Sized> ByteSource for Box<S> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        (**self).read(buf)
    }
    fn reopen(&mut self) -> Option<io::Result<()>> {
        (**self).reopen()
    }
    fn describe(&self) -> String {
        (**self).describe()
    }
    fn reads_time_out(&self) -> bool {
        (**self).reads_time_out()
    }
    fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        (**self).write(bytes)
    }
}

/// A serial port opened from [`PortSettings`]; [`reopen`](ByteSource::reopen) closes it and
/// opens the same path with the same settings, so a stable name (`/dev/serial/by-id/...`, a
/// udev symlink) brings a replugged device back even when its `ttyUSB` number changed.
pub struct SerialSource {
    /// What to open, again and again.
    settings: PortSettings,
    /// The open port; `None` between a disconnect and a successful reopen, so the old
    /// descriptor is closed before the device is looked for again (an open descriptor of an
    /// unplugged USB adapter can keep its `ttyUSB` number taken).
    port: Option<Box<dyn serialport::SerialPort>>,
    /// The USB identity of the device first opened: a reopen that finds another device at the
    /// path (a plain `/dev/ttyUSB0` taken over by another adapter) keeps waiting instead of
    /// recording it into this session.
    identity: Option<DeviceIdentity>,
    /// The last mismatch reported, so a device that stays there is logged once.
    mismatch_logged: Option<DeviceIdentity>,
}

impl SerialSource {
    /// Opens the port; see [`open_port`].
    ///
    /// # Errors
    ///
    /// [`SerialError`] when the port cannot be opened now: the recorder should report it and
    /// not start, rather than wait for a device that may never appear.
    pub fn open(settings: PortSettings) -> Result<Self, SerialError> {
        let port = open_port(&settings)?;
        let identity = identity_of(&list_ports(), &settings.path);
        Ok(Self {
            settings,
            port: Some(port),
            identity,
            mismatch_logged: None,
        })
    }

    /// The settings the port was opened with.
    pub fn settings(&self) -> &PortSettings {
        &self.settings
    }
}

impl std::fmt::Debug for SerialSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialSource")
            .field("settings", &self.settings)
            .field("open", &self.port.is_some())
            .field("identity", &self.identity)
            .finish()
    }
}

impl ByteSource for SerialSource {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self.port.as_mut() {
            Some(port) => port.read(buf),
            None => Err(io::Error::new(
                io::ErrorKind::NotConnected,
                "the port is closed after a disconnect",
            )),
        }
    }

    fn reopen(&mut self) -> Option<io::Result<()>> {
        self.port = None;
        Some(match open_port(&self.settings) {
            Ok(port) => {
                if let Some(want) = &self.identity {
                    let found = identity_of(&list_ports(), &self.settings.path);
                    if let Some(got) = found.filter(|got| !want.same_as(got)) {
                        if self.mismatch_logged.as_ref() != Some(&got) {
                            tracing::warn!(
                                "{}: another device ({got}) is there now, not the one recorded ({want}); waiting for it",
                                self.settings.path.display()
                            );
                            self.mismatch_logged = Some(got.clone());
                        }
                        return Some(Err(io::Error::other(format!(
                            "another device ({got}) at the path"
                        ))));
                    }
                }
                self.mismatch_logged = None;
                self.port = Some(port);
                Ok(())
            }
            Err(e) => Err(io::Error::new(e.io_kind(), e)),
        })
    }

    fn describe(&self) -> String {
        match &self.identity {
            Some(id) => format!("{} ({id})", self.settings),
            None => self.settings.to_string(),
        }
    }

    fn reads_time_out(&self) -> bool {
        // Opened with READ_TIMEOUT: a read returns `TimedOut` when the line is quiet.
        true
    }

    fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        match self.port.as_mut() {
            Some(port) => io::Write::write_all(port, bytes),
            None => Err(io::ErrorKind::NotConnected.into()),
        }
    }
}

/// Any `Read + Send` (a file, a pipe, stdin, a pty opened by hand) as a source that cannot be
/// reopened: its end of stream is the end of the recording.
#[derive(Debug)]
pub struct ReadSource<R> {
    /// The reader.
    inner: R,
    /// What to call it in logs.
    name: String,
}

impl<R: Read + Send> ReadSource<R> {
    /// Wraps `inner`, called `name` in logs.
    pub fn new(inner: R, name: impl Into<String>) -> Self {
        Self {
            inner,
            name: name.into(),
        }
    }

    /// The wrapped reader.
    pub fn into_inner(self) -> R {
        self.inner
    }
}

impl<R: Read + Send> ByteSource for ReadSource<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.inner.read(buf)
    }
    fn reopen(&mut self) -> Option<io::Result<()>> {
        None
    }
    fn describe(&self) -> String {
        self.name.clone()
    }
}

/// Bytes as they came from one read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunk {
    /// The bytes, never empty.
    pub data: Vec<u8>,
    /// Stream position of `data[0]`: the bytes read before this chunk, counted across
    /// reconnects. A receiver that sees a larger offset than it expected missed that many bytes.
    pub offset: u64,
    /// When the read returned, on the monotonic clock: the host receive time of these bytes,
    /// taken before the sink runs so that a queue behind the sink does not delay it.
    pub received_at: Instant,
}

/// What the reader thread tells its sink, in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReaderEvent {
    /// Bytes read.
    Bytes(Chunk),
    /// The device went away (error or hang-up); reopen attempts follow. Only reopenable
    /// sources report this; a file or pipe just ends.
    Disconnected {
        /// What the read said.
        reason: String,
    },
    /// A reopen attempt failed; the next one follows after `retry_in`.
    ReconnectFailed {
        /// 1-based attempt since the disconnect.
        attempt: u32,
        /// Why it failed (the [`SerialError`] text for a serial port).
        error: String,
        /// Wait before the next attempt.
        retry_in: Duration,
    },
    /// The device is open again and bytes follow.
    Reconnected {
        /// Attempts it took since the disconnect (1: the first one).
        attempts: u32,
    },
    /// The thread is ending; always the last event.
    Ended {
        /// Why, the same value the thread returns.
        exit: ReaderExit,
        /// Final counters.
        stats: ReaderStats,
    },
}

/// Why the reader thread ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReaderExit {
    /// The stop flag was set.
    Stopped,
    /// A source that cannot be reopened reached its end (a file read to the end, a closed pipe).
    EndOfStream,
    /// A source that cannot be reopened failed.
    Failed {
        /// The error's kind.
        kind: io::ErrorKind,
        /// The error's text.
        message: String,
    },
}

/// Counters of one reader thread; they only grow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReaderStats {
    /// Bytes read and handed to the sink.
    pub bytes: u64,
    /// Reads that returned bytes.
    pub reads: u64,
    /// Times the device went away.
    pub disconnects: u64,
    /// Times it came back.
    pub reconnects: u64,
}

/// Longest time spent draining buffered bytes after a stop request.
const DRAIN_LIMIT: Duration = Duration::from_millis(500);

/// Tunables of the loop; tests shrink the back-off.
#[derive(Debug, Clone, Copy)]
struct ReaderConfig {
    /// Read buffer size (the largest chunk).
    buffer_bytes: usize,
    /// Wait before the second reopen attempt (the first is immediate).
    initial_backoff: Duration,
    /// Longest wait between attempts.
    max_backoff: Duration,
    /// Longest sleep without looking at the stop flag.
    stop_poll: Duration,
}

impl Default for ReaderConfig {
    fn default() -> Self {
        Self {
            buffer_bytes: 16 * 1024,
            initial_backoff: Duration::from_millis(100),
            max_backoff: Duration::from_secs(2),
            stop_poll: Duration::from_millis(50),
        }
    }
}

/// Starts the reader thread (named `serial-reader`) over `source`.
///
/// The thread reads until `stop` is set or the source ends for good, calling `sink` on the
/// reader thread with every [`ReaderEvent`] (the last is always [`ReaderEvent::Ended`]) and
/// returning the [`ReaderExit`]. The sink **must not block**; see the module docs for designs
/// that keep it quick. It is a plain `std` thread: never run this loop on an async runtime's
/// worker, nor in `spawn_blocking` (which cannot be cancelled).
///
/// # Panics
///
/// Like `std::thread::spawn`, when the system cannot create a thread.
pub fn spawn_reader(
    source: impl ByteSource + 'static,
    stop: Arc<AtomicBool>,
    sink: impl FnMut(ReaderEvent) + Send + 'static,
) -> JoinHandle<ReaderExit> {
    spawn_with(ReaderConfig::default(), source, stop, Beat::new(), sink)
}

/// [`spawn_reader`] that also stamps `beat` at least every 50 ms while the loop runs (reading,
/// waiting for a quiet line, or backing off between reopen attempts), so a supervisor can tell a
/// live reader from a stuck one without looking at the data.
pub fn spawn_reader_beating(
    source: impl ByteSource + 'static,
    stop: Arc<AtomicBool>,
    beat: Beat,
    sink: impl FnMut(ReaderEvent) + Send + 'static,
) -> JoinHandle<ReaderExit> {
    spawn_with(ReaderConfig::default(), source, stop, beat, sink)
}

/// [`spawn_reader_beating`] that also writes what is queued in `outbox` to the device, before
/// each read and once more before it ends at a stop. A failed write is logged, once per
/// connection, and never ends the reading.
pub fn spawn_reader_writing(
    source: impl ByteSource + 'static,
    stop: Arc<AtomicBool>,
    beat: Beat,
    outbox: Outbox,
    sink: impl FnMut(ReaderEvent) + Send + 'static,
) -> JoinHandle<ReaderExit> {
    spawn_full(
        ReaderConfig::default(),
        source,
        stop,
        beat,
        Some(outbox),
        sink,
    )
}

fn spawn_with(
    config: ReaderConfig,
    source: impl ByteSource + 'static,
    stop: Arc<AtomicBool>,
    beat: Beat,
    sink: impl FnMut(ReaderEvent) + Send + 'static,
) -> JoinHandle<ReaderExit> {
    spawn_full(config, source, stop, beat, None, sink)
}

fn spawn_full(
    config: ReaderConfig,
    source: impl ByteSource + 'static,
    stop: Arc<AtomicBool>,
    beat: Beat,
    outbox: Option<Outbox>,
    sink: impl FnMut(ReaderEvent) + Send + 'static,
) -> JoinHandle<ReaderExit> {
    thread::Builder::new()
        .name("serial-reader".to_owned())
        .spawn(move || {
            let mut r = Reader::new(config, source, stop, beat, sink);
            r.outbox = outbox;
            r.run()
        })
        .expect("cannot create the serial reader thread")
}

/// Exponential back-off: `initial`, doubling, capped at `max`.
#[derive(Debug, Clone, Copy)]
struct Backoff {
    initial: Duration,
    max: Duration,
    next: Duration,
}

impl Backoff {
    fn new(initial: Duration, max: Duration) -> Self {
        Self {
            initial,
            max,
            next: initial,
        }
    }

    /// The wait before the next attempt; the one after is twice as long, up to `max`.
    fn take(&mut self) -> Duration {
        let delay = self.next;
        self.next = (self.next * 2).min(self.max);
        delay
    }

    fn reset(&mut self) {
        self.next = self.initial;
    }
}

/// How a connection ended.
enum Lost {
    /// A read returned 0 bytes.
    Eof,
    /// A read failed.
    Error(io::Error),
}

/// The loop's state, on the reader thread.
struct Reader<S, F> {
    config: ReaderConfig,
    source: S,
    stop: Arc<AtomicBool>,
    beat: Beat,
    sink: F,
    stats: ReaderStats,
    backoff: Backoff,
    /// Some `reopen` returned `Some`: the source reconnects, so its end is a disconnect.
    reopenable: bool,
    /// The current connection has delivered bytes (the initial one counts as good).
    delivered: bool,
    /// What to write to the device.
    outbox: Option<Outbox>,
    /// A write failed on this connection (said once).
    write_failed: bool,
}

impl<S: ByteSource, F: FnMut(ReaderEvent)> Reader<S, F> {
    fn new(config: ReaderConfig, source: S, stop: Arc<AtomicBool>, beat: Beat, sink: F) -> Self {
        Self {
            config,
            source,
            stop,
            beat,
            sink,
            stats: ReaderStats::default(),
            backoff: Backoff::new(config.initial_backoff, config.max_backoff),
            reopenable: false,
            delivered: true,
            outbox: None,
            write_failed: false,
        }
    }

    fn write_queued(&mut self) {
        let Some(outbox) = &self.outbox else {
            return;
        };
        for bytes in outbox.take() {
            if let Err(e) = self.source.write(&bytes) {
                if !self.write_failed {
                    self.write_failed = true;
                    tracing::warn!(
                        "{}: writing to the device failed: {e}",
                        self.source.describe()
                    );
                }
            }
        }
    }

    /// Every turn of every loop here asks this, so it is also where the loop shows it is alive.
    fn stopped(&self) -> bool {
        self.beat.beat();
        self.stop.load(Ordering::Relaxed)
    }

    fn run(mut self) -> ReaderExit {
        let exit = self.read_loop();
        let stats = self.stats;
        (self.sink)(ReaderEvent::Ended {
            exit: exit.clone(),
            stats,
        });
        exit
    }

    fn read_loop(&mut self) -> ReaderExit {
        let mut buf = vec![0u8; self.config.buffer_bytes.max(1)];
        loop {
            self.write_queued();
            if self.stopped() {
                self.write_queued();
                self.drain(&mut buf);
                return ReaderExit::Stopped;
            }
            let lost = match self.source.read(&mut buf) {
                Ok(0) => Lost::Eof,
                Ok(n) => {
                    let received_at = Instant::now();
                    // A `Read` that claims more than the buffer breaks its contract; never
                    // slice past the end because of it.
                    let data = buf[..n.min(buf.len())].to_vec();
                    self.deliver(data, received_at);
                    continue;
                }
                Err(e) => match e.kind() {
                    io::ErrorKind::TimedOut | io::ErrorKind::Interrupted => continue,
                    io::ErrorKind::WouldBlock => {
                        // A non-blocking descriptor: do not spin.
                        thread::sleep(Duration::from_millis(5).min(self.config.stop_poll));
                        continue;
                    }
                    _ => Lost::Error(e),
                },
            };
            if let Err(exit) = self.reconnect(lost) {
                return exit;
            }
        }
    }

    /// At a stop, hand on what the device already sent (the kernel's buffer): a clean stop
    /// loses no sample that reached the machine. Bounded in time, and only for sources whose
    /// reads time out.
    fn drain(&mut self, buf: &mut [u8]) {
        if !self.source.reads_time_out() {
            return;
        }
        let deadline = Instant::now() + DRAIN_LIMIT;
        while Instant::now() < deadline {
            match self.source.read(buf) {
                Ok(n) if n > 0 => {
                    let data = buf[..n.min(buf.len())].to_vec();
                    self.deliver(data, Instant::now());
                }
                _ => break,
            }
        }
    }

    fn deliver(&mut self, data: Vec<u8>, received_at: Instant) {
        let len = data.len() as u64;
        let chunk = Chunk {
            data,
            offset: self.stats.bytes,
            received_at,
        };
        self.stats.bytes += len;
        self.stats.reads += 1;
        if !self.delivered {
            self.delivered = true;
            self.backoff.reset();
        }
        (self.sink)(ReaderEvent::Bytes(chunk));
    }

    /// After a lost connection: reopen with back-off, or the reason the thread ends.
    fn reconnect(&mut self, lost: Lost) -> Result<(), ReaderExit> {
        let reason = match &lost {
            Lost::Eof => "the device hung up (a read returned 0 bytes)".to_owned(),
            Lost::Error(e) => format!("read failed: {e}"),
        };
        if self.reopenable {
            self.disconnected(reason.clone());
        }
        // A connection that ended before delivering a byte is flapping: keep backing off
        // instead of trying again at once.
        let mut wait = if self.delivered {
            Duration::ZERO
        } else {
            self.backoff.take()
        };
        let mut attempt: u32 = 0;
        loop {
            if !self.sleep_unless_stopped(wait) {
                return Err(ReaderExit::Stopped);
            }
            attempt = attempt.saturating_add(1);
            let Some(result) = self.source.reopen() else {
                return Err(match lost {
                    Lost::Eof => ReaderExit::EndOfStream,
                    Lost::Error(e) => ReaderExit::Failed {
                        kind: e.kind(),
                        message: e.to_string(),
                    },
                });
            };
            if !self.reopenable {
                self.reopenable = true;
                self.disconnected(reason.clone());
            }
            match result {
                Ok(()) => {
                    self.stats.reconnects += 1;
                    self.delivered = false;
                    self.write_failed = false;
                    (self.sink)(ReaderEvent::Reconnected { attempts: attempt });
                    return Ok(());
                }
                Err(e) => {
                    wait = self.backoff.take();
                    (self.sink)(ReaderEvent::ReconnectFailed {
                        attempt,
                        error: e.to_string(),
                        retry_in: wait,
                    });
                }
            }
        }
    }

    fn disconnected(&mut self, reason: String) {
        self.stats.disconnects += 1;
        (self.sink)(ReaderEvent::Disconnected { reason });
    }

    /// Sleeps `total`, looking at the stop flag at least every `stop_poll`; false if stopped.
    fn sleep_unless_stopped(&self, total: Duration) -> bool {
        let deadline = Instant::now() + total;
        loop {
            if self.stopped() {
                return false;
            }
            let now = Instant::now();
            if now >= deadline {
                return true;
            }
            thread::sleep((deadline - now).min(self.config.stop_poll));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::VecDeque;
    use std::sync::mpsc;

    /// One scripted read result.
    enum Step {
        Data(&'static [u8]),
        Eof,
        Kind(io::ErrorKind),
        Os(i32),
        /// Claims more bytes than the buffer holds.
        Liar,
    }

    /// A source that plays a script; when the script runs out it behaves like an idle port.
    struct Script {
        reads: VecDeque<Step>,
        /// `None` entries mean "cannot reopen"; an empty queue too.
        reopens: VecDeque<Option<io::Result<()>>>,
        reopenable_when_empty: bool,
    }

    impl Script {
        fn new(reads: Vec<Step>, reopens: Vec<Option<io::Result<()>>>) -> Self {
            Self {
                reads: reads.into(),
                reopens: reopens.into(),
                reopenable_when_empty: false,
            }
        }
    }

    impl ByteSource for Script {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            match self.reads.pop_front() {
                Some(Step::Data(d)) => {
                    buf[..d.len()].copy_from_slice(d);
                    Ok(d.len())
                }
                Some(Step::Eof) => Ok(0),
                Some(Step::Kind(kind)) => Err(io::Error::new(kind, "scripted")),
                Some(Step::Os(code)) => Err(io::Error::from_raw_os_error(code)),
                Some(Step::Liar) => Ok(buf.len() + 10),
                None => {
                    thread::sleep(Duration::from_millis(2));
                    Err(io::Error::new(io::ErrorKind::TimedOut, "idle"))
                }
            }
        }
        fn reopen(&mut self) -> Option<io::Result<()>> {
            match self.reopens.pop_front() {
                Some(r) => r,
                None if self.reopenable_when_empty => {
                    Some(Err(io::Error::new(io::ErrorKind::NotFound, "still gone")))
                }
                None => None,
            }
        }
        fn describe(&self) -> String {
            "script".to_owned()
        }
    }

    fn fast() -> ReaderConfig {
        ReaderConfig {
            buffer_bytes: 64,
            initial_backoff: Duration::from_millis(2),
            max_backoff: Duration::from_millis(16),
            stop_poll: Duration::from_millis(2),
        }
    }

    /// Runs the loop on this thread (it must end by itself) and returns events and exit.
    fn run(config: ReaderConfig, source: Script) -> (Vec<ReaderEvent>, ReaderExit) {
        let mut events = Vec::new();
        let stop = Arc::new(AtomicBool::new(false));
        let exit = Reader::new(config, source, stop, Beat::new(), |e| events.push(e)).run();
        (events, exit)
    }

    fn bytes_of(events: &[ReaderEvent]) -> Vec<u8> {
        events
            .iter()
            .filter_map(|e| match e {
                ReaderEvent::Bytes(c) => Some(c.data.clone()),
                _ => None,
            })
            .flatten()
            .collect()
    }

    /// Events with the chunks' details dropped, for comparing shapes.
    fn shape(events: &[ReaderEvent]) -> Vec<String> {
        events
            .iter()
            .map(|e| match e {
                ReaderEvent::Bytes(c) => format!("bytes {}@{}", c.data.len(), c.offset),
                ReaderEvent::Disconnected { .. } => "disconnected".to_owned(),
                ReaderEvent::ReconnectFailed { attempt, .. } => format!("failed {attempt}"),
                ReaderEvent::Reconnected { attempts } => format!("reconnected {attempts}"),
                ReaderEvent::Ended { exit, .. } => format!("ended {exit:?}"),
            })
            .collect()
    }

    #[test]
    fn timeouts_and_interrupts_are_normal_and_eof_ends_a_file() {
        let source = Script::new(
            vec![
                Step::Data(b"ab"),
                Step::Kind(io::ErrorKind::TimedOut),
                Step::Kind(io::ErrorKind::Interrupted),
                Step::Kind(io::ErrorKind::WouldBlock),
                Step::Data(b"cde"),
                Step::Eof,
            ],
            vec![],
        );
        let (events, exit) = run(fast(), source);
        assert_eq!(exit, ReaderExit::EndOfStream);
        assert_eq!(
            shape(&events),
            ["bytes 2@0", "bytes 3@2", "ended EndOfStream"]
        );
        assert_eq!(bytes_of(&events), b"abcde");
        match events.last() {
            Some(ReaderEvent::Ended { stats, .. }) => assert_eq!(
                *stats,
                ReaderStats {
                    bytes: 5,
                    reads: 2,
                    disconnects: 0,
                    reconnects: 0
                }
            ),
            other => panic!("last event {other:?}"),
        }
    }

    #[test]
    fn an_error_ends_a_source_that_cannot_reopen_without_a_disconnect_event() {
        let source = Script::new(vec![Step::Data(b"x"), Step::Os(5)], vec![]);
        let (events, exit) = run(fast(), source);
        match &exit {
            ReaderExit::Failed { message, .. } => assert!(message.contains("os error 5")),
            other => panic!("exit {other:?}"),
        }
        assert_eq!(shape(&events).len(), 2, "{:?}", shape(&events));
    }

    #[test]
    fn device_gone_then_back_reports_both_and_keeps_offsets_continuous() {
        let not_yet = || Some(Err(io::Error::new(io::ErrorKind::NotFound, "not yet")));
        let source = Script::new(
            vec![
                Step::Data(b"abc"),
                Step::Os(5), // EIO
                Step::Data(b"de"),
                Step::Kind(io::ErrorKind::BrokenPipe),
                Step::Data(b"f"),
                Step::Eof, // a serial port that hung up
                Step::Data(b"g"),
                Step::Os(6), // ENXIO
            ],
            vec![
                Some(Ok(())),
                not_yet(),
                not_yet(),
                Some(Ok(())),
                Some(Ok(())),
                None,
            ],
        );
        let (events, exit) = run(fast(), source);
        let shapes = shape(&events);
        assert_eq!(
            shapes[..shapes.len() - 1],
            [
                "bytes 3@0",
                "disconnected",
                "reconnected 1",
                "bytes 2@3",
                "disconnected",
                "failed 1",
                "failed 2",
                "reconnected 3",
                "bytes 1@5",
                "disconnected",
                "reconnected 1",
                "bytes 1@6",
                "disconnected",
            ]
        );
        assert!(shapes[shapes.len() - 1].starts_with("ended Failed"));
        assert_eq!(bytes_of(&events), b"abcdefg");
        match &events[5] {
            ReaderEvent::ReconnectFailed {
                retry_in, error, ..
            } => {
                assert_eq!(*retry_in, Duration::from_millis(2));
                assert!(error.contains("not yet"));
            }
            other => panic!("{other:?}"),
        }
        match &events[6] {
            ReaderEvent::ReconnectFailed { retry_in, .. } => {
                assert_eq!(*retry_in, Duration::from_millis(4))
            }
            other => panic!("{other:?}"),
        }
        match events.last() {
            Some(ReaderEvent::Ended { stats, .. }) => {
                assert_eq!(stats.disconnects, 4);
                assert_eq!(stats.reconnects, 3);
                assert_eq!(stats.bytes, 7);
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(exit, ReaderExit::Failed { .. }));
    }

    #[test]
    fn a_flapping_device_backs_off_instead_of_spinning() {
        // Reopens always succeed, reads always fail: without back-off this would spin.
        let mut reads = Vec::new();
        let mut reopens = Vec::new();
        for _ in 0..6 {
            reads.push(Step::Os(5));
            reopens.push(Some(Ok(())));
        }
        reads.push(Step::Os(5));
        reopens.push(None);
        let config = ReaderConfig {
            initial_backoff: Duration::from_millis(10),
            max_backoff: Duration::from_millis(40),
            ..fast()
        };
        let start = Instant::now();
        let (events, _) = run(config, Script::new(reads, reopens));
        let elapsed = start.elapsed();
        // The first attempt is immediate, then 10, 20, 40, 40, 40 ms before the others.
        assert!(
            elapsed >= Duration::from_millis(150),
            "flapping took only {elapsed:?}"
        );
        let reconnects = events
            .iter()
            .filter(|e| matches!(e, ReaderEvent::Reconnected { .. }))
            .count();
        assert_eq!(reconnects, 6);
    }

    #[test]
    fn backoff_doubles_to_the_cap_and_resets() {
        let mut b = Backoff::new(Duration::from_millis(100), Duration::from_secs(2));
        let waits: Vec<u64> = (0..7).map(|_| b.take().as_millis() as u64).collect();
        assert_eq!(waits, [100, 200, 400, 800, 1600, 2000, 2000]);
        b.reset();
        assert_eq!(b.take(), Duration::from_millis(100));
    }

    #[test]
    fn a_reader_that_overstates_its_count_does_not_panic_the_thread() {
        let source = Script::new(vec![Step::Liar, Step::Eof], vec![]);
        let (events, exit) = run(fast(), source);
        assert_eq!(exit, ReaderExit::EndOfStream);
        assert_eq!(bytes_of(&events).len(), 64);
    }

    #[test]
    fn stop_is_seen_while_waiting_to_reopen() {
        let mut source = Script::new(vec![Step::Os(5)], vec![]);
        source.reopenable_when_empty = true;
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = mpsc::channel();
        let handle = spawn_reader(source, Arc::clone(&stop), move |e| {
            let _ = tx.send(e);
        });
        // Default back-off: immediate, then 100, 200, ... ms. Stop while it waits.
        let first = rx.recv_timeout(Duration::from_secs(2));
        assert!(matches!(first, Ok(ReaderEvent::Disconnected { .. })));
        let failed = rx.recv_timeout(Duration::from_secs(2));
        assert!(matches!(failed, Ok(ReaderEvent::ReconnectFailed { .. })));
        let t = Instant::now();
        stop.store(true, Ordering::Relaxed);
        let exit = handle.join().map_err(|_| "reader panicked");
        assert_eq!(exit, Ok(ReaderExit::Stopped));
        assert!(
            t.elapsed() < Duration::from_millis(500),
            "{:?}",
            t.elapsed()
        );
        let rest: Vec<ReaderEvent> = rx.try_iter().collect();
        assert!(matches!(
            rest.last(),
            Some(ReaderEvent::Ended {
                exit: ReaderExit::Stopped,
                ..
            })
        ));
    }

    #[test]
    fn read_source_wraps_any_reader_and_boxed_sources_work() {
        let data: Vec<u8> = (0..=255u8).cycle().take(1000).collect();
        let boxed: Box<dyn ByteSource> =
            Box::new(ReadSource::new(io::Cursor::new(data.clone()), "cursor"));
        assert_eq!(boxed.describe(), "cursor");
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = mpsc::channel();
        let handle = spawn_reader(boxed, stop, move |e| {
            let _ = tx.send(e);
        });
        let exit = handle.join().map_err(|_| "reader panicked");
        assert_eq!(exit, Ok(ReaderExit::EndOfStream));
        let events: Vec<ReaderEvent> = rx.try_iter().collect();
        assert_eq!(bytes_of(&events), data);
        assert!(ReadSource::new(io::empty(), "e").reopen().is_none());
    }
}
