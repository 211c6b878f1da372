//! Scoring a magnetometer calibration on a closed-loop test recording, without a truth.
//!
//! A Madgwick filter (calibrated accelerometer and gyroscope) tracks the attitude: its tilt
//! from gravity, its heading by integrating the gyroscope. Each calibrated magnetometer reading
//! is turned into the filter's world frame; the angle of its horizontal part is the compass
//! heading's offset from the gyroscope's. With a right calibration that offset stays where it
//! was at the start whatever the IMU does; hard iron, soft iron or a wrong rotation to the
//! accelerometer's frame make it swing with the attitude. The heading error of a reading is its
//! offset's difference from the offset of the start (the circular mean over the first second
//! after the filter's convergence time); the score is its RMS and maximum over the recording.
//! The gyroscope's own drift over a test (a calibrated one: tenths of a degree in 100 s) is in
//! it too: compare calibrations on the same recording, or against the true parameters on a
//! simulated one.
//!
//! The same pass gives the truth-free figures of the field: how much its norm and its dip vary
//! over the recording after calibration.
//!
//! Pure: a calibration, a recording and its magnetometer in, a [`HeadingScore`] out.

use serde::Serialize;

use super::closed_loop::EvalOptions;
use super::madgwick::Madgwick;
use crate::calib::mag::MagParams;
use crate::calib::model::Calibration;
use crate::sample::{MagRecording, Recording};

/// Seconds after the convergence time over which the starting offset is averaged.
const REFERENCE_S: f64 = 1.0;

/// One scored reading: its time, heading error (degrees), the field's norm and dip (degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scored {
    pub t_s: f64,
    pub heading_deg: f64,
    pub norm: f64,
    pub dip_deg: f64,
}

/// What a magnetometer calibration does on one test recording.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeadingScore {
    /// RMS of the heading error over the scored readings, degrees.
    pub heading_rms_deg: f64,
    /// Largest heading error, degrees.
    pub heading_max_deg: f64,
    /// RMS of the readings' norms about their mean, percent of the mean.
    pub norm_spread_percent: f64,
    /// RMS of the readings' dips about their mean, degrees.
    pub dip_spread_deg: f64,
    /// Readings scored.
    pub n: usize,
}

/// The heading error of every magnetometer reading after the filter's convergence time
/// (`opts.discard_s`), with its time, and the field's norm and dip of each; `None` when no
/// reading falls after the convergence time.
pub fn heading_errors(
    cal: &Calibration,
    mag: &MagParams,
    rec: &Recording,
    readings: &MagRecording,
    opts: &EvalOptions,
) -> Option<Vec<Scored>> {
    let t0 = *rec.t_s.first()?;
    let acc0 = cal.apply_acc(&rec.acc_raw[0]);
    let mut filter =
        Madgwick::levelled(opts.beta, &acc0).starting_rate(&cal.apply_gyr(&rec.gyr_raw[0], &acc0));
    let mut out = Vec::new();
    let mut m = readings.t_s.partition_point(|t| *t < t0);
    for i in 0..rec.len() {
        if i > 0 {
            let acc = cal.apply_acc(&rec.acc_raw[i]);
            let w = cal.apply_gyr(&rec.gyr_raw[i], &acc);
            filter.update(&w, &acc, rec.t_s[i] - rec.t_s[i - 1]);
        }
        let next = rec.t_s.get(i + 1).copied().unwrap_or(f64::INFINITY);
        while m < readings.len() && readings.t_s[m] < next {
            let t = readings.t_s[m];
            let h = filter.to_world(&mag.apply(&readings.mag_raw[m]));
            m += 1;
            let n = h.norm();
            if t - t0 < opts.discard_s || !(n > 0.0 && n.is_finite()) {
                continue;
            }
            let offset = h.y.atan2(h.x).to_degrees();
            let dip = (-h.z / n).clamp(-1.0, 1.0).asin().to_degrees();
            out.push(Scored {
                t_s: t,
                heading_deg: offset,
                norm: n,
                dip_deg: dip,
            });
        }
    }
    if out.is_empty() {
        return None;
    }
    let start = out[0].t_s;
    let (s, c) =
        out.iter()
            .filter(|r| r.t_s - start <= REFERENCE_S)
            .fold((0.0, 0.0), |(s, c), r| {
                let a = r.heading_deg.to_radians();
                (s + a.sin(), c + a.cos())
            });
    let reference = s.atan2(c).to_degrees();
    for r in &mut out {
        r.heading_deg = wrap_deg(r.heading_deg - reference);
    }
    Some(out)
}

/// [`heading_errors`] summarised.
pub fn score(
    cal: &Calibration,
    mag: &MagParams,
    rec: &Recording,
    readings: &MagRecording,
    opts: &EvalOptions,
) -> Option<HeadingScore> {
    let e = heading_errors(cal, mag, rec, readings, opts)?;
    let n = e.len() as f64;
    let mean_spread = |v: &dyn Fn(&Scored) -> f64| {
        let mean = e.iter().map(v).sum::<f64>() / n;
        let spread = (e.iter().map(|r| (v(r) - mean).powi(2)).sum::<f64>() / n).sqrt();
        (mean, spread)
    };
    let (norm_mean, norm_spread) = mean_spread(&|r| r.norm);
    let (_, dip_spread) = mean_spread(&|r| r.dip_deg);
    Some(HeadingScore {
        heading_rms_deg: (e.iter().map(|r| r.heading_deg.powi(2)).sum::<f64>() / n).sqrt(),
        heading_max_deg: e.iter().map(|r| r.heading_deg.abs()).fold(0.0, f64::max),
        norm_spread_percent: 100.0 * norm_spread / norm_mean,
        dip_spread_deg: dip_spread,
        n: e.len(),
    })
}

/// The RMS difference of two calibrations' heading errors on the same readings (a
/// calibration against the true parameters: what the calibration costs beyond the noise,
/// which both share).
pub fn rms_difference(a: &[Scored], b: &[Scored]) -> Option<f64> {
    if a.len() != b.len() || a.is_empty() {
        return None;
    }
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| wrap_deg(x.heading_deg - y.heading_deg).powi(2))
        .sum();
    Some((s / a.len() as f64).sqrt())
}

/// The parameters of a magnetometer taken as it reads: no hard or soft iron, its axes the
/// accelerometer's (the uncalibrated baseline).
pub fn uncalibrated(field_norm: f64) -> MagParams {
    MagParams {
        hard_iron: nalgebra::Vector3::zeros(),
        soft_iron: nalgebra::Matrix3::identity(),
        rotation: nalgebra::Matrix3::identity(),
        field_norm,
        dip_rad: 0.0,
    }
}

fn wrap_deg(a: f64) -> f64 {
    (a + 180.0).rem_euclid(360.0) - 180.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::model::TriadParams;
    use crate::sample::Sample;
    use nalgebra::{Matrix3, Rotation3, Vector3};

    /// 30 s still, then a turn about z and a tilt, 100 Hz, ideal sensors in SI units; the
    /// magnetometer reads the field through `a` (readings `a h + o`).
    fn session(a: &Matrix3<f64>, o: &Vector3<f64>) -> (Recording, MagRecording) {
        let h_w = Vector3::new(20.0, 0.0, -40.0);
        let mut rec = Recording::default();
        let mut mag = MagRecording::default();
        let mut r = Matrix3::identity();
        let dt = 0.01;
        for k in 0..6000 {
            let t = k as f64 * dt;
            let w = if (3000..3400).contains(&k) {
                Vector3::new(0.0, 0.0, 0.8)
            } else if (4000..4300).contains(&k) {
                Vector3::new(0.6, 0.2, 0.0)
            } else {
                Vector3::zeros()
            };
            rec.push(Sample {
                t_s: t,
                acc_raw: r.transpose() * Vector3::new(0.0, 0.0, 9.81),
                gyr_raw: w,
            });
            mag.push(t + 0.004, a * (r.transpose() * h_w) + o);
            r *= Rotation3::new(w * dt).into_inner();
        }
        (rec, mag)
    }

    fn ideal() -> Calibration {
        Calibration {
            acc: TriadParams::identity(),
            gyr: TriadParams::identity(),
            gyr_g: Matrix3::zeros(),
        }
    }

    #[test]
    fn a_right_calibration_keeps_the_heading_and_a_raw_magnetometer_does_not() {
        let swap = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
        let d = Matrix3::new(1.05, 0.02, 0.0, 0.02, 0.96, 0.01, 0.0, 0.01, 1.0);
        let a = d * swap;
        let o = Vector3::new(60.0, -30.0, 45.0);
        let (rec, mag) = session(&a, &o);
        let truth = MagParams::from_correction(&a.try_inverse().unwrap(), o, 44.7, 1.1).unwrap();
        let opts = EvalOptions {
            beta: 0.0,
            discard_s: 1.0,
            ..EvalOptions::default()
        };
        let good = score(&ideal(), &truth, &rec, &mag, &opts).unwrap();
        // Without noise and with the gyroscope integrated (beta 0), what is left is the 4 ms
        // between a reading and the filter's sample (0.8 rad/s * 4 ms = 0.18 deg at most) and
        // the filter's interpolation of the rates where they jump (half a step, 0.23 deg).
        assert!(
            good.heading_rms_deg < 0.15 && good.heading_max_deg < 0.5,
            "{good:?}"
        );
        assert!(
            good.norm_spread_percent < 1e-6 && good.dip_spread_deg < 0.2,
            "{good:?}"
        );
        let raw = score(&ideal(), &uncalibrated(1.0), &rec, &mag, &opts).unwrap();
        assert!(raw.heading_rms_deg > 10.0, "{raw:?}");
        assert!(raw.norm_spread_percent > 10.0, "{raw:?}");
    }

    #[test]
    fn the_difference_of_two_calibrations_cancels_what_they_share() {
        let (rec, mag) = session(&Matrix3::identity(), &Vector3::zeros());
        let truth =
            MagParams::from_correction(&Matrix3::identity(), Vector3::zeros(), 44.7, 1.1).unwrap();
        let mut off = truth;
        off.rotation = Rotation3::from_euler_angles(0.0, 0.0, 0.01).into_inner();
        let opts = EvalOptions {
            beta: 0.0,
            discard_s: 1.0,
            ..EvalOptions::default()
        };
        let a = heading_errors(&ideal(), &truth, &rec, &mag, &opts).unwrap();
        let b = heading_errors(&ideal(), &off, &rec, &mag, &opts).unwrap();
        // A rotation of 0.57 deg about the accelerometer's z is taken out with the start's
        // offset while the board is level, and shows once it tilts: of the rotation's size.
        let d = rms_difference(&a, &b).unwrap();
        assert!(d > 0.1 && d < 1.2, "{d}");
        assert_eq!(rms_difference(&a, &a), Some(0.0));
    }
}
