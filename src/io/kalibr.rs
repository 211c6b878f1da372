//! Files for Kalibr (ethz-asl/kalibr): the `imu.yaml` noise configuration that its camera-IMU
//! calibration reads, and a separate, documented file with our intrinsics in the form of Kalibr's
//! `scale-misalignment` IMU model.
//!
//! # `imu.yaml` ([`imu_yaml`])
//!
//! The keys Kalibr's `ImuParameters` reads (`kalibr_common/ConfigReader.py`):
//! `accelerometer_noise_density` [m/s^2/sqrt(Hz)], `accelerometer_random_walk`
//! [m/s^3/sqrt(Hz)], `gyroscope_noise_density` [rad/s/sqrt(Hz)], `gyroscope_random_walk`
//! [rad/s^2/sqrt(Hz)], `rostopic` and `update_rate` \[Hz\]. All four noise figures are
//! continuous-time densities. Kalibr discretises them itself: the standard deviation of one
//! sample's white noise is `sigma_d = sigma_c * sqrt(update_rate)` (its reader divides by
//! `sqrt(1 / update_rate)`), and a bias random walk grows by `sigma_c / sqrt(update_rate)` a
//! sample (Kalibr's "IMU Noise Model" wiki page; the optimiser uses the continuous value directly,
//! as the weight `1 / sigma_c^2` of its bias splines' motion term). Kalibr refuses a value `<= 0`;
//! [`NoiseModel::validate`] applies that check and also refuses values that are not finite.
//! Kalibr takes one figure per sensor; [`NoiseNotes`] carries comments written above a figure
//! (which axes it comes from, when some show none), so the file says how it was chosen.
//! We write the values as measured. Kalibr users commonly inflate them (x2 to x10) for
//! real-world effects the model leaves out (vibration, temperature, scale errors); that choice
//! is left to the user, and the file's header says so.
//!
//! # The intrinsics file ([`intrinsics_yaml`])
//!
//! Kalibr's `imu.yaml` has no place for intrinsics: with `--imu-models scale-misalignment`
//! Kalibr estimates them itself (starting from identity) and reports them in its results file,
//! under `imu0: accelerometers: M` and `imu0: gyroscopes: M, A, C_gyro_i`. Our file uses that
//! layout, so software written for Kalibr's results can read it, and adds what Kalibr does not
//! report (biases, the nominal scales, the frame rotation `C_i_b`). Kalibr's model
//! (`IccScaledMisalignedImu` in `kalibr_imu_camera_calibration/IccSensors.py`; Rehder et al.,
//! "Extending kalibr: Calibrating the extrinsics of multiple IMUs and of individual axes",
//! ICRA 2016) maps true values in its IMU frame `i` to measurements:
//!
//! ```text
//! alpha = M_a a_i + b_a                                   a_i: specific force [m/s^2]
//! omega = M_g C_gyro_i w_i + A C_gyro_i a_i + b_g         w_i: angular rate [rad/s]
//! ```
//!
//! with `M_a` and `M_g` lower triangular (Kalibr's design variables have the mask
//! `[[1,0,0],[1,1,0],[1,1,1]]`), `C_gyro_i` a rotation from `i` to the gyroscope's frame and `A`
//! a full matrix in (rad/s)/(m/s^2). So `i` has its x axis along the accelerometer's x axis and
//! its y axis in the accelerometer's x-y plane.
//!
//! ## Conversion from our `T K` form
//!
//! Ours maps raw counts to true values in our body frame `b`:
//! `a_b = T_a K_a (r_a - b_a)`, `w_b = T_g K_g (r_g - b_g - G a_b)`
//! ([`crate::calib::model`]), so our direction is the opposite of Kalibr's: `M` corresponds to
//! `(T K)^-1`. Three further differences are settled as follows.
//!
//! - **Units of the measurements.** Kalibr's measurements are in SI units; ours are raw counts.
//!   The file relates true SI values to *raw counts times a stated nominal scale*:
//!   `alpha = s_a r_a` [m/s^2], `omega = s_g r_g` [rad/s], with `s_a`, `s_g` from
//!   [`NominalScales`] and written into the file (`nominal_scale` of each sensor). The
//!   `calibrate` command uses [`NominalScales::from_calibration`], the mean of each sensor's
//!   calibrated scales, so `M` is close to identity. A driver that converts counts with another
//!   scale `s'` needs that sensor's `M`, `A` (gyroscope) and `bias` multiplied by `s' / s`: the
//!   model is linear in the measurement.
//! - **Frames.** Our body frame is the one in which the accelerometer's `T` is upper triangular
//!   (z along the accelerometer's z axis, y in its y-z plane), so `(T_a K_a)^-1` is upper
//!   triangular, not lower. An LQ split (the QR decomposition of the transpose) writes it as
//!   `M_a C_i_b`, `M_a` lower triangular with a positive diagonal and `C_i_b` a rotation,
//!   which is the rotation from our frame into Kalibr's: `v_i = C_i_b v_b` (Kalibr's naming:
//!   `C_x_y` maps coordinates in `y` to coordinates in `x`). It is the identity when `T_a` is,
//!   and of the order of the misalignment angles otherwise. It is written as `C_i_b` (our key,
//!   not Kalibr's); the model above is complete without it, with results in frame `i`.
//!   Multiply by `C_i_b^T` to get our frame back.
//! - **`G` and `A`.** We subtract `G a` from the raw gyroscope reading, so the forward model adds
//!   it: same sign. `G` is in counts per m/s^2 of acceleration in frame `b`, `A` in rad/s per
//!   m/s^2 of acceleration in the gyroscope's frame: `A C_gyro_i a_i = s_g G a_b`.
//!
//! Together, with `b_acc`, `b_gyr` our biases in counts:
//!
//! ```text
//! s_a (T_a K_a)^-1           = M_a C_i_b        (LQ split)
//! s_g (T_g K_g)^-1 C_i_b^T   = M_g C_gyro_i     (LQ split)
//! A   = s_g G C_i_b^T C_gyro_i^T
//! b_a = s_a b_acc,   b_g = s_g b_gyr            [m/s^2], [rad/s]
//! ```
//!
//! Kalibr's biases are time-varying (B-splines) and not reported; ours are constants, written as
//! `bias` of each sensor.
//!
//! # Invariants
//!
//! - `M_a` and `M_g` are exactly lower triangular (the upper entries are written as `0.0`), with
//!   a positive diagonal. The one exception: when `det(s (T K)^-1) < 0` (a negative scale), no
//!   rotation can absorb the reflection and the last diagonal entry is negative.
//! - `C_i_b` and `C_gyro_i` are proper rotations (orthonormal to rounding, determinant +1).
//! - The forward model built from the file maps our calibrated values back to raw counts times
//!   the nominal scale ([`KalibrIntrinsics::measure_acc`], [`KalibrIntrinsics::measure_gyr`];
//!   `tests/kalibr.rs` checks it through the written text to 1e-9 relative).
//!
//! # Numbers
//!
//! Every number is written in its shortest round-trip form, so the file reads back bit for bit,
//! and always as a YAML 1.1 float, which is what Kalibr's PyYAML accepts as a number: PyYAML
//! reads `1e-3` as the *string* `"1e-3"` (its float pattern needs a `.`, and a sign in an
//! exponent), and Kalibr would then fail on it. So `0.001`, `1.0e-5`, `200.0`, `1.0e+20` ([`yaml_float`]):
//! plain decimals for magnitudes in [1e-4, 1e16), as Python's `repr` does, scientific
//! otherwise.

use nalgebra::{Matrix3, Vector3};

use crate::calib::model::{rows, Calibration};

/// Why a Kalibr file cannot be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KalibrError {
    /// A value is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NotFinite { what: &'static str, value: f64 },
    /// Kalibr refuses noise figures and update rates that are zero or negative.
    #[error("{what} must be positive for Kalibr, found {value}")]
    NotPositive { what: &'static str, value: f64 },
    /// The ROS topic is empty.
    #[error("rostopic is empty")]
    EmptyTopic,
    /// A nominal scale is zero (the measured units would be meaningless).
    #[error("the {sensor} nominal scale must be non-zero and finite, found {value}")]
    BadNominalScale { sensor: &'static str, value: f64 },
    /// `T K` of a sensor has no inverse, so there is no model from true values to measurements.
    #[error("the {sensor} matrix T K is singular: no Kalibr M exists")]
    Singular { sensor: &'static str },
}

// ---------------------------------------------------------------------------------------------
// imu.yaml
// ---------------------------------------------------------------------------------------------

/// The noise figures of Kalibr's `imu.yaml`, continuous-time, one number per sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseModel {
    /// White noise density [m/s^2/sqrt(Hz)].
    pub acc_noise_density: f64,
    /// Bias random walk [m/s^3/sqrt(Hz)].
    pub acc_random_walk: f64,
    /// White noise density [rad/s/sqrt(Hz)].
    pub gyr_noise_density: f64,
    /// Bias random walk [rad/s^2/sqrt(Hz)].
    pub gyr_random_walk: f64,
    /// Sample rate of the IMU topic \[Hz\] (Kalibr discretises the densities with it).
    pub update_rate_hz: f64,
    /// The ROS topic of the IMU messages, e.g. `/imu0`.
    pub rostopic: String,
}

impl NoiseModel {
    /// Kalibr's own checks (every noise figure and the update rate `> 0`), plus finiteness and a
    /// non-empty topic. [`imu_yaml`] writes whatever it is given; call this first.
    pub fn validate(&self) -> Result<(), KalibrError> {
        let fields = [
            ("accelerometer_noise_density", self.acc_noise_density),
            ("accelerometer_random_walk", self.acc_random_walk),
            ("gyroscope_noise_density", self.gyr_noise_density),
            ("gyroscope_random_walk", self.gyr_random_walk),
            ("update_rate", self.update_rate_hz),
        ];
        for (what, value) in fields {
            if !value.is_finite() {
                return Err(KalibrError::NotFinite { what, value });
            }
            if value <= 0.0 {
                return Err(KalibrError::NotPositive { what, value });
            }
        }
        if self.rostopic.trim().is_empty() {
            return Err(KalibrError::EmptyTopic);
        }
        Ok(())
    }
}

const IMU_YAML_HEADER: &str = "\
# Kalibr IMU configuration (imu.yaml for kalibr_calibrate_imu_camera), written by imu-dumper.
#
# Continuous-time noise densities, as Kalibr expects them:
#   accelerometer_noise_density  [m/s^2/sqrt(Hz)]    white noise
#   accelerometer_random_walk    [m/s^3/sqrt(Hz)]    bias random walk
#   gyroscope_noise_density      [rad/s/sqrt(Hz)]    white noise
#   gyroscope_random_walk        [rad/s^2/sqrt(Hz)]  bias random walk
#   update_rate                  [Hz]
# Do not enter discrete-time values: Kalibr discretises these itself with update_rate. One
# sample's white noise has the standard deviation sigma_d = sigma_c * sqrt(update_rate); a bias
# random walk grows by sigma_c / sqrt(update_rate) a sample.
#
# These are the values as measured, with no margin. Kalibr users commonly inflate them (x2 to
# x10) for real-world effects the model leaves out (vibration, temperature, scale errors);
# imu-dumper has not done so.
";

/// Comments for the figures of `imu.yaml`, one per key at most, written on the lines above it
/// as `# <key>: <note>`. `None`: no comment.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NoiseNotes {
    pub acc_noise_density: Option<String>,
    pub acc_random_walk: Option<String>,
    pub gyr_noise_density: Option<String>,
    pub gyr_random_walk: Option<String>,
}

/// Kalibr's `imu.yaml` for `m`, in the layout of Kalibr's own example, with a header comment on
/// units and discretisation. Does not validate (see [`NoiseModel::validate`]); a topic that is
/// not a plain ROS name is single-quoted, so the file is always valid YAML.
pub fn imu_yaml(m: &NoiseModel) -> String {
    imu_yaml_with_notes(m, &NoiseNotes::default())
}

/// [`imu_yaml`] with `notes` above their figures. Each line of a note becomes a comment line of
/// its own, so no note can end the comment early and turn into YAML.
pub fn imu_yaml_with_notes(m: &NoiseModel, notes: &NoiseNotes) -> String {
    let mut s = String::from(IMU_YAML_HEADER);
    s.push('\n');
    s.push_str("#Accelerometers\n");
    yaml_entry(
        &mut s,
        "accelerometer_noise_density",
        m.acc_noise_density,
        notes.acc_noise_density.as_deref(),
    );
    yaml_entry(
        &mut s,
        "accelerometer_random_walk",
        m.acc_random_walk,
        notes.acc_random_walk.as_deref(),
    );
    s.push('\n');
    s.push_str("#Gyroscopes\n");
    yaml_entry(
        &mut s,
        "gyroscope_noise_density",
        m.gyr_noise_density,
        notes.gyr_noise_density.as_deref(),
    );
    yaml_entry(
        &mut s,
        "gyroscope_random_walk",
        m.gyr_random_walk,
        notes.gyr_random_walk.as_deref(),
    );
    s.push('\n');
    s.push_str(&format!("rostopic: {}\n", yaml_string(&m.rostopic)));
    s.push_str(&format!("update_rate: {}\n", yaml_float(m.update_rate_hz)));
    s
}

/// `key: value`, after the lines of `note` as comments. YAML 1.1 ends a comment at any of its
/// line breaks (CR, LF, NEL, LS, PS), so the note is split at every one of them.
fn yaml_entry(s: &mut String, key: &str, value: f64, note: Option<&str>) {
    if let Some(note) = note {
        let lines = note
            .split(['\n', '\r', '\u{85}', '\u{2028}', '\u{2029}'])
            .map(str::trim_end)
            .filter(|l| !l.is_empty());
        for (i, line) in lines.enumerate() {
            if i == 0 {
                s.push_str(&format!("# {key}: {line}\n"));
            } else {
                s.push_str(&format!("#   {line}\n"));
            }
        }
    }
    s.push_str(&format!("{key}: {}\n", yaml_float(value)));
}

// ---------------------------------------------------------------------------------------------
// Intrinsics
// ---------------------------------------------------------------------------------------------

/// The scales that turn raw counts into the measured quantities of Kalibr's model:
/// `alpha = acc * r_acc`, `omega = gyr * r_gyr`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalScales {
    /// m/s^2 per raw accelerometer count.
    pub acc: f64,
    /// rad/s per raw gyroscope count.
    pub gyr: f64,
}

impl NominalScales {
    /// The mean of each sensor's three calibrated scales (`K`'s diagonal): `M` is then close to
    /// the identity.
    pub fn from_calibration(cal: &Calibration) -> Self {
        Self {
            acc: cal.acc.scale.mean(),
            gyr: cal.gyr.scale.mean(),
        }
    }
}

/// Our calibration in the terms of Kalibr's `scale-misalignment` model (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalibrIntrinsics {
    /// `M_a`, lower triangular, dimensionless (measured per true m/s^2).
    pub acc_m: Matrix3<f64>,
    /// `b_a` [m/s^2, measured units].
    pub acc_bias: Vector3<f64>,
    /// `M_g`, lower triangular, dimensionless.
    pub gyr_m: Matrix3<f64>,
    /// `A` [(rad/s)/(m/s^2)].
    pub gyr_a: Matrix3<f64>,
    /// `C_gyro_i`: rotation from Kalibr's IMU frame `i` to the gyroscope's frame.
    pub c_gyro_i: Matrix3<f64>,
    /// `b_g` [rad/s, measured units].
    pub gyr_bias: Vector3<f64>,
    /// `C_i_b`: rotation from our body frame `b` to Kalibr's `i` (`v_i = C_i_b v_b`).
    pub c_i_b: Matrix3<f64>,
    /// The measured units.
    pub nominal: NominalScales,
}

impl KalibrIntrinsics {
    /// Convert our `T K` calibration (module doc, "Conversion").
    pub fn from_calibration(
        cal: &Calibration,
        nominal: &NominalScales,
    ) -> Result<Self, KalibrError> {
        for (sensor, value) in [("accelerometer", nominal.acc), ("gyroscope", nominal.gyr)] {
            if !value.is_finite() || value == 0.0 {
                return Err(KalibrError::BadNominalScale { sensor, value });
            }
        }
        check_finite("the accelerometer misalignment T", cal.acc.t.iter())?;
        check_finite("the accelerometer scale K", cal.acc.scale.iter())?;
        check_finite("the accelerometer bias", cal.acc.bias.iter())?;
        check_finite("the gyroscope misalignment T", cal.gyr.t.iter())?;
        check_finite("the gyroscope scale K", cal.gyr.scale.iter())?;
        check_finite("the gyroscope bias", cal.gyr.bias.iter())?;
        check_finite("the gyroscope acceleration sensitivity G", cal.gyr_g.iter())?;

        let inv_a = inverse(&cal.acc.tk(), "accelerometer")?;
        let (acc_m, c_i_b) = lq(&(inv_a * nominal.acc)).ok_or(KalibrError::Singular {
            sensor: "accelerometer",
        })?;
        let inv_g = inverse(&cal.gyr.tk(), "gyroscope")?;
        let (gyr_m, c_gyro_i) =
            lq(&(inv_g * nominal.gyr * c_i_b.transpose())).ok_or(KalibrError::Singular {
                sensor: "gyroscope",
            })?;
        let gyr_a = cal.gyr_g * c_i_b.transpose() * c_gyro_i.transpose() * nominal.gyr;
        Ok(Self {
            acc_m,
            acc_bias: cal.acc.bias * nominal.acc,
            gyr_m,
            gyr_a,
            c_gyro_i,
            gyr_bias: cal.gyr.bias * nominal.gyr,
            c_i_b,
            nominal: *nominal,
        })
    }

    /// Kalibr's accelerometer measurement of the true specific force `a_b` (our frame):
    /// `M_a C_i_b a_b + b_a`, equal to the raw counts times the nominal scale.
    pub fn measure_acc(&self, a_b: &Vector3<f64>) -> Vector3<f64> {
        self.acc_m * (self.c_i_b * a_b) + self.acc_bias
    }

    /// Kalibr's gyroscope measurement of the true rate `w_b` under the true specific force `a_b`
    /// (our frame): `M_g C_gyro_i w_i + A C_gyro_i a_i + b_g` with `x_i = C_i_b x_b`.
    pub fn measure_gyr(&self, w_b: &Vector3<f64>, a_b: &Vector3<f64>) -> Vector3<f64> {
        let (w_i, a_i) = (self.c_i_b * w_b, self.c_i_b * a_b);
        self.gyr_m * (self.c_gyro_i * w_i) + self.gyr_a * (self.c_gyro_i * a_i) + self.gyr_bias
    }

    /// The intrinsics file (module doc): Kalibr's results layout under `imu0:`, with a header
    /// comment stating the model, the conversion and the measured units.
    pub fn to_yaml(&self) -> String {
        let mut s = String::from(INTRINSICS_HEADER);
        s.push('\n');
        s.push_str("imu0:\n");
        s.push_str("  model: scale-misalignment\n");
        s.push_str("  accelerometers:\n");
        push_matrix(&mut s, "    ", "M", &self.acc_m);
        push_vector(&mut s, "    ", "bias", &self.acc_bias, "m/s^2");
        s.push_str(&format!(
            "    nominal_scale: {}  # m/s^2 per raw count\n",
            yaml_float(self.nominal.acc)
        ));
        s.push_str("  gyroscopes:\n");
        push_matrix(&mut s, "    ", "M", &self.gyr_m);
        push_matrix(&mut s, "    ", "A", &self.gyr_a);
        push_matrix(&mut s, "    ", "C_gyro_i", &self.c_gyro_i);
        push_vector(&mut s, "    ", "bias", &self.gyr_bias, "rad/s");
        s.push_str(&format!(
            "    nominal_scale: {}  # rad/s per raw count\n",
            yaml_float(self.nominal.gyr)
        ));
        push_matrix(&mut s, "  ", "C_i_b", &self.c_i_b);
        s
    }
}

/// The intrinsics file for `cal` with measured units `nominal` (see the module doc):
/// [`KalibrIntrinsics::from_calibration`], then [`KalibrIntrinsics::to_yaml`].
pub fn intrinsics_yaml(cal: &Calibration, nominal: &NominalScales) -> Result<String, KalibrError> {
    KalibrIntrinsics::from_calibration(cal, nominal).map(|k| k.to_yaml())
}

const INTRINSICS_HEADER: &str = "\
# IMU intrinsics from imu-dumper (IMU-TK model) in the form of Kalibr's scale-misalignment IMU
# model (kalibr_calibrate_imu_camera --imu-models scale-misalignment; Rehder et al., ICRA 2016),
# in the layout of Kalibr's results. Kalibr's imu.yaml has no place for intrinsics (Kalibr
# estimates them itself, starting from identity); this file is for software that consumes
# Kalibr's results, and for comparison with a Kalibr run.
#
# Kalibr's model, true -> measured, in Kalibr's IMU frame i (a_i specific force [m/s^2], w_i
# angular rate [rad/s]):
#   alpha = M_a a_i + b_a                                  accelerometers: M, bias
#   omega = M_g C_gyro_i w_i + A C_gyro_i a_i + b_g        gyroscopes: M, C_gyro_i, A, bias
# M_a, M_g lower triangular; C_gyro_i the rotation from i to the gyroscope frame; A the
# gyroscope's acceleration sensitivity [(rad/s)/(m/s^2)]. Measured -> true:
#   a_i = M_a^-1 (alpha - b_a)
#   w_i = C_gyro_i^T M_g^-1 (omega - b_g - A C_gyro_i a_i)
#
# Measured units: Kalibr's measurements are in SI units, imu-dumper calibrates raw counts r, so
#   alpha = r_acc * accelerometers.nominal_scale   [m/s^2]
#   omega = r_gyr * gyroscopes.nominal_scale       [rad/s]
# If your driver converts counts with another scale s', multiply that sensor's M, A and bias
# by s' / nominal_scale.
#
# Conversion from imu-dumper's a_b = T_a K_a (r_a - b_acc), w_b = T_g K_g (r_g - b_gyr - G a_b)
# (frame b: the accelerometer's T_a upper triangular; b_acc, b_gyr in counts; G in counts per
# m/s^2), with s_a, s_g the nominal scales:
#   s_a (T_a K_a)^-1          = M_a C_i_b        LQ split: M_a lower triangular, C_i_b a rotation
#   s_g (T_g K_g)^-1 C_i_b^T  = M_g C_gyro_i     LQ split
#   A = s_g G C_i_b^T C_gyro_i^T,   b_a = s_a b_acc,   b_g = s_g b_gyr
# C_i_b rotates imu-dumper's frame into Kalibr's (v_i = C_i_b v_b): i has x along the
# accelerometer's x axis and y in its x-y plane, b has z along its z axis and y in its y-z
# plane. The model above is complete without C_i_b; apply C_i_b^T to express results in b.
#
# Not Kalibr's keys: bias (Kalibr estimates time-varying biases and does not report them; these
# are constant), nominal_scale and C_i_b. Matrices are written row by row.
";

fn check_finite<'a>(
    what: &'static str,
    values: impl Iterator<Item = &'a f64>,
) -> Result<(), KalibrError> {
    for &value in values {
        if !value.is_finite() {
            return Err(KalibrError::NotFinite { what, value });
        }
    }
    Ok(())
}

fn inverse(m: &Matrix3<f64>, sensor: &'static str) -> Result<Matrix3<f64>, KalibrError> {
    m.try_inverse()
        .filter(|inv| inv.iter().all(|v| v.is_finite()))
        .ok_or(KalibrError::Singular { sensor })
}

/// LQ split `m = L Q`: `L` lower triangular with a positive diagonal (the last entry negative
/// when `det m < 0`), `Q` a rotation (determinant +1). From the QR decomposition of `m^T`:
/// `m^T = Q' R` gives `m = R^T Q'^T`. `None` when `m` is singular or not finite.
pub fn lq(m: &Matrix3<f64>) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let det = m.determinant();
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let qr = m.transpose().qr();
    let mut l = qr.r().transpose();
    let mut q = qr.q().transpose();
    // m = L Q = (L D)(D Q) for any D = diag(+-1): choose D to make L's diagonal positive.
    for i in 0..3 {
        if l[(i, i)] < 0.0 {
            l.column_mut(i).neg_mut();
            q.row_mut(i).neg_mut();
        }
    }
    // A reflection cannot be a rotation: move it into L's last column (still lower triangular).
    if q.determinant() < 0.0 {
        l.column_mut(2).neg_mut();
        q.row_mut(2).neg_mut();
    }
    for r in 0..3 {
        for c in (r + 1)..3 {
            l[(r, c)] = 0.0;
        }
    }
    Some((l, q))
}

// ---------------------------------------------------------------------------------------------
// YAML scalars
// ---------------------------------------------------------------------------------------------

/// `v` as a YAML 1.1 float in shortest round-trip form (module doc, "Numbers"): `0.0`,
/// `-0.0123`, `200.0`, `1.8e-5`, `1.0e+20`; `.nan`, `.inf`, `-.inf` for the non-finite.
/// Negative zero is written as `0.0`.
pub fn yaml_float(v: f64) -> String {
    if v.is_nan() {
        return ".nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { ".inf" } else { "-.inf" }.into();
    }
    let v = v + 0.0;
    if v == 0.0 {
        return "0.0".into();
    }
    if (1e-4..1e16).contains(&v.abs()) {
        // Display is the shortest round-trip decimal and never uses an exponent.
        let s = format!("{v}");
        return if s.contains('.') { s } else { s + ".0" };
    }
    let s = format!("{v:e}");
    let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
    let mantissa = if mantissa.contains('.') {
        mantissa.to_string()
    } else {
        format!("{mantissa}.0")
    };
    let sign = if exponent.starts_with('-') { "" } else { "+" };
    format!("{mantissa}e{sign}{exponent}")
}

/// A plain scalar when `s` is a ROS graph name (letters, digits, `_`, `/`, `~`, not starting
/// with a digit), else single-quoted (quotes doubled), so any topic stays a YAML string.
fn yaml_string(s: &str) -> String {
    let plain = s
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '~'))
        && s.chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || matches!(c, '/' | '~' | '_'));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "''"))
    }
}

fn flow_list(values: &[f64]) -> String {
    let cells: Vec<String> = values.iter().map(|v| yaml_float(*v)).collect();
    format!("[{}]", cells.join(", "))
}

/// `key:` and one flow-style row a line, as Kalibr's results write matrices.
fn push_matrix(s: &mut String, indent: &str, key: &str, m: &Matrix3<f64>) {
    s.push_str(&format!("{indent}{key}:\n"));
    for row in rows(m) {
        s.push_str(&format!("{indent}- {}\n", flow_list(&row)));
    }
}

fn push_vector(s: &mut String, indent: &str, key: &str, v: &Vector3<f64>, unit: &str) {
    s.push_str(&format!(
        "{indent}{key}: {}  # {unit}\n",
        flow_list(&[v.x, v.y, v.z])
    ));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::model::TriadParams;

    fn fixture() -> Calibration {
        Calibration {
            acc: TriadParams {
                t: Matrix3::new(1.0, -0.0123, 0.0089, 0.0, 1.0, 0.0041, 0.0, 0.0, 1.0),
                scale: Vector3::new(5.981e-4, 6.012e-4, 5.953e-4),
                bias: Vector3::new(123.4, -56.7, 250.1),
            },
            gyr: TriadParams {
                t: Matrix3::new(
                    1.0, 0.0071, -0.0052, -0.0033, 1.0, 0.0094, 0.0061, -0.0027, 1.0,
                ),
                scale: Vector3::new(1.3323e-4, 1.3290e-4, 1.3351e-4),
                bias: Vector3::new(-12.5, 7.25, 3.0),
            },
            gyr_g: Matrix3::new(
                0.021, -0.004, 0.011, 0.003, 0.017, -0.008, -0.012, 0.006, 0.025,
            ),
        }
    }

    fn assert_rotation(q: &Matrix3<f64>) {
        assert!((q * q.transpose() - Matrix3::identity()).abs().max() < 1e-15);
        assert!((q.determinant() - 1.0).abs() < 1e-15);
    }

    fn assert_lower(l: &Matrix3<f64>) {
        for r in 0..3 {
            for c in (r + 1)..3 {
                assert_eq!(l[(r, c)], 0.0, "entry ({r}, {c}) of {l}");
            }
        }
    }

    #[test]
    fn lq_splits_upper_general_and_reflecting_matrices() {
        let upper = Matrix3::new(1.2, -0.3, 0.05, 0.0, 0.9, 0.02, 0.0, 0.0, 1.1);
        let general = Matrix3::new(0.9, 0.02, -0.01, 0.03, 1.1, 0.04, -0.02, 0.05, 1.0);
        let reflecting = Matrix3::new(1.0, 0.1, 0.0, 0.0, -1.0, 0.2, 0.0, 0.0, 1.0);
        for m in [upper, general, reflecting] {
            let (l, q) = lq(&m).expect("invertible");
            assert_lower(&l);
            assert_rotation(&q);
            assert!((l * q - m).abs().max() < 1e-15, "{m}");
            assert!(l[(0, 0)] > 0.0 && l[(1, 1)] > 0.0);
            assert_eq!(l[(2, 2)] > 0.0, m.determinant() > 0.0);
        }
        assert!(lq(&Matrix3::zeros()).is_none());
        assert!(lq(&Matrix3::from_element(f64::NAN)).is_none());
    }

    #[test]
    fn diagonal_misalignment_needs_no_frame_rotation() {
        let mut cal = fixture();
        cal.acc.t = Matrix3::identity();
        let k = KalibrIntrinsics::from_calibration(
            &cal,
            &NominalScales {
                acc: 6e-4,
                gyr: 1.3e-4,
            },
        )
        .unwrap();
        assert!((k.c_i_b - Matrix3::identity()).abs().max() < 1e-15);
        for i in 0..3 {
            let want = 6e-4 / cal.acc.scale[i];
            assert!((k.acc_m[(i, i)] - want).abs() < 1e-15 * want);
        }
    }

    #[test]
    fn the_forward_model_returns_raw_counts_times_the_nominal_scale() {
        let cal = fixture();
        let nominal = NominalScales::from_calibration(&cal);
        let k = KalibrIntrinsics::from_calibration(&cal, &nominal).unwrap();
        assert_lower(&k.acc_m);
        assert_lower(&k.gyr_m);
        assert_rotation(&k.c_i_b);
        assert_rotation(&k.c_gyro_i);
        // The frames do differ: T_a is upper triangular, Kalibr's M_a lower.
        assert!((k.c_i_b - Matrix3::identity()).abs().max() > 1e-3);
        for (ra, rg) in [
            (
                Vector3::new(100.0, -16000.0, 300.0),
                Vector3::new(50.0, -20.0, 900.0),
            ),
            (
                Vector3::new(16500.0, 10.0, -40.0),
                Vector3::new(-3000.0, 0.0, 12.0),
            ),
        ] {
            let a = cal.apply_acc(&ra);
            let w = cal.apply_gyr(&rg, &a);
            let (alpha, omega) = (k.measure_acc(&a), k.measure_gyr(&w, &a));
            assert!((alpha - ra * nominal.acc).norm() < 1e-12 * (ra * nominal.acc).norm());
            assert!((omega - rg * nominal.gyr).norm() < 1e-12 * (rg * nominal.gyr).norm());
        }
    }

    #[test]
    fn nominal_scale_is_the_mean_scale() {
        let cal = fixture();
        let n = NominalScales::from_calibration(&cal);
        assert!((n.acc - (5.981e-4 + 6.012e-4 + 5.953e-4) / 3.0).abs() < 1e-19);
        assert!((n.gyr - (1.3323e-4 + 1.3290e-4 + 1.3351e-4) / 3.0).abs() < 1e-19);
    }

    #[test]
    fn bad_inputs_are_refused() {
        let cal = fixture();
        let ok = NominalScales {
            acc: 6e-4,
            gyr: 1.3e-4,
        };
        let bad = NominalScales { acc: 0.0, ..ok };
        assert!(matches!(
            intrinsics_yaml(&cal, &bad),
            Err(KalibrError::BadNominalScale {
                sensor: "accelerometer",
                ..
            })
        ));
        let mut c = cal;
        c.gyr.scale.y = 0.0;
        assert_eq!(
            intrinsics_yaml(&c, &ok),
            Err(KalibrError::Singular {
                sensor: "gyroscope"
            })
        );
        let mut c = cal;
        c.gyr_g[(1, 2)] = f64::INFINITY;
        assert!(matches!(
            intrinsics_yaml(&c, &ok),
            Err(KalibrError::NotFinite { .. })
        ));
    }

    /// PyYAML's YAML 1.1 float pattern (`[-+]?[0-9][0-9_]*\.[0-9_]*([eE][-+][0-9]+)?`, without
    /// the underscores we never write): what Kalibr reads as a number.
    fn is_yaml11_float(s: &str) -> bool {
        let s = s.strip_prefix('-').unwrap_or(s);
        let (mantissa, exponent) = match s.split_once('e') {
            Some((m, e)) => (m, Some(e)),
            None => (s, None),
        };
        let Some((int, frac)) = mantissa.split_once('.') else {
            return false;
        };
        let digits = |t: &str| t.chars().all(|c| c.is_ascii_digit());
        let exp_ok = exponent.is_none_or(|e| {
            (e.starts_with('-') || e.starts_with('+')) && e.len() > 1 && digits(&e[1..])
        });
        !int.is_empty() && digits(int) && digits(frac) && exp_ok
    }

    #[test]
    fn floats_round_trip_and_are_yaml11_floats() {
        let cases = [
            (0.0, "0.0"),
            (-0.0, "0.0"),
            (1.0, "1.0"),
            (200.0, "200.0"),
            (-0.0123, "-0.0123"),
            (1e-4, "0.0001"),
            (9.99e-5, "9.99e-5"),
            (1.2431490829218913e-5, "1.2431490829218913e-5"),
            (1e-20, "1.0e-20"),
            (1e16, "1.0e+16"),
            (123456789012345.6, "123456789012345.6"),
        ];
        for (v, want) in cases {
            let s = yaml_float(v);
            assert_eq!(s, want, "{v:e}");
            assert!(is_yaml11_float(&s), "{s}");
            assert_eq!(s.parse::<f64>().unwrap(), v + 0.0, "{s}");
        }
        for v in [
            std::f64::consts::PI,
            -5.981e-4,
            f64::MIN_POSITIVE,
            f64::MAX,
            0.1 + 0.2,
        ] {
            let s = yaml_float(v);
            assert!(is_yaml11_float(&s), "{s}");
            assert_eq!(s.parse::<f64>().unwrap(), v, "{s}");
        }
        assert!(!is_yaml11_float("1e-3") && !is_yaml11_float("1.0e3") && !is_yaml11_float("2"));
    }

    #[test]
    fn topics_that_are_not_ros_names_are_quoted() {
        assert_eq!(yaml_string("/imu0"), "/imu0");
        assert_eq!(yaml_string("~imu/data_raw"), "~imu/data_raw");
        assert_eq!(yaml_string("imu #1"), "'imu #1'");
        assert_eq!(yaml_string("it's"), "'it''s'");
        assert_eq!(yaml_string("0imu"), "'0imu'");
        assert_eq!(yaml_string(""), "''");
    }

    #[test]
    fn kalibr_refuses_what_validate_refuses() {
        let good = NoiseModel {
            acc_noise_density: 1.86e-3,
            acc_random_walk: 4.33e-4,
            gyr_noise_density: 1.87e-4,
            gyr_random_walk: 2.66e-5,
            update_rate_hz: 200.0,
            rostopic: "/imu0".into(),
        };
        assert_eq!(good.validate(), Ok(()));
        let e = NoiseModel {
            gyr_random_walk: 0.0,
            ..good.clone()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("gyroscope_random_walk"), "{e}");
        let e = NoiseModel {
            update_rate_hz: f64::NAN,
            ..good.clone()
        }
        .validate()
        .unwrap_err();
        assert!(matches!(
            e,
            KalibrError::NotFinite {
                what: "update_rate",
                ..
            }
        ));
        assert_eq!(
            NoiseModel {
                rostopic: " ".into(),
                ..good
            }
            .validate(),
            Err(KalibrError::EmptyTopic)
        );
    }

    #[test]
    fn notes_are_comments_above_their_key_and_never_yaml() {
        let m = NoiseModel {
            acc_noise_density: 2.08e-3,
            acc_random_walk: 1.139e-4,
            gyr_noise_density: 1.24e-4,
            gyr_random_walk: 1.98e-5,
            update_rate_hz: 100.0,
            rostopic: "/imu0".into(),
        };
        let plain = imu_yaml(&m);
        assert_eq!(imu_yaml_with_notes(&m, &NoiseNotes::default()), plain);
        let notes = NoiseNotes {
            acc_random_walk: Some("largest of x, z; y shows no +1/2 slope".into()),
            gyr_noise_density: Some("two\nlines\rgyroscope_random_walk: 1.0\u{2028}x: 2".into()),
            ..NoiseNotes::default()
        };
        let text = imu_yaml_with_notes(&m, &notes);
        assert!(text.contains(
            "# accelerometer_random_walk: largest of x, z; y shows no +1/2 slope\n\
             accelerometer_random_walk: 0.0001139\n"
        ));
        assert!(text.contains(
            "# gyroscope_noise_density: two\n#   lines\n#   gyroscope_random_walk: 1.0\n#   x: 2\n\
             gyroscope_noise_density: 0.000124\n"
        ));
        // Nothing but comments was added: the same YAML lines in the same order.
        let yaml = |t: &str| -> Vec<String> {
            t.lines()
                .filter(|l| !l.starts_with('#'))
                .map(str::to_owned)
                .collect()
        };
        assert_eq!(yaml(&text), yaml(&plain));
        assert!(!text.contains('\r') && !text.contains('\u{2028}'));
    }
}
