//! Sampling a trajectory through a sensor into a [`Recording`] with known truth.
//!
//! Samples are taken at the instants `k / rate_hz` of the trajectory clock (instantaneous
//! sampling of the finely integrated truth, no anti-alias filter). Timestamp jitter is added to
//! the *reported* times only; dropped samples are removed after the sensor has been read, so the
//! sensor's noise and drift do not depend on which samples were lost. Reported times are shifted
//! so that the first written sample is at exactly `t = 0` (method doc, section 10).
//!
//! Randomness: one `u64` seed; each concern draws from its own ChaCha8 stream of that seed
//! (trajectory, unit errors, sensor noise, jitter, drops, and the magnetometer's unit, noise,
//! disturbances and jitter), so changing e.g. `drop_prob` leaves the trajectory, the unit and
//! the noise realisation unchanged, and a part with a magnetometer gives exactly the acc/gyr
//! output of the same part without one (tested).
//!
//! A part with a magnetometer also gets [`SimOutput::mag`]: the magnetometer samples the same
//! trajectory at its own rate (`magnetometer`), on the recording's time origin.

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::config::SimError;
use super::magnetometer::{
    draw_disturbances, sample_magnetometer, MagClock, MagSpec, MagStreams, MagUnit, SimMag,
};
// Re-exported so that `sim::session::SessionConfig` and friends keep naming the settings, which
// live in `config` (the trajectory needs them too, and must not depend on the sampling here).
pub use super::config::{SessionConfig, SessionKind, Turn};
use super::sensor::{Sensor, SensorSpec, SensorUnit};
use super::trajectory::{Segment, Trajectory};
use crate::calib::model::Calibration;
use crate::sample::{Recording, Sample};

/// Largest number of samples one session may produce (about 5.5 hours at 1 kHz; roughly
/// 150 bytes per sample of output with the truth vectors).
pub const MAX_SAMPLES: usize = 20_000_000;

/// Reported timestamps are the true instants plus jitter truncated to this many sample periods,
/// so consecutive reported times stay at least 0.1 period apart (strictly increasing).
const JITTER_CLAMP_PERIODS: f64 = 0.45;

/// A simulated session and its truth. All per-sample vectors have `recording.len()` entries and
/// describe the written samples only.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOutput {
    /// Raw counts, reported (jittered) times from 0.
    pub recording: Recording,
    /// The exact calibration of the simulated unit (turn-on biases).
    pub truth: Calibration,
    /// The unit's physical parameters (sensitive axes, gains, biases).
    pub unit: SensorUnit,
    /// The motion, on the trajectory clock (recording time + `time_offset_s`).
    pub trajectory: Trajectory,
    /// Jitter-free sample instants, on the recording's time origin.
    pub true_t_s: Vec<f64>,
    /// Integrated orientation at each sample, body to world.
    pub true_orientation: Vec<UnitQuaternion<f64>>,
    /// True body angular velocity at each sample, rad/s.
    pub true_angular_velocity_rads: Vec<Vector3<f64>>,
    /// True body specific force at each sample, m/s^2.
    pub true_specific_force_mps2: Vec<Vector3<f64>>,
    /// Still / hold / moving spans on the recording's time origin.
    pub segments: Vec<Segment>,
    /// Trajectory time of the first written sample (non-zero only when it was dropped).
    pub time_offset_s: f64,
    /// Written samples in which some axis hit the full-scale range.
    pub clipped_samples: usize,
    /// Samples lost to `drop_prob` and the bursts.
    pub dropped_samples: usize,
    /// Accelerometer bias drift at the end of the session, counts (the truth holds the
    /// turn-on bias; this is how far the random walk took it).
    pub final_acc_drift_counts: Vector3<f64>,
    /// Gyroscope bias drift at the end of the session, counts.
    pub final_gyr_drift_counts: Vector3<f64>,
    /// The magnetometer's samples and truth, when the spec has a magnetometer.
    pub mag: Option<SimMag>,
}

// Stream numbers of the one seed; fixed forever so that outputs stay reproducible.
const STREAM_TRAJECTORY: u64 = 1;
const STREAM_UNIT: u64 = 2;
const STREAM_NOISE: u64 = 3;
const STREAM_JITTER: u64 = 4;
const STREAM_DROPS: u64 = 5;
const STREAM_MAG_UNIT: u64 = 6;
const STREAM_MAG_NOISE: u64 = 7;
const STREAM_MAG_DISTURBANCES: u64 = 8;
const STREAM_MAG_JITTER: u64 = 9;

fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Simulate a session: draw the unit from `spec` and the seed, then
/// [`simulate_with_unit`].
pub fn simulate(
    cfg: &SessionConfig,
    spec: &SensorSpec,
    kind: SessionKind,
) -> Result<SimOutput, SimError> {
    spec.validate()?;
    let unit = unit_of_seed(spec, cfg.seed);
    simulate_with_unit(cfg, spec, &unit, kind)
}

/// The unit [`simulate`] draws for a session seeded `seed`: sessions simulated with the same
/// unit (a calibration and its test recordings) come from one physical IMU. The magnetometer's
/// errors come from a stream of their own, so the triads are those of the part without it.
pub fn unit_of_seed(spec: &SensorSpec, seed: u64) -> SensorUnit {
    let triads = SensorSpec { mag: None, ..*spec };
    SensorUnit {
        mag: spec
            .mag
            .map(|m| m.draw_unit(&mut stream(seed, STREAM_MAG_UNIT))),
        ..triads.draw_unit(&mut stream(seed, STREAM_UNIT))
    }
}

/// Simulate a session with a given unit; `spec` supplies noise, drift, quantisation and range.
/// A unit without a magnetometer simulated with a spec that has one gets its magnetometer's
/// errors drawn as [`unit_of_seed`] would for `cfg.seed`.
pub fn simulate_with_unit(
    cfg: &SessionConfig,
    spec: &SensorSpec,
    unit: &SensorUnit,
    kind: SessionKind,
) -> Result<SimOutput, SimError> {
    cfg.validate(kind)?;
    let trajectory = match kind {
        SessionKind::Calibration => {
            Trajectory::calibration(cfg, &mut stream(cfg.seed, STREAM_TRAJECTORY))
        }
        SessionKind::ClosedLoopTest => Trajectory::closed_loop(cfg),
        SessionKind::Still => Trajectory::still(cfg.t_init_s, cfg.g_mag),
    };
    sample_trajectory(cfg, spec, unit, trajectory)
}

/// Simulate a given trajectory (e.g. [`Trajectory::from_moves`], a session built pose by pose)
/// with a given unit; of `cfg` the sampling settings are read (rate, substeps, jitter, drops,
/// seed), and they are validated as for [`SessionKind::Still`].
///
/// A session that grows pose by pose is simulated by simulating the longer trajectory again:
/// the noise, drift and jitter are drawn instant by instant from streams of the one seed, so
/// the recording of a trajectory that extends another one starts with exactly the other's
/// samples (without dropped samples; bursts are placed over the whole length). Tested.
pub fn simulate_trajectory(
    cfg: &SessionConfig,
    spec: &SensorSpec,
    unit: &SensorUnit,
    trajectory: Trajectory,
) -> Result<SimOutput, SimError> {
    cfg.validate(SessionKind::Still)?;
    sample_trajectory(cfg, spec, unit, trajectory)
}

/// The sampling of [`simulate_with_unit`] and [`simulate_trajectory`]; `cfg` is validated.
fn sample_trajectory(
    cfg: &SessionConfig,
    spec: &SensorSpec,
    unit: &SensorUnit,
    trajectory: Trajectory,
) -> Result<SimOutput, SimError> {
    spec.validate()?;
    let truth = unit.truth()?;
    let samples = trajectory.duration_s() * cfg.rate_hz;
    if samples >= MAX_SAMPLES as f64 {
        return Err(SimError::TooManySamples {
            samples,
            limit: MAX_SAMPLES,
        });
    }
    let n = trajectory.sample_count(cfg.rate_hz);
    let dropped = drop_mask(cfg, n);
    let dropped_samples = dropped.iter().filter(|d| **d).count();
    let kept = n - dropped_samples;

    let mut sensor = Sensor::new(spec, unit, cfg.rate_hz);
    let mut noise_rng = stream(cfg.seed, STREAM_NOISE);
    let mut jitter_rng = stream(cfg.seed, STREAM_JITTER);
    let period = 1.0 / cfg.rate_hz;
    let clamp = JITTER_CLAMP_PERIODS * period;

    let mut out = Recording::with_capacity(kept);
    let mut true_t_s = Vec::with_capacity(kept);
    let mut true_orientation = Vec::with_capacity(kept);
    let mut true_w = Vec::with_capacity(kept);
    let mut true_f = Vec::with_capacity(kept);
    let mut clipped_samples = 0;
    // (trajectory time, reported time) of the first written sample.
    let mut origin: Option<(f64, f64)> = None;

    for (s, is_dropped) in trajectory
        .sample_truth(cfg.rate_hz, cfg.substeps)
        .zip(&dropped)
    {
        // Every instant is read and jittered, written or not, so that the random streams stay
        // aligned with the instants.
        let reading = sensor.read(
            &s.specific_force_mps2,
            &s.angular_velocity_rads,
            &mut noise_rng,
        );
        let jitter =
            (cfg.jitter_s * jitter_rng.sample::<f64, _>(StandardNormal)).clamp(-clamp, clamp);
        if *is_dropped {
            continue;
        }
        let reported = s.t_s + jitter;
        let (t0_true, t0_reported) = *origin.get_or_insert((s.t_s, reported));
        out.push(Sample {
            t_s: reported - t0_reported,
            acc_raw: reading.acc_raw,
            gyr_raw: reading.gyr_raw,
        });
        true_t_s.push(s.t_s - t0_true);
        true_orientation.push(s.orientation);
        true_w.push(s.angular_velocity_rads);
        true_f.push(s.specific_force_mps2);
        clipped_samples += usize::from(reading.clipped);
    }

    let time_offset_s = origin.map_or(0.0, |(t, _)| t);
    let segments = trajectory
        .segments()
        .into_iter()
        .map(|seg| Segment {
            start_s: seg.start_s - time_offset_s,
            end_s: seg.end_s - time_offset_s,
            ..seg
        })
        .collect();
    let (final_acc_drift_counts, final_gyr_drift_counts) = sensor.drift_counts();
    let clock = MagClock {
        true_origin_s: time_offset_s,
        reported_origin_s: origin.map_or(0.0, |(_, r)| r),
        jitter_s: cfg.jitter_s,
        jitter_clamp_periods: JITTER_CLAMP_PERIODS,
    };
    let mut unit = *unit;
    let mag = match spec.mag {
        Some(mag_spec) => {
            let mag_unit = *unit
                .mag
                .get_or_insert_with(|| mag_spec.draw_unit(&mut stream(cfg.seed, STREAM_MAG_UNIT)));
            Some(sample_mag(cfg, &mag_spec, &mag_unit, &trajectory, &clock)?)
        }
        None => None,
    };
    Ok(SimOutput {
        recording: out,
        truth,
        unit,
        trajectory,
        true_t_s,
        true_orientation,
        true_angular_velocity_rads: true_w,
        true_specific_force_mps2: true_f,
        segments,
        time_offset_s,
        clipped_samples,
        dropped_samples,
        final_acc_drift_counts,
        final_gyr_drift_counts,
        mag,
    })
}

/// The magnetometer's side of [`sample_trajectory`]: its disturbances, noise and jitter, each
/// from a stream of its own.
fn sample_mag(
    cfg: &SessionConfig,
    spec: &MagSpec,
    unit: &MagUnit,
    trajectory: &Trajectory,
    clock: &MagClock,
) -> Result<SimMag, SimError> {
    let samples = trajectory.duration_s() * spec.rate_hz;
    if samples >= MAX_SAMPLES as f64 {
        return Err(SimError::TooManySamples {
            samples,
            limit: MAX_SAMPLES,
        });
    }
    let disturbances = draw_disturbances(
        trajectory,
        cfg.mag_disturbed_holds,
        spec.field.norm_ut,
        &mut stream(cfg.seed, STREAM_MAG_DISTURBANCES),
    )?;
    let streams = MagStreams {
        noise: stream(cfg.seed, STREAM_MAG_NOISE),
        jitter: stream(cfg.seed, STREAM_MAG_JITTER),
    };
    sample_magnetometer(spec, unit, trajectory, &disturbances, clock, streams)
}

/// Which of the `n` instants are lost: independent drops plus bursts at uniform positions.
fn drop_mask(cfg: &SessionConfig, n: usize) -> Vec<bool> {
    let mut rng = stream(cfg.seed, STREAM_DROPS);
    let mut mask: Vec<bool> = (0..n).map(|_| rng.random_bool(cfg.drop_prob)).collect();
    if n > 0 && cfg.drop_bursts > 0 {
        let max_len = cfg.drop_burst_max_samples.max(1);
        for _ in 0..cfg.drop_bursts {
            let start = rng.random_range(0..n);
            let len = rng.random_range(1..=max_len);
            let end = start.saturating_add(len).min(n);
            mask[start..end].iter_mut().for_each(|d| *d = true);
        }
    }
    mask
}

/// A level IMU lying still for `duration_s` at `rate_hz`: for noise and drift analysis.
pub fn still_recording(
    duration_s: f64,
    rate_hz: f64,
    spec: &SensorSpec,
    seed: u64,
) -> Result<SimOutput, SimError> {
    let cfg = SessionConfig {
        t_init_s: duration_s,
        ..SessionConfig::calibration(rate_hz, seed)
    };
    simulate(&cfg, spec, SessionKind::Still)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::trajectory::SegmentKind;
    use nalgebra::Matrix3;

    fn assert_calibrated_truth_matches(out: &SimOutput) {
        let mut worst_f: f64 = 0.0;
        let mut worst_w: f64 = 0.0;
        for i in 0..out.recording.len() {
            let s = out.recording.get(i);
            let a = out.truth.apply_acc(&s.acc_raw);
            let w = out.truth.apply_gyr(&s.gyr_raw, &a);
            worst_f = worst_f.max((a - out.true_specific_force_mps2[i]).norm());
            worst_w = worst_w.max((w - out.true_angular_velocity_rads[i]).norm());
        }
        assert!(worst_f < 1e-9, "specific force off by {worst_f:e} m/s^2");
        assert!(worst_w < 1e-9, "angular rate off by {worst_w:e} rad/s");
    }

    #[test]
    fn noise_free_session_calibrated_with_the_truth_reproduces_the_motion() {
        let spec = SensorSpec::mpu9250_like().noise_free();
        let out = simulate(
            &SessionConfig::calibration(200.0, 11),
            &spec,
            SessionKind::Calibration,
        )
        .expect("valid");
        assert_eq!(out.clipped_samples, 0);
        assert_calibrated_truth_matches(&out);
        // The motion is real: rates and linear accelerations well away from zero occur.
        let max_w = out
            .true_angular_velocity_rads
            .iter()
            .map(|w| w.norm())
            .fold(0.0, f64::max);
        assert!(max_w > 0.5, "peak rate {max_w} rad/s");
    }

    #[test]
    fn noise_free_session_with_g_sensitivity_is_inverted_by_the_truth() {
        let mut spec = SensorSpec::xsens_like().noise_free();
        spec.gyr_g_counts_per_mps2 = Matrix3::new(0.5, -0.2, 0.3, 0.1, -0.4, 0.25, -0.3, 0.15, 0.6);
        let out = simulate(
            &SessionConfig::closed_loop_test(1000.0, 5),
            &spec,
            SessionKind::ClosedLoopTest,
        )
        .expect("valid");
        assert_eq!(out.truth.gyr_g, spec.gyr_g_counts_per_mps2);
        assert_calibrated_truth_matches(&out);
        // G really enters: ignoring it leaves an error of G f in counts, scaled by T K.
        let s = out.recording.get(0);
        let a = out.truth.apply_acc(&s.acc_raw);
        let mut no_g = out.truth;
        no_g.gyr_g = Matrix3::zeros();
        assert!(no_g.apply_gyr(&s.gyr_raw, &a).norm() > 1e-4);
    }

    #[test]
    fn a_longer_trajectory_starts_with_the_same_samples() {
        use crate::sim::trajectory::Move;
        let cfg = SessionConfig {
            t_init_s: 5.0,
            jitter_s: 0.2e-3,
            ..SessionConfig::calibration(200.0, 3)
        };
        let spec = SensorSpec::mpu9250_like();
        let unit = unit_of_seed(&spec, 3);
        let m = |axis: Vector3<f64>, deg: f64, hold_s: f64| Move {
            axis,
            angle_deg: deg,
            duration_s: 1.3,
            wobble_axis: Vector3::new(0.0, 1.0, 1.0),
            wobble_deg: 2.0,
            translation_m: Vector3::new(0.01, 0.0, 0.02),
            hold_s,
        };
        let short = [m(Vector3::x(), 60.0, 3.0)];
        let longer = [
            m(Vector3::x(), 60.0, 3.5),
            m(Vector3::new(0.0, 1.0, 0.2), -70.0, 3.0),
        ];
        let a = simulate_trajectory(
            &cfg,
            &spec,
            &unit,
            Trajectory::from_moves(&cfg, &short).unwrap(),
        )
        .expect("valid");
        let b = simulate_trajectory(
            &cfg,
            &spec,
            &unit,
            Trajectory::from_moves(&cfg, &longer).unwrap(),
        )
        .expect("valid");
        let n = a.recording.len();
        assert!(b.recording.len() > n + 800);
        for i in 0..n {
            assert_eq!(a.recording.get(i), b.recording.get(i), "sample {i}");
            assert_eq!(a.true_orientation[i], b.true_orientation[i]);
        }
        let bad = [Move {
            angle_deg: f64::NAN,
            ..short[0]
        }];
        assert!(matches!(
            Trajectory::from_moves(&cfg, &bad),
            Err(SimError::InvalidSetting { ref name, .. }) if name == "moves[0].angle_deg"
        ));
    }

    #[test]
    fn still_noise_matches_the_density() {
        // Per-axis noise std in counts is gain * density * sqrt(rate / 2), plus the 1/12 count^2 of
        // rounding. The estimate uses first differences (var(d) = 2 sigma^2), which removes the
        // bias and, to first order, its drift. For N differences of white noise the estimate's
        // relative standard error is about 0.87 / sqrt(N) (0.43 % for N = 40000 and 0.61 % for
        // N = 20000); the tolerance of 3 % is about 5 standard errors for the 1000 Hz case.
        for (rate, dur, seed) in [(200.0, 200.0, 1), (1000.0, 20.0, 2)] {
            for spec in [SensorSpec::mpu9250_like(), SensorSpec::xsens_like()] {
                let out = still_recording(dur, rate, &spec, seed).expect("valid");
                let rec = &out.recording;
                for (triad, data, tspec, gains) in [
                    ("acc", &rec.acc_raw, &spec.acc, out.unit.acc.gains),
                    ("gyr", &rec.gyr_raw, &spec.gyr, out.unit.gyr.gains),
                ] {
                    for axis in 0..3 {
                        let sigma = gains[axis] * tspec.noise_density * (0.5 * rate).sqrt();
                        let expect = (sigma * sigma + 1.0 / 12.0).sqrt();
                        let d: Vec<f64> =
                            data.windows(2).map(|w| w[1][axis] - w[0][axis]).collect();
                        let var = d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64 / 2.0;
                        let got = var.sqrt();
                        let rel = (got / expect - 1.0).abs();
                        assert!(
                            rel < 0.03,
                            "{triad}[{axis}] at {rate} Hz: std {got} vs {expect} counts"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn timestamps_increase_strictly_with_jitter_and_drops() {
        for rate in [200.0, 1000.0] {
            let mut cfg = SessionConfig::calibration(rate, 3);
            cfg.n_poses = 10;
            cfg.jitter_s = 0.15 / rate;
            cfg.drop_prob = 0.02;
            cfg.drop_bursts = 5;
            cfg.drop_burst_max_samples = 50;
            let out = simulate(&cfg, &SensorSpec::mpu9250_like(), SessionKind::Calibration)
                .expect("valid");
            let t = &out.recording.t_s;
            assert_eq!(t[0], 0.0);
            assert!(t.windows(2).all(|w| w[1] > w[0]), "not strictly increasing");
            let n = out.trajectory.sample_count(rate);
            assert_eq!(out.recording.len() + out.dropped_samples, n);
            assert!(out.dropped_samples as f64 > 0.015 * n as f64);
            // The jitter is really there, and bounded.
            let dev: Vec<f64> = t.iter().zip(&out.true_t_s).map(|(a, b)| a - b).collect();
            let spread = dev.iter().fold(0.0f64, |m, d| m.max(d.abs()));
            assert!(
                spread > 0.05 / rate && spread < 1.0 / rate,
                "jitter spread {spread}"
            );
            let period = out.recording.median_period_s().expect("samples");
            assert!((period - 1.0 / rate).abs() < 0.2 / rate);
        }
    }

    #[test]
    fn a_dropped_first_sample_moves_the_time_origin() {
        let mut cfg = SessionConfig::calibration(200.0, 0);
        cfg.n_poses = 2;
        cfg.drop_prob = 0.5;
        // Find a seed whose first sample is dropped, then check the origin follows it.
        let out = (0..64)
            .map(|seed| {
                cfg.seed = seed;
                simulate(&cfg, &SensorSpec::mpu9250_like(), SessionKind::Calibration)
                    .expect("valid")
            })
            .find(|o| o.time_offset_s > 0.0)
            .expect("some seed drops the first sample");
        assert_eq!(out.recording.t_s[0], 0.0);
        assert_eq!(out.true_t_s[0], 0.0);
        assert!((out.segments[0].start_s + out.time_offset_s).abs() < 1e-12);
    }

    #[test]
    fn same_seed_same_output_other_seed_different() {
        let spec = SensorSpec::mpu9250_like();
        let mut cfg = SessionConfig::calibration(200.0, 42);
        cfg.n_poses = 8;
        cfg.jitter_s = 1e-4;
        cfg.drop_prob = 0.01;
        cfg.tremor_deg = 0.05;
        let a = simulate(&cfg, &spec, SessionKind::Calibration).expect("valid");
        let b = simulate(&cfg, &spec, SessionKind::Calibration).expect("valid");
        assert_eq!(a, b);
        cfg.seed = 43;
        let c = simulate(&cfg, &spec, SessionKind::Calibration).expect("valid");
        assert_ne!(a.truth, c.truth);
        assert_ne!(a.trajectory, c.trajectory);
        let n = a.recording.len().min(c.recording.len());
        assert_ne!(a.recording.acc_raw[..n], c.recording.acc_raw[..n]);
    }

    #[test]
    fn drops_do_not_change_the_noise_of_the_kept_samples() {
        let spec = SensorSpec::mpu9250_like();
        let mut cfg = SessionConfig::calibration(200.0, 8);
        cfg.n_poses = 3;
        let full = simulate(&cfg, &spec, SessionKind::Calibration).expect("valid");
        cfg.drop_bursts = 3;
        cfg.drop_burst_max_samples = 20;
        let lossy = simulate(&cfg, &spec, SessionKind::Calibration).expect("valid");
        assert!(lossy.dropped_samples > 0);
        // Every kept sample equals the full session's sample at the same instant.
        let mut j = 0;
        for (i, t) in lossy.true_t_s.iter().enumerate() {
            let t_abs = t + lossy.time_offset_s;
            while full.true_t_s[j] < t_abs - 1e-9 {
                j += 1;
            }
            assert_eq!(full.recording.acc_raw[j], lossy.recording.acc_raw[i]);
            assert_eq!(full.recording.gyr_raw[j], lossy.recording.gyr_raw[i]);
        }
    }

    #[test]
    fn default_sessions_have_the_documented_shape() {
        let spec = SensorSpec::mpu9250_like();
        let out = simulate(
            &SessionConfig::calibration(1000.0, 1),
            &spec,
            SessionKind::Calibration,
        )
        .expect("valid");
        assert_eq!(out.clipped_samples, 0);
        let holds = out
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Hold)
            .count();
        assert_eq!(holds, 40);
        let d = out.recording.duration_s();
        // 50 s + 40 * (1..2 s move + 3 s hold).
        assert!(
            (50.0 + 40.0 * 4.0..=50.0 + 40.0 * 5.0).contains(&d),
            "{d} s"
        );
        assert_eq!(out.recording.len(), out.trajectory.sample_count(1000.0));
        assert!(out.segments.windows(2).all(|w| w[0].end_s == w[1].start_s));

        let out = simulate(
            &SessionConfig::closed_loop_test(200.0, 1),
            &spec,
            SessionKind::ClosedLoopTest,
        )
        .expect("valid");
        let first = out.true_orientation[0];
        let last = out.true_orientation[out.true_orientation.len() - 1];
        assert!(first.angle_to(&last) < 1e-9);
        assert!((out.recording.duration_s() - (20.0 + 60.0 + 3.0 * 2.0 + 10.0)).abs() < 1e-9);
    }

    #[test]
    fn invalid_settings_are_rejected_with_their_name() {
        let spec = SensorSpec::mpu9250_like();
        let bad = |f: &dyn Fn(&mut SessionConfig), kind| {
            let mut cfg = SessionConfig::calibration(200.0, 0);
            f(&mut cfg);
            match simulate(&cfg, &spec, kind) {
                Err(SimError::InvalidSetting { name, .. }) => name,
                other => panic!("accepted: {other:?}"),
            }
        };
        use SessionKind::*;
        assert_eq!(bad(&|c| c.rate_hz = 0.0, Calibration), "rate_hz");
        assert_eq!(bad(&|c| c.rate_hz = f64::NAN, Still), "rate_hz");
        assert_eq!(bad(&|c| c.substeps = 5, Calibration), "substeps");
        assert_eq!(bad(&|c| c.jitter_s = 0.01, Calibration), "jitter_s");
        assert_eq!(bad(&|c| c.drop_prob = 1.0, Calibration), "drop_prob");
        assert_eq!(
            bad(&|c| c.min_angle_deg = 90.0, Calibration),
            "min_angle_deg"
        );
        assert_eq!(
            bad(&|c| c.turns[1].axis = Vector3::zeros(), ClosedLoopTest),
            "turns[1].axis"
        );
        assert_eq!(
            bad(&|c| c.turns[0].duration_s = 3.0, ClosedLoopTest),
            "turns[0].duration_s"
        );
        let mut cfg = SessionConfig::calibration(5000.0, 0);
        cfg.t_init_s = 1e5;
        assert!(matches!(
            simulate(&cfg, &spec, Still),
            Err(SimError::TooManySamples { .. })
        ));
    }

    /// FNV-1a over the bits of every acc/gyr output of a session: the IMU side of the output
    /// and of the unit, not the magnetometer's.
    fn imu_fingerprint(out: &SimOutput) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: f64| {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        let rec = &out.recording;
        for i in 0..rec.len() {
            eat(rec.t_s[i]);
            rec.acc_raw[i]
                .iter()
                .chain(rec.gyr_raw[i].iter())
                .for_each(|v| eat(*v));
            eat(out.true_t_s[i]);
            out.true_orientation[i].coords.iter().for_each(|v| eat(*v));
            out.true_angular_velocity_rads[i]
                .iter()
                .for_each(|v| eat(*v));
            out.true_specific_force_mps2[i].iter().for_each(|v| eat(*v));
        }
        for t in [&out.truth.acc, &out.truth.gyr] {
            t.t.iter()
                .chain(t.scale.iter())
                .chain(t.bias.iter())
                .for_each(|v| eat(*v));
        }
        out.truth.gyr_g.iter().for_each(|v| eat(*v));
        for t in [&out.unit.acc, &out.unit.gyr] {
            t.axes
                .iter()
                .chain(t.gains.iter())
                .chain(t.bias_counts.iter())
                .for_each(|v| eat(*v));
        }
        for s in &out.segments {
            eat(s.start_s);
            eat(s.end_s);
        }
        eat(out.time_offset_s);
        eat(out.clipped_samples as f64);
        eat(out.dropped_samples as f64);
        out.final_acc_drift_counts
            .iter()
            .chain(out.final_gyr_drift_counts.iter())
            .for_each(|v| eat(*v));
        h
    }

    #[test]
    fn acc_gyr_output_is_bit_identical_to_before_the_magnetometer() {
        // Fingerprints of main at 4c54f0c, before the simulator had a magnetometer: the
        // magnetometer draws from streams of its own, so nothing the IMU outputs may move.
        // (Taken on x86-64 Linux: another libm's sin and cos may round the last bit apart.)
        let spec = SensorSpec::mpu9250_like();
        let mut cal = SessionConfig::calibration(200.0, 17);
        cal.n_poses = 6;
        cal.tremor_deg = 0.1;
        cal.jitter_s = 0.1e-3;
        cal.drop_prob = 0.01;
        cal.drop_bursts = 2;
        cal.drop_burst_max_samples = 10;
        let outs = [
            simulate(&cal, &spec, SessionKind::Calibration),
            simulate(
                &SessionConfig::closed_loop_test(100.0, 4),
                &spec,
                SessionKind::ClosedLoopTest,
            ),
            still_recording(20.0, 500.0, &SensorSpec::xsens_like(), 9),
        ];
        let got: Vec<u64> = outs
            .iter()
            .map(|o| imu_fingerprint(o.as_ref().expect("valid")))
            .collect();
        assert_eq!(
            got,
            [
                0x911d_a0e5_4afe_b326,
                0x0b13_3c70_8ef1_0364,
                0xb985_d175_2b50_51e1
            ]
        );
    }
}
