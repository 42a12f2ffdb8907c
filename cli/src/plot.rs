//! Line plots written as plain SVG (no plotting crate): axes with round ticks, curves, optional
//! shaded bands, dashed reference lines and a legend.

use std::fmt::Write;

/// Colours of successive series (colour-blind safe, after Okabe & Ito).
const COLOURS: [&str; 8] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442",
];

/// One curve.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points (x, y) in data units.
    pub points: Vec<(f64, f64)>,
    /// Optional band (x, low, high) drawn shaded under the curve.
    pub band: Vec<(f64, f64, f64)>,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Draw a marker at every point.
    pub markers: bool,
    /// Colour index (into a fixed palette); `None` picks the series' position.
    pub colour: Option<usize>,
}

/// A plot.
#[derive(Clone, Debug, Default)]
pub struct Plot {
    /// Title above the plot.
    pub title: String,
    /// Label of the horizontal axis.
    pub x_label: String,
    /// Label of the vertical axis.
    pub y_label: String,
    /// Curves, drawn in order.
    pub series: Vec<Series>,
    /// Vertical dashed reference lines at these x.
    pub x_marks: Vec<f64>,
    /// Legend entry for the reference lines.
    pub x_marks_label: String,
}

const W: f64 = 760.0;
const H: f64 = 480.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 24.0;
const TOP: f64 = 44.0;
const BOTTOM: f64 = 60.0;

impl Plot {
    /// Renders the plot as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let xs = self.series.iter().flat_map(|s| {
            s.points
                .iter()
                .map(|p| p.0)
                .chain(s.band.iter().map(|b| b.0))
        });
        let ys = self.series.iter().flat_map(|s| {
            s.points
                .iter()
                .map(|p| p.1)
                .chain(s.band.iter().flat_map(|b| [b.1, b.2]))
        });
        let (x0, x1) = range(xs);
        let (y0, y1) = range(ys);
        let (x0, x1, xstep) = nice(x0, x1);
        let (y0, y1, ystep) = nice(y0, y1);
        let px = |x: f64| LEFT + (x - x0) / (x1 - x0) * (W - LEFT - RIGHT);
        let py = |y: f64| H - BOTTOM - (y - y0) / (y1 - y0) * (H - TOP - BOTTOM);

        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="Helvetica, Arial, sans-serif" font-size="13">"#
        );
        let _ = writeln!(s, r#"<rect width="{W}" height="{H}" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="26" text-anchor="middle" font-size="16">{}</text>"#,
            W / 2.0,
            esc(&self.title)
        );
        // Grid and ticks.
        let (pl, pr, pt, pb) = (LEFT, W - RIGHT, TOP, H - BOTTOM);
        for x in ticks(x0, x1, xstep) {
            let xp = px(x);
            let _ = writeln!(
                s,
                r##"<line x1="{xp:.2}" y1="{pt}" x2="{xp:.2}" y2="{pb}" stroke="#e4e4e4"/><text x="{xp:.2}" y="{}" text-anchor="middle">{}</text>"##,
                pb + 18.0,
                label(x, xstep)
            );
        }
        for y in ticks(y0, y1, ystep) {
            let yp = py(y);
            let _ = writeln!(
                s,
                r##"<line x1="{pl}" y1="{yp:.2}" x2="{pr}" y2="{yp:.2}" stroke="#e4e4e4"/><text x="{}" y="{:.2}" text-anchor="end">{}</text>"##,
                pl - 6.0,
                yp + 4.5,
                label(y, ystep)
            );
        }
        let _ = writeln!(
            s,
            r#"<rect x="{pl}" y="{pt}" width="{}" height="{}" fill="none" stroke="black"/>"#,
            pr - pl,
            pb - pt
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle" font-size="14">{}</text>"#,
            (pl + pr) / 2.0,
            H - 16.0,
            esc(&self.x_label)
        );
        let _ = writeln!(
            s,
            r#"<text x="18" y="{0}" text-anchor="middle" font-size="14" transform="rotate(-90 18 {0})">{1}</text>"#,
            (pt + pb) / 2.0,
            esc(&self.y_label)
        );
        // Everything in data space is clipped to the frame.
        let _ = writeln!(
            s,
            r#"<clipPath id="frame"><rect x="{pl}" y="{pt}" width="{}" height="{}"/></clipPath><g clip-path="url(#frame)">"#,
            pr - pl,
            pb - pt
        );
        for &m in &self.x_marks {
            if m >= x0 && m <= x1 {
                let xp = px(m);
                let _ = writeln!(
                    s,
                    r##"<line x1="{xp:.2}" y1="{pt}" x2="{xp:.2}" y2="{pb}" stroke="#777" stroke-dasharray="5 4"/>"##
                );
            }
        }
        let mut markers = String::new();
        for (k, series) in self.series.iter().enumerate() {
            let c = COLOURS[series.colour.unwrap_or(k) % COLOURS.len()];
            if !series.band.is_empty() {
                let mut d = String::new();
                for (i, &(x, lo, _)) in series.band.iter().enumerate() {
                    let _ = write!(
                        d,
                        "{}{:.2},{:.2} ",
                        if i == 0 { 'M' } else { 'L' },
                        px(x),
                        py(lo)
                    );
                }
                for &(x, _, hi) in series.band.iter().rev() {
                    let _ = write!(d, "L{:.2},{:.2} ", px(x), py(hi));
                }
                let _ = writeln!(
                    s,
                    r#"<path d="{}Z" fill="{c}" fill-opacity="0.2" stroke="none"/>"#,
                    d
                );
            }
            let pts: Vec<String> = series
                .points
                .iter()
                .map(|&(x, y)| format!("{:.2},{:.2}", px(x), py(y)))
                .collect();
            let dash = if series.dashed {
                r#" stroke-dasharray="7 4""#
            } else {
                ""
            };
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="1.8"{dash}/>"#,
                pts.join(" ")
            );
            if series.markers && series.points.len() <= 400 {
                for &(x, y) in &series.points {
                    // Outside the clip group: a marker on the frame stays round.
                    let _ = writeln!(
                        markers,
                        r#"<circle cx="{:.2}" cy="{:.2}" r="2.6" fill="{c}"/>"#,
                        px(x),
                        py(y)
                    );
                }
            }
        }
        let _ = writeln!(s, "</g>");
        s.push_str(&markers);
        // Legend inside the frame, in the emptiest corner.
        let mut entries: Vec<(String, &str, bool, bool)> = self
            .series
            .iter()
            .enumerate()
            .filter(|(_, se)| !se.label.is_empty())
            .map(|(k, se)| {
                let c = COLOURS[se.colour.unwrap_or(k) % COLOURS.len()];
                (se.label.clone(), c, se.dashed, !se.band.is_empty())
            })
            .collect();
        if !self.x_marks.is_empty() && !self.x_marks_label.is_empty() {
            entries.push((self.x_marks_label.clone(), "#777", true, false));
        }
        if !entries.is_empty() {
            let width = 60.0
                + 7.2
                    * entries
                        .iter()
                        .map(|e| e.0.chars().count())
                        .max()
                        .unwrap_or(0) as f64;
            let width = width.min(pr - pl - 24.0);
            let height = 10.0 + 20.0 * entries.len() as f64;
            // The corner whose box covers the fewest data points (ties: top left first).
            let pixels: Vec<(f64, f64)> = self
                .series
                .iter()
                .flat_map(|se| {
                    se.points
                        .iter()
                        .copied()
                        .chain(se.band.iter().flat_map(|b| [(b.0, b.1), (b.0, b.2)]))
                })
                .map(|(x, y)| (px(x), py(y)))
                .collect();
            let corners = [
                (pl + 12.0, pt + 10.0),
                (pr - 12.0 - width, pt + 10.0),
                (pr - 12.0 - width, pb - 10.0 - height),
                (pl + 12.0, pb - 10.0 - height),
            ];
            let covered = |&(x, y): &(f64, f64)| {
                pixels
                    .iter()
                    .filter(|p| p.0 >= x - 4.0 && p.0 <= x + width + 4.0)
                    .filter(|p| p.1 >= y - 4.0 && p.1 <= y + height + 4.0)
                    .count()
            };
            let (lx, ly) = corners
                .iter()
                .min_by_key(|c| covered(c))
                .copied()
                .unwrap_or(corners[0]);
            let _ = writeln!(
                s,
                r##"<rect x="{lx:.1}" y="{ly:.1}" width="{width:.1}" height="{height}" fill="white" fill-opacity="0.85" stroke="#bbb"/>"##
            );
            for (i, (text, c, dashed, band)) in entries.iter().enumerate() {
                let y = ly + 18.0 + 20.0 * i as f64;
                if *band {
                    let _ = writeln!(
                        s,
                        r#"<rect x="{}" y="{}" width="30" height="10" fill="{c}" fill-opacity="0.2"/>"#,
                        lx + 8.0,
                        y - 8.0
                    );
                }
                let dash = if *dashed {
                    r#" stroke-dasharray="7 4""#
                } else {
                    ""
                };
                let _ = writeln!(
                    s,
                    r#"<line x1="{}" y1="{:.1}" x2="{}" y2="{:.1}" stroke="{c}" stroke-width="1.8"{dash}/><text x="{}" y="{:.1}">{}</text>"#,
                    lx + 8.0,
                    y - 3.0,
                    lx + 38.0,
                    y - 3.0,
                    lx + 46.0,
                    y + 1.5,
                    esc(text)
                );
            }
        }
        let _ = writeln!(s, "</svg>");
        s
    }
}

/// Smallest and largest finite value, widened when they coincide.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * lo.abs().max(1.0) {
        let pad = 0.05 * lo.abs().max(1e-3);
        return (lo - pad, hi + pad);
    }
    (lo, hi)
}

/// Round axis limits and tick step (1, 2 or 5 × 10^k) giving about six ticks.
fn nice(lo: f64, hi: f64) -> (f64, f64, f64) {
    let raw = (hi - lo) / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    ((lo / step).floor() * step, (hi / step).ceil() * step, step)
}

fn ticks(lo: f64, hi: f64, step: f64) -> impl Iterator<Item = f64> {
    let n = ((hi - lo) / step).round() as i64;
    (0..=n).map(move |i| lo + i as f64 * step)
}

/// A tick label with as many decimals as the step needs.
fn label(v: f64, step: f64) -> String {
    let decimals = (0..10)
        .find(|&d| {
            let scaled = step * 10f64.powi(d);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
        })
        .unwrap_or(10) as usize;
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
