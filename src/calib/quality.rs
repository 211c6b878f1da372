//! Quality figures and plausibility limits of a calibration.
//!
//! The limits are numeric and named so that tests can exercise them and messages can quote them.

use nalgebra::{Matrix3, Vector3};

use super::model::TriadParams;

/// Below this smallest eigenvalue of the covariance of pose gravity directions the calibration is
/// refused (a uniform cover of the sphere gives 1/3; poses in one plane give 0). The covariance
/// is centred, so an axis that is never excited shows as zero even when a poorly determined
/// bias gives it a constant offset.
pub const MIN_COVERAGE_EIGENVALUE: f64 = 0.03;
/// Below this the result carries a warning.
pub const WARN_COVERAGE_EIGENVALUE: f64 = 0.1;
/// Largest plausible misalignment entry (about 5.7 deg).
pub const MAX_MISALIGNMENT: f64 = 0.1;
/// Largest plausible ratio between the largest and the smallest axis scale.
pub const MAX_SCALE_RATIO: f64 = 1.25;
/// Largest plausible accelerometer residual RMS, as a fraction of g.
pub const MAX_ACC_RMS_FRACTION_OF_G: f64 = 0.02;
/// Largest plausible gyroscope residual RMS (difference of unit vectors, about radians).
pub const MAX_GYR_RMS: f64 = 0.05;
/// Rotations between poses above this angle get a warning (integration error grows with it).
pub const WARN_ROTATION_DEG: f64 = 90.0;

/// Eigenvalues (ascending) of the covariance `1/n sum (u - m)(u - m)^T` of unit gravity
/// directions `u` with mean `m`.
pub fn coverage_eigenvalues(dirs: &[Vector3<f64>]) -> [f64; 3] {
    if dirs.is_empty() {
        return [0.0; 3];
    }
    let units: Vec<Vector3<f64>> = dirs.iter().map(|u| u.normalize()).collect();
    let m = units.iter().sum::<Vector3<f64>>() / units.len() as f64;
    let mut s = Matrix3::zeros();
    for u in &units {
        let d = u - m;
        s += d * d.transpose();
    }
    s /= units.len() as f64;
    let mut e: Vec<f64> = s.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| a.total_cmp(b));
    [e[0], e[1], e[2]]
}

/// Why a triad's result is implausible, if it is.
pub fn implausibility(name: &str, p: &TriadParams, rms: f64, rms_limit: f64) -> Option<String> {
    if !p.is_finite() {
        return Some(format!("{name}: parameters are not finite"));
    }
    for r in 0..3 {
        for c in 0..3 {
            if r != c && p.t[(r, c)].abs() > MAX_MISALIGNMENT {
                return Some(format!(
                    "{name}: misalignment T[{r}][{c}] = {:.4} exceeds {MAX_MISALIGNMENT} (axes swapped, or the data does not constrain it)",
                    p.t[(r, c)]
                ));
            }
        }
    }
    if p.scale.iter().any(|s| *s <= 0.0) {
        return Some(format!(
            "{name}: negative scale {:?} (an inverted axis?)",
            p.scale.as_slice()
        ));
    }
    let ratio = p.scale.max() / p.scale.min();
    if ratio > MAX_SCALE_RATIO {
        return Some(format!(
            "{name}: axis scales differ by a factor {ratio:.3} (limit {MAX_SCALE_RATIO})"
        ));
    }
    if rms > rms_limit {
        return Some(format!(
            "{name}: residual RMS {rms:.4e} exceeds {rms_limit:.4e} (the poses were not still, or the model does not fit)"
        ));
    }
    None
}

/// Samples that look clipped: runs of at least three equal readings at an axis' extreme value
/// while the IMU moves (`moving[i]`), plus integer readings at a 16-bit full-scale value.
pub fn clipped_samples(values: &[Vector3<f64>], moving: impl Fn(usize) -> bool) -> usize {
    if values.is_empty() {
        return 0;
    }
    let mut hi = values[0];
    let mut lo = values[0];
    for v in values {
        hi = hi.sup(v);
        lo = lo.inf(v);
    }
    let full_scale = |v: f64| {
        v.fract() == 0.0 && (v == 32767.0 || v == -32768.0 || v == 65535.0 || v == -32767.0)
    };
    let mut clipped = vec![false; values.len()];
    for a in 0..3 {
        if hi[a] == lo[a] {
            // A constant axis (an unused channel, a test signal) is not clipping.
            continue;
        }
        for extreme in [hi[a], lo[a]] {
            let mut i = 0;
            while i < values.len() {
                if values[i][a] == extreme {
                    let s = i;
                    while i < values.len() && values[i][a] == extreme {
                        i += 1;
                    }
                    let run_moving = (s..i).any(&moving);
                    if (i - s >= 3 && run_moving) || full_scale(extreme) {
                        for c in clipped.iter_mut().take(i).skip(s) {
                            *c = true;
                        }
                    }
                } else {
                    i += 1;
                }
            }
        }
    }
    clipped.iter().filter(|c| **c).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_of_axes_is_uniform_and_of_a_plane_is_zero() {
        let axes: Vec<_> = [1.0, -1.0]
            .iter()
            .flat_map(|s| {
                [
                    Vector3::new(*s, 0.0, 0.0),
                    Vector3::new(0.0, *s, 0.0),
                    Vector3::new(0.0, 0.0, *s),
                ]
            })
            .collect();
        let e = coverage_eigenvalues(&axes);
        assert!((e[0] - 1.0 / 3.0).abs() < 1e-12);
        let plane: Vec<_> = (0..12)
            .map(|i| {
                let a = i as f64 * 0.5;
                Vector3::new(a.cos(), a.sin(), 0.0)
            })
            .collect();
        assert!(coverage_eigenvalues(&plane)[0] < MIN_COVERAGE_EIGENVALUE);
    }

    #[test]
    fn implausible_results_are_named() {
        let mut p = TriadParams::nominal(1e-3, Vector3::zeros());
        assert!(implausibility("acc", &p, 0.0, 1.0).is_none());
        p.t[(0, 1)] = 0.2;
        assert!(implausibility("acc", &p, 0.0, 1.0)
            .expect("implausible")
            .contains("T[0][1]"));
        let mut p = TriadParams::nominal(1e-3, Vector3::zeros());
        p.scale.x = 1.5e-3;
        assert!(implausibility("gyr", &p, 0.0, 1.0)
            .expect("implausible")
            .contains("factor"));
        let p = TriadParams::nominal(1e-3, Vector3::zeros());
        assert!(implausibility("gyr", &p, 2.0, 1.0)
            .expect("implausible")
            .contains("RMS"));
    }

    #[test]
    fn clipping_is_counted_only_for_flat_extremes_in_motion() {
        let mut v: Vec<_> = (0..100)
            .map(|i| Vector3::new((i % 7) as f64, 0.0, 1.0))
            .collect();
        // Still: the extreme 6 repeats only singly.
        assert_eq!(clipped_samples(&v, |_| true), 0);
        for s in v.iter_mut().skip(50).take(5) {
            s.x = 20.0;
        }
        assert_eq!(clipped_samples(&v, |_| true), 5);
        assert_eq!(clipped_samples(&v, |_| false), 0);
    }
}
