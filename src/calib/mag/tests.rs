//! The magnetometer's fit on synthetic poses with a known truth: AK8963-like noise (3.3 counts
//! a reading, 300 readings a pose: 0.19 counts on a field of 333 counts, 5.8e-4 of it), an
//! MPU-9250's axis swap, hard iron twice the field, a few percent of soft iron, and turns with
//! the error of a calibrated gyroscope (1e-4 rad a turn).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::poses::MagPose;
use super::*;

const FIELD: f64 = 333.0;
const DIP_DEG: f64 = 60.0;
const READING_NOISE: f64 = 3.3;
const READINGS: usize = 300;
const TURN_NOISE_RAD: f64 = 1e-4;

struct Truth {
    params: MagParams,
    /// Readings `m = a h + o` of the body field `h`.
    a: Matrix3<f64>,
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample(StandardNormal)
}

fn small_rotation(rng: &mut ChaCha8Rng, sigma: f64) -> Matrix3<f64> {
    let v = Vector3::new(gauss(rng), gauss(rng), gauss(rng)) * sigma;
    Rotation3::new(v).into_inner()
}

fn truth(rng: &mut ChaCha8Rng) -> Truth {
    let swap = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    // acc frame to mag frame: the swap after a small misalignment
    let r_ma = swap * small_rotation(rng, 0.01);
    let mut d = Matrix3::identity();
    for r in 0..3 {
        d[(r, r)] += 0.05 * (2.0 * rng.random::<f64>() - 1.0);
        for c in r + 1..3 {
            let v = 0.03 * (2.0 * rng.random::<f64>() - 1.0);
            d[(r, c)] = v;
            d[(c, r)] = v;
        }
    }
    let o = Vector3::new(gauss(rng), gauss(rng), gauss(rng)).normalize() * 2.0 * FIELD;
    let a = d * r_ma;
    let params = MagParams::from_correction(
        &a.try_inverse().expect("invertible"),
        o,
        FIELD,
        DIP_DEG.to_radians(),
    )
    .expect("a valid truth");
    Truth { params, a }
}

/// `n` poses at random orientations, body to world.
fn orientations(rng: &mut ChaCha8Rng, n: usize) -> Vec<Matrix3<f64>> {
    (0..n)
        .map(|_| {
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                gauss(rng),
                gauss(rng),
                gauss(rng),
                gauss(rng),
            ));
            q.to_rotation_matrix().into_inner()
        })
        .collect()
}

/// Poses seen by the truth's magnetometer; `disturb[k]` adds a world field to pose `k`.
fn session(
    rng: &mut ChaCha8Rng,
    t: &Truth,
    c: &[Matrix3<f64>],
    disturb: &[(usize, Vector3<f64>)],
) -> Vec<MagPose> {
    let dip = DIP_DEG.to_radians();
    let h_w = Vector3::new(dip.cos(), 0.0, -dip.sin()) * FIELD;
    let mut chain = Matrix3::identity();
    let mut poses: Vec<MagPose> = Vec::new();
    for (k, ck) in c.iter().enumerate() {
        let extra = disturb
            .iter()
            .find(|(i, _)| *i == k)
            .map_or(Vector3::zeros(), |(_, v)| *v);
        let h_b = ck.transpose() * (h_w + extra);
        let noise = Vector3::new(gauss(rng), gauss(rng), gauss(rng)) * READING_NOISE
            / (READINGS as f64).sqrt();
        if k > 0 {
            // The gyroscope's rotation from this body frame to the previous one, a little off.
            chain = chain * c[k - 1].transpose() * ck * small_rotation(rng, TURN_NOISE_RAD);
        }
        poses.push(MagPose {
            span_s: (5.0 * k as f64, 5.0 * k as f64 + 3.0),
            mean_raw: t.a * h_b + t.params.hard_iron + noise,
            var_raw: Vector3::repeat(READING_NOISE * READING_NOISE),
            n: READINGS,
            clipped: 0,
            up: ck.transpose() * Vector3::z(),
            chain: 0,
            to_chain_start: chain,
        });
    }
    poses
}

fn rotation_error_deg(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Vector3<f64> {
    Rotation3::from_matrix_unchecked(a * b.transpose())
        .scaled_axis()
        .map(f64::to_degrees)
}

fn run(seed: u64, n: usize, disturb: usize) -> (Truth, MagOutcome, Vec<usize>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let t = truth(&mut rng);
    let c = orientations(&mut rng, n);
    let bad: Vec<(usize, Vector3<f64>)> = (0..disturb)
        .map(|i| {
            let dir = Vector3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)).normalize();
            (5 + 11 * i, dir * FIELD * 0.2)
        })
        .collect();
    let poses = session(&mut rng, &t, &c, &bad);
    let out = calibrate_poses(poses, &MagOptions::default()).expect("a calibration");
    (t, out, bad.iter().map(|b| b.0).collect())
}

#[test]
fn recovers_the_truth_and_the_axis_swap_within_its_sigma() {
    let (t, out, _) = run(1, 40, 0);
    let p = &out.params;
    let sd = &out.std_dev;
    let rot = rotation_error_deg(&p.rotation, &t.params.rotation);
    for a in 0..3 {
        let s = sd.rotation_deg[a].expect("determined");
        // The noise puts the pose means 5.8e-4 of the field off: about 0.03 deg of direction
        // each, so over 40 poses the rotation is known to about 0.01 deg.
        assert!(s > 1e-4 && s < 0.05, "sigma {s} deg");
        assert!(rot[a].abs() < 5.0 * s, "rotation error {rot} vs sigma {s}");
        let s_o = sd.hard_iron[a].expect("determined");
        let e_o = p.hard_iron[a] - t.params.hard_iron[a];
        assert!(e_o.abs() < 5.0 * s_o, "hard iron {e_o} vs sigma {s_o}");
        assert!(s_o < 1.0, "hard iron sigma {s_o} counts");
    }
    let s_n = sd.field_norm.expect("determined");
    assert!((p.field_norm - t.params.field_norm).abs() < 5.0 * s_n);
    assert!((p.dip_rad - t.params.dip_rad).to_degrees().abs() < 5.0 * sd.dip_deg.unwrap());
    assert!((p.soft_iron - t.params.soft_iron).norm() < 5e-3);
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    assert_eq!(out.used.len(), 40);
    // The spread after calibration is the noise: 5.8e-4 of the norm.
    assert!(out.spread.norm_percent < 0.1, "{}", out.spread.norm_percent);
}

#[test]
fn disturbed_poses_are_found_named_and_left_out() {
    let (t, out, bad) = run(2, 40, 3);
    let left: Vec<usize> = out.report.left_out.iter().map(|l| l.pose - 1).collect();
    assert_eq!(left, bad);
    let named = out
        .warnings
        .iter()
        .filter(|w| w.kind == WarningKind::MagDisturbed)
        .count();
    assert_eq!(named, 3);
    assert!(
        out.warnings[0]
            .text
            .starts_with("pose 6 at t = 26.5 s left out"),
        "{}",
        out.warnings[0].text
    );
    let rot = rotation_error_deg(&out.params.rotation, &t.params.rotation);
    assert!(rot.norm() < 0.05, "{rot}");
}

#[test]
fn sigmas_are_honest_over_many_sessions() {
    // z-scores of the rotation and of the hard iron over 60 sessions: their RMS is 1 when the
    // sigmas are right; 180 values each pin it to about +-0.05, so 0.75..1.3 fails only a
    // wrong sigma (the weighted fit's own inverse normal matrix, which ignores that a pose's
    // noise enters its norm, its dip and two turns, gave 1.5).
    let (mut z_rot, mut z_o) = (Vec::new(), Vec::new());
    for seed in 100..160 {
        let (t, out, _) = run(seed, 40, 0);
        let rot = rotation_error_deg(&out.params.rotation, &t.params.rotation);
        for a in 0..3 {
            z_rot.push(rot[a] / out.std_dev.rotation_deg[a].unwrap());
            let e = out.params.hard_iron[a] - t.params.hard_iron[a];
            z_o.push(e / out.std_dev.hard_iron[a].unwrap());
        }
    }
    for (name, z) in [("rotation", z_rot), ("hard iron", z_o)] {
        let rms = (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
        assert!((0.75..1.3).contains(&rms), "{name}: z-score RMS {rms}");
    }
}

#[test]
fn clipped_poses_are_left_out_and_too_many_refuse() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let t = truth(&mut rng);
    let c = orientations(&mut rng, 20);
    let mut poses = session(&mut rng, &t, &c, &[]);
    poses[4].clipped = 7;
    let out = calibrate_poses(poses.clone(), &MagOptions::default()).unwrap();
    assert!(!out.used.contains(&4));
    assert!(out
        .warnings
        .iter()
        .any(|w| w.kind == WarningKind::MagClipped));
    for p in poses.iter_mut().take(10) {
        p.clipped = 1;
    }
    let err = calibrate_poses(poses, &MagOptions::default()).unwrap_err();
    assert_eq!(
        err,
        MagError::Saturated {
            clipped: 10,
            poses: 20,
            left: 10
        }
    );
}

#[test]
fn too_few_poses_or_too_few_directions_are_refused() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let t = truth(&mut rng);
    let c = orientations(&mut rng, 8);
    let poses = session(&mut rng, &t, &c, &[]);
    assert_eq!(
        calibrate_poses(poses, &MagOptions::default()).unwrap_err(),
        MagError::TooFewPoses { found: 8, need: 12 }
    );
    // Turning only about the field's own direction keeps it fixed in the body: no ellipsoid.
    let dip = DIP_DEG.to_radians();
    let axis = nalgebra::Unit::new_normalize(Vector3::new(dip.cos(), 0.0, -dip.sin()));
    let c: Vec<_> = (0..20)
        .map(|k| Rotation3::from_axis_angle(&axis, k as f64 * 0.3).into_inner())
        .collect();
    let poses = session(&mut rng, &t, &c, &[]);
    let err = calibrate_poses(poses, &MagOptions::default()).unwrap_err();
    assert!(
        matches!(err, MagError::NoEllipsoid | MagError::PoorCoverage { .. }),
        "{err}"
    );
}

#[test]
fn a_norm_that_varies_beyond_the_noise_is_warned_of() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let t = truth(&mut rng);
    let c = orientations(&mut rng, 40);
    let dip = DIP_DEG.to_radians();
    // Every pose 1 % stronger or weaker along the field itself: norm changes, dip does not.
    let h_w = Vector3::new(dip.cos(), 0.0, -dip.sin()) * FIELD;
    let disturb: Vec<_> = (0..40).map(|k| (k, h_w * 0.01 * gauss(&mut rng))).collect();
    let poses = session(&mut rng, &t, &c, &disturb);
    let out = calibrate_poses(poses, &MagOptions::default()).unwrap();
    assert!(
        out.warnings
            .iter()
            .any(|w| w.kind == WarningKind::MagNormVaries),
        "{:?}",
        out.warnings
    );
}
