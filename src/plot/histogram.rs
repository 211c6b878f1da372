//! Histograms of calibration parameters, like imu_tk2's `plotAllCalibParams`: a grid of small
//! panels (one per parameter, say the x gyro scale), each overlaying one series per option set,
//! so the spread of the estimates over data sets or trials can be compared at a glance.
//!
//! [`histogram_bins`] chooses the bins; [`histograms_svg`] draws the grid.
//!
//! Invariants (besides the module-wide ones of `plot`):
//! - all series of a panel share that panel's bins, chosen from all its values together, so
//!   their heights compare bin for bin;
//! - every finite value is counted in exactly one bin: bins are `[lo + i·w, lo + (i+1)·w)`, the
//!   last one closed, and `lo + n·w` is not below the largest value;
//! - non-finite values are left out and counted in the panel's note.

use std::fmt::Write;

use super::axes::{
    fixed_tick, format_sig, nice_ticks, quantile_sorted, scaled_tick_labels, with_multiplier, Axes,
    Rect,
};
use super::svg::{
    coord, legend_layout, svg_open, text_width, truncate_to_width, write_legend, xml_escape,
    SeriesColours, GRID_COLOUR, LEGEND_TOP, MIN_WIDTH, NOTE_COLOUR, TEXT_COLOUR,
};

const MIN_BINS: usize = 5;
const MAX_BINS: usize = 30;
const OUTER: f64 = 16.0;
const CELL_W: f64 = 330.0;
const CELL_H: f64 = 262.0;
const GAP_X: f64 = 14.0;
const GAP_Y: f64 = 10.0;
/// Frame inside a cell: room on the left for count labels and "count", below for the x tick
/// labels, the unit and the note, above for the panel title.
const FRAME_LEFT: f64 = 58.0;
const FRAME_RIGHT: f64 = 14.0;
const FRAME_TOP: f64 = 26.0;
const FRAME_BOTTOM: f64 = 56.0;
const TICK_FONT: f64 = 11.0;

/// One panel of [`histograms_svg`]: a title (the parameter), the unit shown under its x axis,
/// and the series overlaid in it as `(name, values)` (say one per option set).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HistPanel {
    pub title: String,
    pub unit: String,
    pub series: Vec<(String, Vec<f64>)>,
}

/// Bins for the finite values of `values`: `(lo, width, counts)`, bin `i` being
/// `[lo + i·width, lo + (i+1)·width)` and the last one closed. None when no value is finite.
///
/// The width follows Freedman–Diaconis (2·IQR/n^⅓, robust to outliers), the count clamped to
/// 5..=30 so a panel is neither a single block nor a comb. Values that are all equal (to 1e-12
/// relative) get one bin 2 % of the value wide (1 for zero) centred on them.
pub fn histogram_bins(values: &[f64]) -> Option<(f64, f64, Vec<usize>)> {
    let (lo, width, n) = bin_layout(values)?;
    Some((lo, width, count_bins(values, lo, width, n)))
}

fn bin_layout(values: &[f64]) -> Option<(f64, f64, usize)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let (min, max) = (v[0], v[v.len() - 1]);
    // Halves, so that the span of values near ±f64::MAX does not overflow.
    let half_span = max / 2.0 - min / 2.0;
    if half_span <= max.abs().max(min.abs()) * 0.5e-12 {
        let centre = min / 2.0 + max / 2.0;
        let width = if centre == 0.0 {
            1.0
        } else {
            centre.abs() * 0.02
        };
        return Some((centre - width / 2.0, width, 1));
    }
    let half_iqr = quantile_sorted(&v, 0.75) / 2.0 - quantile_sorted(&v, 0.25) / 2.0;
    let half_fd = 2.0 * half_iqr / (v.len() as f64).cbrt();
    // An IQR of zero (most values equal) asks for infinitely many bins: the most allowed.
    let n = if half_fd > 0.0 {
        (half_span / half_fd).ceil()
    } else {
        MAX_BINS as f64
    };
    let n = (n as usize).clamp(MIN_BINS, MAX_BINS);
    let mut width = max / n as f64 - min / n as f64;
    // Rounding can leave the top edge a hair under the largest value; widen by ulps until the
    // bins hold it, so "every value lies in its bin" holds exactly, not within a tolerance.
    for _ in 0..64 {
        if min + n as f64 * width >= max {
            break;
        }
        width = width.next_up();
    }
    Some((min, width, n))
}

/// The bin of `v` (finite) among `n` bins from `lo` of `width`, consistent with the edges
/// `lo + i·width` as computed in floating point (the division alone can be one off).
fn bin_index(v: f64, lo: f64, width: f64, n: usize) -> usize {
    let guess = ((v - lo) / width).floor();
    let mut i = if guess >= 0.0 {
        (guess as usize).min(n - 1)
    } else {
        0
    };
    while i > 0 && v < lo + i as f64 * width {
        i -= 1;
    }
    while i + 1 < n && v >= lo + (i + 1) as f64 * width {
        i += 1;
    }
    i
}

fn count_bins(values: &[f64], lo: f64, width: f64, n: usize) -> Vec<usize> {
    let mut counts = vec![0; n];
    for &v in values.iter().filter(|v| v.is_finite()) {
        counts[bin_index(v, lo, width, n)] += 1;
    }
    counts
}

/// A grid of histogram panels, `columns` wide (at least 1), as a self-contained SVG document
/// with one legend of the series names above the grid.
pub fn histograms_svg(title: &str, panels: &[HistPanel], columns: usize) -> String {
    let cols = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(cols);
    let natural = 2.0 * OUTER + cols as f64 * CELL_W + (cols - 1) as f64 * GAP_X;
    let cell_w = if natural < MIN_WIDTH {
        (MIN_WIDTH - 2.0 * OUTER - (cols - 1) as f64 * GAP_X) / cols as f64
    } else {
        CELL_W
    };
    let width = natural.max(MIN_WIDTH);

    let colours = SeriesColours::new(
        panels
            .iter()
            .flat_map(|p| p.series.iter().map(|(n, _)| n.as_str())),
    );
    let legend_entries = colours.legend(|name| {
        panels.iter().any(|p| {
            p.series
                .iter()
                .any(|(n, v)| n == name && v.iter().any(|x| x.is_finite()))
        })
    });
    let legend = legend_layout(&legend_entries, OUTER, LEGEND_TOP, width - 2.0 * OUTER);
    let grid_top = LEGEND_TOP + legend.height + 8.0;
    let height = grid_top + rows as f64 * (CELL_H + GAP_Y) + 4.0;

    let mut s = String::with_capacity(16 * 1024);
    svg_open(&mut s, width, height, title);
    write_legend(&mut s, &legend);
    for (k, panel) in panels.iter().enumerate() {
        let (row, col) = (k / cols, k % cols);
        let cell = Rect {
            left: OUTER + col as f64 * (cell_w + GAP_X),
            top: grid_top + row as f64 * (CELL_H + GAP_Y),
            width: cell_w,
            height: CELL_H,
        };
        write_panel(&mut s, panel, &cell, &colours);
    }
    s.push_str("</svg>\n");
    s
}

/// X ticks whose labels fit side by side under a frame `frame_w` px wide showing `range`: the
/// most ticks (aiming at 6 down to 2) whose spacing leaves 6 px between neighbouring labels.
/// Returns (ticks, labels, power of ten factored out).
fn x_ticks_that_fit(range: (f64, f64), frame_w: f64) -> (Vec<f64>, Vec<String>, i32) {
    let mut last = (Vec::new(), Vec::new(), 0);
    for target in (2..=6).rev() {
        let (ticks, step) = nice_ticks(range.0, range.1, target);
        let (labels, e) = scaled_tick_labels(&ticks, step);
        let spacing = step / (range.1 - range.0) * frame_w;
        let widest = labels
            .iter()
            .map(|l| text_width(l, TICK_FONT))
            .fold(0.0, f64::max);
        let fits = widest + 6.0 <= spacing;
        last = (ticks, labels, e);
        if fits {
            break;
        }
    }
    last
}

fn write_panel(s: &mut String, panel: &HistPanel, cell: &Rect, colours: &SeriesColours) {
    let frame = Rect {
        left: cell.left + FRAME_LEFT,
        top: cell.top + FRAME_TOP,
        width: cell.width - FRAME_LEFT - FRAME_RIGHT,
        height: cell.height - FRAME_TOP - FRAME_BOTTOM,
    };
    let pooled: Vec<f64> = panel
        .series
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .collect();
    let non_finite = pooled.iter().filter(|v| !v.is_finite()).count();
    let layout = bin_layout(&pooled);
    let counted: Vec<(&str, Vec<usize>, usize)> = match layout {
        Some((lo, w, n)) => panel
            .series
            .iter()
            .filter_map(|(name, v)| {
                let finite = v.iter().filter(|x| x.is_finite()).count();
                (finite > 0).then(|| (name.as_str(), count_bins(v, lo, w, n), finite))
            })
            .collect(),
        None => Vec::new(),
    };
    let y_max = counted
        .iter()
        .flat_map(|(_, c, _)| c.iter().copied())
        .max()
        .unwrap_or(0);
    let x_range = match layout {
        // One bin: show it in the middle fifth, so it reads as a narrow spike, not a wall.
        Some((lo, w, 1)) => (lo - 2.0 * w, lo + 3.0 * w),
        Some((lo, w, n)) => (lo, lo + n as f64 * w),
        None => (0.0, 1.0),
    };
    let axes = Axes::new(frame, x_range, (0.0, (y_max.max(1) as f64) * 1.1));

    let _ = writeln!(s, r#"<g class="hist-panel">"#);
    let shown_title = truncate_to_width(&panel.title, cell.width - 8.0, 13.0);
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="13" fill="{TEXT_COLOUR}"><title>{}</title>{}</text>"#,
        coord(frame.left + frame.width / 2.0),
        coord(cell.top + 16.0),
        xml_escape(&panel.title),
        xml_escape(&shown_title)
    );

    // Counts are whole: drop fractional ticks of small ranges.
    let (y_ticks, y_step) = nice_ticks(axes.y_range.0, axes.y_range.1, 4);
    let y_ticks: Vec<f64> = y_ticks
        .into_iter()
        .filter(|t| layout.is_some() && t.fract().abs() < 1e-9)
        .collect();
    // Without data there is nothing to read off the axes: an empty frame says it best.
    let (x_ticks, x_labels, e) = match layout {
        Some(_) => x_ticks_that_fit(axes.x_range, frame.width),
        None => (Vec::new(), Vec::new(), 0),
    };

    let _ = writeln!(s, r#"<g stroke="{GRID_COLOUR}" stroke-width="1">"#);
    for &t in &y_ticks {
        let y = coord(axes.y(t));
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}"/>"#,
            frame.left,
            frame.right()
        );
    }
    for &t in &x_ticks {
        let x = coord(axes.x(t));
        let _ = writeln!(
            s,
            r#"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}"/>"#,
            frame.top,
            frame.bottom()
        );
    }
    s.push_str("</g>\n");

    if let Some((lo, w, _)) = layout {
        for (name, counts, finite) in &counted {
            write_series(s, &axes, name, counts, *finite, lo, w, colours.colour(name));
        }
    } else {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" fill="{NOTE_COLOUR}" font-size="14">no data</text>"#,
            frame.left + frame.width / 2.0,
            frame.top + frame.height / 2.0
        );
    }

    let _ = writeln!(
        s,
        r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="{TEXT_COLOUR}"/>"#,
        frame.left, frame.top, frame.width, frame.height
    );
    let _ = writeln!(s, r#"<g fill="{TEXT_COLOUR}" font-size="{TICK_FONT}">"#);
    for (&t, label) in x_ticks.iter().zip(&x_labels) {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            coord(axes.x(t)),
            frame.bottom() + 14.0,
            xml_escape(label)
        );
    }
    for &t in &y_ticks {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            frame.left - 5.0,
            coord(axes.y(t)) + 4.0,
            fixed_tick(t, y_step.max(1.0))
        );
    }
    let (lx, ly) = (cell.left + 12.0, frame.top + frame.height / 2.0);
    let _ = writeln!(
        s,
        r#"<text x="{lx:.1}" y="{ly:.1}" text-anchor="middle" transform="rotate(-90 {lx:.1} {ly:.1})">count</text>"#
    );
    s.push_str("</g>\n");
    let unit = truncate_to_width(&with_multiplier(&panel.unit, e), cell.width - 8.0, 12.0);
    let _ = writeln!(
        s,
        r#"<text class="unit" x="{:.1}" y="{:.1}" text-anchor="middle" fill="{TEXT_COLOUR}">{}</text>"#,
        coord(frame.left + frame.width / 2.0),
        frame.bottom() + 31.0,
        xml_escape(&unit)
    );
    if non_finite > 0 {
        let plural = if non_finite == 1 { "value" } else { "values" };
        let _ = writeln!(
            s,
            r#"<text class="note" x="{:.1}" y="{:.1}" text-anchor="middle" fill="{NOTE_COLOUR}" font-size="10">Not drawn: {non_finite} non-finite {plural}.</text>"#,
            coord(frame.left + frame.width / 2.0),
            frame.bottom() + 45.0,
        );
    }
    s.push_str("</g>\n");
}

/// One series as a filled, outlined step shape: semi-transparent so overlaid series show through
/// each other, outlined so each keeps a crisp edge where they overlap.
#[allow(clippy::too_many_arguments)] // one call site; the series and the bins it is drawn in
fn write_series(
    s: &mut String,
    axes: &Axes,
    name: &str,
    counts: &[usize],
    finite: usize,
    lo: f64,
    width: f64,
    colour: &str,
) {
    let base = coord(axes.y(0.0));
    let mut d = format!("M{:.1},{base:.1}", coord(axes.x(lo)));
    for (i, &c) in counts.iter().enumerate() {
        let _ = write!(
            d,
            "V{:.1}H{:.1}",
            coord(axes.y(c as f64)),
            coord(axes.x(lo + (i + 1) as f64 * width))
        );
    }
    let _ = write!(d, "V{base:.1}Z");
    let _ = writeln!(
        s,
        r#"<g class="hist" stroke="{colour}" fill="{colour}"><title>{}: n = {finite}, bins of {} from {}</title>
<path d="{d}" fill-opacity="0.18" stroke-width="1.6" stroke-linejoin="miter"/>
</g>"#,
        xml_escape(name),
        format_sig(width),
        format_sig(lo)
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{assert_plot_invariants, count, write_example};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn assert_bins_hold(values: &[f64]) {
        let (lo, w, counts) = histogram_bins(values).unwrap();
        let n = counts.len();
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        assert_eq!(counts.iter().sum::<usize>(), finite.len());
        assert!(w > 0.0 && w.is_finite() && lo.is_finite());
        let all_equal = finite.iter().all(|v| *v == finite[0]);
        if all_equal {
            assert_eq!(n, 1);
        } else {
            assert!((MIN_BINS..=MAX_BINS).contains(&n), "{n} bins");
        }
        let mut seen = vec![0; n];
        for &v in &finite {
            let i = bin_index(v, lo, w, n);
            let (a, b) = (lo + i as f64 * w, lo + (i + 1) as f64 * w);
            assert!(
                a <= v && (v < b || (i == n - 1 && v <= b)),
                "{v} not in [{a}, {b})"
            );
            seen[i] += 1;
        }
        assert_eq!(seen, counts);
    }

    #[test]
    fn bins_count_every_value_once() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let normal = Normal::new(0.001_33, 2e-6).unwrap();
        let scale: Vec<f64> = (0..500).map(|_| normal.sample(&mut rng)).collect();
        assert_bins_hold(&scale);
        assert_bins_hold(&[1.0, 2.0]);
        assert_bins_hold(&[0.1, 0.2, 0.3, 0.7, f64::NAN, f64::INFINITY]);
        // one far outlier: FD keeps the count bounded
        let mut with_outlier: Vec<f64> = (0..1000).map(|i| f64::from(i) * 1e-3).collect();
        with_outlier.push(1e6);
        assert_bins_hold(&with_outlier);
        // mostly equal (IQR = 0)
        let mut mostly = vec![5.0; 100];
        mostly.push(6.0);
        assert_bins_hold(&mostly);
        // sums where the top edge would round below the maximum
        let awkward: Vec<f64> = (0..97).map(|i| 0.1 * f64::from(i) + 1e-17).collect();
        assert_bins_hold(&awkward);
        assert_bins_hold(&[-f64::MAX, f64::MAX, 0.0]);
    }

    #[test]
    fn many_values_reach_more_bins_but_at_most_thirty() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let normal = Normal::new(0.0, 1.0).unwrap();
        let few: Vec<f64> = (0..10).map(|_| normal.sample(&mut rng)).collect();
        let many: Vec<f64> = (0..100_000).map(|_| normal.sample(&mut rng)).collect();
        assert_eq!(histogram_bins(&few).unwrap().2.len(), MIN_BINS);
        assert_eq!(histogram_bins(&many).unwrap().2.len(), MAX_BINS);
        let (_, _, c) = histogram_bins(&(0..200).map(f64::from).collect::<Vec<_>>()).unwrap();
        // FD for a uniform 0..199: width 2·99.5/200^⅓ ≈ 34 → 6 bins
        assert_eq!(c.len(), 6);
    }

    #[test]
    fn constant_data_gets_one_bin_around_the_value() {
        let (lo, w, c) = histogram_bins(&[0.0023; 7]).unwrap();
        assert_eq!(c, vec![7]);
        assert!(lo < 0.0023 && 0.0023 < lo + w && w < 0.001);
        let (lo, w, c) = histogram_bins(&[0.0, 0.0, f64::NAN]).unwrap();
        assert_eq!((c, lo + w / 2.0), (vec![2], 0.0));
        let (lo, w, c) = histogram_bins(&[-4.0]).unwrap();
        assert_eq!(c, vec![1]);
        assert!(lo < -4.0 && -4.0 < lo + w);
        assert!(histogram_bins(&[]).is_none());
        assert!(histogram_bins(&[f64::NAN, f64::NEG_INFINITY]).is_none());
    }

    fn example_panels(rng: &mut rand_chacha::ChaCha8Rng) -> Vec<HistPanel> {
        let sets = [
            ("default", 1.0),
            ("no gyro bias", 1.6),
            ("robust (Huber)", 0.8),
        ];
        let mut panel = |title: &str, unit: &str, mean: f64, sd: f64| HistPanel {
            title: title.to_owned(),
            unit: unit.to_owned(),
            series: sets
                .iter()
                .enumerate()
                .map(|(k, (name, f))| {
                    let d = Normal::new(mean + sd * 0.7 * k as f64, sd * f).unwrap();
                    ((*name).to_owned(), (0..60).map(|_| d.sample(rng)).collect())
                })
                .collect(),
        };
        let mut panels = vec![
            panel("gyro scale x", "rad/s per count", 0.001_33, 2e-6),
            panel("gyro scale y", "rad/s per count", 0.001_331, 3e-6),
            panel("acc scale z", "m/s² per count", 0.002_3, 4e-6),
            panel("acc misalignment yz", "rad", 1e-3, 4e-4),
            panel("gyro bias x", "counts", -31.0, 2.5),
            panel("acc bias <z> & more", "counts", 12000.0, 40.0),
        ];
        panels.push(HistPanel {
            title: "fixed g (all equal)".into(),
            unit: "m/s²".into(),
            series: vec![("default".into(), vec![9.81; 20])],
        });
        panels.push(HistPanel {
            title: "diverged".into(),
            unit: "".into(),
            series: vec![("default".into(), vec![f64::NAN, f64::INFINITY])],
        });
        panels[0].series[0].1.push(f64::NAN);
        panels
    }

    #[test]
    fn histograms_are_well_formed_with_legend_units_and_readable_ticks() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let panels = example_panels(&mut rng);
        let svg = histograms_svg("Calibration <params> & spread", &panels, 3);
        assert_plot_invariants(&svg);
        assert!(svg.contains("Calibration &lt;params&gt; &amp; spread"));
        assert!(svg.contains("acc bias &lt;z&gt; &amp; more"));
        assert_eq!(count(&svg, r#"<g class="legend""#), 1);
        for name in ["default", "no gyro bias", "robust (Huber)"] {
            assert_eq!(
                count(&svg, &format!(">{name}</text>")),
                1,
                "legend has {name}"
            );
        }
        assert_eq!(count(&svg, r#"<g class="hist-panel""#), panels.len());
        assert!(svg.contains("rad/s per count (×10⁻³)"));
        assert!(svg.contains("m/s² per count (×10⁻³)"));
        assert!(svg.contains("counts (×10³)"));
        assert!(svg.contains("Not drawn: 1 non-finite value."));
        assert!(svg.contains("Not drawn: 2 non-finite values."));
        assert!(svg.contains("no data"));
        // Scale-like ticks are short: no label with a run of leading zeros.
        assert!(!svg.contains(">0.00"), "unscaled tick label");
        // 3 series in 6 panels, 1 in the constant one, none in the diverged one
        assert_eq!(count(&svg, r#"<g class="hist""#), 19);
    }

    #[test]
    fn uncalibrated_is_black_and_colours_match_across_panels() {
        let p = |names: &[&str]| HistPanel {
            title: "p".into(),
            unit: "u".into(),
            series: names
                .iter()
                .map(|n| ((*n).to_owned(), vec![1.0, 2.0, 3.0]))
                .collect(),
        };
        let svg = histograms_svg(
            "",
            &[p(&["a", "uncalibrated"]), p(&["uncalibrated", "a"])],
            2,
        );
        assert_plot_invariants(&svg);
        assert_eq!(
            count(
                &svg,
                r##"<g class="hist" stroke="#000000" fill="#000000"><title>uncalibrated"##
            ),
            2
        );
        assert_eq!(
            count(
                &svg,
                r##"<g class="hist" stroke="#1f77b4" fill="#1f77b4"><title>a:"##
            ),
            2
        );
    }

    #[test]
    fn odd_inputs_give_valid_documents() {
        let odd = HistPanel {
            title: "\u{2}\"q\" 'a' <>".into(),
            unit: "&".into(),
            series: vec![
                (
                    "x".into(),
                    vec![-f64::MAX, f64::MAX, f64::NAN, f64::NEG_INFINITY],
                ),
                ("y".into(), vec![]),
                ("z".into(), vec![1e-300, 2e-300]),
            ],
        };
        for (panels, cols) in [
            (vec![], 0),
            (vec![HistPanel::default()], 3),
            (vec![odd.clone()], 1),
            (vec![odd.clone(), odd.clone(), odd], 2),
        ] {
            let svg = histograms_svg("", &panels, cols);
            assert_plot_invariants(&svg);
        }
    }

    /// Writes the example to `target/plot-examples/` for review (PNG too with rsvg-convert).
    #[test]
    fn render_example() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let panels = example_panels(&mut rng);
        let svg = histograms_svg("Calibration parameters by option set", &panels, 3);
        assert_plot_invariants(&svg);
        write_example("histograms", &svg);
    }
}
