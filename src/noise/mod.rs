//! Noise characterisation of a still recording: the overlapping Allan deviation of each axis,
//! streamed in constant memory, and the figures read off it (white-noise density, bias random
//! walk, bias instability), in SI units.
//!
//! - [`allan`]: the streaming estimator and the fit of the figures on one axis's curve.
//! - [`analyze`]: [`analyze_file`], one triad file through the estimator ([`TriadNoise`]), and
//!   [`analyze_imu_file`], both triads of a one-file log in one pass.
//! - [`figures`]: the three axes turned into the one figure per sensor that Kalibr takes.
//!
//! This file only declares the parts and re-exports their main items.

pub mod allan;
pub mod analyze;
pub mod figures;

pub use analyze::{
    analyze_file, analyze_imu_file, analyze_imu_stream, isotropic, NoiseOptions, TriadNoise,
};
pub use figures::{longer_recording, random_walk_tau, Figure, LongerRecording, SensorFigure};
