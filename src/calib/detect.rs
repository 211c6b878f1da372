//! Static-interval detection on the accelerometer, and refinement of those intervals with the
//! gyroscope.
//!
//! Everything here is O(n) in the number of samples: window variances come from running sums
//! (prefix sums of the values and their squares, re-centred on the first sample so that large raw
//! offsets such as unsigned counts near 32768 do not cost precision), of which only every 32nd
//! is stored ([`RunningStats`]).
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

/// Samples between two stored prefix sums of [`RunningStats`]: the stored sums cost
/// `48 / STATS_STRIDE` bytes a sample (1.5 at 32, instead of 48), and a sum in between is at most
/// 31 additions away.
const STATS_STRIDE: usize = 32;

/// Prefix sums of a 3-vector signal and of its squares, centred on a reference value, for means
/// and variances over any interval in O(1).
///
/// Only every 32nd prefix sum is stored; the others are replayed from the values,
/// adding the same terms in the same order, so every sum (and every mean and variance) is bit for
/// bit what a table of all of them would give, in a thirty-second of the memory. [`Sliding`]
/// follows windows that move forward one sample at a time with two additions a step.
pub struct RunningStats<'a> {
    values: &'a [Vector3<f64>],
    reference: Vector3<f64>,
    /// `sum[c]`: the sum of `values[..c * STATS_STRIDE] - reference`.
    sum: Vec<Vector3<f64>>,
    /// The same for the squares, component-wise.
    sum_sq: Vec<Vector3<f64>>,
}

impl<'a> RunningStats<'a> {
    pub fn new(values: &'a [Vector3<f64>]) -> Self {
        let reference = values.first().copied().unwrap_or_else(Vector3::zeros);
        let stored = values.len() / STATS_STRIDE + 1;
        let mut sum = Vec::with_capacity(stored);
        let mut sum_sq = Vec::with_capacity(stored);
        let mut s = Vector3::zeros();
        let mut s2 = Vector3::zeros();
        for (i, v) in values.iter().enumerate() {
            if i.is_multiple_of(STATS_STRIDE) {
                sum.push(s);
                sum_sq.push(s2);
            }
            let d = v - reference;
            s += d;
            s2 += d.component_mul(&d);
        }
        if values.len().is_multiple_of(STATS_STRIDE) {
            sum.push(s);
            sum_sq.push(s2);
        }
        Self {
            values,
            reference,
            sum,
            sum_sq,
        }
    }

    /// Mean over `iv`.
    pub fn mean(&self, iv: Interval) -> Vector3<f64> {
        Sliding::new(self).mean(iv)
    }

    /// Unbiased per-axis variance over `iv` (zero for a single sample).
    pub fn variance(&self, iv: Interval) -> Vector3<f64> {
        Sliding::new(self).variance(iv)
    }

    /// A cursor at the stored prefix sum at or before `k`.
    fn cursor_at(&self, k: usize) -> Cursor {
        let c = k / STATS_STRIDE;
        Cursor {
            k: c * STATS_STRIDE,
            s: self.sum[c],
            s2: self.sum_sq[c],
        }
    }

    /// Move `cur` to prefix `k`: forward from where it is, or from the stored sum before `k`
    /// when that is nearer (or `k` lies behind). Either way the terms and their order are those of
    /// the full table, so the result does not depend on the path.
    fn seek(&self, cur: &mut Cursor, k: usize) {
        if k < cur.k || (k / STATS_STRIDE) * STATS_STRIDE > cur.k {
            *cur = self.cursor_at(k);
        }
        for v in &self.values[cur.k..k] {
            let d = v - self.reference;
            cur.s += d;
            cur.s2 += d.component_mul(&d);
        }
        cur.k = k;
    }
}

/// A prefix sum of [`RunningStats`]: `s` and `s2` sum the first `k` centred values.
#[derive(Clone, Copy)]
struct Cursor {
    k: usize,
    s: Vector3<f64>,
    s2: Vector3<f64>,
}

/// Means and variances of a window that moves forward through a [`RunningStats`]: each end is a
/// cursor, so a window that advances one sample costs two additions. Jumps anywhere work too.
pub struct Sliding<'s, 'a> {
    stats: &'s RunningStats<'a>,
    lo: Cursor,
    hi: Cursor,
}

impl<'s, 'a> Sliding<'s, 'a> {
    pub fn new(stats: &'s RunningStats<'a>) -> Self {
        let start = stats.cursor_at(0);
        Self {
            stats,
            lo: start,
            hi: start,
        }
    }

    /// Sums over `iv` (`s`, `s2`).
    fn sums(&mut self, iv: Interval) -> (Vector3<f64>, Vector3<f64>) {
        // The end first: it never lies behind the start, so a forward walk stays forward.
        self.stats.seek(&mut self.hi, iv.end + 1);
        self.stats.seek(&mut self.lo, iv.start);
        (self.hi.s - self.lo.s, self.hi.s2 - self.lo.s2)
    }

    /// Mean over `iv`.
    pub fn mean(&mut self, iv: Interval) -> Vector3<f64> {
        let n = iv.len() as f64;
        let (s, _) = self.sums(iv);
        s / n + self.stats.reference
    }

    /// Unbiased per-axis variance over `iv` (zero for a single sample).
    pub fn variance(&mut self, iv: Interval) -> Vector3<f64> {
        let n = iv.len() as f64;
        if n < 2.0 {
            return Vector3::zeros();
        }
        let (s, s2) = self.sums(iv);
        let mut var = (s2 - s.component_mul(&s) / n) / (n - 1.0);
        // Cancellation can leave tiny negative values on perfectly constant data.
        var.apply(|v| *v = v.max(0.0));
        var
    }
}

/// Norm of the windowed variance around every sample (window of `win` samples, odd, centred).
/// Samples closer than `win/2` to either end get `f64::INFINITY`: they can never be static, as in
/// IMU-TK.
pub fn window_variance_norms(stats: &RunningStats<'_>, n: usize, win: usize) -> Vec<f64> {
    let h = win / 2;
    let mut out = vec![f64::INFINITY; n];
    if n < win {
        return out;
    }
    let mut window = Sliding::new(stats);
    for (i, o) in out.iter_mut().enumerate().take(n - h).skip(h) {
        *o = window
            .variance(Interval {
                start: i - h,
                end: i + h,
            })
            .norm();
    }
    out
}

/// Mark every window that spans a gap (a step in `t_s` longer than `max_step_s`) as never
/// static (`f64::INFINITY`), so that no static interval, the initial one included, is built
/// across a gap: the samples on either side may be at different poses, and the time between
/// them is not still time. Returns the number of gaps. Without gaps nothing changes.
pub fn mask_gaps(var_norms: &mut [f64], t_s: &[f64], win: usize, max_step_s: f64) -> usize {
    let h = win / 2;
    let n = var_norms.len().min(t_s.len());
    let mut gaps = 0;
    for j in 0..n.saturating_sub(1) {
        if t_s[j + 1] - t_s[j] > max_step_s {
            gaps += 1;
            // Windows centred at i cover i-h..=i+h: those holding both j and j+1.
            let (lo, hi) = ((j + 1).saturating_sub(h), (j + h).min(n - 1));
            for v in &mut var_norms[lo..=hi] {
                *v = f64::INFINITY;
            }
        }
    }
    gaps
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
    stats: &RunningStats<'_>,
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
pub(crate) fn noise_floor(var_norms: &[f64]) -> Option<f64> {
    // Sized exactly: a collect that grows by doubling would hold up to twice the samples.
    let n_finite = var_norms.iter().filter(|v| v.is_finite()).count();
    let mut finite: Vec<f64> = Vec::with_capacity(n_finite);
    finite.extend(var_norms.iter().copied().filter(|v| v.is_finite()));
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
    gyr_stats: &RunningStats<'_>,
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
fn median_of_window_means(
    stats: &RunningStats<'_>,
    iv: Interval,
    win: usize,
) -> Option<Vector3<f64>> {
    let win = win.max(1);
    let mut window = Sliding::new(stats);
    let means: Vec<Vector3<f64>> = (iv.start..=iv.end)
        .step_by(win)
        .filter(|s| s + win - 1 <= iv.end)
        .map(|s| {
            window.mean(Interval {
                start: s,
                end: s + win - 1,
            })
        })
        .collect();
    (means.len() >= 3).then(|| median_vec(&means))
}

fn longest_still_run(
    gyr_stats: &RunningStats<'_>,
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
    let mut window = Sliding::new(gyr_stats);
    for i in iv.start..=iv.end {
        // Windows are clipped to the interval: samples outside it may be moving.
        let lo = i.saturating_sub(h).max(iv.start);
        let hi = (i + h).min(iv.end);
        let m = window.mean(Interval { start: lo, end: hi }) - level;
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

/// The longest quiet stretch of a recording (seconds, and where it starts from the first
/// sample), by the static intervals at ten times the noise floor of `var_norms`; zero when
/// there is none. For the error of a recording without its initial still period.
pub fn longest_quiet(t_s: &[f64], var_norms: &[f64]) -> (f64, f64) {
    let (mut longest_s, mut at_s) = (0.0, 0.0);
    if let Some(floor) = noise_floor(var_norms) {
        for iv in static_intervals(var_norms, 10.0 * floor) {
            let d = t_s[iv.end] - t_s[iv.start];
            if d > longest_s {
                longest_s = d;
                at_s = t_s[iv.start] - t_s[0];
            }
        }
    }
    (longest_s, at_s)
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
        let values = series(&vals);
        let s = RunningStats::new(&values);
        let iv = Interval { start: 5, end: 40 };
        let xs = &vals[5..=40];
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64;
        assert!((s.variance(iv).x - var).abs() < 1e-9 * var);
        assert!((s.mean(iv).x - mean).abs() < 1e-9);
    }

    /// The table [`RunningStats`] stands for: every prefix sum, as plain sequential additions.
    fn full_table(values: &[Vector3<f64>]) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let r = values[0];
        let (mut s, mut s2) = (Vector3::zeros(), Vector3::zeros());
        let (mut sum, mut sum_sq) = (vec![s], vec![s2]);
        for v in values {
            let d = v - r;
            s += d;
            s2 += d.component_mul(&d);
            sum.push(s);
            sum_sq.push(s2);
        }
        (sum, sum_sq)
    }

    proptest::proptest! {
        /// The stored sums are a thirty-second of the table, yet every mean and variance is bit
        /// for bit the table's, for one-shot queries, sliding windows and windows that jump back.
        #[test]
        fn strided_sums_equal_the_full_table_bit_for_bit(
            raw in proptest::collection::vec(-1e5f64..1e5, 1..300),
            queries in proptest::collection::vec((0usize..300, 0usize..300), 1..40),
        ) {
            let values: Vec<Vector3<f64>> = raw
                .iter()
                .map(|x| Vector3::new(32768.0 + x, x * 1e-3, 1e6 - x))
                .collect();
            let n = values.len();
            let (sum, sum_sq) = full_table(&values);
            let stats = RunningStats::new(&values);
            let mut sliding = Sliding::new(&stats);
            for (a, b) in queries {
                let iv = Interval { start: a.min(b) % n, end: a.max(b) % n };
                let iv = Interval { start: iv.start.min(iv.end), end: iv.start.max(iv.end) };
                let len = iv.len() as f64;
                let s = sum[iv.end + 1] - sum[iv.start];
                let s2 = sum_sq[iv.end + 1] - sum_sq[iv.start];
                let mean = s / len + values[0];
                proptest::prop_assert_eq!(stats.mean(iv), mean);
                proptest::prop_assert_eq!(sliding.mean(iv), mean);
                if iv.len() > 1 {
                    let mut var = (s2 - s.component_mul(&s) / len) / (len - 1.0);
                    var.apply(|v| *v = v.max(0.0));
                    proptest::prop_assert_eq!(stats.variance(iv), var);
                    proptest::prop_assert_eq!(sliding.variance(iv), var);
                }
            }
            // A window sliding over everything, as the detector moves it.
            let win = 11.min(n);
            let h = win / 2;
            let mut slide = Sliding::new(&stats);
            for i in h..n - h {
                let iv = Interval { start: i - h, end: i + h };
                let s = sum[iv.end + 1] - sum[iv.start];
                proptest::prop_assert_eq!(slide.mean(iv), s / iv.len() as f64 + values[0]);
            }
        }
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

    #[test]
    fn no_static_interval_spans_a_gap() {
        // 100 Hz, still throughout, with 30 s missing after sample 499.
        let n = 1_000;
        let t: Vec<f64> = (0..n)
            .map(|k| k as f64 * 0.01 + if k >= 500 { 30.0 } else { 0.0 })
            .collect();
        let vals: Vec<Vector3<f64>> = (0..n)
            .map(|k| Vector3::new(0.0, 0.0, 1.0 + 1e-3 * ((k * 7919 % 13) as f64 - 6.0)))
            .collect();
        let stats = RunningStats::new(&vals);
        let mut v = window_variance_norms(&stats, n, 11);
        let before = static_intervals(&v, 1.0);
        assert_eq!(before.len(), 1, "one interval across the gap: {before:?}");
        assert_eq!(mask_gaps(&mut v, &t, 11, 0.04), 1);
        let after = static_intervals(&v, 1.0);
        assert_eq!(after.len(), 2, "{after:?}");
        assert!(after[0].end < 500 && after[1].start >= 500, "{after:?}");
        // Both pieces keep every window that lies on one side of the gap.
        assert_eq!((after[0].end, after[1].start), (499 - 5, 500 + 5));
        // No gap, no change.
        let mut w = window_variance_norms(&stats, n, 11);
        let steady: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        assert_eq!(mask_gaps(&mut w, &steady, 11, 0.04), 0);
        assert_eq!(static_intervals(&w, 1.0), before);
    }
}
