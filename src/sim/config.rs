//! The settings of a simulated session ([`SessionConfig`], [`Turn`], [`SessionKind`]), their
//! validation, and [`SimError`], why a simulation could not be set up.
//!
//! Both the trajectory (poses, moves, turns) and the sampling read these settings, so they live
//! here rather than with either: `trajectory` and `session` depend on this file, never on each
//! other's settings.
//!
//! Invariant: every field is checked before use ([`SessionConfig::validate`]); an invalid one is
//! a [`SimError::InvalidSetting`] naming it, never a panic.

use nalgebra::Vector3;

/// Why a simulation could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A setting is out of its range or not finite.
    #[error("invalid simulation setting `{name}` = {value}: expected {expected}")]
    InvalidSetting {
        name: String,
        value: f64,
        expected: &'static str,
    },
    /// The session would be too long to hold in memory.
    #[error("the simulated session would have {samples:.0} samples; the limit is {limit}")]
    TooManySamples { samples: f64, limit: usize },
    /// A unit's response matrix cannot be inverted (only possible with a hand-made unit).
    #[error("the simulated {triad}'s sensitive axes are degenerate: its response is singular")]
    DegenerateSensor { triad: &'static str },
}

/// `Ok` when `ok` holds and `value` is finite, else an [`SimError::InvalidSetting`] for `name`.
pub(super) fn check(
    name: &str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), SimError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(SimError::InvalidSetting {
            name: name.to_string(),
            value,
            expected,
        })
    }
}

/// The largest accepted `jitter_s`, in sample periods: the sampling's truncation of the jitter
/// (`JITTER_CLAMP_PERIODS` in `session`, 0.45 periods) is then beyond three standard deviations
/// and barely changes the distribution.
const MAX_JITTER_PERIODS: f64 = 0.15;

/// One full turn of the closed-loop test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turn {
    /// Rotation axis, body frame (normalised internally; must be non-zero).
    pub axis: Vector3<f64>,
    /// Signed number of revolutions; whole numbers return to the start orientation.
    pub revolutions: f64,
    /// Duration including both rate ramps, seconds (at least `2 * turn_ramp_s`).
    pub duration_s: f64,
}

/// Which motion to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SessionKind {
    /// Multi-position calibration session (method doc, section 2).
    Calibration,
    /// Closed-loop test: still, full turns about several axes, still, back at the start.
    ClosedLoopTest,
    /// A level IMU lying still for `t_init_s` (noise and drift analysis).
    Still,
}

/// Everything about a simulated session except the sensor. Build it with
/// [`SessionConfig::calibration`] or [`SessionConfig::closed_loop_test`] and adjust fields.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionConfig {
    /// Output sample rate, Hz, in [50, 5000] (100..2000 is the tested range).
    pub rate_hz: f64,
    /// RK4 steps per output period for the orientation, in [10, 1000].
    pub substeps: usize,
    /// Initial still, seconds (the calibrator's `t_init`).
    pub t_init_s: f64,
    /// Number of calibration poses.
    pub n_poses: usize,
    /// Hold at each pose, seconds.
    pub t_hold_s: f64,
    /// Smallest pose rotation angle, degrees, `0 < min_angle_deg <= max_angle_deg`.
    pub min_angle_deg: f64,
    /// Largest pose rotation angle, degrees, at most 180 (any size up to it calibrates as well:
    /// `calib::quality`'s module docs).
    pub max_angle_deg: f64,
    /// Duration of a move by `min_angle_deg`, seconds (durations are linear in the angle).
    pub min_move_s: f64,
    /// Duration of a move by `max_angle_deg`, seconds.
    pub max_move_s: f64,
    /// Peak wobble about an axis perpendicular to each pose rotation, degrees (drawn in
    /// [0.5, 1] times this, random sign).
    pub wobble_deg: f64,
    /// Hand translation per move, metres (drawn in [0.5, 1] times this, random direction).
    pub translation_m: f64,
    /// Tremor amplitude per body axis during pose holds, degrees (0: none).
    pub tremor_deg: f64,
    /// Closed-loop turns, in order.
    pub turns: Vec<Turn>,
    /// Rate ramp at each end of a turn, seconds (> 0).
    pub turn_ramp_s: f64,
    /// Still pause between turns, seconds.
    pub turn_pause_s: f64,
    /// Final still after the last motion, seconds.
    pub t_end_s: f64,
    /// Standard deviation of the Gaussian timestamp jitter, seconds, at most 0.15 periods.
    pub jitter_s: f64,
    /// Probability that any one sample is dropped, in [0, 1).
    pub drop_prob: f64,
    /// Number of bursts of consecutive dropped samples.
    pub drop_bursts: usize,
    /// Longest burst, samples (each burst's length is uniform in 1..=this).
    pub drop_burst_max_samples: usize,
    /// Local gravity, m/s^2 (default imu_tk2's `g_mag`).
    pub g_mag: f64,
    /// Number of calibration holds with nearby iron (a steel table under that pose) that adds
    /// 15 % to 40 % of the Earth's field to what the magnetometer sees, drawn from the seed
    /// among the trajectory's holds (at most that many; ignored without a magnetometer).
    pub mag_disturbed_holds: usize,
    /// The one seed of all randomness.
    pub seed: u64,
}

impl SessionConfig {
    /// The calibration session of the method doc: 50 s still, 40 poses of 60..85 degrees,
    /// 1-2 s moves with 3 degrees of wobble and 3 cm of translation, 3 s holds, no tremor,
    /// no jitter, no drops, no disturbed holds.
    pub fn calibration(rate_hz: f64, seed: u64) -> Self {
        Self {
            rate_hz,
            substeps: 20,
            t_init_s: 50.0,
            n_poses: 40,
            t_hold_s: 3.0,
            min_angle_deg: 60.0,
            max_angle_deg: 85.0,
            min_move_s: 1.0,
            max_move_s: 2.0,
            wobble_deg: 3.0,
            translation_m: 0.03,
            tremor_deg: 0.0,
            turns: default_turns(),
            turn_ramp_s: 2.0,
            turn_pause_s: 2.0,
            t_end_s: 0.0,
            jitter_s: 0.0,
            drop_prob: 0.0,
            drop_bursts: 0,
            drop_burst_max_samples: 1,
            g_mag: 9.805622,
            mag_disturbed_holds: 0,
            seed,
        }
    }

    /// The closed-loop test recording: 20 s still, then 2 turns about x, -1 about y, 2 about z
    /// and 1 about the (1, 1, 1) diagonal (6 revolutions in 60 s of turning, 2 s ramps, 2 s
    /// pauses), then 10 s still.
    pub fn closed_loop_test(rate_hz: f64, seed: u64) -> Self {
        Self {
            t_init_s: 20.0,
            t_end_s: 10.0,
            ..Self::calibration(rate_hz, seed)
        }
    }

    /// Check every field for the given kind; errors name the field.
    pub fn validate(&self, kind: SessionKind) -> Result<(), SimError> {
        let c = check;
        c(
            "rate_hz",
            self.rate_hz,
            (50.0..=5000.0).contains(&self.rate_hz),
            "a rate in [50, 5000] Hz",
        )?;
        c(
            "substeps",
            self.substeps as f64,
            (10..=1000).contains(&self.substeps),
            "10 to 1000 steps per sample",
        )?;
        for (name, v) in [
            ("t_init_s", self.t_init_s),
            ("t_hold_s", self.t_hold_s),
            ("t_end_s", self.t_end_s),
            ("turn_pause_s", self.turn_pause_s),
        ] {
            c(name, v, (0.0..=1e6).contains(&v), "0 to 1e6 seconds")?;
        }
        c(
            "g_mag",
            self.g_mag,
            self.g_mag > 0.0 && self.g_mag <= 100.0,
            "a gravity in (0, 100] m/s^2",
        )?;
        let period = 1.0 / self.rate_hz;
        c(
            "jitter_s",
            self.jitter_s,
            self.jitter_s >= 0.0 && self.jitter_s <= MAX_JITTER_PERIODS * period,
            "0 to 0.15 sample periods",
        )?;
        c(
            "drop_prob",
            self.drop_prob,
            (0.0..1.0).contains(&self.drop_prob),
            "a probability in [0, 1)",
        )?;
        c(
            "drop_bursts",
            self.drop_bursts as f64,
            self.drop_bursts <= 100_000,
            "at most 100000 bursts",
        )?;
        c(
            "mag_disturbed_holds",
            self.mag_disturbed_holds as f64,
            self.mag_disturbed_holds <= 100_000,
            "at most 100000 holds",
        )?;
        c(
            "drop_burst_max_samples",
            self.drop_burst_max_samples as f64,
            self.drop_bursts == 0 || self.drop_burst_max_samples >= 1,
            "at least 1 sample when bursts are requested",
        )?;
        match kind {
            SessionKind::Calibration => self.validate_calibration()?,
            SessionKind::ClosedLoopTest => self.validate_turns()?,
            SessionKind::Still => {}
        }
        Ok(())
    }

    fn validate_calibration(&self) -> Result<(), SimError> {
        let c = check;
        c(
            "n_poses",
            self.n_poses as f64,
            self.n_poses <= 100_000,
            "at most 100000 poses",
        )?;
        c(
            "min_angle_deg",
            self.min_angle_deg,
            self.min_angle_deg > 0.0 && self.min_angle_deg <= self.max_angle_deg,
            "an angle in (0, max_angle_deg]",
        )?;
        c(
            "max_angle_deg",
            self.max_angle_deg,
            self.max_angle_deg <= 180.0,
            "an angle of at most 180 degrees",
        )?;
        c(
            "min_move_s",
            self.min_move_s,
            self.min_move_s > 0.0 && self.min_move_s <= self.max_move_s,
            "a duration in (0, max_move_s]",
        )?;
        c(
            "max_move_s",
            self.max_move_s,
            self.max_move_s <= 600.0,
            "at most 600 s",
        )?;
        c(
            "wobble_deg",
            self.wobble_deg,
            (0.0..=30.0).contains(&self.wobble_deg),
            "0 to 30 degrees",
        )?;
        c(
            "translation_m",
            self.translation_m,
            (0.0..=2.0).contains(&self.translation_m),
            "0 to 2 m",
        )?;
        c(
            "tremor_deg",
            self.tremor_deg,
            (0.0..=5.0).contains(&self.tremor_deg),
            "0 to 5 degrees",
        )
    }

    fn validate_turns(&self) -> Result<(), SimError> {
        check(
            "turn_ramp_s",
            self.turn_ramp_s,
            self.turn_ramp_s > 0.0 && self.turn_ramp_s <= 1e4,
            "a ramp in (0, 1e4] s",
        )?;
        for (i, t) in self.turns.iter().enumerate() {
            let n = |f: &str| format!("turns[{i}].{f}");
            let norm = t.axis.norm();
            check(&n("axis"), norm, norm > 1e-9, "a non-zero finite axis")?;
            check(
                &n("revolutions"),
                t.revolutions,
                t.revolutions.abs() <= 1000.0,
                "at most 1000 revolutions",
            )?;
            check(
                &n("duration_s"),
                t.duration_s,
                t.duration_s >= 2.0 * self.turn_ramp_s && t.duration_s <= 1e6,
                "at least 2 * turn_ramp_s seconds",
            )?;
        }
        Ok(())
    }
}

fn default_turns() -> Vec<Turn> {
    let turn = |axis: Vector3<f64>, revolutions: f64, duration_s: f64| Turn {
        axis,
        revolutions,
        duration_s,
    };
    vec![
        turn(Vector3::x(), 2.0, 18.0),
        turn(Vector3::y(), -1.0, 12.0),
        turn(Vector3::z(), 2.0, 18.0),
        turn(Vector3::new(1.0, 1.0, 1.0), 1.0, 12.0),
    ]
}
