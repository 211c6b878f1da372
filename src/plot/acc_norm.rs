//! The calibrated accelerometer norm over time ([`acc_norm_svg`]), the plot `calibrate --plot`
//! writes.
//!
//! It shows the norm, the static intervals the calibration used (shaded), and the local gravity
//! `g_mag` (dashed), with ticks, labels and a legend. Long recordings are decimated to at most
//! [`MAX_DRAWN_POINTS`] points by keeping the minimum and the maximum of each pixel-wide bucket,
//! so a one-sample spike still shows and a 10-minute 1 kHz recording gives a file of a few tens
//! of kB. Non-finite samples are not drawn: a run of them leaves a gap in the line.
//!
//! The output is pinned byte for byte by `tests/golden/acc_norm_small.svg`.

use std::fmt::Write;

use super::axes::{finite_min_max, format_tick, nice_ticks, usable_range, Axes, Rect};
use super::svg::{xml_escape, GRID_COLOUR};

/// Upper bound on the vertices of the drawn line (two per bucket when decimating).
pub const MAX_DRAWN_POINTS: usize = 4000;

const WIDTH: f64 = 1000.0;
const HEIGHT: f64 = 420.0;
const MARGIN_LEFT: f64 = 72.0;
const MARGIN_RIGHT: f64 = 20.0;
const MARGIN_TOP: f64 = 50.0;
const MARGIN_BOTTOM: f64 = 55.0;

const LINE_COLOUR: &str = "#1f5fbf";
const STATIC_COLOUR: &str = "#2ca02c";
const G_COLOUR: &str = "#d62728";

/// The points to draw, in drawing order; `None` breaks the line.
///
/// Up to [`MAX_DRAWN_POINTS`] finite samples are kept as they are. Above, the x range is cut into
/// `MAX_DRAWN_POINTS / 2` buckets and each keeps its minimum and maximum sample (in time order),
/// so extremes survive; an empty bucket breaks the line.
pub fn decimate_min_max(t: &[f64], v: &[f64], x_range: (f64, f64)) -> Vec<Option<(f64, f64)>> {
    let n = t.len().min(v.len());
    let finite = |i: usize| t[i].is_finite() && v[i].is_finite();
    let n_finite = (0..n).filter(|&i| finite(i)).count();
    if n_finite <= MAX_DRAWN_POINTS {
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            if finite(i) {
                out.push(Some((t[i], v[i])));
            } else if out.last().is_some_and(Option::is_some) {
                out.push(None);
            }
        }
        return out;
    }

    let buckets = MAX_DRAWN_POINTS / 2;
    let (lo, hi) = usable_range(x_range);
    // (index of min, index of max) per bucket
    let mut ext: Vec<Option<(usize, usize)>> = vec![None; buckets];
    for i in 0..n {
        if !finite(i) {
            continue;
        }
        let b = (((t[i] - lo) / (hi - lo)) * buckets as f64).floor();
        let b = if b >= 0.0 {
            (b as usize).min(buckets - 1)
        } else {
            0
        };
        ext[b] = Some(match ext[b] {
            None => (i, i),
            Some((mn, mx)) => (
                if v[i] < v[mn] { i } else { mn },
                if v[i] > v[mx] { i } else { mx },
            ),
        });
    }
    let mut out = Vec::with_capacity(MAX_DRAWN_POINTS + 1);
    for e in ext {
        match e {
            None => {
                if out.last().is_some_and(Option::is_some) {
                    out.push(None);
                }
            }
            Some((mn, mx)) => {
                let (a, b) = if mn <= mx { (mn, mx) } else { (mx, mn) };
                out.push(Some((t[a], v[a])));
                if b != a {
                    out.push(Some((t[b], v[b])));
                }
            }
        }
    }
    out
}

/// SVG path data for a polyline with breaks: `M x,y L x,y x,y ... M ...`.
fn path_data(axes: &Axes, pts: &[Option<(f64, f64)>]) -> String {
    let mut d = String::with_capacity(pts.len() * 13);
    // Points after the first `L` of a subpath need only a separator (implicit lineto).
    let mut since_move = None::<usize>;
    for p in pts {
        match p {
            None => since_move = None,
            Some((x, y)) => {
                let cmd = match since_move {
                    None => "M",
                    Some(0) => "L",
                    Some(_) => " ",
                };
                let _ = write!(d, "{cmd}{:.1},{:.1}", axes.x(*x), axes.y(*y));
                since_move = Some(since_move.map_or(0, |k| k + 1));
            }
        }
    }
    d
}

/// The calibrated accelerometer norm over time, as a self-contained SVG document.
///
/// `t_s` and `norm_mps2` are paired by index (extra entries of the longer one are ignored);
/// `static_intervals_s` are `(start, end)` times, one shaded rectangle each (clamped to the time
/// axis; non-finite ones are left out); `g_mag` is drawn as a dashed line when finite.
pub fn acc_norm_svg(
    t_s: &[f64],
    norm_mps2: &[f64],
    static_intervals_s: &[(f64, f64)],
    g_mag: f64,
    title: &str,
) -> String {
    let n = t_s.len().min(norm_mps2.len());
    let (t_s, norm) = (&t_s[..n], &norm_mps2[..n]);
    let plot = Rect {
        left: MARGIN_LEFT,
        top: MARGIN_TOP,
        width: WIDTH - MARGIN_LEFT - MARGIN_RIGHT,
        height: HEIGHT - MARGIN_TOP - MARGIN_BOTTOM,
    };

    let finite_pairs = || {
        t_s.iter()
            .zip(norm)
            .filter(|(t, v)| t.is_finite() && v.is_finite())
    };
    let x_range = finite_min_max(finite_pairs().map(|(t, _)| *t)).unwrap_or((0.0, 1.0));
    let y_data = finite_min_max(
        finite_pairs()
            .map(|(_, v)| *v)
            .chain(std::iter::once(g_mag)),
    );
    let y_range = match y_data {
        Some((lo, hi)) => {
            let pad = ((hi - lo) * 0.05)
                .max(hi.abs().max(lo.abs()) * 1e-3)
                .max(1e-9);
            (lo - pad, hi + pad)
        }
        None => (0.0, 1.0),
    };
    let axes = Axes::new(plot, x_range, y_range);

    let mut s = String::with_capacity(64 * 1024);
    let _ = writeln!(
        s,
        r#"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">
<title>{t}</title>
<rect x="0" y="0" width="{WIDTH}" height="{HEIGHT}" fill="white"/>
<text x="{MARGIN_LEFT}" y="18" font-size="15">{t}</text>"#,
        t = xml_escape(title),
    );

    // Shaded static intervals first, so the grid and the data stay visible on top.
    let _ = writeln!(s, r#"<g fill="{STATIC_COLOUR}" fill-opacity="0.18">"#);
    for &(a, b) in static_intervals_s {
        if !(a.is_finite() && b.is_finite()) {
            continue;
        }
        let (x0, x1) = (axes.x_clamped(a.min(b)), axes.x_clamped(a.max(b)));
        let _ = writeln!(
            s,
            r#"<rect class="static" x="{x0:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/>"#,
            plot.top,
            x1 - x0,
            plot.height
        );
    }
    s.push_str("</g>\n");

    write_grid_and_ticks(&mut s, &axes);

    if let Some(gy) = Some(g_mag).filter(|g| g.is_finite()) {
        let y = axes.y(gy);
        let _ = writeln!(
            s,
            r#"<line class="g" x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{G_COLOUR}" stroke-width="1.2" stroke-dasharray="6 4"/>"#,
            plot.left,
            plot.right()
        );
    }

    let pts = decimate_min_max(t_s, norm, axes.x_range);
    if pts.iter().any(Option::is_some) {
        let _ = writeln!(
            s,
            r#"<path class="norm" d="{}" fill="none" stroke="{LINE_COLOUR}" stroke-width="1" stroke-linejoin="round"/>"#,
            path_data(&axes, &pts)
        );
    } else {
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" fill="#888888" font-size="16">no data</text>"##,
            plot.left + plot.width / 2.0,
            plot.top + plot.height / 2.0
        );
    }

    // Frame on top of everything drawn inside it.
    let _ = writeln!(
        s,
        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#333333"/>"##,
        plot.left, plot.top, plot.width, plot.height
    );
    write_legend(&mut s, &plot, g_mag);
    s.push_str("</svg>\n");
    s
}

fn write_grid_and_ticks(s: &mut String, axes: &Axes) {
    let plot = axes.px;
    let (x_ticks, x_step) = nice_ticks(axes.x_range.0, axes.x_range.1, 10);
    let (y_ticks, y_step) = nice_ticks(axes.y_range.0, axes.y_range.1, 6);
    let _ = writeln!(s, r#"<g stroke="{GRID_COLOUR}" stroke-width="1">"#);
    for &v in &x_ticks {
        let x = axes.x(v);
        let _ = writeln!(
            s,
            r#"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}"/>"#,
            plot.top,
            plot.bottom()
        );
    }
    for &v in &y_ticks {
        let y = axes.y(v);
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}"/>"#,
            plot.left,
            plot.right()
        );
    }
    s.push_str("</g>\n<g stroke=\"#333333\" stroke-width=\"1\">\n");
    for &v in &x_ticks {
        let x = axes.x(v);
        let _ = writeln!(
            s,
            r#"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}"/>"#,
            plot.bottom(),
            plot.bottom() + 5.0
        );
    }
    for &v in &y_ticks {
        let y = axes.y(v);
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}"/>"#,
            plot.left - 5.0,
            plot.left
        );
    }
    s.push_str("</g>\n<g fill=\"#333333\">\n");
    for &v in &x_ticks {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            axes.x(v),
            plot.bottom() + 18.0,
            format_tick(v, x_step)
        );
    }
    for &v in &y_ticks {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            plot.left - 8.0,
            axes.y(v) + 4.0,
            format_tick(v, y_step)
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">time (s)</text>"#,
        plot.left + plot.width / 2.0,
        plot.bottom() + 40.0
    );
    let (lx, ly) = (18.0, plot.top + plot.height / 2.0);
    let _ = writeln!(
        s,
        r#"<text x="{lx:.1}" y="{ly:.1}" text-anchor="middle" transform="rotate(-90 {lx:.1} {ly:.1})">|a| (m/s²)</text>"#
    );
    s.push_str("</g>\n");
}

/// One row in the top margin, right-aligned, so it never hides data.
fn write_legend(s: &mut String, plot: &Rect, g_mag: f64) {
    let g_label = if g_mag.is_finite() {
        format!("g = {g_mag} m/s²")
    } else {
        "g (not given)".to_owned()
    };
    // Widths estimated at ~6.5 px a character of the 12 px font.
    let text_w = |t: &str| t.chars().count() as f64 * 6.5;
    let entries = ["calibrated |a|", "static interval", g_label.as_str()];
    let total: f64 = entries.iter().map(|t| 30.0 + text_w(t) + 16.0).sum();
    let y = plot.top - 14.0;
    let mut x = plot.right() - total;
    s.push_str("<g class=\"legend\" fill=\"#333333\">\n");
    for (k, label) in entries.iter().enumerate() {
        let _ = match k {
            0 => writeln!(
                s,
                r#"<line x1="{x:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{LINE_COLOUR}" stroke-width="1.5"/>"#,
                x + 24.0
            ),
            1 => writeln!(
                s,
                r#"<rect x="{x:.1}" y="{:.1}" width="24" height="10" fill="{STATIC_COLOUR}" fill-opacity="0.18" stroke="{STATIC_COLOUR}" stroke-opacity="0.5"/>"#,
                y - 5.0
            ),
            _ => writeln!(
                s,
                r#"<line x1="{x:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{G_COLOUR}" stroke-width="1.2" stroke-dasharray="6 4"/>"#,
                x + 24.0
            ),
        };
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
            x + 30.0,
            y + 4.0,
            xml_escape(label)
        );
        x += 30.0 + text_w(label) + 16.0;
    }
    s.push_str("</g>\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{check_xml, count};

    /// 10 minutes at 1 kHz, a few poses, one spike.
    fn long_recording() -> (Vec<f64>, Vec<f64>) {
        let n = 600_000;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
        let v = (0..n)
            .map(|i| {
                let noise = ((i as f64 * 12.9898).sin() * 43758.5453).fract() * 0.05;
                let moving = (i / 5000) % 2 == 1;
                if i == 333_333 {
                    40.0
                } else if moving {
                    9.8 + 3.0 * (i as f64 * 0.01).sin() + noise
                } else {
                    9.81 + noise
                }
            })
            .collect();
        (t, v)
    }

    /// The whole document for a small input, so layout changes are seen in review.
    #[test]
    fn small_plot_matches_golden() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|t| {
                if (1.0..2.5).contains(t) {
                    9.81 + (t * 7.0).sin()
                } else {
                    9.81
                }
            })
            .collect();
        let svg = acc_norm_svg(&t, &v, &[(0.0, 0.9), (2.6, 4.9)], 9.81, "golden <plot>");
        check_xml(&svg).unwrap();
        crate::io::golden::assert_golden("acc_norm_small.svg", &svg);
    }

    #[test]
    fn plot_is_well_formed_with_one_rect_per_interval() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        let v: Vec<f64> = t.iter().map(|t| 9.81 + (t * 3.0).sin()).collect();
        let intervals = [
            (0.0, 1.0),
            (2.5, 3.0),
            (4.0, 4.5),
            (9.0, 20.0),
            (f64::NAN, 1.0),
        ];
        let svg = acc_norm_svg(&t, &v, &intervals, 9.81744, "Xsens <acc> & \"gyro\"");
        let names = check_xml(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
        assert_eq!(names[0], "svg");
        assert_eq!(
            count(&svg, r#"class="static""#),
            4,
            "non-finite interval left out"
        );
        assert_eq!(count(&svg, r#"class="g""#), 1);
        assert_eq!(count(&svg, r#"class="norm""#), 1);
        assert!(svg.contains("Xsens &lt;acc&gt; &amp; &quot;gyro&quot;"));
        assert!(svg.contains(">time (s)<") && svg.contains("m/s²"));
        assert!(svg.contains(r#"class="legend""#));
    }

    #[test]
    fn long_recordings_stay_small_and_keep_spikes() {
        let (t, v) = long_recording();
        let intervals: Vec<(f64, f64)> = (0..60)
            .map(|k| (k as f64 * 10.0, k as f64 * 10.0 + 5.0))
            .collect();
        let svg = acc_norm_svg(&t, &v, &intervals, 9.81, "long");
        assert!(svg.len() < 300_000, "{} bytes", svg.len());
        check_xml(&svg).unwrap();
        assert_eq!(count(&svg, r#"class="static""#), 60);

        let pts = decimate_min_max(&t, &v, (0.0, 600.0));
        assert!(pts.len() <= MAX_DRAWN_POINTS + 1, "{}", pts.len());
        assert!(
            pts.iter().flatten().any(|p| p.1 == 40.0),
            "the spike must survive"
        );
        // The path's highest point (smallest pixel y) is the spike.
        let axes_top = MARGIN_TOP;
        let d_start = svg.find(r#"class="norm" d=""#).unwrap();
        let d = &svg[d_start + 16..];
        let d = &d[..d.find('"').unwrap()];
        let min_y = d
            .split(['M', 'L', ' '])
            .filter_map(|p| p.split_once(',').and_then(|(_, y)| y.parse::<f64>().ok()))
            .fold(f64::INFINITY, f64::min);
        assert!(
            (min_y - axes_top).abs() < 20.0,
            "spike drawn at y = {min_y}"
        );
    }

    #[test]
    fn empty_nan_and_odd_inputs_do_not_panic() {
        let cases: Vec<(Vec<f64>, Vec<f64>, f64)> = vec![
            (vec![], vec![], 9.81),
            (vec![1.0], vec![9.8], 9.81),
            (vec![f64::NAN; 10], vec![f64::NAN; 10], f64::NAN),
            (
                vec![0.0, 1.0, 2.0, 3.0],
                vec![9.8, f64::NAN, f64::INFINITY, 9.9],
                9.81,
            ),
            (vec![5.0; 5000], vec![9.81; 5000], 9.81),
            (vec![0.0, 1.0, 2.0], vec![1.0], f64::INFINITY),
            (
                (0..9000)
                    .map(|i| if i % 3 == 0 { f64::NAN } else { i as f64 })
                    .collect(),
                vec![1.0; 9000],
                1.0,
            ),
        ];
        for (t, v, g) in cases {
            let svg = acc_norm_svg(&t, &v, &[(0.0, 1.0), (3.0, -1.0)], g, "");
            check_xml(&svg).unwrap_or_else(|e| panic!("{e} for {:?}", &t[..t.len().min(5)]));
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{svg}");
        }
        let svg = acc_norm_svg(&[], &[], &[], 9.81, "empty");
        assert!(svg.contains("no data"));
    }

    #[test]
    fn nan_runs_break_the_line() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let v = [1.0, 2.0, f64::NAN, 3.0, 4.0];
        let pts = decimate_min_max(&t, &v, (0.0, 4.0));
        assert_eq!(
            pts,
            vec![
                Some((0.0, 1.0)),
                Some((1.0, 2.0)),
                None,
                Some((3.0, 3.0)),
                Some((4.0, 4.0))
            ]
        );
        let axes = Axes::new(
            Rect {
                left: 0.0,
                top: 0.0,
                width: 4.0,
                height: 4.0,
            },
            (0.0, 4.0),
            (0.0, 4.0),
        );
        assert_eq!(path_data(&axes, &pts), "M0.0,3.0L1.0,2.0M3.0,1.0L4.0,0.0");
    }
}
