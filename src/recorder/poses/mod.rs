//! The pose tracker: a pure state machine that follows a calibration session sample by sample
//! and says what the user should do next.
//!
//! It is driven only by the samples' own timestamps (`t_s`), so a replay at any speed runs the
//! whole protocol and tests need no wall clock. It never drops or changes samples: the recorder
//! keeps every sample, and this only watches.
//!
//! # Protocol (method doc, section 2)
//!
//! 1. [`Phase::Warmup`] (optional, `warmup_s`): wait.
//! 2. [`Phase::InitialStill`]: hold still for `t_init_s`. Moving restarts the countdown (and an
//!    [`Event::InitialRestarted`] says so), and so does a gap in the samples longer than
//!    [`GAP_PERIODS`](protocol::GAP_PERIODS) periods (an unplug, a device that power-cycled:
//!    [`Event::InitialGap`]), so that no still stretch spans a gap; all samples stay in the
//!    files, and the calibrator finds the first still stretch that is long enough.
//! 3. [`Phase::Poses`]: for each pose, rotate to a new orientation ([`Step::Rotate`]), then
//!    hold still ([`Step::Hold`], a countdown); the pose is captured
//!    ([`Event::PoseCaptured`]) when the hold is as long as `t_wait_s` *and* the calibrator's
//!    detector would accept it. A gap ends a hold not yet captured ([`Event::HoldGap`]): the
//!    hold starts again after it.
//! 4. [`Phase::Done`]: `target_poses + extra_poses` poses are in and the coverage of gravity
//!    directions is good; with `auto_stop`, [`Status::should_stop`] asks the recorder to stop.
//!
//! # Parts
//!
//! - [`protocol`]: [`Session`], the state machine: phases, countdowns, pose capture and the
//!   orientation of each pose.
//! - [`still`]: when samples are still as the calibrator sees it ([`SlidingVariance`], the
//!   thresholds), and the runs of still samples the protocol counts.
//! - [`coverage`](mod@coverage): coverage of the sphere of gravity directions ([`Coverage`]).
//! - [`config`]: what the tracker is told ([`SessionConfig`]).
//! - [`report`]: what it says: [`Phase`], [`Step`], [`Event`], [`Pose`], [`Warning`], [`Status`].
//!
//! [`protocol`] uses the four others, [`report`] uses [`coverage`](mod@coverage) (a status shows
//! the coverage); [`still`], [`coverage`](mod@coverage) and [`config`] use none of the others.
//! This file only declares and re-exports.

pub mod config;
pub mod coverage;
pub mod protocol;
pub mod report;
pub mod still;

pub use config::SessionConfig;
pub use coverage::{coverage, Coverage, AXIS_NAMES, AXIS_VISIT_DEG};
pub use protocol::{Session, ELLIPSOID_MIN_POSES, GAP_PERIODS, REPEAT_DEG, SAME_POSE_DEG};
pub use report::{AngleSource, Event, Phase, Pose, Rotation, Status, Step, Warning};
pub use still::{SlidingVariance, DETECTOR_MULTIPLIER, INITIAL_QUIET_FACTOR, MAX_QUIET_STD_MPS2};
