//! A physically honest simulated IMU with known truth.
//!
//! It produces calibration sessions and closed-loop test recordings for the calibrator's
//! accuracy tests, the demo and the benchmarks. It deliberately shares none of the calibrator's
//! shortcuts: the motion is an analytic angular-velocity profile integrated finely (RK4 at 20
//! steps per output sample by default), the sensor is a per-axis projection model (gain times
//! sensitive axis, plus bias, drift, noise, rounding and clipping) rather than `T K (r - b)` run
//! backwards, and the truth handed out is derived from that physics.
//!
//! # Layout
//!
//! - [`trajectory`]: pieces of still, hold and motion strung into sessions; analytic angular
//!   velocity, linear acceleration and orientation; the integrated truth at the output instants
//!   ([`Trajectory::sample_truth`]).
//! - `profile` (private): the closed-form motion of one piece (angle profiles, elementary rotations),
//!   which `trajectory` strings together.
//! - [`sensor`]: [`SensorSpec`] (error ranges, noise, range; presets
//!   [`SensorSpec::mpu9250_like`] and [`SensorSpec::xsens_like`]), a drawn [`SensorUnit`] and its
//!   exact [`Calibration`](crate::calib::model::Calibration), and the running [`Sensor`].
//! - [`magnetometer`]: the Earth's field ([`EarthField`]), [`MagSpec`] (preset
//!   [`MagSpec::ak8963_like`], the MPU-9250's), a drawn [`MagUnit`] (hard iron, soft iron,
//!   mounting) and its exact [`MagParams`](crate::calib::mag::MagParams), nearby iron in chosen
//!   holds, and the sampling at the magnetometer's own rate into a [`SimMag`].
//! - [`config`]: [`SessionConfig`] (with its [`Turn`]s), [`SessionKind`], their validation and
//!   [`SimError`]; read by both the trajectory and the sampling, which depend on it and not on
//!   each other.
//! - [`session`]: [`simulate`] and [`still_recording`]: sampling, jitter, drops, and the
//!   [`SimOutput`] with the recording and its truth (and the magnetometer's, [`SimOutput::mag`]).
//! - [`person`]: [`Person`], a simulated person who follows turn suggestions with a hand's
//!   errors (or ignores them), giving the [`Move`]s of a session built pose by pose
//!   ([`Trajectory::from_moves`], [`simulate_trajectory`]).
//! - [`choice`]: [`SimChoice`] and [`simulated_session`], the sessions the binary's `simulate`
//!   and `demo` offer (an MPU-9250-like unit with scaled or replaced noise and errors).
//! - [`stream`]: a simulated recording as the byte stream of a wire format, as a device sends it.
//! - [`autopilot`]: a simulated flight controller on a MAVLink link: IMU messages at its stream
//!   rate, heartbeats, and answers to rate requests (accept, refuse, silent).
//!
//! This file only declares the parts and re-exports their main items.
//!
//! # Use
//!
//! ```
//! use imu_dumper::sim::{simulate, SensorSpec, SessionConfig, SessionKind};
//! # fn main() -> Result<(), imu_dumper::sim::SimError> {
//! let out = simulate(
//!     &SessionConfig::calibration(200.0, 7),
//!     &SensorSpec::mpu9250_like(),
//!     SessionKind::Calibration,
//! )?;
//! // out.recording: raw counts; out.truth: the exact T, K, b, G of the simulated unit;
//! // out.true_orientation, true_angular_velocity_rads, true_specific_force_mps2: per sample;
//! // out.segments: still, hold and moving spans on the recording's clock.
//! let rec = &out.recording;
//! let a = out.truth.apply_acc(&rec.acc_raw[0]);
//! let w = out.truth.apply_gyr(&rec.gyr_raw[0], &a);
//! assert!((a.norm() - 9.805622).abs() < 0.1); // still and level at the start: noise only
//! assert!(w.norm() < 0.02);
//! // out.mag: the magnetometer's raw counts at its own rate and its truth (the MPU-9250's
//! // AK8963); calibrated, it reads the site's field.
//! let mag = out.mag.as_ref().expect("the MPU-9250 has a magnetometer");
//! let h = mag.truth.apply_scaled(&mag.recording.mag_raw[0], Some(mag.field.norm_ut));
//! assert!((h.norm() - 50.0).abs() < 2.0); // 0.5 µT of noise per axis
//! # Ok(())
//! # }
//! ```
//!
//! # Invariants
//!
//! - Conventions follow the method doc (sections 1 and 10): the body frame is the accelerometer's
//!   (its true `T` is upper triangular), `x = T K (r - b)`, and `G` is in gyroscope counts per
//!   m/s^2 of calibrated acceleration: `w = T K (r - b - G a_cal)`.
//! - Orientations are body to world, world z up, `g_world = (0, 0, -g_mag)`: a still, level IMU
//!   reads `+g_mag` on z.
//! - Noise-free and unquantised, `truth.apply_acc(raw)` and `truth.apply_gyr(raw, a)` reproduce
//!   the true specific force and angular rate to 1e-9 (tested).
//! - Samples are taken at `k / rate_hz`; reported times carry the jitter, increase strictly and
//!   start at 0 for the first written sample.
//! - All randomness comes from `SessionConfig::seed` (ChaCha8, one stream per concern): the same
//!   configuration gives bit-identical output, and a magnetometer (its own streams) changes
//!   nothing of the acc/gyr output (tested against the fingerprints of the simulator before it).
//! - The magnetometer's world frame is the same, with x along the field's horizontal component:
//!   `h_world = |h| (cos dip, 0, -sin dip)`; its samples are on the recording's time origin.
//! - Every setting is validated; invalid ones give [`SimError::InvalidSetting`] naming the
//!   field. Nothing here panics on user input.

pub mod autopilot;
pub mod choice;
pub mod config;
pub mod magnetometer;
pub mod person;
mod profile;
pub mod sensor;
pub mod session;
pub mod stream;
pub mod trajectory;

pub use choice::{simulated_session, SimChoice};
pub use config::{SessionConfig, SessionKind, SimError, Turn};
pub use magnetometer::{EarthField, MagReading, MagSpec, MagUnit, Magnetometer, SimMag};
pub use person::{Person, PersonSpec};
pub use sensor::{Reading, Sensor, SensorSpec, SensorUnit, TriadSpec, TriadUnit};
pub use session::{
    simulate, simulate_trajectory, simulate_with_unit, still_recording, unit_of_seed, SimOutput,
};
pub use trajectory::{Move, Segment, SegmentKind, Trajectory, TruthSample};
