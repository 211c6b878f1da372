//! What the magnetometer's calibration reads off a finished accelerometer and gyroscope
//! calibration: one [`MagPose`] per still core (the magnetometer's mean reading, the
//! calibrated gravity direction) and the rotations between them from the calibrated gyroscope.
//!
//! Invariants:
//! - poses are in time order, each with at least [`MIN_POSE_SAMPLES`] magnetometer readings;
//! - `to_chain_start` of a pose rotates vectors in its body frame into the body frame of the
//!   first pose of its chain; a chain breaks where the rotation between two poses cannot be
//!   integrated (a gap in the data, a pose change longer than [`MAX_TURN_S`]), so rotations
//!   are only ever compared within one chain.

use nalgebra::{Matrix3, Vector3};

use crate::calib::model::Calibration;
use crate::calib::quality;
use crate::calib::rotation;
use crate::sample::{MagRecording, Recording};

/// Fewest magnetometer readings in a still core for its mean to count as a pose.
pub const MIN_POSE_SAMPLES: usize = 5;
/// A pose change longer than this is not integrated (the gyroscope stage's limit too).
pub const MAX_TURN_S: f64 = 20.0;
/// A step longer than this many median periods is a gap, never integrated across.
const GAP_FACTOR: f64 = 4.0;

/// One still pose as the magnetometer's calibration sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct MagPose {
    /// The still core, seconds from the first sample.
    pub span_s: (f64, f64),
    /// Mean magnetometer reading, raw units.
    pub mean_raw: Vector3<f64>,
    /// Per-axis sample variance of the readings, raw units squared.
    pub var_raw: Vector3<f64>,
    /// Readings averaged.
    pub n: usize,
    /// Readings that look clipped (saturated).
    pub clipped: usize,
    /// Unit "up" in the body frame: the calibrated accelerometer's mean direction.
    pub up: Vector3<f64>,
    /// Which chain of integrable rotations the pose belongs to.
    pub chain: usize,
    /// Body frame of this pose to the body frame of its chain's first pose.
    pub to_chain_start: Matrix3<f64>,
}

impl MagPose {
    /// The middle of the still core, seconds.
    pub fn at_s(&self) -> f64 {
        0.5 * (self.span_s.0 + self.span_s.1)
    }
}

/// The rotation that takes a world-fixed vector seen in pose `i`'s body frame to pose `j`'s
/// (both of one chain).
pub fn turn(poses: &[MagPose], i: usize, j: usize) -> Matrix3<f64> {
    poses[j].to_chain_start.transpose() * poses[i].to_chain_start
}

/// The poses of a calibrated session: the magnetometer readings of every still core
/// (`cores_s`, time order), the calibrated gravity direction and the rotations between cores.
/// Cores with fewer than [`MIN_POSE_SAMPLES`] readings are left out (the chain goes on across
/// them: the rotation is integrated from the last pose kept).
pub fn extract(
    rec: &Recording,
    cal: &Calibration,
    cores_s: &[(f64, f64)],
    mag: &MagRecording,
) -> Vec<MagPose> {
    let clipped = quality::clipped_mask(&mag.mag_raw, |_| true);
    let max_step_s = rec.median_period_s().unwrap_or(f64::INFINITY) * GAP_FACTOR;
    let mut poses: Vec<MagPose> = Vec::new();
    let mut chain = 0;
    for &(a, b) in cores_s {
        let m = mag.range(a, b);
        if m.len() < MIN_POSE_SAMPLES {
            continue;
        }
        let imu = rec.t_s.partition_point(|t| *t < a)..rec.t_s.partition_point(|t| *t <= b);
        if imu.is_empty() {
            continue;
        }
        let (mean_raw, var_raw) = mean_var(&mag.mag_raw[m.clone()]);
        let acc: Vector3<f64> = imu
            .clone()
            .map(|i| cal.apply_acc(&rec.acc_raw[i]))
            .sum::<Vector3<f64>>();
        let Some(up) = acc.try_normalize(0.0) else {
            continue;
        };
        let to_chain_start = match poses.last() {
            None => Matrix3::identity(),
            Some(prev) => {
                let from = rec
                    .t_s
                    .partition_point(|t| *t <= prev.span_s.1)
                    .saturating_sub(1);
                match integrate(rec, cal, from, imu.start, max_step_s) {
                    Some(q) => prev.to_chain_start * q,
                    None => {
                        chain += 1;
                        Matrix3::identity()
                    }
                }
            }
        };
        poses.push(MagPose {
            span_s: (a, b),
            mean_raw,
            var_raw,
            n: m.len(),
            clipped: clipped[m].iter().filter(|c| **c).count(),
            up,
            chain,
            to_chain_start,
        });
    }
    poses
}

/// The body rotation from sample `from` to sample `to` (body at `to` into body at `from`) of
/// the calibrated gyroscope, or `None` across a gap or over too long a time.
fn integrate(
    rec: &Recording,
    cal: &Calibration,
    from: usize,
    to: usize,
    max_step_s: f64,
) -> Option<Matrix3<f64>> {
    if to <= from || to >= rec.len() || rec.t_s[to] - rec.t_s[from] > MAX_TURN_S {
        return None;
    }
    let rate = |i: usize| {
        let acc = cal.apply_acc(&rec.acc_raw[i]);
        cal.apply_gyr(&rec.gyr_raw[i], &acc)
    };
    let mut q = rotation::IDENTITY;
    let mut w0 = rate(from);
    for i in from..to {
        let dt = rec.t_s[i + 1] - rec.t_s[i];
        if !(dt > 0.0 && dt <= max_step_s) {
            return None;
        }
        let w1 = rate(i + 1);
        q = rotation::rk4_step(&q, &w0, &w1, dt);
        w0 = w1;
    }
    Some(rotation::to_matrix(&q))
}

fn mean_var(v: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<Vector3<f64>>() / n;
    let var = v
        .iter()
        .map(|x| (x - mean).component_mul(&(x - mean)))
        .sum::<Vector3<f64>>()
        / (n - 1.0).max(1.0);
    (mean, var)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still_then_turn() -> (Recording, MagRecording) {
        // 1 s still, 1 s turning about z at 90 deg/s, 1 s still; 100 Hz.
        let mut rec = Recording::default();
        let mut mag = MagRecording::default();
        let w = std::f64::consts::FRAC_PI_2;
        for k in 0..300 {
            let t = k as f64 * 0.01;
            let rate = if (100..200).contains(&k) { w } else { 0.0 };
            rec.push(crate::sample::Sample {
                t_s: t,
                acc_raw: Vector3::new(0.0, 0.0, 9.81),
                gyr_raw: Vector3::new(0.0, 0.0, rate),
            });
            if k % 2 == 0 {
                let yaw = if k < 200 { 0.0 } else { w };
                let h = Vector3::new(yaw.cos() * 20.0, -yaw.sin() * 20.0, -40.0);
                mag.push(t, h);
            }
        }
        (rec, mag)
    }

    #[test]
    fn poses_carry_the_gyroscope_rotation_between_them() {
        let (rec, mag) = still_then_turn();
        let cal = Calibration {
            acc: crate::calib::TriadParams::identity(),
            gyr: crate::calib::TriadParams::identity(),
            gyr_g: Matrix3::zeros(),
        };
        let poses = extract(&rec, &cal, &[(0.0, 0.98), (2.0, 2.99)], &mag);
        assert_eq!(poses.len(), 2);
        assert_eq!(poses[0].n, 49);
        assert!((poses[0].up - Vector3::z()).norm() < 1e-12);
        // The field seen in pose 0, turned into pose 1's frame, is what pose 1 reads.
        let t = turn(&poses, 0, 1);
        let predicted = t * poses[0].mean_raw;
        assert!(
            (predicted - poses[1].mean_raw).norm() < 1e-6 * 45.0,
            "{predicted} vs {}",
            poses[1].mean_raw
        );
        assert_eq!(poses[0].chain, poses[1].chain);
    }

    #[test]
    fn a_gap_breaks_the_chain_and_a_short_core_is_no_pose() {
        let (mut rec, mut mag) = still_then_turn();
        for t in rec.t_s.iter_mut().chain(mag.t_s.iter_mut()) {
            if *t > 1.495 {
                *t += 1.0;
            }
        }
        let cal = Calibration {
            acc: crate::calib::TriadParams::identity(),
            gyr: crate::calib::TriadParams::identity(),
            gyr_g: Matrix3::zeros(),
        };
        let poses = extract(&rec, &cal, &[(0.0, 0.98), (1.0, 1.05), (3.0, 3.99)], &mag);
        assert_eq!(poses.len(), 2, "the 50 ms core holds too few readings");
        assert_ne!(poses[0].chain, poses[1].chain);
    }
}
