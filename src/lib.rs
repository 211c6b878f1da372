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
//! - [`sim`]: a physically modelled simulated IMU with known truth, for tests, the demo and the
//!   benchmarks.
//!
//! Data flows one way: recording -> files -> calibration -> parameter files; each stage owns its
//! output and hands it on.

pub mod calib;
pub mod eval;
pub mod io;
pub mod plot;
pub mod sample;
pub mod sim;
pub mod wire;
