//! The SVG pieces every plot shares: escaping user text, writing coordinates, estimating text
//! width to wrap and truncate labels, the colours, series colours by name, the legend and the
//! document's opening.
//!
//! Invariants: user text always goes through [`xml_escape`]; every coordinate written goes through
//! `coord`, so no input puts `NaN` or `inf` in a document; a series keeps its colour across the
//! groups and panels of one plot, and "uncalibrated" is always black.

use std::fmt::Write;

pub(super) const GRID_COLOUR: &str = "#dddddd";

pub(super) const TEXT_COLOUR: &str = "#333333";
pub(super) const NOTE_COLOUR: &str = "#777777";
const UNCALIBRATED_COLOUR: &str = "#000000";
/// matplotlib's "tab10" order, with its grey last: grey is the colour most easily confused with
/// the black of "uncalibrated", so it is used only when nine names are not enough.
const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#bcbd22",
    "#17becf", "#7f7f7f",
];
const LEGEND_ROW: f64 = 18.0;
const LEGEND_SWATCH: f64 = 14.0;

/// Escape text for an XML text node or attribute value.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            // Control characters other than tab/newline are not allowed in XML 1.0 at all.
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A pixel coordinate or length as written: non-finite becomes 0 and huge values are clamped, so
/// that no input, however extreme, puts `NaN` or `inf` in a document (an SVG viewer would reject
/// it, and a clamped shape is off-canvas anyway).
pub(super) fn coord(v: f64) -> f64 {
    if v.is_finite() {
        v.clamp(-1e6, 1e6)
    } else {
        0.0
    }
}

/// Estimated rendered width of `s` in the sans-serif font at `font_px`. Generous (0.6 em per
/// character, wider than the average glyph) because overlap is worse than a little air.
pub(super) fn text_width(s: &str, font_px: f64) -> f64 {
    s.chars().count() as f64 * font_px * 0.6
}

/// `s` cut to fit `max_w` (estimated), with an ellipsis when cut.
pub(super) fn truncate_to_width(s: &str, max_w: f64, font_px: f64) -> String {
    if text_width(s, font_px) <= max_w {
        return s.to_owned();
    }
    let keep = ((max_w / (font_px * 0.6)).floor() as usize).saturating_sub(1);
    let mut out: String = s.chars().take(keep).collect();
    out.push('…');
    out
}

/// Greedy word wrap of `s` into lines of at most `max_w` (estimated); a word longer than a line
/// is truncated. Always at least one line.
pub(super) fn wrap_text(s: &str, max_w: f64, font_px: f64) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in s.split_whitespace() {
        let candidate = if line.is_empty() {
            word.to_owned()
        } else {
            format!("{line} {word}")
        };
        if text_width(&candidate, font_px) <= max_w || line.is_empty() {
            line = candidate;
        } else {
            lines.push(std::mem::take(&mut line));
            line = word.to_owned();
        }
    }
    lines.push(line);
    lines
        .into_iter()
        .map(|l| truncate_to_width(&l, max_w, font_px))
        .collect()
}

/// Colours of named series: by order of first appearance, "uncalibrated" (any case) black and
/// not taking a palette slot, so adding or removing the reference does not recolour the rest.
#[derive(Debug, Clone, Default)]
pub(super) struct SeriesColours {
    entries: Vec<(String, &'static str)>,
}

impl SeriesColours {
    pub(super) fn new<'a>(names: impl IntoIterator<Item = &'a str>) -> Self {
        let mut entries: Vec<(String, &'static str)> = Vec::new();
        let mut next = 0;
        for name in names {
            if entries.iter().any(|(n, _)| n == name) {
                continue;
            }
            let colour = if is_uncalibrated(name) {
                UNCALIBRATED_COLOUR
            } else {
                next += 1;
                PALETTE[(next - 1) % PALETTE.len()]
            };
            entries.push((name.to_owned(), colour));
        }
        Self { entries }
    }

    pub(super) fn colour(&self, name: &str) -> &'static str {
        self.entries
            .iter()
            .find(|(n, _)| n == name)
            .map_or(PALETTE[0], |(_, c)| c)
    }

    /// The entries whose name satisfies `keep` (the ones actually drawn), in colour order.
    pub(super) fn legend(&self, keep: impl Fn(&str) -> bool) -> Vec<(String, &'static str)> {
        self.entries
            .iter()
            .filter(|(n, _)| keep(n))
            .cloned()
            .collect()
    }
}

fn is_uncalibrated(name: &str) -> bool {
    name.trim().eq_ignore_ascii_case("uncalibrated")
}

/// Where each legend entry goes: rows of swatch + name, wrapped to `width`, starting at
/// (`left`, `top`). Laid out before drawing so the plots below can start under it and the legend
/// never covers data.
pub(super) struct LegendLayout {
    /// (swatch x, row top, text, colour)
    items: Vec<(f64, f64, String, &'static str)>,
    /// Rows times the row height; 0 without entries. The plots start below it.
    pub(super) height: f64,
}

pub(super) fn legend_layout(
    entries: &[(String, &'static str)],
    left: f64,
    top: f64,
    width: f64,
) -> LegendLayout {
    let gap = 18.0;
    let text_room = (width - LEGEND_SWATCH - 5.0).max(20.0);
    let mut items = Vec::with_capacity(entries.len());
    let (mut x, mut row) = (left, 0usize);
    for (name, colour) in entries {
        let text = truncate_to_width(name, text_room, 12.0);
        let w = LEGEND_SWATCH + 5.0 + text_width(&text, 12.0);
        if x > left && x + w > left + width {
            x = left;
            row += 1;
        }
        items.push((x, top + row as f64 * LEGEND_ROW, text, *colour));
        x += w + gap;
    }
    let height = if items.is_empty() {
        0.0
    } else {
        (row + 1) as f64 * LEGEND_ROW
    };
    LegendLayout { items, height }
}

pub(super) fn write_legend(s: &mut String, layout: &LegendLayout) {
    let _ = writeln!(s, r#"<g class="legend" fill="{TEXT_COLOUR}">"#);
    for (x, y, text, colour) in &layout.items {
        let _ = writeln!(
            s,
            r#"<rect x="{:.1}" y="{:.1}" width="{LEGEND_SWATCH}" height="10" fill="{colour}" fill-opacity="0.35" stroke="{colour}" stroke-width="1.5"/>"#,
            coord(*x),
            coord(y + 3.0)
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
            coord(x + LEGEND_SWATCH + 5.0),
            coord(y + 12.0),
            xml_escape(text)
        );
    }
    s.push_str("</g>\n");
}

/// The document's opening: root element (no XML declaration, so the text can be inlined in HTML
/// as it is), tooltip title, white background and the visible title.
pub(super) fn svg_open(s: &mut String, width: f64, height: f64, title: &str) {
    let (w, h) = (coord(width).round(), coord(height).round());
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">
<title>{t}</title>
<rect x="0" y="0" width="{w}" height="{h}" fill="white"/>
<text x="16" y="24" font-size="15" fill="{TEXT_COLOUR}">{shown}</text>"#,
        t = xml_escape(title),
        shown = xml_escape(&truncate_to_width(title, w - 32.0, 15.0)),
    );
}

/// Narrowest new-style document, so a plot of two boxes or one histogram still has room for its
/// title and legend.
pub(super) const MIN_WIDTH: f64 = 640.0;

/// Top of the legend band, under the title.
pub(super) const LEGEND_TOP: f64 = 36.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_follow_first_appearance_and_uncalibrated_is_black() {
        let c = SeriesColours::new(["a", "uncalibrated", "b", "a", "Uncalibrated"]);
        assert_eq!(c.colour("a"), PALETTE[0]);
        assert_eq!(c.colour("uncalibrated"), UNCALIBRATED_COLOUR);
        assert_eq!(c.colour("Uncalibrated"), UNCALIBRATED_COLOUR);
        assert_eq!(
            c.colour("b"),
            PALETTE[1],
            "the reference takes no palette slot"
        );
        assert_eq!(c.legend(|n| n != "b").len(), 3);
    }

    #[test]
    fn text_helpers_wrap_and_truncate() {
        assert_eq!(
            wrap_text("xsens 20 s static", 60.0, 10.0),
            vec!["xsens 20 s", "static"]
        );
        assert_eq!(wrap_text("", 60.0, 10.0), vec![""]);
        let t = truncate_to_width("a very long legend name indeed", 60.0, 10.0);
        assert!(t.ends_with('…') && text_width(&t, 10.0) <= 60.0, "{t}");
        assert_eq!(coord(f64::NAN), 0.0);
        assert_eq!(coord(f64::INFINITY), 0.0);
        assert_eq!(coord(-1e300), -1e6);
    }

    #[test]
    fn legend_wraps_into_rows_within_the_width() {
        let entries: Vec<(String, &'static str)> = (0..12)
            .map(|i| (format!("option set {i}"), PALETTE[0]))
            .collect();
        let l = legend_layout(&entries, 20.0, 40.0, 600.0);
        assert!(l.height >= 2.0 * LEGEND_ROW);
        for (x, _, text, _) in &l.items {
            let right = x + LEGEND_SWATCH + 5.0 + text_width(text, 12.0);
            assert!(*x >= 20.0 && right <= 620.0 + 1e-9, "{text} at {x}");
        }
        assert_eq!(legend_layout(&[], 0.0, 0.0, 100.0).height, 0.0);
    }
}
