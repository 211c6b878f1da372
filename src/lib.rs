//! imu-dumper: record a MEMS IMU over a serial link and calibrate it without special equipment.
//!
//! # Layout
//!
//! Shared by every layer:
//! - [`sample`]: sample types (units in the names).
//! - [`shutdown`]: the stop token the signal handler counts into.
//! - [`heartbeat`]: liveness beats of the reader thread and the pipeline, read by the watchdog.
//!
//! The numerics, pure and synchronous (no I/O, no async):
//! - [`calib`]: the calibration engine: static detection, accelerometer and gyroscope stages,
//!   the Levenberg-Marquardt solver, quality checks, warnings and the JSON report.
//! - [`noise`]: streamed overlapping Allan deviation and the noise figures read off it.
//! - [`eval`]: accuracy against a truth, closed-loop scoring, the experiment matrix.
//! - [`sim`]: a physically modelled simulated IMU with known truth, for tests, the demo and the
//!   benchmarks, and its wire byte streams.
//!
//! Files and devices:
//! - [`io`]: file formats: the IMUCalibDumper acc/gyr files (plain or gzip: reading, pairing,
//!   writing), IMU-TK parameter files and the event-driven ini, the calibration outputs, the
//!   crash journal, durable session files (acc, gyr and, with readings, mag), Kalibr YAML.
//! - [`plot`]: SVG output.
//! - [`wire`]: sans-I/O decoders of the serial wire formats (text lines, WitMotion frames,
//!   MAVLink, and `auto`, which tells them apart from the first bytes), with the magnetometer
//!   readings they carry, the sniffer behind `auto`, and the diagnosis in words of bytes that
//!   decode to nothing.
//! - [`serial`]: port settings and opening, the dedicated reader thread (reconnects), port
//!   listing from sysfs, the per-device session lock (UUCP lock files in `/run/lock`).
//!
//! On top:
//! - [`daemon`]: the systemd notify protocol and watchdog supervisor, session folders and the
//!   `latest` link.
//! - [`recorder`]: the live recorder and its parts:
//!   - [`recorder::pipeline`]: reader thread -> decoder -> journal -> files -> calibration
//!     hand-off, and the stop order;
//!   - [`recorder::journaling`]: the crash journal on the reader thread, its failures and
//!     catch-up;
//!   - [`recorder::store`]: the writes of a stop (acc, gyr and mag files, the journal) behind a
//!     trait;
//!   - [`recorder::saving`]: the stop's write when the storage fails: retries, the fallback
//!     folder, the count of what was lost;
//!   - [`recorder::timebase`]: sample timestamps from device clocks (unwrapped) or smoothed host
//!     time, and the rate check;
//!   - [`recorder::poses`]: the pose tracker, a pure state machine driven by sample timestamps;
//!   - [`recorder::wirecheck`]: when to say that the wire settings do not fit the bytes (and
//!     what `--format auto` chose), a pure state machine driven by receive times;
//!   - [`recorder::display`]: the terminal display of the tracker (in-place redraw, plain log
//!     fallback).
//!
//! - [`session`]: a recording session as a person follows it: one state built from the
//!   recorder's progress (the pose tracker, the guide, the live calibration, alerts), and its
//!   views: the terminal display, the log, `STATUS=`, and the watch socket that `imu-dumper
//!   watch` reads; the session's port lock and device wait.
//!
//! Lower layers never import higher ones: nothing below `recorder` and `daemon` knows of them,
//! and `calib` knows nothing of `io`; nothing but the binary knows `session`. No two files
//! import each other. The binary's side (argument parsing, exit codes, one file per command)
//! is in `src/app/`, outside the library.
//!
//! Data flows one way: serial port -> reader thread -> decoder -> timestamps -> journal and
//! recording -> acc/gyr (and mag) files -> calibration -> parameter files; each stage owns its
//! output and hands it on, and the calibration sees only a finished recording.

pub mod calib;
pub mod daemon;
pub mod eval;
pub mod heartbeat;
pub mod io;
pub mod noise;
pub mod plot;
pub mod recorder;
pub mod sample;
pub mod serial;
pub mod session;
pub mod shutdown;
pub mod sim;
pub mod wire;
