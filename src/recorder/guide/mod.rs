//! The pose guide: which pose to take next during a calibration session, said as a turn a
//! person can follow ("next: turn about X by about +70 deg until +Y points up"), and a small
//! text map of the gravity directions captured so far.
//!
//! Pure: no I/O, no clock. It is fed the poses the tracker ([`super::poses::Session`])
//! captures — the gravity direction of each and, when the gyroscope is known, the rotation
//! vector of the turn to it — and answers from the last pose added, so when the person did
//! something else than suggested, the next suggestion starts from where they are.
//!
//! # Conventions
//!
//! - "Up" is the direction the accelerometer reads when still, in board (body) axes: `(0, 0, 1)`
//!   when the board lies flat with +Z up.
//! - A turn "about X by +70 deg" is a rotation of the board about its own +X axis by 70 degrees
//!   by the right-hand rule: positive is counter-clockwise when looking from the tip of +X
//!   towards the origin. The board's up direction then moves by the opposite rotation in body
//!   axes: turning about X by +90 deg from flat brings +Y up.
//! - Turns are about one board axis (what a hand can do) by at most [`MAX_TURN_DEG`]. That is
//!   not the calibration's limit (it integrates whole rotations, and turns of up to 180 degrees
//!   cost it nothing: `calib::quality`'s module docs) but the planner's: larger suggestions
//!   flip the board between opposite faces and cover the sphere later ([`planner`]).
//!
//! # Parts
//!
//! - [`planner`]: [`Planner`], the choice of the next pose ([`Suggestion`]).
//! - [`words`]: the sentence of a suggestion and the names of directions ([`up_label`]).
//! - [`map`]: [`gravity_map`], the text map, and [`field_line`], the magnetometer's line of it.
//!
//! [`planner`] uses [`words`] for the labels; [`map`] uses [`words`]; [`words`] uses neither.
//! This file only declares and re-exports.

pub mod map;
pub mod planner;
pub mod words;

pub use map::{field_line, gravity_map};
pub use planner::{
    AccTerm, GyroTerm, Planner, PlannerOptions, Suggestion, Wanted, GYRO_WEIGHT, MAX_TURN_DEG,
    MIN_TURN_DEG, REPEAT_AVOID_DEG, TURN_STEP_DEG, WANTED_STEP,
};
pub use words::{up_label, BoardAxis};
