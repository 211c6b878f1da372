//! Allan deviation plots: log-log curves per axis with the fitted noise lines.
//!
//! Invariant: only finite, positive values are drawn (a log axis has no place for others), so
//! the output never holds `NaN`.

use std::fmt::Write as _;

use super::svg::xml_escape;

const COLORS: [&str; 3] = ["#1f77b4", "#d62728", "#2ca02c"];

/// One sensor's curves and fits.
#[derive(Debug, Clone, Default)]
pub struct AllanPanel {
    pub title: String,
    /// The unit of the deviation (rad/s, m/s^2).
    pub unit: String,
    /// `(tau [s], [adev x, y, z])`.
    pub points: Vec<(f64, [f64; 3])>,
    /// Per axis: white-noise density `N` (line `N / sqrt(tau)`).
    pub white: [Option<f64>; 3],
    /// Per axis: bias random walk `K` (line `K sqrt(tau / 3)`).
    pub random_walk: [Option<f64>; 3],
    /// Per axis: bias instability `B` (line at `0.664 B`).
    pub instability: [Option<f64>; 3],
}

fn good(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// Decade range covering `lo..hi` (both positive).
fn decades(lo: f64, hi: f64) -> (i32, i32) {
    let a = lo.log10().floor() as i32;
    let b = hi.log10().ceil() as i32;
    (a, b.max(a + 1))
}

/// Stacked log-log panels, one per sensor.
pub fn allan_svg(title: &str, panels: &[AllanPanel]) -> String {
    let (w, ph) = (760.0, 380.0);
    let (left, right, top, bottom) = (80.0, 150.0, 40.0, 50.0);
    let height = 30.0 + panels.len() as f64 * (ph + 20.0);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{height}" viewBox="0 0 {w} {height}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/><text x="{left}" y="20" font-size="15">{}</text>"#,
        xml_escape(title)
    );
    for (i, p) in panels.iter().enumerate() {
        let y0 = 30.0 + i as f64 * (ph + 20.0);
        let (px0, py0, pw, pht) = (left, y0 + top, w - left - right, ph - top - bottom);
        let taus: Vec<f64> = p.points.iter().map(|q| q.0).filter(|t| good(*t)).collect();
        let vals: Vec<f64> = p
            .points
            .iter()
            .flat_map(|q| q.1)
            .filter(|v| good(*v))
            .collect();
        let _ = write!(
            s,
            r##"<g><text x="{px0}" y="{}" font-size="13">{}</text><rect x="{px0}" y="{py0}" width="{pw}" height="{pht}" fill="none" stroke="#444"/>"##,
            py0 - 8.0,
            xml_escape(&p.title)
        );
        if taus.is_empty() || vals.is_empty() {
            let _ = write!(
                s,
                r#"<text x="{}" y="{}" text-anchor="middle">no data</text></g>"#,
                px0 + pw / 2.0,
                py0 + pht / 2.0
            );
            continue;
        }
        let (tx0, tx1) = decades(
            taus.iter().copied().fold(f64::INFINITY, f64::min),
            taus.iter().copied().fold(0.0, f64::max),
        );
        let (vy0, vy1) = decades(
            vals.iter().copied().fold(f64::INFINITY, f64::min),
            vals.iter().copied().fold(0.0, f64::max),
        );
        let x = |t: f64| px0 + (t.log10() - tx0 as f64) / (tx1 - tx0) as f64 * pw;
        let y = |v: f64| py0 + pht - (v.log10() - vy0 as f64) / (vy1 - vy0) as f64 * pht;
        for k in tx0..=tx1 {
            let xx = x(10f64.powi(k));
            let _ = write!(
                s,
                r##"<line x1="{xx:.1}" y1="{py0}" x2="{xx:.1}" y2="{}" stroke="#ddd"/><text x="{xx:.1}" y="{}" text-anchor="middle">1e{k}</text>"##,
                py0 + pht,
                py0 + pht + 16.0
            );
        }
        for k in vy0..=vy1 {
            let yy = y(10f64.powi(k));
            let _ = write!(
                s,
                r##"<line x1="{px0}" y1="{yy:.1}" x2="{}" y2="{yy:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">1e{k}</text>"##,
                px0 + pw,
                px0 - 6.0,
                yy + 4.0
            );
        }
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">tau [s]</text><text transform="translate({},{}) rotate(-90)" text-anchor="middle">Allan deviation [{}]</text>"#,
            px0 + pw / 2.0,
            py0 + pht + 36.0,
            px0 - 58.0,
            py0 + pht / 2.0,
            xml_escape(&p.unit)
        );
        let (t_lo, t_hi) = (10f64.powi(tx0), 10f64.powi(tx1));
        let (v_lo, v_hi) = (10f64.powi(vy0), 10f64.powi(vy1));
        let clip = |v: f64| v.clamp(v_lo, v_hi);
        for (a, color) in COLORS.iter().enumerate() {
            let pts: Vec<String> = p
                .points
                .iter()
                .filter(|q| good(q.0) && good(q.1[a]))
                .map(|q| format!("{:.1},{:.1}", x(q.0), y(q.1[a])))
                .collect();
            if !pts.is_empty() {
                let _ = write!(
                    s,
                    r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.8"/>"#,
                    pts.join(" "),
                    color
                );
            }
            // Fitted lines, dashed: white noise over the left part, random walk over the right,
            // the instability floor across.
            let mut line = |f: &dyn Fn(f64) -> f64, dash: &str| {
                let n = 24;
                let pts: Vec<String> = (0..=n)
                    .map(|i| t_lo * (t_hi / t_lo).powf(i as f64 / n as f64))
                    .filter(|t| good(f(*t)) && f(*t) >= v_lo && f(*t) <= v_hi)
                    .map(|t| format!("{:.1},{:.1}", x(t), y(clip(f(t)))))
                    .collect();
                if pts.len() >= 2 {
                    let _ = write!(
                        s,
                        r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1" stroke-dasharray="{dash}"/>"#,
                        pts.join(" "),
                        color
                    );
                }
            };
            if let Some(nw) = p.white[a].filter(|v| good(*v)) {
                line(&|t: f64| nw / t.sqrt(), "6,3");
            }
            if let Some(k) = p.random_walk[a].filter(|v| good(*v)) {
                line(&|t: f64| k * (t / 3.0).sqrt(), "2,3");
            }
            if let Some(b) = p.instability[a].filter(|v| good(*v)) {
                line(&|_t: f64| 0.664 * b, "1,4");
            }
        }
        // Legend.
        let lx = px0 + pw + 14.0;
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            let ly = py0 + 14.0 + a as f64 * 18.0;
            let _ = write!(
                s,
                r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{}" stroke-width="2"/><text x="{}" y="{}">{name}</text>"#,
                lx + 22.0,
                COLORS[a],
                lx + 28.0,
                ly + 4.0
            );
        }
        for (k, (dash, what)) in [
            ("6,3", "N / sqrt(tau)"),
            ("2,3", "K sqrt(tau/3)"),
            ("1,4", "0.664 B"),
        ]
        .iter()
        .enumerate()
        {
            let ly = py0 + 80.0 + k as f64 * 18.0;
            let _ = write!(
                s,
                r##"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="#444" stroke-dasharray="{dash}"/><text x="{}" y="{}">{what}</text>"##,
                lx + 22.0,
                lx + 28.0,
                ly + 4.0
            );
        }
        s.push_str("</g>");
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_curves_and_fits_and_never_nan() {
        let points: Vec<(f64, [f64; 3])> = (0..30)
            .map(|i| {
                let t = 0.01 * 1.5f64.powi(i);
                let v = 0.01 / t.sqrt() + 0.001 * (t / 3.0).sqrt();
                (t, [v, 2.0 * v, f64::NAN])
            })
            .collect();
        let p = AllanPanel {
            title: "gyroscope".into(),
            unit: "rad/s".into(),
            points,
            white: [Some(0.01), Some(0.02), None],
            random_walk: [Some(0.001), None, None],
            instability: [Some(0.002), None, Some(f64::NAN)],
        };
        let svg = allan_svg("Allan <deviation>", &[p, AllanPanel::default()]);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
        assert!(svg.contains("Allan &lt;deviation&gt;"));
        assert!(svg.contains("no data"));
        // Two curves (z is all NaN), three fitted lines on x, one on y.
        assert_eq!(svg.matches("stroke-width=\"1.8\"").count(), 2);
        assert_eq!(
            svg.matches("stroke-width=\"1\" stroke-dasharray").count(),
            4
        );
        assert_eq!(svg.matches("<g>").count(), svg.matches("</g>").count());
    }
}
