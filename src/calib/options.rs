//! Calibration options (imu_tk2's `test_imu_calib` options, with the same defaults and meaning)
//! and the settings derived from them and from the data.
//!
//! Options that imu_tk2 gives as sample counts (`interval_n_samples`, the detector window) are
//! `None` unless the user sets them; then they follow from the measured sample rate
//! ([`Derived`] records which rule applied). Initial guesses left unset are derived from the data.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// imu_tk2's default initial gyroscope scale, rad/s per count (a 250 deg/s, 16-bit part).
pub const IMUTK2_INIT_GYR_SCALE: f64 = 250.0 * std::f64::consts::PI / (2.0 * 180.0 * 16384.0);

/// Everything the calibration can be told.
#[derive(Debug, Clone)]
pub struct CalibOptions {
    /// Local gravity magnitude, m/s^2.
    pub g_mag: f64,
    /// Duration of the initial still interval (`t_init`), s.
    pub init_interval_duration_s: f64,
    /// Fixed gyroscope sample period, s; `None` (imu_tk2: -1) uses the timestamps.
    pub gyr_dt_s: Option<f64>,
    /// Raw accelerometer norm of 1 g (datasheet); `None`: derived from the data.
    pub nominal_1g_norm: Option<f64>,
    /// Hard minimum of usable static intervals.
    pub min_num_intervals: usize,
    /// Minimum samples per static interval; `None`: 1 s of samples, all samples of an interval used.
    pub interval_n_samples: Option<usize>,
    /// Detector window, samples (odd, >= 11); `None`: 1 s of samples (101 at 100 Hz, IMU-TK's).
    pub win_n_samples: Option<usize>,
    /// Solver iteration limit.
    pub max_iter: usize,
    /// One mean residual per static interval in the accelerometer stage.
    pub acc_use_means: bool,
    /// Gyroscope bias from all static intervals instead of the initial one.
    pub opt_gyr_b: bool,
    /// Estimate the acceleration-sensitive gyroscope bias `G` (implies `opt_gyr_b`).
    pub use_gyr_g: bool,
    /// Initial accelerometer bias, raw counts, every axis; `None`: derived from the data.
    pub init_acc_bias: Option<f64>,
    /// Initial gyroscope scale, rad/s per count; `None`: derived from the data.
    pub init_gyr_scale: Option<f64>,
    /// imu_tk2's bound on the accelerometer biases (off by default; see the method doc, section 4).
    pub acc_bias_bound: bool,
    /// IMU-TK's gyroscope stage (end of one accelerometer-static interval to the start of the
    /// next, gravity from the whole interval, the constant bias of the initial interval), kept
    /// only to compare against the refined spans and the bias followed over the holds.
    pub legacy_spans: bool,
    /// Cancels the solvers between iterations (a second Ctrl-C, a stop timeout).
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Default for CalibOptions {
    fn default() -> Self {
        Self {
            g_mag: 9.805622,
            init_interval_duration_s: 50.0,
            gyr_dt_s: None,
            nominal_1g_norm: None,
            min_num_intervals: 9,
            interval_n_samples: None,
            win_n_samples: None,
            max_iter: 100,
            acc_use_means: false,
            opt_gyr_b: false,
            use_gyr_g: false,
            init_acc_bias: None,
            init_gyr_scale: None,
            acc_bias_bound: false,
            legacy_spans: false,
            cancel: None,
        }
    }
}

/// Pose count below which a result carries a warning (the report's recommendation).
pub const RECOMMENDED_INTERVALS: usize = 36;

/// Settings that follow from the options and the measured sample rate.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Derived {
    pub rate_hz: f64,
    pub median_period_s: f64,
    pub win_n_samples: usize,
    pub interval_n_samples: usize,
    /// When true, every sample of a usable interval is used (time-derived default); when false,
    /// the first `interval_n_samples` (imu_tk2's meaning of a user-set count).
    pub use_whole_intervals: bool,
    pub gyro_core_win_n_samples: usize,
    /// Samples per block mean of the accelerometer residuals (time-derived default mode).
    pub acc_block_n_samples: usize,
    /// Human-readable rules that applied, for the report.
    pub rules: Vec<String>,
}

impl CalibOptions {
    /// Validate the options on their own (the data is checked later).
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a positive number, got {v}"))
            }
        };
        pos("g_mag", self.g_mag)?;
        pos("init_interval_duration", self.init_interval_duration_s)?;
        if let Some(dt) = self.gyr_dt_s {
            pos("gyr_dt", dt)?;
        }
        if let Some(v) = self.nominal_1g_norm {
            pos("nominal_1g_norm", v)?;
        }
        if let Some(v) = self.init_gyr_scale {
            pos("init_gyr_scale", v)?;
        }
        if let Some(v) = self.init_acc_bias {
            if !v.is_finite() {
                return Err(format!("init_acc_bias must be finite, got {v}"));
            }
        }
        if self.min_num_intervals < 2 {
            return Err(format!(
                "min_num_intervals must be at least 2 (the gyroscope needs pose pairs), got {}",
                self.min_num_intervals
            ));
        }
        if let Some(n) = self.interval_n_samples {
            if n < 2 {
                return Err(format!("interval_n_samples must be at least 2, got {n}"));
            }
        }
        if let Some(w) = self.win_n_samples {
            if w < 11 || w % 2 == 0 {
                return Err(format!(
                    "win_n_samples must be odd and at least 11, got {w}"
                ));
            }
        }
        if self.max_iter == 0 {
            return Err("max_iter must be at least 1".into());
        }
        Ok(())
    }

    /// Sample-count settings from the options and the measured period.
    pub fn derive(&self, median_period_s: f64) -> Derived {
        let rate_hz = 1.0 / median_period_s;
        let mut rules = Vec::new();
        let win_n_samples = match self.win_n_samples {
            Some(w) => w,
            None => {
                let w = odd_at_least((1.0 * rate_hz).round() as usize, 11);
                rules.push(format!(
                    "detector window: 1 s at {rate_hz:.1} Hz = {w} samples"
                ));
                w
            }
        };
        let (interval_n_samples, use_whole_intervals) = match self.interval_n_samples {
            Some(n) => (n, false),
            None => {
                let n = ((1.0 * rate_hz).round() as usize).max(10);
                rules.push(format!(
                    "minimum static interval: 1 s at {rate_hz:.1} Hz = {n} samples; all samples of each interval used"
                ));
                (n, true)
            }
        };
        let gyro_core_win_n_samples = odd_at_least((0.1 * rate_hz).round() as usize, 5);
        let acc_block_n_samples = ((0.1 * rate_hz).round() as usize).max(1);
        if use_whole_intervals && !self.acc_use_means {
            rules.push(format!(
                "accelerometer residuals: means of {acc_block_n_samples}-sample (0.1 s) blocks"
            ));
        }
        Derived {
            rate_hz,
            median_period_s,
            win_n_samples,
            interval_n_samples,
            use_whole_intervals,
            gyro_core_win_n_samples,
            acc_block_n_samples,
            rules,
        }
    }
}

fn odd_at_least(n: usize, min: usize) -> usize {
    let n = n.max(min);
    if n.is_multiple_of(2) {
        n + 1
    } else {
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_is_imu_tk_default_at_100_hz_and_follows_rate() {
        let o = CalibOptions::default();
        assert_eq!(o.derive(0.01).win_n_samples, 101);
        assert_eq!(o.derive(0.001).win_n_samples, 1001);
        assert_eq!(o.derive(0.005).interval_n_samples, 200);
        assert!(o.derive(0.005).use_whole_intervals);
    }

    #[test]
    fn user_counts_keep_imu_tk2_meaning() {
        let o = CalibOptions {
            interval_n_samples: Some(300),
            ..Default::default()
        };
        let d = o.derive(0.001);
        assert_eq!(d.interval_n_samples, 300);
        assert!(!d.use_whole_intervals);
    }

    #[test]
    fn validation_names_the_option() {
        let o = CalibOptions {
            g_mag: -1.0,
            ..Default::default()
        };
        assert!(o.validate().unwrap_err().contains("g_mag"));
        let o = CalibOptions {
            win_n_samples: Some(20),
            ..Default::default()
        };
        assert!(o.validate().unwrap_err().contains("win_n_samples"));
    }
}
