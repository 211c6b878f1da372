//! Sample times from coarse timestamps: a logger that writes its stamps with a resolution
//! coarser than the sample period (epoch seconds to 10 ms at 200 Hz) gives runs of equal stamps,
//! which pairing would otherwise drop as duplicates (half the data, in that example).
//!
//! [`rebuild`] recognises such stamps, where the positive steps are whole multiples of one
//! resolution and equal stamps repeat, and rebuilds each sample's time from its index and a rate
//! fitted per gap-free segment.
//!
//! Invariants:
//! - A rebuilt time is within one resolution of its stamp (the centre of the band every stamp
//!   of its segment allows, with [`BAND_SLACK`] for stamps on a band's edge). Whether the
//!   logger truncates or rounds cannot be told from the stamps (the bands differ by a constant
//!   half resolution), so the rebuilt times are centred in the band: a constant offset of at
//!   most half a resolution, which no calibration sees.
//! - Where no steady rate fits every stamp of a segment, nothing is rebuilt: the stamps are
//!   kept as written ([`Verdict::Irregular`]).
//! - The function is pure: the same stamps give the same times, so an accelerometer file and a
//!   gyroscope file with the same stamps get the same times and still pair one to one.
//!
//! [`repeated_lines`] judges the lines that repeat the stamp and the values of the line before:
//! on fine stamps each is a line written twice (dropped before pairing); on coarse stamps, where
//! equal stamps are the rule, a still sensor of few bits also repeats its values by chance, and
//! only the sample count tells a line written twice (one sample too many for the steady rate)
//! from a real sample.

/// A step longer than this many sample periods (plus one resolution) ends a segment: a gap.
pub const GAP_PERIODS: f64 = 4.0;
/// Steps must be whole multiples of the resolution to within this fraction of it.
const MULTIPLE_TOLERANCE: f64 = 0.01;
/// Slack on the band every residual must fit in, as a fraction of the resolution.
const BAND_SLACK: f64 = 0.02;
/// Samples of a block for the robust period estimate.
const PERIOD_BLOCK: usize = 64;

/// What [`rebuild`] found.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// No equal stamps, or steps that are not multiples of one resolution: nothing to rebuild.
    Fine,
    /// Quantised stamps, rebuilt.
    Rebuilt(Rebuilt),
    /// Quantised stamps where no steady rate fits every stamp of a segment: kept.
    Irregular {
        resolution_s: f64,
        /// The first sample (0-based) of the segment that no rate fits.
        segment_start: usize,
    },
}

/// Rebuilt sample times and what they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Rebuilt {
    /// One time per stamp, strictly increasing.
    pub t_s: Vec<f64>,
    /// The stamps' resolution, seconds.
    pub resolution_s: f64,
    /// Fitted rate of the longest segment, Hz.
    pub rate_hz: f64,
    /// Gap-free segments fitted.
    pub segments: usize,
    /// Stamps that shared their value with the one before (the ones pairing would drop).
    pub repeated_stamps: usize,
}

/// Recognise quantised stamps in `t` (non-decreasing, as [`check_order`](super::reading)
/// ensures) and rebuild the sample times. Fewer than `2 * PERIOD_BLOCK` stamps are never
/// rebuilt.
pub fn rebuild(t: &[f64]) -> Verdict {
    let repeated_stamps = t.windows(2).filter(|w| w[1] == w[0]).count();
    if repeated_stamps == 0 || t.len() < 2 * PERIOD_BLOCK {
        return Verdict::Fine;
    }
    let Some(resolution_s) = resolution(t) else {
        return Verdict::Fine;
    };
    let Some(period_s) = robust_period(t) else {
        return Verdict::Fine;
    };
    // A steady stream at a resolution finer than its period has no equal stamps: these are
    // duplicate lines, not quantisation (pairing drops them, as before).
    if period_s >= resolution_s {
        return Verdict::Fine;
    }
    let gap_s = resolution_s + GAP_PERIODS * period_s;
    let mut out = Vec::with_capacity(t.len());
    let (mut start, mut segments, mut longest) = (0usize, 0usize, (0usize, period_s));
    for i in 1..=t.len() {
        if i < t.len() && t[i] - t[i - 1] <= gap_s {
            continue;
        }
        let seg = &t[start..i];
        match fit(seg, resolution_s) {
            Some((c, p)) => {
                out.extend((0..seg.len()).map(|k| c + p * k as f64));
                if seg.len() > longest.0 {
                    longest = (seg.len(), p);
                }
            }
            None if seg.len() < 2 => out.extend_from_slice(seg),
            None => {
                return Verdict::Irregular {
                    resolution_s,
                    segment_start: start,
                }
            }
        }
        segments += 1;
        start = i;
    }
    // Segments are separated by gaps longer than a resolution, so their rebuilt times, each
    // within half a resolution of its stamps, cannot overlap.
    Verdict::Rebuilt(Rebuilt {
        t_s: out,
        resolution_s,
        rate_hz: 1.0 / longest.1,
        segments,
        repeated_stamps,
    })
}

/// Samples on each side of a repeated line whose stamps judge it ([`repeated_lines`]).
const REPEAT_WINDOW: usize = PERIOD_BLOCK;

/// Of the `candidates` (strictly increasing sample indices whose stamp and values equal those
/// of the sample before), the ones that are lines written twice rather than samples.
///
/// On stamps finer than the sample period (or too few to tell) every candidate is one: two
/// samples of a steady stream never share a stamp. On coarse stamps ([`rebuild`]'s case) a
/// candidate is one when the stamps of the samples around it (up to [`REPEAT_WINDOW`] each side,
/// within its gap-free stretch) fit a steady rate more tightly without it: an extra line shifts
/// the index of every later sample by one period, a real sample does not. Candidates are judged
/// in order, each with the verdicts on the earlier ones applied and the later ones counted as
/// samples; a tie drops the line.
pub fn repeated_lines(t: &[f64], candidates: &[usize]) -> Vec<usize> {
    if candidates.is_empty() {
        return Vec::new();
    }
    let coarse = (t.len() >= 2 * PERIOD_BLOCK)
        .then(|| Some((resolution(t)?, robust_period(t)?)))
        .flatten()
        .filter(|(r, p)| p < r);
    let Some((r, p)) = coarse else {
        return candidates.to_vec();
    };
    let gap_s = r + GAP_PERIODS * p;
    let mut dropped: Vec<usize> = Vec::new();
    for &j in candidates {
        if j == 0 || j >= t.len() {
            continue;
        }
        let mut lo = j;
        while lo > 0 && j - lo < REPEAT_WINDOW && t[lo] - t[lo - 1] <= gap_s {
            lo -= 1;
        }
        let mut hi = j;
        while hi + 1 < t.len() && hi - j < REPEAT_WINDOW && t[hi + 1] - t[hi] <= gap_s {
            hi += 1;
        }
        // The samples of the window as the index counts them: without the lines already
        // dropped, and (for the second fit) without `j`.
        let window = |without_j: bool| {
            let mut k = 0.0;
            let mut pts = Vec::with_capacity(hi - lo + 1);
            for (i, &ti) in t.iter().enumerate().take(hi + 1).skip(lo) {
                if (without_j && i == j) || dropped.binary_search(&i).is_ok() {
                    continue;
                }
                pts.push((k, ti));
                k += 1.0;
            }
            residual_range(&pts)
        };
        if window(true) <= window(false) {
            dropped.push(j);
        }
    }
    dropped
}

/// Spread (largest minus smallest residual) of the least-squares line through `(k, t)`.
fn residual_range(pts: &[(f64, f64)]) -> f64 {
    let Some(&(_, t0)) = pts.first() else {
        return 0.0;
    };
    let n = pts.len() as f64;
    let k_mean = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let t_mean = pts.iter().map(|p| p.1 - t0).sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &(k, t) in pts {
        sxy += (k - k_mean) * (t - t0 - t_mean);
        sxx += (k - k_mean) * (k - k_mean);
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(k, t) in pts {
        let e = t - t0 - slope * k;
        lo = lo.min(e);
        hi = hi.max(e);
    }
    hi - lo
}

/// The smallest positive step, when every positive step is a whole multiple of it.
fn resolution(t: &[f64]) -> Option<f64> {
    let r = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    if !r.is_finite() {
        return None;
    }
    let whole = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .all(|d| {
            let m = d / r;
            (m - m.round()).abs() <= MULTIPLE_TOLERANCE * m.max(1.0)
        });
    whole.then_some(r)
}

/// Median time per sample over blocks of [`PERIOD_BLOCK`] samples: robust to gaps, and right
/// where single steps are 0 or one resolution.
fn robust_period(t: &[f64]) -> Option<f64> {
    let mut per: Vec<f64> = t
        .windows(PERIOD_BLOCK + 1)
        .step_by(PERIOD_BLOCK)
        .map(|w| (w[PERIOD_BLOCK] - w[0]) / PERIOD_BLOCK as f64)
        .filter(|p| *p > 0.0)
        .collect();
    if per.is_empty() {
        return None;
    }
    let mid = per.len() / 2;
    let (_, m, _) = per.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// `(c, p)` with `c + p k` within half a resolution of the centre of stamp `k`'s band for every
/// `k`, or `None`. The slope is the least-squares one; the offset the centre of the band of
/// offsets every stamp allows.
fn fit(seg: &[f64], r: f64) -> Option<(f64, f64)> {
    let n = seg.len();
    if n < 2 {
        return None;
    }
    // Relative to the first stamp, so epoch seconds keep their digits.
    let t0 = seg[0];
    let nf = n as f64;
    let k_mean = (nf - 1.0) / 2.0;
    let t_mean = seg.iter().map(|t| t - t0).sum::<f64>() / nf;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, t) in seg.iter().enumerate() {
        let dk = k as f64 - k_mean;
        sxy += dk * (t - t0 - t_mean);
        sxx += dk * dk;
    }
    let p = sxy / sxx;
    if p.is_nan() || p <= 0.0 {
        return None;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, t) in seg.iter().enumerate() {
        let e = t - t0 - p * k as f64;
        lo = lo.min(e);
        hi = hi.max(e);
    }
    // Every residual within one band width, with 2 % of slack for a stamp on the edge of its
    // band (a true time of exactly 130.01 s truncated in floating point to 130.00).
    (hi - lo <= r * (1.0 + BAND_SLACK)).then(|| (t0 + (lo + hi) / 2.0, p))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` samples at `rate` Hz from `t0`, stamped with `res` truncation.
    fn truncated(t0: f64, n: usize, rate: f64, res: f64) -> (Vec<f64>, Vec<f64>) {
        let truth: Vec<f64> = (0..n).map(|k| t0 + k as f64 / rate).collect();
        let stamps = truth.iter().map(|t| (t / res).floor() * res).collect();
        (truth, stamps)
    }

    #[test]
    fn epoch_stamps_at_10_ms_for_200_hz_are_rebuilt_within_their_resolution() {
        let t0 = 1_700_000_000.123_4;
        let (truth, stamps) = truncated(t0, 6_000, 200.0, 0.01);
        let Verdict::Rebuilt(r) = rebuild(&stamps) else {
            panic!("not rebuilt: {:?}", rebuild(&stamps));
        };
        assert_eq!(r.t_s.len(), stamps.len());
        assert!((r.resolution_s - 0.01).abs() < 1e-6, "{}", r.resolution_s);
        assert!((r.rate_hz - 200.0).abs() < 0.01, "{}", r.rate_hz);
        assert_eq!(r.segments, 1);
        assert!(r.repeated_stamps > 2_500, "{}", r.repeated_stamps);
        assert!(r.t_s.windows(2).all(|w| w[1] > w[0]), "strictly increasing");
        for (k, (t, s)) in r.t_s.iter().zip(&stamps).enumerate() {
            // Within the stamp's resolution (centred in the band the stamps allow).
            assert!(
                (t - s).abs() <= 0.01 * (1.0 + BAND_SLACK),
                "sample {k}: {t} vs {s}"
            );
        }
        // The steps are the true period: the rate is what the calibration integrates with.
        let worst = r
            .t_s
            .windows(2)
            .zip(truth.windows(2))
            .map(|(a, b)| ((a[1] - a[0]) - (b[1] - b[0])).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "{worst}");
    }

    #[test]
    fn a_gap_starts_a_new_segment_with_its_own_fit() {
        let (_, mut a) = truncated(100.0, 2_000, 200.0, 0.01);
        let (_, b) = truncated(130.0, 2_000, 200.0, 0.01);
        a.extend(b);
        let Verdict::Rebuilt(r) = rebuild(&a) else {
            panic!("not rebuilt: {:?}", rebuild(&a));
        };
        assert_eq!(r.segments, 2);
        assert!((r.t_s[2_000] - 130.0).abs() <= 0.01, "{}", r.t_s[2_000]);
        assert!(r.t_s[1_999] < 110.0);
    }

    #[test]
    fn fine_stamps_and_duplicate_lines_are_left_alone() {
        // Microsecond stamps at 100 Hz: nothing repeats.
        let t: Vec<f64> = (0..1_000).map(|k| k as f64 * 0.01).collect();
        assert_eq!(rebuild(&t), Verdict::Fine);
        // A repeated line in a fine stream is a duplicate, not quantisation.
        let mut d = t.clone();
        d.insert(500, d[500]);
        assert_eq!(rebuild(&d), Verdict::Fine);
    }

    /// Lines written twice among coarse stamps are found by the sample count they break; equal
    /// values that a still sensor gives by chance (same stamp, real samples) are kept.
    #[test]
    fn repeated_lines_among_coarse_stamps_are_told_from_chance_repeats() {
        let (_, stamps) = truncated(1_700_000_000.123_4, 6_000, 199.97, 0.01);
        // Real samples whose values would repeat by chance: every 97th with the stamp before.
        let chance: Vec<usize> = (1..stamps.len())
            .filter(|&i| i % 97 == 0 && stamps[i] == stamps[i - 1])
            .collect();
        assert!(chance.len() > 20);
        // Lines written twice, in the numbering of the file that holds them.
        let mut t = Vec::new();
        let mut candidates = Vec::new();
        let mut written_twice = Vec::new();
        for (i, &s) in stamps.iter().enumerate() {
            if chance.binary_search(&i).is_ok() {
                candidates.push(t.len());
            }
            t.push(s);
            if i % 503 == 250 {
                written_twice.push(t.len());
                candidates.push(t.len());
                t.push(s);
            }
        }
        let got = repeated_lines(&t, &candidates);
        assert_eq!(got, written_twice);
        // Without them, the stamps rebuild.
        let kept: Vec<f64> = (0..t.len())
            .filter(|i| got.binary_search(i).is_err())
            .map(|i| t[i])
            .collect();
        assert!(matches!(rebuild(&kept), Verdict::Rebuilt(_)));
        // A clock 150 ppm slow, so the stamps' phase sweeps the whole resolution: the extra
        // lines then leave no steady rate that fits every stamp.
        assert!(
            !matches!(rebuild(&t), Verdict::Rebuilt(_)),
            "the repeats break it"
        );
    }

    #[test]
    fn on_fine_stamps_every_repeated_line_is_dropped() {
        let mut t: Vec<f64> = (0..1_000).map(|k| k as f64 * 0.005).collect();
        t.insert(300, t[299]);
        t.insert(700, t[699]);
        assert_eq!(repeated_lines(&t, &[300, 700]), vec![300, 700]);
        assert!(repeated_lines(&t, &[]).is_empty());
    }

    #[test]
    fn a_rate_that_wanders_is_kept_as_written() {
        // The logger's rate drifts by 5 % over the recording: no single rate fits every stamp.
        let mut t = Vec::new();
        let mut x = 0.0;
        for k in 0..4_000 {
            x += 0.005 * (1.0 + 0.05 * k as f64 / 4_000.0);
            t.push((x / 0.01_f64).floor() * 0.01);
        }
        assert!(matches!(
            rebuild(&t),
            Verdict::Irregular {
                segment_start: 0,
                ..
            }
        ));
    }
}
