//! The simulated sessions the binary's `simulate` and `demo` commands offer: an MPU-9250-like
//! unit (with its magnetometer) whose noise and errors are scaled or replaced by a few knobs
//! ([`SimChoice`]), run through [`simulated_session`].

use super::{
    simulate_with_unit, unit_of_seed, SensorSpec, SessionConfig, SessionKind, SimError, SimOutput,
};

/// What to simulate: the session kind and the knobs of `simulate`.
#[derive(Debug, Clone)]
pub struct SimChoice {
    pub session: SessionKind,
    pub rate: f64,
    pub seed: u64,
    pub poses: usize,
    pub noise_scale: f64,
    pub error_scale: f64,
    /// Seed of the unit; `None`: `seed`.
    pub unit_seed: Option<u64>,
    /// Length of a still recording \[s\].
    pub duration_s: f64,
    /// Allan white-noise coefficients (acc, gyr) replacing the part's, SI per sqrt(Hz).
    pub noise_density: [Option<f64>; 2],
    /// Bias random walks (acc, gyr) replacing the part's, SI per sqrt(s).
    pub random_walk: [Option<f64>; 2],
    /// Calibration holds with nearby iron for the magnetometer
    /// ([`SessionConfig::mag_disturbed_holds`]).
    pub mag_disturbed_holds: usize,
}

impl SimChoice {
    /// A calibration session of 40 poses with the part's own noise and errors (the demo's).
    pub fn calibration(rate: f64, seed: u64) -> Self {
        Self {
            session: SessionKind::Calibration,
            rate,
            seed,
            poses: 40,
            noise_scale: 1.0,
            error_scale: 1.0,
            unit_seed: None,
            duration_s: 3600.0,
            noise_density: [None; 2],
            random_walk: [None; 2],
            mag_disturbed_holds: 0,
        }
    }
}

/// The simulated session `simulate` and `demo` use: an MPU-9250-like unit.
pub fn simulated_session(c: &SimChoice) -> Result<SimOutput, SimError> {
    let mut spec = SensorSpec::mpu9250_like();
    for (i, t) in [&mut spec.acc, &mut spec.gyr].into_iter().enumerate() {
        t.noise_density *= c.noise_scale;
        t.bias_random_walk *= c.noise_scale;
        // The simulator's density is the one-sided datasheet figure D, whose Allan white-noise
        // coefficient is D / sqrt(2) (see sim::sensor): the option gives the Allan figure.
        if let Some(n) = c.noise_density[i] {
            t.noise_density = n * std::f64::consts::SQRT_2;
        }
        if let Some(k) = c.random_walk[i] {
            t.bias_random_walk = k;
        }
        t.max_gain_error *= c.error_scale;
        t.max_axis_tilt_rad *= c.error_scale;
        t.max_bias_counts *= c.error_scale;
    }
    spec.gyr_max_misalignment_rad *= c.error_scale;
    // The magnetometer's noise and errors follow the same knobs (its noise has no Allan
    // figure to replace).
    if let Some(m) = &mut spec.mag {
        m.noise_ut *= c.noise_scale;
        m.hard_iron_min_ut *= c.error_scale;
        m.hard_iron_max_ut *= c.error_scale;
        m.max_soft_iron_diag *= c.error_scale;
        m.max_soft_iron_off_diag *= c.error_scale;
        m.max_misalignment_rad *= c.error_scale;
    }
    let mut cfg = match c.session {
        SessionKind::Calibration => {
            let mut cfg = SessionConfig::calibration(c.rate, c.seed);
            cfg.n_poses = c.poses;
            cfg
        }
        SessionKind::ClosedLoopTest => SessionConfig::closed_loop_test(c.rate, c.seed),
        SessionKind::Still => SessionConfig {
            t_init_s: c.duration_s,
            ..SessionConfig::calibration(c.rate, c.seed)
        },
    };
    cfg.mag_disturbed_holds = c.mag_disturbed_holds;
    spec.validate()?;
    let unit = unit_of_seed(&spec, c.unit_seed.unwrap_or(c.seed));
    simulate_with_unit(&cfg, &spec, &unit, c.session)
}
