//! imu-dumper: record a MEMS IMU over a serial link and calibrate it without special equipment.
//!
//! # Layout
//!
//! - [`sample`]: sample types shared by every stage (units in the names).
//! - [`calib`]: the calibration engine, pure and synchronous: static detection, accelerometer and
//!   gyroscope stages, the Levenberg-Marquardt solver, quality checks and the JSON report.
//! - [`io`]: file formats: the IMUCalibDumper acc/gyr files, IMU-TK parameter files, the
//!   event-driven ini.
//! - [`plot`]: SVG output.
//! - [`wire`]: sans-I/O decoders of the serial wire formats (text lines, WitMotion frames).
//! - [`serial`]: port settings, the dedicated reader thread (reconnects), port listing.
//! - [`recorder`]: the live recorder and its parts:
//!   - [`recorder::timebase`]: sample timestamps from device clocks (unwrapped) or smoothed host
//!     time.
//!   - [`recorder::poses`]: the pose tracker, a pure state machine driven by sample timestamps.
//!   - [`recorder::display`]: the terminal display of the tracker (in-place redraw, plain log
//!     fallback).
//!   - [`recorder::pipeline`]: the recorder itself: reader thread, journal, lossless stop,
//!     calibration hand-off.
//! - [`shutdown`]: the stop token a signal handler counts into.
//! - [`sim`]: a physically modelled simulated IMU with known truth, for tests, the demo and the
//!   benchmarks.
//!
//! Data flows one way: serial port -> reader thread -> decoder -> timestamps -> journal and
//! recording -> acc/gyr files -> calibration -> parameter files; each stage owns its output and
//! hands it on, and the calibration sees only a finished recording.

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
pub mod shutdown;
pub mod sim;
pub mod wire;
