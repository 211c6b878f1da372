//! What the pose tracker says: where the session is ([`Phase`], [`Step`]), what happened at a
//! sample ([`Event`], with the captured [`Pose`], its [`Rotation`] and [`Warning`]s), and the
//! snapshot for display ([`Status`]).
//!
//! Plain data and their texts (`Display`: the words the terminal and the service status show);
//! nothing here holds or changes the tracker's state. A [`Status`] is cheap to build, so a
//! display asks for a fresh one at every redraw.

use std::fmt;

use nalgebra::Vector3;

use super::coverage::Coverage;

/// Where the session is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Waiting `warmup_s` before the initial period.
    Warmup,
    /// Holding still for `t_init_s`.
    InitialStill,
    /// Collecting poses.
    Poses,
    /// Enough poses and good coverage (poses are still tracked).
    Done,
}

/// Within [`Phase::Poses`] and [`Phase::Done`]: what the user is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Rotate to a new orientation.
    Rotate,
    /// Hold still: a pose is being captured.
    Hold,
}

/// How a rotation angle was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AngleSource {
    /// Integrated gyroscope with the scale guess.
    Gyroscope,
    /// Angle between gravity directions (a lower bound: rotation about gravity is invisible).
    Gravity,
}

/// An approximate rotation between two poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation {
    pub deg: f64,
    pub source: AngleSource,
}

impl fmt::Display for Rotation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.source {
            AngleSource::Gyroscope => write!(f, "~{:.0} deg", self.deg),
            AngleSource::Gravity => write!(f, "~{:.0} deg (from gravity)", self.deg),
        }
    }
}

/// Something the user should know about a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Warning {
    /// Gyroscope samples at a full-scale value during the rotation to this pose: the
    /// calibrator's integral of this pose change is wrong.
    ClippedRotation { samples: usize },
    /// Gravity is within [`REPEAT_DEG`](super::REPEAT_DEG) of an earlier pose (0: the initial
    /// still period).
    RepeatedOrientation { pose: usize, deg: f64 },
    /// The stream had a gap during the rotation: the calibrator cannot use this pose change.
    GapInRotation { gap_s: f64 },
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Warning::ClippedRotation { samples } => write!(
                f,
                "the gyroscope clipped during the rotation ({samples} samples at full scale), so this turn cannot be measured: turn more slowly or use a larger gyroscope range"
            ),
            Warning::RepeatedOrientation { pose: 0, deg } => write!(
                f,
                "same orientation as the initial still period ({deg:.0} deg apart): choose a new one"
            ),
            Warning::RepeatedOrientation { pose, deg } => write!(
                f,
                "same orientation as pose {pose} ({deg:.0} deg apart): choose a new one"
            ),
            Warning::GapInRotation { gap_s } => write!(
                f,
                "{:.0} ms of samples missing during the rotation: this pose change is lost",
                gap_s * 1e3
            ),
        }
    }
}

/// A captured pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// 1-based pose number.
    pub number: usize,
    /// The target, for messages.
    pub target: usize,
    /// When it was captured, s.
    pub t_s: f64,
    /// Length of the hold so far, s.
    pub hold_s: f64,
    /// Gravity direction (unit, body frame), when the offset is known.
    pub gravity_dir: Option<Vector3<f64>>,
    /// Rotation from the previous pose.
    pub rotation: Option<Rotation>,
    /// Rotation vector (axis times angle, body frame, radians) of the turn from the previous
    /// pose, from the gyroscope integrated with the scale guess. `None` without a gyroscope
    /// scale guess (the raw rate's scale is unknown, and an angle from gravity alone misses
    /// the rotation about gravity) or when a gap interrupted the rotation.
    pub turn_body: Option<Vector3<f64>>,
    pub warnings: Vec<Warning>,
    /// This pose completed the session.
    pub done: bool,
}

/// Something that happened at a sample.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The warm-up is over: hold still for the initial period.
    InitialStarted { t_init_s: f64 },
    /// Moved during the initial period: the countdown starts again.
    InitialRestarted { still_for_s: f64, t_init_s: f64 },
    /// No sample for `gap_s` (an unplug, a device that power-cycled, lost samples) during the
    /// initial period: the countdown starts again, since the still stretch cannot be known to
    /// span the gap.
    InitialGap {
        gap_s: f64,
        still_for_s: f64,
        t_init_s: f64,
    },
    /// The initial period is complete.
    InitialDone {
        t_s: f64,
        /// Accelerometer noise: square root of the variance norm, counts.
        acc_noise_counts: f64,
        /// The same in m/s^2, when the scale is known.
        acc_noise_mps2: Option<f64>,
        /// Sample rate the detector was set for, Hz.
        rate_hz: f64,
    },
    /// Moved before the hold was long enough: the pose is not captured.
    HoldInterrupted {
        held_s: f64,
        need_s: f64,
        pose: usize,
    },
    /// No sample for `gap_s` during a hold: the hold starts again after the gap, since the IMU
    /// cannot be known to have stayed still across it.
    HoldGap {
        gap_s: f64,
        held_s: f64,
        need_s: f64,
        pose: usize,
    },
    /// A hold at the previous pose's orientation (a bump): not counted.
    SameOrientation { pose: usize, deg: f64 },
    /// A pose was captured.
    PoseCaptured(Pose),
}

impl fmt::Display for Event {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Event::InitialStarted { t_init_s } => write!(
                f,
                "initial still period: hold the IMU still for {t_init_s:.0} s"
            ),
            Event::InitialRestarted {
                still_for_s,
                t_init_s,
            } => write!(
                f,
                "moved after {still_for_s:.1} s: initial still period restarted, hold still for {t_init_s:.0} s"
            ),
            Event::InitialGap {
                gap_s,
                still_for_s,
                t_init_s,
            } => write!(
                f,
                "no samples for {gap_s:.1} s after {still_for_s:.1} s of stillness: initial still \
                 period restarted, hold the IMU still for {t_init_s:.0} s"
            ),
            Event::InitialDone {
                t_s,
                acc_noise_counts,
                acc_noise_mps2,
                rate_hz,
            } => {
                write!(
                    f,
                    "initial still period done at {t_s:.1} s ({rate_hz:.1} Hz, accelerometer noise {acc_noise_counts:.3} counts"
                )?;
                if let Some(n) = acc_noise_mps2 {
                    write!(f, " = {n:.4} m/s^2")?;
                }
                write!(f, "): now rotate to a new orientation and hold")
            }
            Event::HoldInterrupted {
                held_s,
                need_s,
                pose,
            } => write!(
                f,
                "pose {pose}: moved after {held_s:.1} s of {need_s:.1} s: hold still again"
            ),
            Event::HoldGap {
                gap_s,
                held_s,
                need_s,
                pose,
            } => write!(
                f,
                "pose {pose}: no samples for {gap_s:.1} s after {held_s:.1} s of {need_s:.1} s: \
                 hold still again"
            ),
            Event::SameOrientation { pose: 0, deg } => write!(
                f,
                "not a new pose: {deg:.0} deg from the initial still period: rotate to a new orientation"
            ),
            Event::SameOrientation { pose, deg } => write!(
                f,
                "not a new pose: {deg:.0} deg from pose {pose}: rotate to a new orientation"
            ),
            Event::PoseCaptured(p) => {
                write!(f, "pose {}/{} captured", p.number, p.target)?;
                if let Some(r) = p.rotation {
                    write!(f, ", rotated {r}")?;
                }
                for w in &p.warnings {
                    write!(f, "; warning: {w}")?;
                }
                if p.done {
                    write!(f, "; done: enough poses with good coverage")?;
                }
                Ok(())
            }
        }
    }
}

/// A snapshot for display. Cheap to build (a few small vectors): call it when redrawing.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// Time of the latest sample, s.
    pub t_s: f64,
    pub phase: Phase,
    /// In [`Phase::Poses`] / [`Phase::Done`].
    pub step: Step,
    /// Countdown: warm-up left, initial period left (`None` while moving), hold left.
    pub seconds_left: Option<f64>,
    /// `t_init_s`, for messages.
    pub t_init_s: f64,
    /// Poses captured.
    pub poses: usize,
    pub target: usize,
    /// Poses for done (target plus margin).
    pub done_poses: usize,
    /// Still right now (`None` until the detector window is full).
    pub still_now: Option<bool>,
    /// Times the initial countdown restarted.
    pub initial_restarts: u32,
    /// Rotation since the last pose, from the gyroscope (when its scale is known).
    pub rotation_now_deg: Option<f64>,
    /// The last captured pose.
    pub last_pose: Option<Pose>,
    /// `None` until the gravity directions are known.
    pub coverage: Option<Coverage>,
    /// Warnings so far.
    pub warnings_total: usize,
    /// Sample rate the detector uses, Hz (`None` while measuring).
    pub rate_hz: Option<f64>,
    pub done: bool,
    pub should_stop: bool,
}

impl Status {
    /// The short form, as for systemd's `STATUS=`: "initial still period: 31 s left",
    /// "pose 17/40: hold 2.1 s", "done: 42 poses".
    pub fn summary(&self) -> String {
        self.to_string()
    }

    /// The pose being worked on (1-based).
    pub fn current_pose(&self) -> usize {
        self.poses + 1
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.phase {
            Phase::Warmup => write!(
                f,
                "warm-up: {:.0} s left",
                self.seconds_left.unwrap_or(0.0).ceil()
            ),
            Phase::InitialStill => match self.seconds_left {
                Some(s) => write!(f, "initial still period: {:.0} s left", s.ceil()),
                None if self.initial_restarts > 0 => write!(
                    f,
                    "initial still period: moving, hold still for {:.0} s",
                    self.t_init_s
                ),
                // The same words as `Event::InitialStarted`, which is logged at the same moment.
                None => write!(
                    f,
                    "initial still period: hold the IMU still for {:.0} s",
                    self.t_init_s
                ),
            },
            Phase::Poses => match (self.step, self.seconds_left) {
                (Step::Hold, Some(s)) => write!(
                    f,
                    "pose {}/{}: hold {:.1} s",
                    self.current_pose(),
                    self.target,
                    s.max(0.0)
                ),
                _ => write!(
                    f,
                    "pose {}/{}: rotate to a new orientation",
                    self.current_pose(),
                    self.target
                ),
            },
            Phase::Done => write!(f, "done: {} poses", self.poses),
        }
    }
}
