//! The simulated magnetometer: the Earth's field, a drawn unit's hard and soft iron and
//! mounting, and the sampling of a trajectory at the magnetometer's own rate.
//!
//! The world frame is the simulator's (z up, see `trajectory`) with x along the horizontal
//! component of the field (magnetic north), so the field is `h_world = |h| (cos dip, 0, -sin
//! dip)` and a body at orientation `q` (body to world) sees `h_body = q^-1 h_world`. A unit
//! reads, in integer counts,
//!
//! ```text
//! m = clip(round((D R_ma h_body + o + n) / res))
//! ```
//!
//! with `R_ma` the rotation from the accelerometer's (body) frame to the magnetometer's (the
//! part's axis map, e.g. the AK8963's in an MPU-9250, times a small misalignment), `D` the soft
//! iron and gain errors (symmetric positive definite), `o` the hard iron, `n` white noise, all
//! in µT, and `res` the resolution in µT per count. The truth handed out is that model inverted
//! exactly: [`MagUnit::truth`] is `MagParams::from_correction((D R_ma / res)^-1, o / res, |h|,
//! dip)`, which splits the inverse into the rotation `R_ma^T` and a det-1 `S`.
//!
//! Nearby iron (a steel table under one pose) adds a constant world-frame field during a hold;
//! the holds are drawn from the session's seed ([`draw_disturbances`]).
//!
//! Invariants:
//! - samples are taken at `k / rate_hz` of the trajectory clock, the magnetometer's own
//!   instants, with the orientation of the closed-form motion (within 1e-9 rad of the
//!   integrated truth the IMU samples carry: `trajectory`'s tests), and reported on the
//!   recording's time origin with the IMU's jitter model; reported times increase strictly;
//! - noise-free and unquantised, the truth applied to a reading gives the field the sensor saw
//!   to 1e-9 (tested);
//! - every random draw comes from the generator handed in, a fixed number per sample, so the
//!   noise of one sample does not depend on which samples are kept.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use rand::Rng;
use rand_distr::{StandardNormal, UnitSphere};

use super::config::{check, SimError};
use super::trajectory::{SegmentKind, Trajectory};
use crate::calib::mag::MagParams;
use crate::sample::MagRecording;

/// The geomagnetic field at the simulated site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarthField {
    /// Total intensity, µT (22 to 67 on Earth).
    pub norm_ut: f64,
    /// Inclination below the horizontal, degrees (positive: pointing down, northern hemisphere).
    pub dip_deg: f64,
}

impl Default for EarthField {
    /// 50 µT at 60 degrees: central Europe.
    fn default() -> Self {
        Self {
            norm_ut: 50.0,
            dip_deg: 60.0,
        }
    }
}

impl EarthField {
    /// The field in the world frame (z up, x magnetic north), µT.
    pub fn world_ut(&self) -> Vector3<f64> {
        let (s, c) = self.dip_deg.to_radians().sin_cos();
        Vector3::new(c, 0.0, -s) * self.norm_ut
    }

    fn validate(&self) -> Result<(), SimError> {
        check(
            "mag.field.norm_ut",
            self.norm_ut,
            self.norm_ut > 0.0 && self.norm_ut <= 1000.0,
            "a field in (0, 1000] µT",
        )?;
        check(
            "mag.field.dip_deg",
            self.dip_deg,
            (-90.0..=90.0).contains(&self.dip_deg),
            "a dip in [-90, 90] degrees",
        )
    }
}

/// The AK8963's axes in an MPU-9250, as a map of accelerometer-frame vectors to
/// magnetometer-frame ones: x and y swapped, z reversed (a proper rotation, det +1).
pub fn ak8963_axis_map() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// The magnetometer type: rate, resolution, noise, range, the ranges one unit's errors are
/// drawn from, and the site's field (kept here since only the magnetometer sees it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagSpec {
    /// Sample rate, Hz, in [1, 5000]; the magnetometer's own clock, not the IMU's.
    pub rate_hz: f64,
    /// µT per count.
    pub resolution_ut: f64,
    /// White noise per axis and sample, µT (one sigma, before quantisation).
    pub noise_ut: f64,
    /// Readings are clipped to `+-floor(range_ut / resolution_ut)` counts (and counted as
    /// saturated).
    pub range_ut: f64,
    /// Smallest hard iron, µT (its size is uniform between this and the largest, its direction
    /// uniform on the sphere).
    pub hard_iron_min_ut: f64,
    /// Largest hard iron, µT.
    pub hard_iron_max_ut: f64,
    /// Each diagonal entry of `D` is `1 + e`, `e` uniform in `[-max, max]`.
    pub max_soft_iron_diag: f64,
    /// Each off-diagonal entry of the symmetric `D` is uniform in `[-max, max]`.
    pub max_soft_iron_off_diag: f64,
    /// Acc frame to mag frame as mounted by design (a proper rotation).
    pub axis_map: Matrix3<f64>,
    /// The mounting's misalignment on top of `axis_map`: a rotation by an angle uniform in
    /// `[0, max]` rad about an axis uniform on the sphere.
    pub max_misalignment_rad: f64,
    /// Round readings to integer counts.
    pub quantize: bool,
    /// The site's field.
    pub field: EarthField,
}

impl MagSpec {
    /// An AK8963 (the MPU-9250's magnetometer) in its 16-bit continuous mode 2: 100 Hz,
    /// 0.15 µT per count, +-4912 µT, 0.5 µT of noise per axis; hard iron of 50 to 150 µT (1 to
    /// 3 times the default field: a board's speaker, battery and screws), soft iron within
    /// +-5 % on the diagonal and +-3 % off it, the MPU-9250's axis map with up to 1 degree of
    /// misalignment; the default [`EarthField`].
    pub fn ak8963_like() -> Self {
        Self {
            rate_hz: 100.0,
            resolution_ut: 0.15,
            noise_ut: 0.5,
            range_ut: 4912.0,
            hard_iron_min_ut: 50.0,
            hard_iron_max_ut: 150.0,
            max_soft_iron_diag: 0.05,
            max_soft_iron_off_diag: 0.03,
            axis_map: ak8963_axis_map(),
            max_misalignment_rad: 1f64.to_radians(),
            quantize: true,
            field: EarthField::default(),
        }
    }

    /// The same part without noise or quantisation (range clipping stays, as the IMU's).
    pub fn noise_free(mut self) -> Self {
        self.noise_ut = 0.0;
        self.quantize = false;
        self
    }

    /// The clip limit, counts (symmetric about zero).
    pub fn full_scale_counts(&self) -> f64 {
        (self.range_ut / self.resolution_ut).floor()
    }

    /// Check every field; errors name the field (`mag.` prefixed).
    pub fn validate(&self) -> Result<(), SimError> {
        check(
            "mag.rate_hz",
            self.rate_hz,
            (1.0..=5000.0).contains(&self.rate_hz),
            "a rate in [1, 5000] Hz",
        )?;
        check(
            "mag.resolution_ut",
            self.resolution_ut,
            self.resolution_ut > 0.0 && self.resolution_ut <= 1e3,
            "a resolution in (0, 1000] µT per count",
        )?;
        check(
            "mag.noise_ut",
            self.noise_ut,
            (0.0..=1e3).contains(&self.noise_ut),
            "0 to 1000 µT",
        )?;
        let fs = self.range_ut / self.resolution_ut;
        check(
            "mag.range_ut",
            self.range_ut,
            (1.0..=1e9).contains(&fs),
            "a range of 1 to 1e9 counts",
        )?;
        check(
            "mag.hard_iron_min_ut",
            self.hard_iron_min_ut,
            self.hard_iron_min_ut >= 0.0 && self.hard_iron_min_ut <= self.hard_iron_max_ut,
            "0 to hard_iron_max_ut µT",
        )?;
        check(
            "mag.hard_iron_max_ut",
            self.hard_iron_max_ut,
            self.hard_iron_max_ut <= 1e5,
            "at most 1e5 µT",
        )?;
        check(
            "mag.max_soft_iron_diag",
            self.max_soft_iron_diag,
            (0.0..=0.3).contains(&self.max_soft_iron_diag),
            "a fraction in [0, 0.3]",
        )?;
        // With diagonal entries of at least 0.7 and off-diagonal ones of at most 0.15, every
        // drawn D is diagonally dominant, hence positive definite.
        check(
            "mag.max_soft_iron_off_diag",
            self.max_soft_iron_off_diag,
            (0.0..=0.15).contains(&self.max_soft_iron_off_diag),
            "a fraction in [0, 0.15]",
        )?;
        let r = &self.axis_map;
        let off = (r * r.transpose() - Matrix3::identity()).abs().max();
        check(
            "mag.axis_map",
            r.determinant(),
            off < 1e-9 && r.determinant() > 0.0,
            "a proper rotation (orthonormal, det +1)",
        )?;
        check(
            "mag.max_misalignment_rad",
            self.max_misalignment_rad,
            (0.0..=0.175).contains(&self.max_misalignment_rad),
            "an angle in [0, 0.175] rad",
        )?;
        self.field.validate()
    }

    /// Draw one unit's hard iron, soft iron and misalignment (a fixed number of draws).
    pub fn draw_unit(&self, rng: &mut impl Rng) -> MagUnit {
        let size = self.hard_iron_min_ut
            + (self.hard_iron_max_ut - self.hard_iron_min_ut) * rng.random::<f64>();
        let hard_iron_ut = unit_vector(rng) * size;
        let mut sym = |max: f64| max * (2.0 * rng.random::<f64>() - 1.0);
        let (d, o) = (self.max_soft_iron_diag, self.max_soft_iron_off_diag);
        let diag = Vector3::new(1.0 + sym(d), 1.0 + sym(d), 1.0 + sym(d));
        let (xy, xz, yz) = (sym(o), sym(o), sym(o));
        let soft_iron = Matrix3::new(
            diag.x, xy, xz, //
            xy, diag.y, yz, //
            xz, yz, diag.z,
        );
        let axis = Unit::new_normalize(unit_vector(rng));
        let angle = self.max_misalignment_rad * rng.random::<f64>();
        let misalignment = Rotation3::from_axis_angle(&axis, angle).into_inner();
        MagUnit {
            hard_iron_ut,
            soft_iron,
            acc_to_mag: self.axis_map * misalignment,
        }
    }
}

fn unit_vector(rng: &mut impl Rng) -> Vector3<f64> {
    let [x, y, z]: [f64; 3] = rng.sample(UnitSphere);
    Vector3::new(x, y, z)
}

/// The drawn (or given) errors of one magnetometer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagUnit {
    /// Hard iron `o`, µT, magnetometer frame.
    pub hard_iron_ut: Vector3<f64>,
    /// Soft iron and gain errors `D` (symmetric positive definite), magnetometer frame.
    pub soft_iron: Matrix3<f64>,
    /// `R_ma`: accelerometer-frame vectors to magnetometer-frame ones (axis map times
    /// misalignment), a proper rotation.
    pub acc_to_mag: Matrix3<f64>,
}

impl MagUnit {
    /// `D R_ma / res`: body-frame field in µT to bias-free counts.
    pub fn response_counts(&self, spec: &MagSpec) -> Matrix3<f64> {
        self.soft_iron * self.acc_to_mag / spec.resolution_ut
    }

    /// The exact calibration of this unit in `calib::mag`'s form, in counts, with the field
    /// of `spec`.
    pub fn truth(&self, spec: &MagSpec) -> Result<MagParams, SimError> {
        let degenerate = || SimError::DegenerateSensor {
            triad: "magnetometer",
        };
        let m = self
            .response_counts(spec)
            .try_inverse()
            .ok_or_else(degenerate)?;
        MagParams::from_correction(
            &m,
            self.hard_iron_ut / spec.resolution_ut,
            spec.field.norm_ut,
            spec.field.dip_deg.to_radians(),
        )
        .ok_or_else(degenerate)
    }
}

/// One reading of the magnetometer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagReading {
    /// Counts.
    pub raw: Vector3<f64>,
    /// Some axis hit the range and was clipped.
    pub saturated: bool,
}

/// A running magnetometer: a unit plus the noise, quantisation and range of its spec.
#[derive(Debug, Clone, PartialEq)]
pub struct Magnetometer {
    response: Matrix3<f64>,
    offset_counts: Vector3<f64>,
    noise_counts: f64,
    full_scale: f64,
    quantize: bool,
}

impl Magnetometer {
    pub fn new(spec: &MagSpec, unit: &MagUnit) -> Self {
        Self {
            response: unit.response_counts(spec),
            offset_counts: unit.hard_iron_ut / spec.resolution_ut,
            noise_counts: spec.noise_ut / spec.resolution_ut,
            full_scale: spec.full_scale_counts(),
            quantize: spec.quantize,
        }
    }

    /// Read the body-frame field `h_body_ut` (µT). Three draws from `rng` per call, noise or
    /// not, so that the stream stays aligned with the instants.
    pub fn read(&self, h_body_ut: &Vector3<f64>, rng: &mut impl Rng) -> MagReading {
        let noise =
            Vector3::from_fn(|_, _| self.noise_counts * rng.sample::<f64, _>(StandardNormal));
        let r = self.response * h_body_ut + self.offset_counts + noise;
        let r = if self.quantize { r.map(f64::round) } else { r };
        let fs = self.full_scale;
        MagReading {
            raw: r.map(|v| v.clamp(-fs, fs)),
            saturated: r.iter().any(|v| v.abs() > fs),
        }
    }
}

/// Nearby iron during one hold: a constant field added in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disturbance {
    /// The hold's span, trajectory time, `[start_s, end_s)`.
    pub start_s: f64,
    pub end_s: f64,
    /// The added field, world frame, µT.
    pub field_world_ut: Vector3<f64>,
}

/// Smallest and largest disturbance, as fractions of the field's norm: a steel table a few
/// centimetres under the IMU.
const DISTURBANCE_FRACTION: (f64, f64) = (0.15, 0.40);

/// Pick `count` of the trajectory's holds (never a still, so never the initial still period)
/// and give each a disturbance of 15 % to 40 % of `field_norm_ut` in a uniform direction; in
/// time order. More holds than the trajectory has is an error naming `mag_disturbed_holds`.
pub fn draw_disturbances(
    trajectory: &Trajectory,
    count: usize,
    field_norm_ut: f64,
    rng: &mut impl Rng,
) -> Result<Vec<Disturbance>, SimError> {
    let holds: Vec<_> = trajectory
        .segments()
        .into_iter()
        .filter(|s| s.kind == SegmentKind::Hold)
        .collect();
    check(
        "mag_disturbed_holds",
        count as f64,
        count <= holds.len(),
        "at most the trajectory's number of holds",
    )?;
    let mut picked = rand::seq::index::sample(rng, holds.len(), count).into_vec();
    picked.sort_unstable();
    let (lo, hi) = DISTURBANCE_FRACTION;
    Ok(picked
        .into_iter()
        .map(|i| {
            let size = field_norm_ut * (lo + (hi - lo) * rng.random::<f64>());
            Disturbance {
                start_s: holds[i].start_s,
                end_s: holds[i].end_s,
                field_world_ut: unit_vector(rng) * size,
            }
        })
        .collect())
}

/// A simulated session's magnetometer output and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct SimMag {
    /// Raw counts at the reported (jittered) times, on the IMU recording's time origin.
    pub recording: MagRecording,
    /// The unit's exact calibration, in counts, with the field's norm and dip.
    pub truth: MagParams,
    /// The site's field (without disturbances).
    pub field: EarthField,
    /// Jitter-free sample instants, on the recording's time origin.
    pub true_t_s: Vec<f64>,
    /// The field each sample really saw, disturbances included, body frame, µT.
    pub true_field_body_ut: Vec<Vector3<f64>>,
    /// The disturbed holds' spans `[start, end)`, on the recording's time origin, in order.
    pub disturbed_spans_s: Vec<(f64, f64)>,
    /// Samples in which some axis was clipped at the range.
    pub saturated_samples: usize,
}

/// How the magnetometer's instants map onto the recording's clock: the IMU's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct MagClock {
    /// Trajectory time of the recording's first (written) IMU sample.
    pub true_origin_s: f64,
    /// Reported trajectory time (jitter included) of that sample: `t = 0` of the recording.
    pub reported_origin_s: f64,
    /// Standard deviation of the Gaussian jitter of the reported times, seconds.
    pub jitter_s: f64,
    /// The jitter is truncated to this many magnetometer periods (below 0.5: strictly
    /// increasing times).
    pub jitter_clamp_periods: f64,
}

/// The random streams of the magnetometer's sampling, one per concern.
pub(super) struct MagStreams<R> {
    pub noise: R,
    pub jitter: R,
}

/// Sample `trajectory` through the magnetometer at `k / spec.rate_hz`, keeping the samples
/// reported at or after the recording's first IMU sample (`t >= 0`). `spec` is validated.
pub(super) fn sample_magnetometer<R: Rng>(
    spec: &MagSpec,
    unit: &MagUnit,
    trajectory: &Trajectory,
    disturbances: &[Disturbance],
    clock: &MagClock,
    mut streams: MagStreams<R>,
) -> Result<SimMag, SimError> {
    let truth = unit.truth(spec)?;
    let sensor = Magnetometer::new(spec, unit);
    let h_world = spec.field.world_ut();
    let n = trajectory.sample_count(spec.rate_hz);
    let clamp = clock.jitter_clamp_periods / spec.rate_hz;

    let mut recording = MagRecording::default();
    let mut true_t_s = Vec::with_capacity(n);
    let mut true_field_body_ut = Vec::with_capacity(n);
    let mut saturated_samples = 0;
    let mut next_disturbance = 0;
    for k in 0..n {
        let t = k as f64 / spec.rate_hz;
        while disturbances
            .get(next_disturbance)
            .is_some_and(|d| t >= d.end_s)
        {
            next_disturbance += 1;
        }
        let extra = disturbances
            .get(next_disturbance)
            .filter(|d| t >= d.start_s)
            .map_or(Vector3::zeros(), |d| d.field_world_ut);
        let q = trajectory.analytic_orientation(t);
        let h_body = q.inverse_transform_vector(&(h_world + extra));
        // Read and jittered at every instant, kept or not, so the streams stay aligned.
        let reading = sensor.read(&h_body, &mut streams.noise);
        let jitter =
            (clock.jitter_s * streams.jitter.sample::<f64, _>(StandardNormal)).clamp(-clamp, clamp);
        let reported = t + jitter - clock.reported_origin_s;
        if reported < 0.0 {
            continue;
        }
        recording.push(reported, reading.raw);
        true_t_s.push(t - clock.true_origin_s);
        true_field_body_ut.push(h_body);
        saturated_samples += usize::from(reading.saturated);
    }
    let disturbed_spans_s = disturbances
        .iter()
        .map(|d| {
            (
                d.start_s - clock.true_origin_s,
                d.end_s - clock.true_origin_s,
            )
        })
        .collect();
    Ok(SimMag {
        recording,
        truth,
        field: spec.field,
        true_t_s,
        true_field_body_ut,
        disturbed_spans_s,
        saturated_samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{simulate, SensorSpec, SensorUnit, SessionConfig, SessionKind, SimOutput};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn session(spec: &SensorSpec, cfg: &SessionConfig, kind: SessionKind) -> SimOutput {
        simulate(cfg, spec, kind).expect("valid session")
    }

    fn short_calibration(rate_hz: f64, seed: u64) -> SessionConfig {
        SessionConfig {
            t_init_s: 5.0,
            n_poses: 8,
            ..SessionConfig::calibration(rate_hz, seed)
        }
    }

    fn mag_spec(spec: &SensorSpec) -> MagSpec {
        spec.mag.expect("a part with a magnetometer")
    }

    fn mag_of(out: &SimOutput) -> &SimMag {
        out.mag.as_ref().expect("magnetometer output")
    }

    /// The angle between two vectors, accurate near zero too (`acos` of the cosine is not:
    /// it bottoms out near 1e-8 rad).
    fn angle(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        a.cross(b).norm().atan2(a.dot(b))
    }

    /// Largest body-frame error, µT, of the truth applied to a reading rounded to counts: half
    /// a count per axis (`0.5 sqrt(3)` in norm) through `(D R_ma)^-1`, whose largest gain is
    /// `1 / sigma_min(D)` µT per µT.
    fn quantisation_bound_ut(spec: &MagSpec, unit: &MagUnit) -> f64 {
        let sigma_min = unit.soft_iron.singular_values().min();
        0.5 * 3f64.sqrt() * spec.resolution_ut / sigma_min
    }

    #[test]
    fn the_body_field_has_the_earth_field_s_norm_and_the_imu_s_orientation() {
        let spec = SensorSpec::mpu9250_like().noise_free();
        let out = session(
            &spec,
            &short_calibration(200.0, 1),
            SessionKind::Calibration,
        );
        let mag = mag_of(&out);
        let field = mag_spec(&spec).field;
        for h in &mag.true_field_body_ut {
            assert!((h.norm() - field.norm_ut).abs() < 1e-12 * field.norm_ut);
        }
        // At the instants both sample (100 Hz of 200 Hz), the field turned by the IMU's
        // integrated orientation is the one the magnetometer saw, far below 0.01 degree.
        let mut worst: f64 = 0.0;
        for (i, t) in mag.true_t_s.iter().enumerate() {
            let j = (t * 200.0).round() as usize;
            assert!((out.true_t_s[j] - t).abs() < 1e-12);
            let expect = out.true_orientation[j].inverse_transform_vector(&field.world_ut());
            worst = worst.max(angle(&expect, &mag.true_field_body_ut[i]));
        }
        assert!(worst < 1e-8, "orientation off by {worst:e} rad");
    }

    #[test]
    fn the_truth_inverts_the_readings_to_within_quantisation() {
        // Without quantisation the inverse is exact.
        let spec = SensorSpec::mpu9250_like().noise_free();
        let out = session(
            &spec,
            &short_calibration(200.0, 2),
            SessionKind::Calibration,
        );
        let mag = mag_of(&out);
        let norm = mag_spec(&spec).field.norm_ut;
        for (raw, h) in mag.recording.mag_raw.iter().zip(&mag.true_field_body_ut) {
            let back = mag.truth.apply_scaled(raw, Some(norm));
            assert!((back - h).norm() < 1e-9 * norm, "{back} vs {h}");
        }
        // Rounded to counts: within half a count per axis, i.e. a direction error of at most
        // about (0.15 µT / 50 µT) * 0.5 sqrt(3) / sigma_min(D).
        let mut spec = SensorSpec::mpu9250_like().noise_free();
        let mut m = mag_spec(&spec);
        m.quantize = true;
        spec.mag = Some(m);
        let out = session(
            &spec,
            &short_calibration(200.0, 2),
            SessionKind::Calibration,
        );
        let mag = mag_of(&out);
        let unit = out.unit.mag.expect("unit");
        let bound = quantisation_bound_ut(&m, &unit);
        let angle_bound = (bound / (m.field.norm_ut - bound)).asin();
        let (mut worst, mut worst_angle) = (0.0f64, 0.0f64);
        for (raw, h) in mag.recording.mag_raw.iter().zip(&mag.true_field_body_ut) {
            assert!(raw.iter().all(|v| v.fract() == 0.0));
            let back = mag.truth.apply_scaled(raw, Some(m.field.norm_ut));
            worst = worst.max((back - h).norm());
            worst_angle = worst_angle.max(angle(&back, h));
        }
        assert!(worst <= bound, "{worst} µT > {bound} µT");
        assert!(
            worst_angle <= angle_bound,
            "{worst_angle} rad > {angle_bound} rad"
        );
        // The bound is not vacuous: the rounding really shows.
        assert!(worst > 0.2 * bound, "{worst} µT");
    }

    #[test]
    fn the_truth_splits_into_the_mounting_and_a_det_1_soft_iron() {
        let spec = MagSpec::ak8963_like();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let unit = spec.draw_unit(&mut rng);
            let o = unit.hard_iron_ut.norm();
            assert!((spec.hard_iron_min_ut..=spec.hard_iron_max_ut).contains(&o));
            let d = unit.soft_iron;
            assert_eq!(d, d.transpose());
            for i in 0..3 {
                assert!((d[(i, i)] - 1.0).abs() <= spec.max_soft_iron_diag);
                for j in (0..3).filter(|j| *j != i) {
                    assert!(d[(i, j)].abs() <= spec.max_soft_iron_off_diag);
                }
            }
            let mis = Rotation3::from_matrix_unchecked(spec.axis_map.transpose() * unit.acc_to_mag);
            assert!(mis.angle() <= spec.max_misalignment_rad + 1e-12);
            let truth = unit.truth(&spec).expect("regular unit");
            // R is mag to acc: the mounting's transpose; the scale goes into the norm.
            assert!((truth.rotation - unit.acc_to_mag.transpose()).norm() < 1e-9);
            assert!((truth.soft_iron.determinant() - 1.0).abs() < 1e-12);
            let scale = d.determinant().cbrt() / spec.resolution_ut;
            let norm = spec.field.norm_ut * scale;
            assert!((truth.field_norm - norm).abs() < 1e-12 * norm);
            assert!((truth.hard_iron - unit.hard_iron_ut / spec.resolution_ut).norm() < 1e-12);
            assert_eq!(truth.dip_rad, spec.field.dip_deg.to_radians());
        }
    }

    #[test]
    fn samples_come_at_the_magnetometer_s_rate_on_the_recording_s_clock() {
        let spec = SensorSpec::mpu9250_like();
        let m = mag_spec(&spec);
        for rate in [200.0, 1000.0] {
            let out = session(&spec, &short_calibration(rate, 4), SessionKind::Calibration);
            let mag = mag_of(&out);
            let n = out.trajectory.sample_count(m.rate_hz);
            assert_eq!(mag.recording.len(), n);
            assert_eq!(mag.recording.len(), mag.true_field_body_ut.len());
            assert_eq!(mag.recording.len(), mag.true_t_s.len());
            assert_eq!(mag.recording.t_s[0], 0.0);
            let last = mag.recording.t_s[n - 1];
            assert!((last - (n - 1) as f64 / m.rate_hz).abs() < 1e-9);
            assert!(last <= out.recording.duration_s() + 1e-9);
        }
        // With jitter and lost IMU samples (the first ones included): times increase strictly,
        // start at or after the first IMU sample, and differ from the true instants by the two
        // jitters only (the magnetometer's and that of the IMU sample defining t = 0).
        let mut cfg = short_calibration(200.0, 0);
        cfg.jitter_s = 0.15 / 200.0;
        cfg.drop_prob = 0.3;
        let out = (0..64)
            .map(|seed| {
                session(
                    &spec,
                    &SessionConfig {
                        seed,
                        ..cfg.clone()
                    },
                    SessionKind::Calibration,
                )
            })
            .find(|o| o.time_offset_s > 0.0)
            .expect("some seed drops the first sample");
        let mag = mag_of(&out);
        let t = &mag.recording.t_s;
        assert!(t[0] >= 0.0);
        assert!(t.windows(2).all(|w| w[1] > w[0]), "not strictly increasing");
        let limit = 0.45 / m.rate_hz + 0.45 / 200.0;
        let dev: Vec<f64> = t.iter().zip(&mag.true_t_s).map(|(a, b)| a - b).collect();
        assert!(dev.iter().all(|d| d.abs() <= limit));
        assert!(dev.iter().any(|d| d.abs() > 0.05 / 200.0), "no jitter");
        assert!(mag.true_t_s[0] >= -limit);
        // The samples before the recording's first one are not part of it.
        let before = (out.time_offset_s * m.rate_hz).floor() as usize;
        let lost = out.trajectory.sample_count(m.rate_hz) - mag.recording.len();
        assert!(
            lost.abs_diff(before) <= 2,
            "{lost} lost, {before} before the start"
        );
    }

    #[test]
    fn same_seed_same_magnetometer_other_seed_different() {
        let spec = SensorSpec::mpu9250_like();
        let mut cfg = short_calibration(200.0, 42);
        cfg.jitter_s = 0.1e-3;
        cfg.mag_disturbed_holds = 2;
        let a = session(&spec, &cfg, SessionKind::Calibration);
        let b = session(&spec, &cfg, SessionKind::Calibration);
        assert_eq!(a.mag, b.mag);
        assert_eq!(a.unit.mag, b.unit.mag);
        cfg.seed = 43;
        let c = session(&spec, &cfg, SessionKind::Calibration);
        assert_ne!(mag_of(&a).recording, mag_of(&c).recording);
        assert_ne!(a.unit.mag, c.unit.mag);
    }

    #[test]
    fn the_magnetometer_leaves_the_acc_gyr_output_alone() {
        let with = SensorSpec::mpu9250_like();
        let without = SensorSpec { mag: None, ..with };
        let mut cfg = short_calibration(200.0, 5);
        cfg.jitter_s = 0.1e-3;
        cfg.drop_prob = 0.01;
        for kind in [
            SessionKind::Calibration,
            SessionKind::ClosedLoopTest,
            SessionKind::Still,
        ] {
            // Only calibration sessions have holds to disturb.
            cfg.mag_disturbed_holds = if kind == SessionKind::Calibration {
                3
            } else {
                0
            };
            let a = session(&with, &cfg, kind);
            let b = session(&without, &cfg, kind);
            assert!(a.mag.is_some() && b.mag.is_none());
            assert!(a.unit.mag.is_some() && b.unit.mag.is_none());
            let strip = |o: SimOutput| SimOutput {
                mag: None,
                unit: SensorUnit {
                    mag: None,
                    ..o.unit
                },
                ..o
            };
            assert_eq!(strip(a), strip(b), "{kind:?}");
        }
        // The unit's triads do not depend on the magnetometer either.
        let u = crate::sim::unit_of_seed(&with, 9);
        assert_eq!(
            SensorUnit { mag: None, ..u },
            crate::sim::unit_of_seed(&without, 9)
        );
    }

    #[test]
    fn disturbed_holds_are_holds_and_change_the_field_there_only() {
        let spec = SensorSpec::mpu9250_like();
        let mut cfg = short_calibration(200.0, 6);
        let clean = session(&spec, &cfg, SessionKind::Calibration);
        cfg.mag_disturbed_holds = 3;
        let iron = session(&spec, &cfg, SessionKind::Calibration);
        let (c, d) = (mag_of(&clean), mag_of(&iron));
        assert!(c.disturbed_spans_s.is_empty());
        assert_eq!(d.disturbed_spans_s.len(), 3);
        let holds: Vec<_> = iron
            .segments
            .iter()
            .filter(|s| s.kind == SegmentKind::Hold)
            .map(|s| (s.start_s, s.end_s))
            .collect();
        for span in &d.disturbed_spans_s {
            assert!(holds.contains(span), "{span:?} is not a hold");
        }
        assert!(d.disturbed_spans_s.windows(2).all(|w| w[0].1 <= w[1].0));
        let norm = mag_spec(&spec).field.norm_ut;
        let mut inside = 0;
        for i in 0..d.recording.len() {
            let t = d.true_t_s[i];
            let disturbed = d
                .disturbed_spans_s
                .iter()
                .any(|(a, b)| (*a..*b).contains(&t));
            let delta = (d.true_field_body_ut[i] - c.true_field_body_ut[i]).norm();
            if disturbed {
                inside += 1;
                assert!(
                    (0.15 * norm - 1e-9..=0.40 * norm + 1e-9).contains(&delta),
                    "disturbance of {delta} µT at {t} s"
                );
                assert_ne!(d.recording.mag_raw[i], c.recording.mag_raw[i]);
            } else {
                // Bit for bit: the same noise at the same instants.
                assert_eq!(d.true_field_body_ut[i], c.true_field_body_ut[i]);
                assert_eq!(d.recording.mag_raw[i], c.recording.mag_raw[i]);
            }
        }
        // Three 3 s holds at 100 Hz (an instant more or less at each edge).
        assert!(
            (inside as i64 - 3 * 300).abs() <= 3,
            "{inside} samples disturbed"
        );
        assert_eq!(iron.recording, clean.recording);

        cfg.mag_disturbed_holds = cfg.n_poses + 1;
        match simulate(&cfg, &spec, SessionKind::Calibration) {
            Err(SimError::InvalidSetting { name, .. }) => assert_eq!(name, "mag_disturbed_holds"),
            other => panic!("accepted: {other:?}"),
        }
        let test = SessionConfig {
            mag_disturbed_holds: 1,
            ..SessionConfig::closed_loop_test(200.0, 1)
        };
        assert!(simulate(&test, &spec, SessionKind::ClosedLoopTest).is_err());
    }

    #[test]
    fn readings_beyond_the_range_are_clipped_and_counted() {
        let mut spec = SensorSpec::mpu9250_like().noise_free();
        let mut m = mag_spec(&spec);
        // A range as large as the hard iron's largest component: the field takes that axis
        // beyond it in about half of the poses (the unit's draws do not depend on the range).
        let o = crate::sim::unit_of_seed(&spec, 7)
            .mag
            .expect("unit")
            .hard_iron_ut;
        m.range_ut = o.abs().max();
        spec.mag = Some(m);
        let out = session(
            &spec,
            &short_calibration(200.0, 7),
            SessionKind::Calibration,
        );
        let mag = mag_of(&out);
        let unit = out.unit.mag.expect("unit");
        let fs = m.full_scale_counts();
        let mut expect = 0;
        for (raw, h) in mag.recording.mag_raw.iter().zip(&mag.true_field_body_ut) {
            let ideal = unit.response_counts(&m) * h + unit.hard_iron_ut / m.resolution_ut;
            let over = ideal.iter().any(|v| v.abs() > fs);
            expect += usize::from(over);
            for k in 0..3 {
                assert_eq!(raw[k], ideal[k].clamp(-fs, fs));
            }
        }
        assert!(expect > 0, "the range was never reached");
        assert!(expect < mag.recording.len(), "every sample saturated");
        let at_the_limit = mag.recording.mag_raw.iter().filter(|r| r.abs().max() == fs);
        assert_eq!(at_the_limit.count(), expect);
        assert_eq!(mag.saturated_samples, expect);
        let full = session(
            &SensorSpec::mpu9250_like(),
            &short_calibration(200.0, 7),
            SessionKind::Calibration,
        );
        assert_eq!(mag_of(&full).saturated_samples, 0);
    }

    #[test]
    fn a_still_imu_sees_the_configured_dip() {
        // Noisy, level and still: the dip is the angle between the calibrated "up" and the
        // calibrated field, less 90 degrees. The means' errors come from the white noise
        // (magnetometer noise and rounding, accelerometer noise) and the accelerometer's bias
        // walk (its mean over T has sigma rw sqrt(T / 3)); the tolerance is 5 sigma.
        let spec = SensorSpec::mpu9250_like();
        let m = mag_spec(&spec);
        let duration = 60.0;
        let out = crate::sim::still_recording(duration, 200.0, &spec, 8).expect("valid");
        let mag = mag_of(&out);
        let mean = |v: &mut dyn Iterator<Item = Vector3<f64>>| {
            let (sum, n) = v.fold((Vector3::zeros(), 0.0), |(s, n), x| (s + x, n + 1.0));
            sum / n
        };
        let up = mean(&mut out.recording.acc_raw.iter().map(|r| out.truth.apply_acc(r)));
        let h = mean(&mut mag.recording.mag_raw.iter().map(|r| mag.truth.apply(r)));
        let dip = angle(&up, &h) - std::f64::consts::FRAC_PI_2;
        let unit = out.unit.mag.expect("unit");
        let n_mag = mag.recording.len() as f64;
        let n_acc = out.recording.len() as f64;
        let sigma_mag = (m.noise_ut.powi(2) + m.resolution_ut.powi(2) / 12.0).sqrt()
            / unit.soft_iron.singular_values().min()
            / (n_mag.sqrt() * m.field.norm_ut);
        let acc = spec.acc;
        let sigma_acc = (acc.noise_density * (0.5 * 200.0f64).sqrt() / n_acc.sqrt()
            + acc.bias_random_walk * (duration / 3.0).sqrt())
            / out.trajectory.g_mag();
        let tol = 5.0 * (sigma_mag.powi(2) + sigma_acc.powi(2)).sqrt();
        let err = dip - m.field.dip_deg.to_radians();
        assert!(
            err.abs() < tol,
            "dip off by {err:e} rad (tolerance {tol:e})"
        );

        // In every pose of a calibration session without noise, sample by sample: within the
        // rounding's direction error.
        let mut spec = SensorSpec::mpu9250_like().noise_free();
        let mut m = mag_spec(&spec);
        m.quantize = true;
        m.field = EarthField {
            norm_ut: 35.0,
            dip_deg: -40.0,
        };
        spec.mag = Some(m);
        let out = session(
            &spec,
            &short_calibration(200.0, 9),
            SessionKind::Calibration,
        );
        let mag = mag_of(&out);
        let unit = out.unit.mag.expect("unit");
        let bound = quantisation_bound_ut(&m, &unit);
        let tol = (bound / (m.field.norm_ut - bound)).asin();
        let mut checked = 0;
        for seg in out.segments.iter().filter(|s| s.kind.is_still()) {
            let j = out.recording.t_s.partition_point(|t| *t < seg.mid_s());
            let up = out.truth.apply_acc(&out.recording.acc_raw[j]);
            for i in mag.recording.range(seg.start_s, seg.end_s) {
                let h = mag.truth.apply(&mag.recording.mag_raw[i]);
                let err =
                    angle(&up, &h) - std::f64::consts::FRAC_PI_2 - m.field.dip_deg.to_radians();
                assert!(
                    err.abs() <= tol,
                    "dip off by {err:e} rad (tolerance {tol:e})"
                );
                checked += 1;
            }
        }
        assert!(checked > 8 * 300);
    }

    #[test]
    fn invalid_magnetometer_settings_are_named() {
        let bad = |f: &dyn Fn(&mut MagSpec)| {
            let mut m = MagSpec::ak8963_like();
            f(&mut m);
            let spec = SensorSpec {
                mag: Some(m),
                ..SensorSpec::mpu9250_like()
            };
            match spec.validate() {
                Err(SimError::InvalidSetting { name, .. }) => name,
                other => panic!("accepted: {other:?}"),
            }
        };
        assert_eq!(bad(&|m| m.rate_hz = 0.0), "mag.rate_hz");
        assert_eq!(bad(&|m| m.resolution_ut = f64::NAN), "mag.resolution_ut");
        assert_eq!(bad(&|m| m.range_ut = 0.01), "mag.range_ut");
        assert_eq!(bad(&|m| m.hard_iron_min_ut = 200.0), "mag.hard_iron_min_ut");
        assert_eq!(
            bad(&|m| m.max_soft_iron_off_diag = 0.2),
            "mag.max_soft_iron_off_diag"
        );
        // A reflection is not a mounting: the frames would not both be right-handed.
        assert_eq!(
            bad(&|m| m.axis_map = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0))),
            "mag.axis_map"
        );
        assert_eq!(bad(&|m| m.field.dip_deg = 91.0), "mag.field.dip_deg");
        assert_eq!(bad(&|m| m.field.norm_ut = 0.0), "mag.field.norm_ut");
        assert!(MagSpec::ak8963_like().validate().is_ok());
        assert_eq!(ak8963_axis_map().determinant(), 1.0);
    }
}
