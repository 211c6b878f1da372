//! Tukey box plots of an evaluation's errors: one x label per group (a data set), one box per
//! series (an option set) side by side, like Figures 3 and 4 of the imu_tk2 report.
//!
//! [`box_stats`] computes the statistics; [`box_plot_svg`] draws one plot and [`box_panels_svg`]
//! stacks several (say orientation error above velocity error) in one document with a shared
//! legend.
//!
//! Invariants (besides the module-wide ones of `plot`):
//! - the y range covers every box, whisker end and outlier drawn ([`box_y_range`]);
//! - empty series (after dropping what cannot be drawn) take no room; a group without any data
//!   keeps its slot and label so the groups of stacked panels still read the same;
//! - on a log axis the statistics are those of the positive values (as matplotlib draws a box
//!   plot on a log axis), and the dropped non-positive values are counted in a note, as are
//!   non-finite ones on any axis;
//! - the width grows with the number of boxes (never under `MIN_WIDTH`), so boxes never get
//!   thinner than a readable slot.

use std::fmt::Write;

use super::axes::{
    format_sig, nice_ticks, quantile_sorted, scaled_tick_labels, with_multiplier, Axes, Rect,
};
use super::svg::{
    coord, legend_layout, svg_open, text_width, truncate_to_width, wrap_text, write_legend,
    xml_escape, SeriesColours, GRID_COLOUR, LEGEND_TOP, MIN_WIDTH, NOTE_COLOUR, TEXT_COLOUR,
};

/// Natural horizontal room per box.
const SLOT: f64 = 30.0;
/// At most this wide however much room there is: a fat box reads as more important.
const MAX_BOX_W: f64 = 36.0;
const GROUP_PAD: f64 = 12.0;
const MIN_GROUP_W: f64 = 56.0;
/// Group labels wrap at word boundaries; a group is widened up to this for its longest word.
const MAX_LABEL_W: f64 = 200.0;
const PANEL_H_SINGLE: f64 = 300.0;
const PANEL_H_STACKED: f64 = 230.0;
const LABEL_LINE: f64 = 14.0;
const NOTE_LINE: f64 = 16.0;
const PANEL_GAP: f64 = 22.0;
const OUTER: f64 = 16.0;
const RIGHT: f64 = 20.0;
const SEPARATOR_COLOUR: &str = "#e4e4e4";

/// Tukey box statistics: quartiles by linear interpolation between order statistics (type 7, as
/// numpy's default), whiskers at the most extreme data within 1.5 IQR of the box, the rest
/// outliers. NaN values are ignored; None when no finite value.
///
/// Infinities are ignored too (they have no place on an axis). `n` counts the values used;
/// `outliers` are sorted ascending. As in matplotlib, a whisker never ends inside the box: with
/// so few values that the data nearest to the box lie beyond the fence, it ends at the quartile.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxStats {
    pub n: usize,
    pub min: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub max: f64,
    pub whisker_lo: f64,
    pub whisker_hi: f64,
    pub outliers: Vec<f64>,
}

/// See [`BoxStats`].
pub fn box_stats(values: &[f64]) -> Option<BoxStats> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let (q1, median, q3) = (
        quantile_sorted(&v, 0.25),
        quantile_sorted(&v, 0.5),
        quantile_sorted(&v, 0.75),
    );
    // With values near ±f64::MAX the IQR overflows to +inf: then nothing is an outlier, which is
    // the honest answer for data spread over the whole range.
    let iqr = q3 - q1;
    let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let inside = |x: &&f64| (lo_fence..=hi_fence).contains(*x);
    let whisker_lo = v.iter().find(inside).map_or(q1, |&x| x.min(q1));
    let whisker_hi = v.iter().rev().find(inside).map_or(q3, |&x| x.max(q3));
    let outliers = v
        .iter()
        .copied()
        .filter(|x| !(lo_fence..=hi_fence).contains(x))
        .collect();
    Some(BoxStats {
        n: v.len(),
        min: v[0],
        q1,
        median,
        q3,
        max: v[v.len() - 1],
        whisker_lo,
        whisker_hi,
        outliers,
    })
}

/// One box: the values of one series (say one option set) in one group.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoxSeries {
    pub name: String,
    pub values: Vec<f64>,
}

/// Boxes side by side under one x label (say one data set).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoxGroup {
    pub label: String,
    pub series: Vec<BoxSeries>,
}

/// A box plot as a self-contained SVG document: `groups` along x, the statistics of each series
/// as a box, a y axis labelled `y_label` (log10 when `log_y`), and a legend of the series names.
pub fn box_plot_svg(title: &str, y_label: &str, groups: &[BoxGroup], log_y: bool) -> String {
    render(
        title,
        &[PanelSpec {
            y_label,
            groups,
            log_y,
        }],
    )
}

/// Several box plots stacked vertically in one SVG sharing one legend (and one colour per series
/// name): each panel is `(y label, groups, log y)`. Panels are as wide as the widest needs, so
/// with the same groups in every panel the boxes line up.
pub fn box_panels_svg(title: &str, panels: &[(String, Vec<BoxGroup>, bool)]) -> String {
    let specs: Vec<PanelSpec> = panels
        .iter()
        .map(|(y_label, groups, log_y)| PanelSpec {
            y_label,
            groups,
            log_y: *log_y,
        })
        .collect();
    render(title, &specs)
}

struct PanelSpec<'a> {
    y_label: &'a str,
    groups: &'a [BoxGroup],
    log_y: bool,
}

/// A panel reduced to what is drawn.
struct Prepared<'a> {
    y_label: &'a str,
    log_y: bool,
    /// (label, [(series name, stats)])
    groups: Vec<(&'a str, Vec<(&'a str, BoxStats)>)>,
    non_finite: usize,
    non_positive: usize,
}

fn prepare<'a>(spec: &PanelSpec<'a>) -> Prepared<'a> {
    let (mut non_finite, mut non_positive) = (0, 0);
    let groups = spec
        .groups
        .iter()
        .map(|g| {
            let boxes = g
                .series
                .iter()
                .filter_map(|s| {
                    non_finite += s.values.iter().filter(|v| !v.is_finite()).count();
                    let drawable: Vec<f64> = if spec.log_y {
                        non_positive += s
                            .values
                            .iter()
                            .filter(|v| v.is_finite() && **v <= 0.0)
                            .count();
                        s.values.iter().copied().filter(|v| *v > 0.0).collect()
                    } else {
                        s.values.clone()
                    };
                    box_stats(&drawable).map(|st| (s.name.as_str(), st))
                })
                .collect();
            (g.label.as_str(), boxes)
        })
        .collect();
    Prepared {
        y_label: spec.y_label,
        log_y: spec.log_y,
        groups,
        non_finite,
        non_positive,
    }
}

impl Prepared<'_> {
    fn stats(&self) -> impl Iterator<Item = &BoxStats> {
        self.groups
            .iter()
            .flat_map(|(_, b)| b.iter().map(|(_, s)| s))
    }

    /// "Not drawn: …" when data was dropped, else None.
    fn note(&self) -> Option<String> {
        let plural = |n: usize| if n == 1 { "value" } else { "values" };
        let mut parts = Vec::new();
        if self.non_positive > 0 {
            parts.push(format!(
                "{} non-positive {} (log axis)",
                self.non_positive,
                plural(self.non_positive)
            ));
        }
        if self.non_finite > 0 {
            parts.push(format!(
                "{} non-finite {}",
                self.non_finite,
                plural(self.non_finite)
            ));
        }
        (!parts.is_empty()).then(|| format!("Not drawn: {}.", parts.join(", ")))
    }
}

/// The y range, in axis units (values, or log10 of values when `log_y`), that shows every box,
/// whisker end and outlier of `stats`, with 5 % of air at each end; None without stats.
///
/// A linear range of non-negative data (errors) starts at 0 rather than below it. With `log_y`
/// the statistics must be of positive values, as [`box_plot_svg`] computes them.
fn box_y_range<'a>(
    stats: impl IntoIterator<Item = &'a BoxStats>,
    log_y: bool,
) -> Option<(f64, f64)> {
    let (lo, hi) = stats.into_iter().fold(None, |acc: Option<(f64, f64)>, s| {
        // min and max bound the whiskers and the outliers; the whiskers are included anyway so
        // the promise holds for hand-made stats too.
        let (a, b) = (s.min.min(s.whisker_lo), s.max.max(s.whisker_hi));
        Some(acc.map_or((a, b), |(lo, hi)| (lo.min(a), hi.max(b))))
    })?;
    let to_axis = |v: f64| if log_y { v.log10() } else { v };
    let (alo, ahi) = (to_axis(lo), to_axis(hi));
    if !(alo.is_finite() && ahi.is_finite()) {
        return None;
    }
    let span = ahi - alo;
    let pad = if span > 0.0 && span.is_finite() {
        0.05 * span
    } else if span == 0.0 {
        if log_y || alo == 0.0 {
            0.5
        } else {
            alo.abs() * 0.1
        }
    } else {
        0.0
    };
    let mut bottom = (alo - pad).max(-f64::MAX);
    if !log_y && lo >= 0.0 && bottom < 0.0 {
        bottom = 0.0;
    }
    Some((bottom, (ahi + pad).min(f64::MAX)))
}

/// Ticks of the y axis: labelled (axis position, label), unlabelled minor positions, and the
/// power of ten factored out of the labels (linear axes only).
fn y_ticks(range: (f64, f64), log_y: bool) -> (Vec<(f64, String)>, Vec<f64>, i32) {
    if log_y {
        let (major, minor) = log_ticks(range.0, range.1);
        return (major, minor, 0);
    }
    let (ticks, step) = nice_ticks(range.0, range.1, 6);
    let (labels, e) = scaled_tick_labels(&ticks, step);
    (ticks.into_iter().zip(labels).collect(), Vec::new(), e)
}

/// Log10 axis ticks between `lo` and `hi` (in decades): labels at powers of ten (every few when
/// the range spans many decades), at 1-2-5 when fewer than two powers fall inside, at linear
/// nice values when even those are too few; minor ticks at 2…9 × 10^k when ≤ 6 decades.
fn log_ticks(lo: f64, hi: f64) -> (Vec<(f64, String)>, Vec<f64>) {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return (Vec::new(), Vec::new());
    }
    // Far beyond any f64 anyway; keeps the loops short for absurd ranges.
    let (lo, hi) = (lo.max(-330.0), hi.min(330.0));
    let (k_lo, k_hi) = (lo.floor() as i32, hi.ceil() as i32);
    let decades = hi - lo;
    let every = ((decades / 8.0).ceil() as i32).max(1);
    let inside = |p: f64| p >= lo - 1e-9 && p <= hi + 1e-9;
    let label = |p: f64| format_sig(10f64.powf(p));
    let mut major: Vec<(f64, String)> = (k_lo..=k_hi)
        .filter(|k| k.rem_euclid(every) == 0 && inside(f64::from(*k)))
        .map(|k| (f64::from(k), label(f64::from(k))))
        .collect();
    if major.len() < 2 {
        major = (k_lo..=k_hi)
            .flat_map(|k| [1.0f64, 2.0, 5.0].map(|m| m.log10() + f64::from(k)))
            .filter(|p| inside(*p))
            .map(|p| (p, label(p)))
            .collect();
    }
    if major.len() < 2 {
        let (ticks, _) = nice_ticks(10f64.powf(lo), 10f64.powf(hi), 4);
        major = ticks
            .into_iter()
            .filter(|t| *t > 0.0)
            .map(|t| (t.log10(), format_sig(t)))
            .collect();
    }
    let minor = if decades <= 6.0 {
        (k_lo..=k_hi)
            .flat_map(|k| (2..=9).map(move |m| f64::from(m).log10() + f64::from(k)))
            .filter(|p| inside(*p) && !major.iter().any(|(q, _)| (q - p).abs() < 1e-9))
            .collect()
    } else {
        Vec::new()
    };
    (major, minor)
}

/// Horizontal layout of one panel's groups: (left, width) of each group and the centres and
/// width of its boxes.
struct GroupLayout {
    left: f64,
    width: f64,
    centres: Vec<f64>,
    box_w: f64,
}

fn natural_group_width(label: &str, n_boxes: usize) -> f64 {
    let longest_word = label
        .split_whitespace()
        .map(|w| text_width(w, 12.0))
        .fold(0.0, f64::max);
    (n_boxes as f64 * SLOT + 2.0 * GROUP_PAD)
        .max(MIN_GROUP_W)
        .max((longest_word + 10.0).min(MAX_LABEL_W))
}

fn layout_groups(p: &Prepared, left: f64, plot_w: f64) -> Vec<GroupLayout> {
    let natural: Vec<f64> = p
        .groups
        .iter()
        .map(|(label, boxes)| natural_group_width(label, boxes.len()))
        .collect();
    let total: f64 = natural.iter().sum();
    // Extra room is shared in proportion, so relative group widths stay as they were.
    let scale = if total > 0.0 { plot_w / total } else { 1.0 };
    let mut x = left;
    natural
        .iter()
        .zip(&p.groups)
        .map(|(w, (_, boxes))| {
            let width = w * scale;
            let n = boxes.len();
            let slot = if n == 0 {
                0.0
            } else {
                ((width - 2.0 * GROUP_PAD) / n as f64).min(2.0 * MAX_BOX_W)
            };
            let start = x + (width - slot * n as f64) / 2.0;
            let centres = (0..n).map(|i| start + (i as f64 + 0.5) * slot).collect();
            let g = GroupLayout {
                left: x,
                width,
                centres,
                box_w: (slot * 0.7).min(MAX_BOX_W),
            };
            x += width;
            g
        })
        .collect()
}

fn render(title: &str, specs: &[PanelSpec]) -> String {
    let panels: Vec<Prepared> = specs.iter().map(prepare).collect();
    let colours = SeriesColours::new(
        specs
            .iter()
            .flat_map(|p| p.groups.iter())
            .flat_map(|g| g.series.iter().map(|s| s.name.as_str())),
    );
    let drawn = |name: &str| {
        panels.iter().any(|p| {
            p.groups
                .iter()
                .any(|(_, b)| b.iter().any(|(n, _)| *n == name))
        })
    };
    let legend_entries = colours.legend(drawn);

    let panel_h = if panels.len() > 1 {
        PANEL_H_STACKED
    } else {
        PANEL_H_SINGLE
    };
    // Ranges and ticks first: the widest tick label sets the left margin of every panel.
    let axes_info: Vec<_> = panels
        .iter()
        .map(|p| {
            let range = box_y_range(p.stats(), p.log_y);
            let ticks = range.map(|r| y_ticks(r, p.log_y));
            (range, ticks)
        })
        .collect();
    let widest_tick = axes_info
        .iter()
        .filter_map(|(_, t)| t.as_ref())
        .flat_map(|(major, _, _)| major.iter().map(|(_, l)| text_width(l, 12.0)))
        .fold(0.0, f64::max);
    let left = OUTER + 14.0 + 10.0 + widest_tick + 8.0;
    let natural_w = panels
        .iter()
        .map(|p| {
            p.groups
                .iter()
                .map(|(label, b)| natural_group_width(label, b.len()))
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    let plot_w = natural_w.max(MIN_WIDTH - left - RIGHT);
    let width = left + plot_w + RIGHT;

    let legend = legend_layout(&legend_entries, left, LEGEND_TOP, plot_w);
    // Vertical layout: frame tops, label line counts, notes.
    let mut y = LEGEND_TOP + legend.height + 12.0;
    let mut placed = Vec::with_capacity(panels.len());
    for p in &panels {
        let groups = layout_groups(p, left, plot_w);
        let labels: Vec<Vec<String>> = p
            .groups
            .iter()
            .zip(&groups)
            .map(|((label, _), g)| wrap_text(label, g.width - 8.0, 12.0))
            .collect();
        let lines = labels.iter().map(Vec::len).max().unwrap_or(0);
        let frame = Rect {
            left,
            top: y,
            width: plot_w,
            height: panel_h,
        };
        let note = p.note();
        y += panel_h + 8.0 + lines as f64 * LABEL_LINE;
        if note.is_some() {
            y += NOTE_LINE;
        }
        y += PANEL_GAP;
        placed.push((frame, groups, labels, note));
    }
    let height = y - PANEL_GAP + 12.0;

    let mut s = String::with_capacity(16 * 1024);
    svg_open(&mut s, width, height, title);
    write_legend(&mut s, &legend);
    for ((p, (range, ticks)), (frame, groups, labels, note)) in
        panels.iter().zip(&axes_info).zip(&placed)
    {
        write_panel(
            &mut s,
            p,
            *range,
            ticks.as_ref(),
            frame,
            groups,
            labels,
            note.as_deref(),
            &colours,
        );
    }
    s.push_str("</svg>\n");
    s
}

type Ticks = (Vec<(f64, String)>, Vec<f64>, i32);

#[allow(clippy::too_many_arguments)] // one call site; a struct would only rename the list
fn write_panel(
    s: &mut String,
    p: &Prepared,
    range: Option<(f64, f64)>,
    ticks: Option<&Ticks>,
    frame: &Rect,
    groups: &[GroupLayout],
    labels: &[Vec<String>],
    note: Option<&str>,
    colours: &SeriesColours,
) {
    let axes = Axes::new(*frame, (0.0, 1.0), range.unwrap_or((0.0, 1.0)));
    let ya = |v: f64| coord(axes.y(if p.log_y { v.log10() } else { v }));
    let _ = writeln!(s, r#"<g class="panel">"#);

    // Grid under everything.
    let empty = (Vec::new(), Vec::new(), 0);
    let (major, minor, e) = ticks.unwrap_or(&empty);
    let _ = writeln!(s, r#"<g stroke="{GRID_COLOUR}" stroke-width="1">"#);
    for (pos, _) in major {
        let y = coord(axes.y(*pos));
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}"/>"#,
            frame.left,
            frame.right()
        );
    }
    s.push_str("</g>\n");
    // Separators between groups, so each label plainly owns its boxes.
    let _ = writeln!(s, r#"<g stroke="{SEPARATOR_COLOUR}" stroke-width="1">"#);
    for g in groups.iter().skip(1) {
        let _ = writeln!(
            s,
            r#"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}"/>"#,
            frame.top,
            frame.bottom(),
            x = coord(g.left)
        );
    }
    s.push_str("</g>\n");

    for ((label, boxes), g) in p.groups.iter().zip(groups) {
        for ((name, st), &c) in boxes.iter().zip(&g.centres) {
            write_box(s, name, label, st, c, g.box_w, &ya, colours.colour(name));
        }
    }
    if range.is_none() {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" fill="{NOTE_COLOUR}" font-size="16">no data</text>"#,
            frame.left + frame.width / 2.0,
            frame.top + frame.height / 2.0
        );
    }

    let _ = writeln!(
        s,
        r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="{TEXT_COLOUR}"/>"#,
        frame.left, frame.top, frame.width, frame.height
    );
    let _ = writeln!(s, r#"<g stroke="{TEXT_COLOUR}" stroke-width="1">"#);
    for (pos, len) in major
        .iter()
        .map(|(p, _)| (*p, 5.0))
        .chain(minor.iter().map(|p| (*p, 3.0)))
    {
        let y = coord(axes.y(pos));
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}"/>"#,
            frame.left - len,
            frame.left
        );
    }
    s.push_str("</g>\n");

    let _ = writeln!(s, r#"<g fill="{TEXT_COLOUR}">"#);
    for (pos, label) in major {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            frame.left - 8.0,
            coord(axes.y(*pos)) + 4.0,
            xml_escape(label)
        );
    }
    let y_label = truncate_to_width(&with_multiplier(p.y_label, *e), frame.height, 13.0);
    let (lx, ly) = (OUTER + 8.0, frame.top + frame.height / 2.0);
    let _ = writeln!(
        s,
        r#"<text x="{lx:.1}" y="{ly:.1}" text-anchor="middle" font-size="13" transform="rotate(-90 {lx:.1} {ly:.1})">{}</text>"#,
        xml_escape(&y_label)
    );
    for (lines, g) in labels.iter().zip(groups) {
        let x = coord(g.left + g.width / 2.0);
        for (i, line) in lines.iter().enumerate() {
            let _ = writeln!(
                s,
                r#"<text class="group-label" x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                frame.bottom() + 16.0 + i as f64 * LABEL_LINE,
                xml_escape(line)
            );
        }
    }
    s.push_str("</g>\n");
    if let Some(note) = note {
        let lines = labels.iter().map(Vec::len).max().unwrap_or(0);
        let _ = writeln!(
            s,
            r#"<text class="note" x="{:.1}" y="{:.1}" fill="{NOTE_COLOUR}" font-size="11">{}</text>"#,
            frame.left,
            frame.bottom() + 18.0 + lines as f64 * LABEL_LINE,
            xml_escape(note)
        );
    }
    s.push_str("</g>\n");
}

#[allow(clippy::too_many_arguments)] // the box, where, and how: all needed, one call site
fn write_box(
    s: &mut String,
    name: &str,
    group: &str,
    st: &BoxStats,
    centre: f64,
    box_w: f64,
    ya: &impl Fn(f64) -> f64,
    colour: &str,
) {
    let (x, half, cap) = (coord(centre), box_w / 2.0, box_w / 4.0);
    let _ = writeln!(
        s,
        r#"<g class="box" stroke="{colour}" fill="{colour}"><title>{}: n = {}, median {}, quartiles {} to {}, whiskers {} to {}, {} outliers</title>"#,
        xml_escape(&format!("{name} · {group}")),
        st.n,
        format_sig(st.median),
        format_sig(st.q1),
        format_sig(st.q3),
        format_sig(st.whisker_lo),
        format_sig(st.whisker_hi),
        st.outliers.len()
    );
    let (y_q1, y_q3, y_med) = (ya(st.q1), ya(st.q3), ya(st.median));
    let (y_lo, y_hi) = (ya(st.whisker_lo), ya(st.whisker_hi));
    let _ = writeln!(
        s,
        r#"<line x1="{x:.1}" y1="{y_q1:.1}" x2="{x:.1}" y2="{y_lo:.1}"/>
<line x1="{x:.1}" y1="{y_q3:.1}" x2="{x:.1}" y2="{y_hi:.1}"/>
<line x1="{:.1}" y1="{y_lo:.1}" x2="{:.1}" y2="{y_lo:.1}"/>
<line x1="{:.1}" y1="{y_hi:.1}" x2="{:.1}" y2="{y_hi:.1}"/>
<rect x="{:.1}" y="{y_q3:.1}" width="{:.1}" height="{:.1}" fill-opacity="0.3" stroke-width="1.2"/>
<line x1="{:.1}" y1="{y_med:.1}" x2="{:.1}" y2="{y_med:.1}" stroke-width="2.2"/>"#,
        x - cap,
        x + cap,
        x - cap,
        x + cap,
        x - half,
        box_w,
        (y_q1 - y_q3).max(0.0),
        x - half,
        x + half,
    );
    // Outliers closer than half a pixel would be drawn on top of each other: draw one.
    let mut ys: Vec<f64> = st
        .outliers
        .iter()
        .map(|&v| (ya(v) * 2.0).round() / 2.0)
        .collect();
    ys.dedup();
    for y in ys {
        let _ = writeln!(
            s,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="2.5" fill="none"/>"#
        );
    }
    s.push_str("</g>\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::test_util::{assert_plot_invariants, count, write_example};
    use rand::SeedableRng;
    use rand_distr::{Distribution, LogNormal};

    fn series(name: &str, values: Vec<f64>) -> BoxSeries {
        BoxSeries {
            name: name.to_owned(),
            values,
        }
    }

    #[test]
    fn stats_of_one_to_nine() {
        let v: Vec<f64> = (1..=9).map(f64::from).collect();
        let s = box_stats(&v).unwrap();
        assert_eq!((s.n, s.min, s.max), (9, 1.0, 9.0));
        assert_eq!((s.q1, s.median, s.q3), (3.0, 5.0, 7.0));
        assert_eq!((s.whisker_lo, s.whisker_hi), (1.0, 9.0));
        assert!(s.outliers.is_empty());
    }

    #[test]
    fn numpy_type_7_quartiles() {
        // numpy.percentile([1, 2, 3, 4, 10], [25, 50, 75]) = [2, 3, 4]
        let s = box_stats(&[10.0, 1.0, 3.0, 2.0, 4.0]).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (2.0, 3.0, 4.0));
        // ... and of [1, 2, 3, 4]: [1.75, 2.5, 3.25]
        let s = box_stats(&[4.0, 3.0, 2.0, 1.0]).unwrap();
        assert_eq!((s.q1, s.median, s.q3), (1.75, 2.5, 3.25));
    }

    #[test]
    fn a_far_value_is_an_outlier_not_a_whisker() {
        let mut v: Vec<f64> = (1..=9).map(f64::from).collect();
        v.push(100.0);
        v.push(-50.0);
        let s = box_stats(&v).unwrap();
        assert_eq!(s.outliers, vec![-50.0, 100.0]);
        assert_eq!((s.whisker_lo, s.whisker_hi), (1.0, 9.0));
        assert_eq!((s.min, s.max), (-50.0, 100.0));
    }

    #[test]
    fn nan_and_infinities_are_ignored() {
        let v = [
            f64::NAN,
            1.0,
            2.0,
            f64::INFINITY,
            3.0,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let s = box_stats(&v).unwrap();
        assert_eq!(s, box_stats(&[1.0, 2.0, 3.0]).unwrap());
        assert_eq!(s.n, 3);
        assert!(box_stats(&[]).is_none());
        assert!(box_stats(&[f64::NAN, f64::INFINITY]).is_none());
    }

    #[test]
    fn one_value_gives_all_equal() {
        let s = box_stats(&[2.5]).unwrap();
        for v in [
            s.min,
            s.q1,
            s.median,
            s.q3,
            s.max,
            s.whisker_lo,
            s.whisker_hi,
        ] {
            assert_eq!(v, 2.5);
        }
        assert_eq!(s.n, 1);
        assert!(s.outliers.is_empty());
    }

    #[test]
    fn whiskers_never_end_inside_the_box() {
        // q1 = 75 interpolated between 0 and 100; the nearest datum inside the fence is 100.
        let s = box_stats(&[0.0, 100.0, 101.0, 102.0]).unwrap();
        assert_eq!(s.q1, 75.0);
        assert_eq!(s.outliers, vec![0.0]);
        assert_eq!(s.whisker_lo, 75.0);
        assert!(s.whisker_hi >= s.q3);
    }

    #[test]
    fn extreme_values_give_finite_stats() {
        let s = box_stats(&[-f64::MAX, 0.0, f64::MAX]).unwrap();
        for v in [s.q1, s.median, s.q3, s.whisker_lo, s.whisker_hi] {
            assert!(v.is_finite(), "{s:?}");
        }
    }

    #[test]
    fn y_range_covers_every_whisker_and_outlier() {
        let data = [
            vec![1.0, 2.0, 3.0, 4.0, 50.0],
            vec![0.001, 0.002, 0.003],
            vec![7.0],
            (1..=100).map(|i| f64::from(i) * 0.37).collect(),
        ];
        let stats: Vec<BoxStats> = data.iter().filter_map(|v| box_stats(v)).collect();
        for log_y in [false, true] {
            let (lo, hi) = box_y_range(&stats, log_y).unwrap();
            let axis = |v: f64| if log_y { v.log10() } else { v };
            for s in &stats {
                for v in [s.whisker_lo, s.whisker_hi, s.q1, s.q3]
                    .into_iter()
                    .chain(s.outliers.iter().copied())
                {
                    assert!(lo <= axis(v) && axis(v) <= hi, "{v} outside {lo}..{hi}");
                }
            }
            assert!(hi > lo);
        }
        // A single value still gets a range around it; errors start at 0.
        let one = [box_stats(&[3.0]).unwrap()];
        let (lo, hi) = box_y_range(&one, false).unwrap();
        assert!(lo < 3.0 && 3.0 < hi);
        assert_eq!(box_y_range(&stats, false).unwrap().0, 0.0);
        assert!(box_y_range(&[], false).is_none());
    }

    #[test]
    fn log_ticks_are_labelled_in_every_case() {
        let (major, minor) = log_ticks(-3.2, 1.1);
        let labels: Vec<&str> = major.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, vec!["0.001", "0.01", "0.1", "1", "10"]);
        assert!(!minor.is_empty());
        // less than a decade: 1-2-5 or linear ticks, still at least two
        assert!(log_ticks(0.1, 0.6).0.len() >= 2);
        assert!(
            log_ticks(0.31, 0.32).0.len() >= 2,
            "{:?}",
            log_ticks(0.31, 0.32)
        );
        // many decades: thinned
        assert!(log_ticks(-30.0, 30.0).0.len() <= 10);
        assert!(log_ticks(f64::NAN, 1.0).0.is_empty());
    }

    fn example_groups(rng: &mut rand_chacha::ChaCha8Rng, scale: f64) -> Vec<BoxGroup> {
        let sets = [
            ("uncalibrated", 8.0),
            ("default", 1.0),
            ("no gyro bias", 2.0),
            ("robust (Huber)", 0.9),
        ];
        [
            "Xsens MTi 20 s",
            "Xsens MTi 60 s",
            "sim noisy",
            "sim & <bias drift>",
        ]
        .iter()
        .enumerate()
        .map(|(gi, label)| BoxGroup {
            label: (*label).to_owned(),
            series: sets
                .iter()
                .map(|(name, m)| {
                    let d =
                        LogNormal::new((m * scale * (1.0 + gi as f64 * 0.3)).ln(), 0.5).unwrap();
                    series(name, (0..40).map(|_| d.sample(rng)).collect())
                })
                .collect(),
        })
        .collect()
    }

    #[test]
    fn box_plot_is_well_formed_with_legend_labels_and_black_reference() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut groups = example_groups(&mut rng, 1.0);
        groups[0].series[1]
            .values
            .extend([f64::NAN, f64::INFINITY, -3.0, 0.0]);
        groups.push(BoxGroup {
            label: "empty".to_owned(),
            series: vec![series("default", vec![f64::NAN]), series("unused", vec![])],
        });
        for log_y in [false, true] {
            let svg = box_plot_svg("Errors <after> 60 s & more", "error [deg]", &groups, log_y);
            assert_plot_invariants(&svg);
            assert!(svg.contains("Errors &lt;after&gt; 60 s &amp; more"));
            assert!(svg.contains("sim &amp; &lt;bias"), "escaped group label");
            for name in ["uncalibrated", "default", "no gyro bias", "robust (Huber)"] {
                assert!(
                    svg.contains(&format!(">{name}</text>")),
                    "legend has {name}"
                );
            }
            assert!(
                !svg.contains(">unused</text>"),
                "an empty series is not in the legend"
            );
            assert!(
                svg.contains(">empty</text>"),
                "an empty group keeps its label"
            );
            // 4 groups × 4 series, the empty group draws nothing
            assert_eq!(count(&svg, r#"<g class="box""#), 16);
            // every uncalibrated box is black, and only those
            assert_eq!(
                count(
                    &svg,
                    r##"<g class="box" stroke="#000000" fill="#000000"><title>uncalibrated"##
                ),
                4
            );
            assert_eq!(count(&svg, r##"<g class="box" stroke="#000000""##), 4);
            let note = if log_y {
                "Not drawn: 2 non-positive values (log axis), 3 non-finite values."
            } else {
                "Not drawn: 3 non-finite values."
            };
            assert!(svg.contains(note), "{log_y}");
        }
    }

    #[test]
    fn odd_inputs_give_valid_documents() {
        let odd = vec![
            series(
                "uncalibrated",
                vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY],
            ),
            series("huge", vec![-f64::MAX, f64::MAX, 0.0, 1e300]),
            series("tiny", vec![1e-300, 2e-300, f64::MIN_POSITIVE]),
            series("same", vec![4.0; 10]),
            series("", vec![1.0]),
        ];
        let cases: Vec<Vec<BoxGroup>> = vec![
            vec![],
            vec![BoxGroup::default()],
            vec![BoxGroup {
                label: "\u{1}ctl\u{7f} \"q\" 'a'".to_owned(),
                series: odd.clone(),
            }],
            odd.into_iter()
                .map(|s| BoxGroup {
                    label: s.name.clone(),
                    series: vec![s],
                })
                .collect(),
        ];
        for groups in &cases {
            for log_y in [false, true] {
                let svg = box_plot_svg("", "", groups, log_y);
                assert_plot_invariants(&svg);
            }
        }
        let svg = box_plot_svg("t", "y", &[], false);
        assert!(svg.contains("no data"));
    }

    #[test]
    fn width_grows_with_the_number_of_boxes() {
        let width = |svg: &str| -> f64 {
            let at = svg.find("width=\"").unwrap() + 7;
            svg[at..].split('"').next().unwrap().parse().unwrap()
        };
        let few = vec![BoxGroup {
            label: "a".into(),
            series: vec![series("x", vec![1.0, 2.0])],
        }];
        assert_eq!(width(&box_plot_svg("", "", &few, false)), MIN_WIDTH);
        let many: Vec<BoxGroup> = (0..12)
            .map(|g| BoxGroup {
                label: format!("data set {g}"),
                series: (0..5)
                    .map(|k| series(&format!("s{k}"), vec![1.0, 2.0, 3.0]))
                    .collect(),
            })
            .collect();
        let w = width(&box_plot_svg("", "", &many, false));
        assert!(w >= 12.0 * 5.0 * SLOT, "{w}");
    }

    #[test]
    fn stacked_panels_share_one_legend() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let panels = vec![
            (
                "orientation error [deg]".to_owned(),
                example_groups(&mut rng, 1.0),
                true,
            ),
            (
                "velocity error [m/s]".to_owned(),
                example_groups(&mut rng, 0.0001),
                false,
            ),
        ];
        let svg = box_panels_svg("Closed-loop errors", &panels);
        assert_plot_invariants(&svg);
        assert_eq!(count(&svg, r#"<g class="legend""#), 1);
        assert_eq!(count(&svg, r#"<g class="panel""#), 2);
        assert_eq!(count(&svg, ">default</text>"), 1);
        assert!(svg.contains("orientation error [deg]"));
        assert!(svg.contains("velocity error [m/s] (×10⁻³)"), "scaled ticks");
        assert!(box_panels_svg("none", &[]).starts_with("<svg"));
    }

    /// Writes the examples to `target/plot-examples/` for review (PNG too with rsvg-convert).
    #[test]
    fn render_examples() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut groups = example_groups(&mut rng, 1.0);
        groups[1].series[2].values.push(f64::NAN);
        let svg = box_plot_svg(
            "Orientation error after the closed loop",
            "orientation error [deg]",
            &groups,
            true,
        );
        assert_plot_invariants(&svg);
        write_example("boxplot", &svg);
        let panels = vec![
            (
                "orientation error [deg]".to_owned(),
                example_groups(&mut rng, 1.0),
                true,
            ),
            (
                "velocity error [m/s]".to_owned(),
                example_groups(&mut rng, 0.002),
                false,
            ),
        ];
        let svg = box_panels_svg("Closed-loop errors by data set and option set", &panels);
        assert_plot_invariants(&svg);
        write_example("box_panels", &svg);

        // Crowded: many option sets (the legend wraps), long labels (they wrap), a group with one
        // value, an empty group.
        let names = [
            "uncalibrated",
            "default",
            "no gyro bias",
            "robust (Huber)",
            "fixed g = 9.80665",
            "minimum static intervals 12",
            "no misalignment",
            "accelerometer only",
        ];
        let labels = [
            "Xsens MTi-630 20 minutes on the desk",
            "x",
            "simulation with a 0.5 deg/s gyro bias drift",
            "nothing here",
            "one value",
        ];
        let groups: Vec<BoxGroup> = labels
            .iter()
            .enumerate()
            .map(|(g, label)| BoxGroup {
                label: (*label).to_owned(),
                series: match g {
                    3 => vec![],
                    4 => vec![series("default", vec![0.004])],
                    _ => names
                        .iter()
                        .enumerate()
                        .map(|(k, n)| {
                            let d = LogNormal::new((0.001 * (1.0 + k as f64)).ln(), 0.4).unwrap();
                            series(n, (0..30).map(|_| d.sample(&mut rng)).collect())
                        })
                        .collect(),
                },
            })
            .collect();
        let svg = box_plot_svg(
            "Crowded: velocity error",
            "velocity error [m/s]",
            &groups,
            false,
        );
        assert_plot_invariants(&svg);
        write_example("boxplot_crowded", &svg);
    }
}
