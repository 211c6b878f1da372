//! Numbers to pixels and pixels to labels: the data-to-pixel mapping ([`Axes`] over a [`Rect`]),
//! "nice" tick values (1, 2 or 5 times a power of ten, [`nice_ticks`]) and the formatting of tick
//! labels and values, plus the quantile the box plots and histograms share.
//!
//! Invariants: a mapping never divides by zero (empty, reversed or non-finite ranges are
//! replaced by a usable one); no formatter here returns `NaN` or `inf`; nothing panics on data.

/// A rectangle in pixels, y growing downwards as in SVG.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub left: f64,
    pub top: f64,
    pub width: f64,
    pub height: f64,
}

impl Rect {
    pub fn right(&self) -> f64 {
        self.left + self.width
    }

    pub fn bottom(&self) -> f64 {
        self.top + self.height
    }
}

/// Linear mapping from a data range to a pixel rectangle (y up in data, down in pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axes {
    pub px: Rect,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
}

impl Axes {
    /// Ranges that are empty, reversed or not finite are replaced by a usable one around them,
    /// so the mapping never divides by zero.
    pub fn new(px: Rect, x_range: (f64, f64), y_range: (f64, f64)) -> Self {
        Self {
            px,
            x_range: usable_range(x_range),
            y_range: usable_range(y_range),
        }
    }

    pub fn x(&self, x: f64) -> f64 {
        let (lo, hi) = self.x_range;
        self.px.left + (x - lo) / (hi - lo) * self.px.width
    }

    pub fn y(&self, y: f64) -> f64 {
        let (lo, hi) = self.y_range;
        self.px.bottom() - (y - lo) / (hi - lo) * self.px.height
    }

    /// `x` in pixels, clamped to the plot area.
    pub fn x_clamped(&self, x: f64) -> f64 {
        self.x(x).clamp(self.px.left, self.px.right())
    }
}

pub(super) fn usable_range((lo, hi): (f64, f64)) -> (f64, f64) {
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) if hi > lo => (lo, hi),
        (true, true) if hi == lo => {
            let half = if lo == 0.0 { 0.5 } else { lo.abs() * 0.05 };
            (lo - half, lo + half)
        }
        (true, true) => (hi, lo),
        (true, false) => (lo - 0.5, lo + 0.5),
        (false, true) => (hi - 0.5, hi + 0.5),
        (false, false) => (0.0, 1.0),
    }
}

/// Tick values inside `[lo, hi]` spaced by a nice step (1, 2 or 5 times a power of ten), about
/// `target` of them. Returns the ticks and the step (for label precision); no ticks for an empty
/// or non-finite range.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    // A span that overflows (lo, hi near ∓f64::MAX) would make the step infinite and 0·step NaN.
    if !(lo.is_finite() && hi.is_finite() && hi > lo && (hi - lo).is_finite()) || target == 0 {
        return (Vec::new(), 0.0);
    }
    let raw = (hi - lo) / target as f64;
    let mag = 10f64.powf(raw.log10().floor());
    // The candidate whose tick count comes closest to the target.
    let span = hi - lo;
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .min_by(|a, b| {
            let miss = |s: f64| (span / s - target as f64).abs();
            miss(*a).total_cmp(&miss(*b))
        })
        .unwrap_or(mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    // Guards against a pathological range producing millions of ticks.
    let ticks = (first..=last)
        .take(target * 3 + 2)
        .map(|k| k as f64 * step)
        .collect();
    (ticks, step)
}

/// A tick label with as many decimals as the step needs (and no `-0`).
pub fn format_tick(v: f64, step: f64) -> String {
    let decimals = if step > 0.0 && step < 1.0 {
        (-step.log10().floor()) as usize
    } else {
        0
    };
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

pub(super) fn finite_min_max(vals: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    vals.filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// A tick label with as many decimals as `step` needs. Unlike [`format_tick`] it tolerates a
/// step that is a hair off its power of ten (0.09999… after rescaling), which would otherwise
/// add a spurious decimal.
pub(super) fn fixed_tick(v: f64, step: f64) -> String {
    let decimals = if step > 0.0 && step.is_finite() {
        ((-step.log10() - 1e-9).ceil().max(0.0) as usize).min(15)
    } else {
        0
    };
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

/// Tick labels for `ticks` (spaced by `step`) and the power of ten factored out of them, `0` for
/// none. Ticks all below 0.01 in magnitude, or reaching 10^4, are shown as multiples of 10^e with
/// e a multiple of three, so a scale factor of 0.00133 rad/s per count reads "1.33" next to
/// "×10⁻³" in the axis title rather than as a row of zeros that does not fit a small panel.
pub(super) fn scaled_tick_labels(ticks: &[f64], step: f64) -> (Vec<String>, i32) {
    let m = ticks
        .iter()
        .filter(|t| t.is_finite())
        .fold(0.0f64, |m, t| m.max(t.abs()));
    let e = if m > 0.0 && !(1e-2..1e4).contains(&m) {
        (m.log10().floor() / 3.0).floor() as i32 * 3
    } else {
        0
    };
    // Scale by an exact power of ten (multiply or divide by 10^|e|, exact up to 10^22).
    let scale = |v: f64| {
        if e < 0 {
            v * 10f64.powi(-e)
        } else {
            v / 10f64.powi(e)
        }
    };
    let labels = ticks
        .iter()
        .map(|&t| fixed_tick(scale(t), scale(step)))
        .collect();
    (labels, e)
}

/// "×10⁻³" for `e = -3`; empty for `e = 0`.
fn times_ten_to(e: i32) -> String {
    if e == 0 {
        return String::new();
    }
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::from("×10");
    if e < 0 {
        s.push('⁻');
    }
    for d in e.unsigned_abs().to_string().bytes() {
        s.push(SUP[usize::from(d - b'0')]);
    }
    s
}

/// `label` with the factored-out power of ten appended: "error [m/s] (×10⁻³)".
pub(super) fn with_multiplier(label: &str, e: i32) -> String {
    match (label.is_empty(), e) {
        (_, 0) => label.to_owned(),
        (true, _) => times_ten_to(e),
        (false, _) => format!("{label} ({})", times_ten_to(e)),
    }
}

/// `v` with about four significant digits, for tooltips and log-axis labels: plain decimals for
/// 0.001 <= |v| < 10^5, otherwise exponent form (`2.5e-6`). Never `NaN` or `inf`.
pub(super) fn format_sig(v: f64) -> String {
    if !v.is_finite() {
        return "?".to_owned();
    }
    if v == 0.0 {
        return "0".to_owned();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        trim_fraction_zeros(&format!("{v:.decimals$}"))
    } else {
        let s = format!("{v:.3e}");
        match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim_fraction_zeros(m)),
            None => s,
        }
    }
}

fn trim_fraction_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s.to_owned()
    }
}

/// Quantile of sorted finite values by linear interpolation between order statistics (type 7 of
/// Hyndman and Fan, numpy's default). `sorted` must not be empty.
pub(super) fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    let (a, b, f) = (sorted[lo], sorted[hi], h - lo as f64);
    if f == 0.0 {
        return a;
    }
    let d = b - a;
    // `b - a` overflows for values near ±f64::MAX; the weighted form cannot.
    if d.is_finite() {
        a + f * d
    } else {
        a * (1.0 - f) + b * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice() {
        let (t, step) = nice_ticks(0.02984, 511.718, 10);
        assert_eq!(step, 50.0);
        assert_eq!(t.first(), Some(&50.0));
        assert_eq!(t.last(), Some(&500.0));
        let (t, step) = nice_ticks(9.3, 10.4, 6);
        assert_eq!(step, 0.2);
        assert_eq!(
            t.iter().map(|v| format_tick(*v, step)).collect::<Vec<_>>(),
            vec!["9.4", "9.6", "9.8", "10.0", "10.2", "10.4"]
        );
        assert_eq!(format_tick(-1e-17, 0.1), "0.0");
        assert!(nice_ticks(1.0, 1.0, 5).0.is_empty());
        assert!(nice_ticks(0.0, f64::NAN, 5).0.is_empty());
        assert!(nice_ticks(-1e300, 1e300, 5).0.len() <= 17);
        assert!(nice_ticks(-f64::MAX, f64::MAX, 5).0.is_empty());
    }

    #[test]
    fn axes_map_corners_and_survive_degenerate_ranges() {
        let px = Rect {
            left: 10.0,
            top: 20.0,
            width: 100.0,
            height: 50.0,
        };
        let a = Axes::new(px, (0.0, 10.0), (-1.0, 1.0));
        assert_eq!((a.x(0.0), a.y(-1.0)), (10.0, 70.0));
        assert_eq!((a.x(10.0), a.y(1.0)), (110.0, 20.0));
        assert_eq!(a.x_clamped(1e9), 110.0);
        let d = Axes::new(px, (3.0, 3.0), (f64::NAN, f64::NAN));
        assert!(d.x(3.0).is_finite() && d.y(0.5).is_finite());
    }

    #[test]
    fn scale_like_ticks_get_short_labels_and_a_multiplier() {
        // 0.00133 rad/s per count, a few ppm of spread.
        let (ticks, step) = nice_ticks(0.0013290, 0.0013362, 4);
        let (labels, e) = scaled_tick_labels(&ticks, step);
        assert_eq!(e, -3);
        assert_eq!(labels, vec!["1.330", "1.332", "1.334", "1.336"]);
        assert_eq!(times_ten_to(e), "×10⁻³");
        assert_eq!(with_multiplier("rad/s", e), "rad/s (×10⁻³)");
        // 0.0023 m/s² per count
        let (ticks, step) = nice_ticks(0.00225, 0.00236, 5);
        let (labels, e) = scaled_tick_labels(&ticks, step);
        assert_eq!((e, labels.first().map(String::as_str)), (-3, Some("2.26")));
        // ordinary values stay as they are, big ones get ×10³
        let (ticks, step) = nice_ticks(-2.0, 9.0, 5);
        assert_eq!(scaled_tick_labels(&ticks, step).1, 0);
        let (ticks, step) = nice_ticks(0.0, 60000.0, 4);
        let (labels, e) = scaled_tick_labels(&ticks, step);
        assert_eq!((e, labels[1].as_str()), (3, "20"));
        assert_eq!(times_ten_to(12), "×10¹²");
        assert_eq!(fixed_tick(0.30000000000000004, 0.09999999999999999), "0.3");
    }

    #[test]
    fn sig_format_is_short_and_never_nan() {
        assert_eq!(format_sig(0.001), "0.001");
        assert_eq!(format_sig(1e-5), "1e-5");
        assert_eq!(format_sig(2.5e-6), "2.5e-6");
        assert_eq!(format_sig(123.456), "123.5");
        assert_eq!(format_sig(100000.0), "1e5");
        assert_eq!(format_sig(-0.5), "-0.5");
        assert_eq!(format_sig(f64::NAN), "?");
        assert_eq!(format_sig(f64::NEG_INFINITY), "?");
    }

    #[test]
    fn quantiles_interpolate_linearly() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&v, 0.25), 1.75);
        assert_eq!(quantile_sorted(&v, 0.5), 2.5);
        assert_eq!(quantile_sorted(&v, 1.0), 4.0);
        assert_eq!(quantile_sorted(&[7.0], 0.3), 7.0);
        let big = [-f64::MAX, f64::MAX];
        assert!(quantile_sorted(&big, 0.25).is_finite());
    }
}
