//! Static-interval detection on the accelerometer, and refinement of those intervals with the
//! gyroscope.
//!
//! Everything here is O(n) in the number of samples: window variances come from running sums
//! (prefix sums of the values and their squares, re-centred on the first sample so that large raw
//! offsets such as unsigned counts near 32768 do not cost precision).
//!
//! Index conventions: an [`Interval`] is `start..=end` (both inclusive), as IMU-TK's
//! `DataInterval`.

use nalgebra::Vector3;

/// Inclusive index range `start..=end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Interval {
    pub start: usize,
    pub end: usize,
}

impl Interval {
    pub fn len(&self) -> usize {
        self.end + 1 - self.start
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    /// The first `n` samples (imu_tk2's choice when it takes a fixed number per interval: its
    /// costs on the Xsens reference recording are reproduced to six digits with this rule).
    pub fn first(&self, n: usize) -> Interval {
        Interval {
            start: self.start,
            end: (self.start + n.max(1) - 1).min(self.end),
        }
    }
}

/// Prefix sums of a 3-vector signal and of its squares, centred on a reference value.
pub struct RunningStats {
    reference: Vector3<f64>,
    sum: Vec<Vector3<f64>>,
    sum_sq: Vec<Vector3<f64>>,
}

impl RunningStats {
    pub fn new(values: &[Vector3<f64>]) -> Self {
        let reference = values.first().copied().unwrap_or_else(Vector3::zeros);
        let mut sum = Vec::with_capacity(values.len() + 1);
        let mut sum_sq = Vec::with_capacity(values.len() + 1);
        let mut s = Vector3::zeros();
        let mut s2 = Vector3::zeros();
        sum.push(s);
        sum_sq.push(s2);
        for v in values {
            let d = v - reference;
            s += d;
            s2 += d.component_mul(&d);
            sum.push(s);
            sum_sq.push(s2);
        }
        Self {
            reference,
            sum,
            sum_sq,
        }
    }

    /// Mean over `iv`.
    pub fn mean(&self, iv: Interval) -> Vector3<f64> {
        let n = iv.len() as f64;
        (self.sum[iv.end + 1] - self.sum[iv.start]) / n + self.reference
    }

    /// Unbiased per-axis variance over `iv` (zero for a single sample).
    pub fn variance(&self, iv: Interval) -> Vector3<f64> {
        let n = iv.len() as f64;
        if n < 2.0 {
            return Vector3::zeros();
        }
        let s = self.sum[iv.end + 1] - self.sum[iv.start];
        let s2 = self.sum_sq[iv.end + 1] - self.sum_sq[iv.start];
        let mut var = (s2 - s.component_mul(&s) / n) / (n - 1.0);
        // Cancellation can leave tiny negative values on perfectly constant data.
        var.apply(|v| *v = v.max(0.0));
        var
    }
}

/// Norm of the windowed variance around every sample (window of `win` samples, odd, centred).
/// Samples closer than `win/2` to either end get `f64::INFINITY`: they can never be static, as in
/// IMU-TK.
pub fn window_variance_norms(stats: &RunningStats, n: usize, win: usize) -> Vec<f64> {
    let h = win / 2;
    let mut out = vec![f64::INFINITY; n];
    if n < win {
        return out;
    }
    for (i, o) in out.iter_mut().enumerate().take(n - h).skip(h) {
        *o = stats
            .variance(Interval {
                start: i - h,
                end: i + h,
            })
            .norm();
    }
    out
}

/// Maximal runs of samples whose window-variance norm is below `threshold`.
pub fn static_intervals(var_norms: &[f64], threshold: f64) -> Vec<Interval> {
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    for (i, v) in var_norms.iter().enumerate() {
        let is_static = *v < threshold;
        match (is_static, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push(Interval {
                    start: s,
                    end: i - 1,
                });
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push(Interval {
            start: s,
            end: var_norms.len() - 1,
        });
    }
    out
}

/// End index (inclusive) of a stretch of `duration_s` starting at `start`: the first sample at or
/// past `t[start] + duration_s`, as IMU-TK's initial interval (its bias matches imu_tk2's on the
/// Xsens reference to every printed digit with this rule).
pub fn end_after(t_s: &[f64], start: usize, duration_s: f64) -> usize {
    let rel = |t: f64| t - t_s[start];
    let idx = t_s[start..].partition_point(|t| rel(*t) < duration_s) + start;
    idx.min(t_s.len() - 1)
}

/// Where the initial still interval was found and how.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct InitialInterval {
    pub interval: Interval,
    /// `||var(acc)||` over the interval, raw counts^2: the unit of the detection thresholds.
    pub acc_variance_norm: f64,
    /// True when the recording starts with it (imu_tk2's `[t0, t0 + t_init]`).
    pub at_start: bool,
}

/// The first still stretch of at least `duration_s`.
///
/// A sample is quiet when its window variance is below `quiet_factor` times the 10th percentile of
/// all window variances (the noise floor: calibration recordings are mostly still). When the first
/// `duration_s` seconds are quiet on the whole, the interval is imu_tk2's `[t0, t0 + duration_s]`;
/// otherwise it is the first run of quiet samples lasting `duration_s`.
pub fn find_initial_interval(
    t_s: &[f64],
    stats: &RunningStats,
    var_norms: &[f64],
    duration_s: f64,
    quiet_factor: f64,
) -> Option<InitialInterval> {
    let n = t_s.len();
    if n < 2 || t_s[n - 1] - t_s[0] < duration_s {
        return None;
    }
    let floor = noise_floor(var_norms)?;
    let quiet = quiet_factor * floor;
    let first = Interval {
        start: 0,
        end: end_after(t_s, 0, duration_s),
    };
    let first_var = stats.variance(first).norm();
    if first_var <= quiet {
        return Some(InitialInterval {
            interval: first,
            acc_variance_norm: first_var,
            at_start: true,
        });
    }
    for run in static_intervals(var_norms, quiet) {
        if t_s[run.end] - t_s[run.start] >= duration_s {
            let iv = Interval {
                start: run.start,
                end: end_after(t_s, run.start, duration_s),
            };
            return Some(InitialInterval {
                interval: iv,
                acc_variance_norm: stats.variance(iv).norm(),
                at_start: false,
            });
        }
    }
    None
}

/// 10th percentile of the finite window variances.
fn noise_floor(var_norms: &[f64]) -> Option<f64> {
    let mut finite: Vec<f64> = var_norms
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if finite.is_empty() {
        return None;
    }
    let k = finite.len() / 10;
    let (_, v, _) = finite.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    Some(*v)
}

/// Refine an accelerometer-static interval to the part in which the gyroscope is really still.
///
/// The accelerometer detector sees only variance, so it labels the slow start and end of a hand
/// rotation as static. Here a sample is still when the gyroscope, averaged over `win` samples
/// around it, is consistent with zero rotation: the chi-square statistic of the window mean against
/// the local still level, with per-axis noise `sigma` (raw counts, from the initial interval), is
/// below `chi2_limit`. The local level (so slow bias drift does not matter) starts as the median
/// of the window means over `iv` and is then re-estimated as the mean of the core found with it
/// (the plain median of a range that still contains some motion is pulled towards it by a
/// fraction of the per-sample noise, which is many times the noise of a window mean). The core is the longest run of still
/// samples; `None` when it is shorter than `min_len`.
pub fn still_core(
    gyr_stats: &RunningStats,
    gyr: &[Vector3<f64>],
    iv: Interval,
    sigma: &Vector3<f64>,
    win: usize,
    chi2_limit: f64,
    min_len: usize,
) -> Option<Interval> {
    if iv.len() < win.max(min_len) {
        return None;
    }
    // The level starts as the median of window means: over the still part they cluster within
    // the noise of a window mean, so the motion in the range moves the median by a fraction of
    // that, not of the per-sample noise.
    let mut level = median_of_window_means(gyr_stats, iv, win)
        .unwrap_or_else(|| median_vec(&gyr[iv.start..=iv.end]));
    let mut core = None;
    for _ in 0..2 {
        core = longest_still_run(gyr_stats, iv, &level, sigma, win, chi2_limit);
        match core {
            Some(c) if c.len() >= min_len => level = gyr_stats.mean(c),
            _ => return None,
        }
    }
    core.filter(|c| c.len() >= min_len)
}

/// Per-axis median of the means of consecutive windows of `win` samples in `iv`.
fn median_of_window_means(stats: &RunningStats, iv: Interval, win: usize) -> Option<Vector3<f64>> {
    let win = win.max(1);
    let means: Vec<Vector3<f64>> = (iv.start..=iv.end)
        .step_by(win)
        .filter(|s| s + win - 1 <= iv.end)
        .map(|s| {
            stats.mean(Interval {
                start: s,
                end: s + win - 1,
            })
        })
        .collect();
    (means.len() >= 3).then(|| median_vec(&means))
}

fn longest_still_run(
    gyr_stats: &RunningStats,
    iv: Interval,
    level: &Vector3<f64>,
    sigma: &Vector3<f64>,
    win: usize,
    chi2_limit: f64,
) -> Option<Interval> {
    let h = win / 2;
    let inv_var = sigma.map(|s| 1.0 / (s * s).max(f64::MIN_POSITIVE));
    let mut best: Option<Interval> = None;
    let mut run_start: Option<usize> = None;
    let close = |s: usize, e: usize, best: &mut Option<Interval>| {
        let cand = Interval { start: s, end: e };
        if best.is_none_or(|b| cand.len() > b.len()) {
            *best = Some(cand);
        }
    };
    for i in iv.start..=iv.end {
        // Windows are clipped to the interval: samples outside it may be moving.
        let lo = i.saturating_sub(h).max(iv.start);
        let hi = (i + h).min(iv.end);
        let m = gyr_stats.mean(Interval { start: lo, end: hi }) - level;
        let n = (hi - lo + 1) as f64;
        let chi2 = n * (m.x * m.x * inv_var.x + m.y * m.y * inv_var.y + m.z * m.z * inv_var.z);
        match (chi2 < chi2_limit, run_start) {
            (true, None) => run_start = Some(i),
            (false, Some(s)) => {
                close(s, i - 1, &mut best);
                run_start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = run_start {
        close(s, iv.end, &mut best);
    }
    best
}

/// Per-axis median (of a copy).
pub fn median_vec(v: &[Vector3<f64>]) -> Vector3<f64> {
    let mut out = Vector3::zeros();
    if v.is_empty() {
        return out;
    }
    let mut buf: Vec<f64> = Vec::with_capacity(v.len());
    for a in 0..3 {
        buf.clear();
        buf.extend(v.iter().map(|x| x[a]));
        let mid = buf.len() / 2;
        let (_, m, _) = buf.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
        out[a] = *m;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(vals: &[f64]) -> Vec<Vector3<f64>> {
        vals.iter().map(|v| Vector3::new(*v, 0.0, 0.0)).collect()
    }

    #[test]
    fn running_variance_matches_direct_computation_with_large_offset() {
        let vals: Vec<f64> = (0..50)
            .map(|i| 32768.0 + ((i * 7919) % 13) as f64)
            .collect();
        let s = RunningStats::new(&series(&vals));
        let iv = Interval { start: 5, end: 40 };
        let xs = &vals[5..=40];
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64;
        assert!((s.variance(iv).x - var).abs() < 1e-9 * var);
        assert!((s.mean(iv).x - mean).abs() < 1e-9);
    }

    #[test]
    fn intervals_are_maximal_inclusive_runs() {
        let v = [9.0, 1.0, 1.0, 9.0, 1.0, 9.0, 1.0, 1.0, 1.0];
        let iv = static_intervals(&v, 2.0);
        assert_eq!(
            iv,
            vec![
                Interval { start: 1, end: 2 },
                Interval { start: 4, end: 4 },
                Interval { start: 6, end: 8 }
            ]
        );
    }

    #[test]
    fn edges_are_never_static() {
        let vals = vec![Vector3::zeros(); 20];
        let s = RunningStats::new(&vals);
        let v = window_variance_norms(&s, 20, 5);
        assert!(v[0].is_infinite() && v[1].is_infinite());
        assert_eq!(v[2], 0.0);
        assert!(v[19].is_infinite());
    }

    #[test]
    fn first_takes_the_start() {
        let iv = Interval { start: 10, end: 29 };
        assert_eq!(iv.first(10), Interval { start: 10, end: 19 });
        assert_eq!(iv.first(100), iv);
    }

    #[test]
    fn still_core_trims_slow_motion_at_the_edges() {
        // Gyro: constant bias 100 with unit noise-free level, a slow ramp at both ends.
        let mut g = Vec::new();
        for i in 0..300 {
            let ramp = if i < 50 {
                (50 - i) as f64 * 0.5
            } else if i >= 250 {
                (i - 249) as f64 * 0.5
            } else {
                0.0
            };
            let wiggle = if i % 2 == 0 { 0.3 } else { -0.3 };
            g.push(Vector3::new(100.0 + ramp + wiggle, 5.0 - wiggle, 7.0));
        }
        let s = RunningStats::new(&g);
        let core = still_core(
            &s,
            &g,
            Interval { start: 0, end: 299 },
            &Vector3::new(0.3, 0.3, 0.3),
            10,
            25.0,
            20,
        )
        .expect("core");
        assert!(core.start >= 45 && core.start <= 55, "{core:?}");
        assert!(core.end >= 245 && core.end <= 255, "{core:?}");
    }
}
