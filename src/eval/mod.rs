//! Evaluation of calibrations: parameter errors against a known truth, and integration of
//! closed-loop test recordings (start and end still, in the same orientation).
//!
//! Pure and synchronous, like the calibration engine it judges.
//!
//! - [`truth`]: a triad's estimated parameters against the known truth ([`triad_errors`]).
//! - [`closed_loop`]: scoring a calibration on a closed-loop test recording
//!   ([`closed_loop_error_deg`], [`closed_loop::score`]), with the [`madgwick`] filter.
//! - [`heading`]: a magnetometer calibration on a test recording: the compass heading against
//!   the gyroscope's, and the spread of the field's norm and dip, all without a truth.
//! - [`accuracy`]: the calibration's accuracy on simulated sessions with known truth.
//! - [`guided`]: guided (pose guide + simulated person, through the real tracker) against
//!   unguided sessions: poses until the live figures meet their targets, truth at the stop.
//! - [`matrix`]: the report's experiment matrix (calibrations x test recordings x bias policies).
//!
//! This file only declares the parts and re-exports their main items.

pub mod accuracy;
pub mod closed_loop;
pub mod guided;
pub mod heading;
pub mod madgwick;
pub mod mag_accuracy;
pub mod matrix;
pub mod truth;

pub use closed_loop::{closed_loop_error_deg, rotation_between_deg, BiasPolicy};
pub use truth::{triad_errors, TriadErrors};
