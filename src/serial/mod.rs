//! The serial input side of the recorder: port settings, opening a port, the reader thread that
//! turns a byte source into [`ReaderEvent`]s (reconnecting when the device comes back), and the
//! list of serial ports this machine has.
//!
//! # Parts
//!
//! - [`settings`]: [`PortSettings`] with [`DataBits`], [`Parity`], [`StopBits`] and
//!   [`FlowControl`]: what the command line or the config file says about the link, each parsed
//!   with `FromStr` and printed back with `Display` in the same spelling (`8`, `none`, `1`,
//!   `none`).
//! - [`open`]: [`open_port`], a `serialport` port with a [`READ_TIMEOUT`] read timeout (never the
//!   crate's 0 ms default, which turns every read into a busy spin) and **shared**, not
//!   exclusive, access; [`SerialError`]: why a port could not be opened, naming the port and
//!   what to do.
//! - [`reader`]: [`spawn_reader`] runs a blocking read loop on a plain `std` thread over any
//!   [`ByteSource`] ([`SerialSource`] for a port that can be reopened, [`ReadSource`] for files
//!   and pipes) and hands every event to a sink closure that the caller chooses;
//!   [`reader::spawn_reader_writing`] also writes what is queued in an [`outbox::Outbox`] (the
//!   MAVLink rate request's frames) to the connection of the moment.
//! - [`ports`]: [`list_ports`] from sysfs and `/dev/serial/by-id/` (no libudev needed), and
//!   [`ports::udev_rule`], the udev rule that gives one USB adapter a stable name.
//! - [`lock`]: [`PortLock`], the session lock of a device in the UUCP lock-file convention
//!   (`/run/lock/LCK..ttyUSB0`, as minicom, picocom and screen use it), so that only one
//!   recorder reads a device; [`LockError`], why it could not be taken (busy: who holds it).
//!
//! Dependencies go one way: `open` uses `settings`; `reader` uses both, `ports` and `outbox`
//! (which uses nothing); `lock` uses
//! none of them (it never opens the device). This file
//! only declares the parts and re-exports their main items (and documents the whole).
//!
//! # Use
//!
//! ```no_run
//! use std::sync::atomic::{AtomicBool, Ordering};
//! use std::sync::{mpsc, Arc};
//! use imu_dumper::serial::{spawn_reader, PortSettings, ReaderEvent, SerialSource};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let settings = PortSettings::new("/dev/serial/by-id/usb-WitMotion-if00-port0");
//! let source = SerialSource::open(settings)?;
//! let stop = Arc::new(AtomicBool::new(false));
//! let (tx, rx) = mpsc::channel(); // unbounded: sending never blocks the reader thread
//! let reader = spawn_reader(source, Arc::clone(&stop), move |event| {
//!     let _ = tx.send(event);
//! });
//! while let Ok(event) = rx.recv() {
//!     match event {
//!         ReaderEvent::Bytes(chunk) => { /* decoder.feed(&chunk.data, &mut samples) */ }
//!         ReaderEvent::Ended { .. } => break,
//!         other => eprintln!("{other:?}"),
//!     }
//! }
//! // On shutdown, from anywhere: stop.store(true, Ordering::Relaxed); the reader then ends
//! // within about 50 ms, sends Ended, and join returns why.
//! let exit = reader.join();
//! # let _ = (exit, Ordering::Relaxed);
//! # Ok(())
//! # }
//! ```
//!
//! # Shared access, and the session lock
//!
//! Ports are opened without `TIOCEXCL` and with a shared `flock`, so a second open of the same
//! path succeeds (the pty tests rely on it, and so does a reopen while the old descriptor is
//! still being torn down). Two readers of one tty each get *part* of the stream, so nothing
//! else may read the port while recording. A recording session therefore takes a [`PortLock`]
//! before its first open and keeps it across reopens: other `imu-dumper` instances and the
//! serial tools that follow the UUCP convention then refuse the device. ModemManager does not
//! look at lock files: keep it away from the IMU (it probes `ttyACM*` devices; a udev rule with
//! `ENV{ID_MM_DEVICE_IGNORE}="1"` does it). A program that holds an exclusive lock on the
//! device still makes [`open_port`] fail with [`SerialError::Busy`].

pub mod lock;
pub mod open;
pub mod outbox;
pub mod ports;
pub mod reader;
pub mod settings;

pub use lock::{LockError, PortLock};
pub use open::{open_port, SerialError, READ_TIMEOUT};
pub use ports::{list_ports, list_ports_in, PortInfo, PortKind};
pub use reader::{
    spawn_reader, spawn_reader_beating, ByteSource, Chunk, ReadSource, ReaderEvent, ReaderExit,
    ReaderStats, SerialSource,
};
pub use settings::{
    DataBits, FlowControl, Parity, ParseSettingError, PortSettings, StopBits, DEFAULT_BAUD,
};
