//! What the pose tracker is told: [`SessionConfig`], with the defaults of the method doc and of
//! the calibrator.
//!
//! The detector settings come from the calibrator's own options ([`CalibOptions`]: `t_init`,
//! the detector window and minimum interval, the initial guesses), so that the tracker counts a
//! pose exactly when the calibration will find a static interval there.

use crate::calib::options::CalibOptions;

/// What the tracker is told. Defaults follow the method doc and the calibrator's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionConfig {
    /// Initial still period, s (the calibrator's `init_interval_duration`).
    pub t_init_s: f64,
    /// Hold per pose, s.
    pub t_wait_s: f64,
    /// Poses to collect.
    pub target_poses: usize,
    /// Extra poses beyond the target before the session is done. 0 by default: `target_poses`
    /// is the session's maximum, and the accuracy targets of the live calibration
    /// (`recorder::target`) end it earlier.
    pub extra_poses: usize,
    /// Wait before the initial period, s (e.g. sensor warm-up).
    pub warmup_s: f64,
    /// Accelerometer scale guess, m/s^2 per count.
    pub acc_scale: Option<f64>,
    /// Accelerometer offset guess, counts, every axis (the calibrator's `init_acc_bias`; 0 for
    /// signed counts, 32768 for unsigned 16-bit).
    pub acc_offset_counts: Option<f64>,
    /// Gyroscope scale guess, rad/s per count.
    pub gyr_scale: Option<f64>,
    /// Ask to stop once done.
    pub auto_stop: bool,
    /// Local gravity, m/s^2 (for the ellipsoid fit and the noise figure).
    pub g_mag: f64,
    /// The calibrator's detector window, samples (`None`: derived from the rate).
    pub win_n_samples: Option<usize>,
    /// The calibrator's minimum static interval, samples (`None`: derived from the rate).
    pub interval_n_samples: Option<usize>,
}

impl Default for SessionConfig {
    fn default() -> Self {
        Self {
            t_init_s: 50.0,
            t_wait_s: 3.0,
            target_poses: 40,
            extra_poses: 0,
            warmup_s: 0.0,
            acc_scale: None,
            acc_offset_counts: None,
            gyr_scale: None,
            auto_stop: false,
            g_mag: 9.805622,
            win_n_samples: None,
            interval_n_samples: None,
        }
    }
}

impl SessionConfig {
    /// The settings the calibration will use: `t_init`, the detector counts, the initial
    /// guesses (`nominal_1g_norm` gives the accelerometer scale, `init_acc_bias` the offset).
    pub fn from_calib_options(opts: &CalibOptions) -> Self {
        Self {
            t_init_s: opts.init_interval_duration_s,
            acc_scale: opts.nominal_1g_norm.map(|n| opts.g_mag / n),
            acc_offset_counts: opts.init_acc_bias,
            gyr_scale: opts.init_gyr_scale,
            g_mag: opts.g_mag,
            win_n_samples: opts.win_n_samples,
            interval_n_samples: opts.interval_n_samples,
            ..Self::default()
        }
    }

    /// The calibrator's options that the detector depends on.
    pub(super) fn detector_options(&self) -> CalibOptions {
        CalibOptions {
            init_interval_duration_s: self.t_init_s,
            win_n_samples: self.win_n_samples,
            interval_n_samples: self.interval_n_samples,
            ..CalibOptions::default()
        }
    }

    /// Poses needed for done.
    pub fn done_poses(&self) -> usize {
        self.target_poses + self.extra_poses
    }
}
