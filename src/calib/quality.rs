//! Quality figures and plausibility limits of a calibration.
//!
//! The limits are numeric and named so that tests can exercise them and messages can quote them.
//!
//! # No limit on the rotation between poses
//!
//! imu_tk2 advises rotations under 90 deg between poses, and this engine warned above that. The
//! gyroscope stage integrates the whole rotation (RK4 on every sample of the span, `rotation`,
//! `gyro`), so the size of a turn does not matter to it; on the simulator it does not cost
//! accuracy either. `cargo bench --bench accuracy -- rotation` (20 seeds per case, MPU-9250-like
//! noise, 40 poses) gives the median of the largest gyroscope scale error, relative to 60-85 deg
//! poses turned in 1-2 s at the same rate (70, 78 and 82 ppm at 100 Hz, 200 Hz and 1 kHz):
//!
//! | poses, moves (peak rate)              | 100 Hz | 200 Hz | 1 kHz |
//! |---------------------------------------|--------|--------|-------|
//! | 60-85 deg in 0.3-0.6 s (375 deg/s)    | 0.88   | 0.95   | 0.73  |
//! | 90-135 deg in 1-2 s (170 deg/s)       | 0.83   | 0.89   | 0.62  |
//! | 90-135 deg in 0.3-0.6 s (560 deg/s)   | 0.67   | 0.66   | 0.55  |
//! | 135-180 deg in 1-2 s (250 deg/s)      | 0.83   | 0.73   | 0.58  |
//! | 135-180 deg in 0.3-0.6 s (840 deg/s)  | 0.69   | 0.51   | 0.42  |
//!
//! Larger turns carry more signal of the scale against the same noise; every 95 % interval of
//! these medians overlaps its reference's or lies below it, and the largest errors of these
//! cases over the seeds stay within the accuracy targets (at most 146 ppm and 0.017 deg for the
//! accelerometer, 167 ppm and 0.015 deg for the gyroscope).
//!
//! What does cost is a rate beyond the gyroscope's range ([`CLIPPING_COST`]): with a
//! +-250 deg/s gyroscope, fast 135-180 deg flips (peaks near 840 deg/s) clipped every pose
//! change and made all 20 calibrations implausible, while 1-2 s turns of the same size (peaks
//! near 250 deg/s, at the edge of the range) calibrated as well as 60-85 deg poses (0.76 of
//! them). With a +-234 deg/s gyroscope the same 1-2 s turns clipped 1 or 2 pose changes (17 to
//! 43 samples) on 9 of 20 seeds; those gave 98 to 1323 ppm (median 380) against 18 to 107 ppm
//! (median 60) for the 11 unclipped ones, and passed every plausibility check. Hence a warning
//! for each pose change with clipped gyroscope samples ([`clipped_mask`]), and none for the
//! angle.

use nalgebra::{Matrix3, Vector3};

use super::detect::Interval;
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

/// Shortest run of equal readings at an axis' extreme value that counts as clipping (readings at
/// a 16-bit full-scale value count alone). A noisy, quantised rate peaks with a few equal
/// readings by chance: on the accuracy bench's rotation sweep (`cargo bench --bench accuracy --
/// rotation`, 20 seeds per case) 7 of the 400 unclipped sessions (all at 100 or 200 Hz) had a
/// run of 3 equal gyroscope readings at their fastest turn and were warned of 3 clipped samples
/// when 3 was the limit; none had a run of 4. A saturated axis stays flat for as long as the
/// rate exceeds the range (tens of samples in a fast flip).
pub const MIN_CLIP_RUN: usize = 5;

/// What clipped gyroscope samples in a pose change cost, for the messages that name them (the
/// +-234 deg/s case of the module docs).
pub const CLIPPING_COST: &str =
    "in simulation 1 or 2 such pose changes of 40 cost 100 to 1300 ppm of gyroscope scale";

/// A reading at a 16-bit full-scale value (signed or unsigned): an integer at -32768, -32767,
/// 32767 or 65535.
pub fn at_full_scale(v: f64) -> bool {
    v.fract() == 0.0 && (v == 32767.0 || v == -32768.0 || v == 65535.0 || v == -32767.0)
}

/// Samples that look clipped: runs of at least [`MIN_CLIP_RUN`] equal readings at an axis'
/// extreme value while the IMU moves (`moving[i]`), plus readings at a 16-bit full-scale value
/// ([`at_full_scale`]). `mask[i]`: sample `i` looks clipped on some axis.
pub fn clipped_mask(values: &[Vector3<f64>], moving: impl Fn(usize) -> bool) -> Vec<bool> {
    let mut clipped = vec![false; values.len()];
    let Some(first) = values.first() else {
        return clipped;
    };
    let mut hi = *first;
    let mut lo = *first;
    for v in values {
        hi = hi.sup(v);
        lo = lo.inf(v);
    }
    // One pass for all six (axis, extreme) pairs: each keeps the start of its current run and
    // whether the IMU moved during it.
    let extremes = [[hi.x, lo.x], [hi.y, lo.y], [hi.z, lo.z]];
    // A constant axis (an unused channel, a test signal) is not clipping.
    let active = [hi.x != lo.x, hi.y != lo.y, hi.z != lo.z];
    let mut runs: [[Option<(usize, bool)>; 2]; 3] = [[None; 2]; 3];
    let close = |clipped: &mut [bool], e: f64, s: usize, i: usize, moved: bool| {
        if (i - s >= MIN_CLIP_RUN && moved) || at_full_scale(e) {
            for c in clipped.iter_mut().take(i).skip(s) {
                *c = true;
            }
        }
    };
    for (i, v) in values.iter().enumerate() {
        for a in (0..3).filter(|&a| active[a]) {
            for (k, &e) in extremes[a].iter().enumerate() {
                let run = &mut runs[a][k];
                if v[a] == e {
                    match run {
                        Some((_, moved)) => *moved = *moved || moving(i),
                        None => *run = Some((i, moving(i))),
                    }
                } else if let Some((s, moved)) = run.take() {
                    close(&mut clipped, e, s, i, moved);
                }
            }
        }
    }
    for a in 0..3 {
        for (k, &e) in extremes[a].iter().enumerate() {
            if let Some((s, moved)) = runs[a][k].take() {
                close(&mut clipped, e, s, values.len(), moved);
            }
        }
    }
    clipped
}

/// The number of samples [`clipped_mask`] marks.
pub fn clipped_samples(values: &[Vector3<f64>], moving: impl Fn(usize) -> bool) -> usize {
    clipped_mask(values, moving).iter().filter(|c| **c).count()
}

/// The clipped (saturated) samples of the moving parts of a recording, those outside the static
/// `intervals`: how many of the accelerometer's, and which of the gyroscope's.
pub fn clipped_while_moving(
    acc: &[Vector3<f64>],
    gyr: &[Vector3<f64>],
    intervals: &[Interval],
) -> (usize, Vec<bool>) {
    let mut moving = vec![true; acc.len().max(gyr.len())];
    for iv in intervals {
        for v in moving.iter_mut().take(iv.end + 1).skip(iv.start) {
            *v = false;
        }
    }
    rayon::join(
        || clipped_samples(acc, |i| moving[i]),
        || clipped_mask(gyr, |i| moving[i]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The mask by its definition, an axis and an extreme at a time.
    fn mask_by_definition(values: &[Vector3<f64>], moving: &[bool]) -> Vec<bool> {
        let mut clipped = vec![false; values.len()];
        for a in 0..3 {
            let hi = values
                .iter()
                .map(|v| v[a])
                .fold(f64::NEG_INFINITY, f64::max);
            let lo = values.iter().map(|v| v[a]).fold(f64::INFINITY, f64::min);
            if hi == lo {
                continue;
            }
            for e in [hi, lo] {
                let mut i = 0;
                while i < values.len() {
                    if values[i][a] != e {
                        i += 1;
                        continue;
                    }
                    let s = i;
                    while i < values.len() && values[i][a] == e {
                        i += 1;
                    }
                    if (i - s >= MIN_CLIP_RUN && moving[s..i].iter().any(|m| *m))
                        || at_full_scale(e)
                    {
                        clipped[s..i].iter_mut().for_each(|c| *c = true);
                    }
                }
            }
        }
        clipped
    }

    proptest! {
        #[test]
        fn the_one_pass_mask_is_the_definitions(
            // Few distinct values, so extremes repeat in runs of every length.
            raw in prop::collection::vec((0u8..4, 0u8..3, 0u8..5, any::<bool>()), 0..200),
            full_scale in any::<bool>(),
        ) {
            let top = if full_scale { 32767.0 } else { 3.0 };
            let values: Vec<Vector3<f64>> = raw
                .iter()
                .map(|&(x, y, z, _)| {
                    let x = if x == 3 { top } else { f64::from(x) };
                    Vector3::new(x, f64::from(y), f64::from(z.min(2)))
                })
                .collect();
            let moving: Vec<bool> = raw.iter().map(|r| r.3).collect();
            prop_assert_eq!(
                clipped_mask(&values, |i| moving[i]),
                mask_by_definition(&values, &moving)
            );
        }
    }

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
        // A shorter flat top is a quantised peak, not a saturated axis.
        v[54].x = 19.0;
        assert_eq!(clipped_samples(&v, |_| true), 0);
        // A 16-bit full-scale reading is clipped however short, moving or not.
        v[10].y = 32767.0;
        let mask = clipped_mask(&v, |_| false);
        assert_eq!(mask.iter().filter(|c| **c).count(), 1);
        assert!(mask[10]);
    }
}
