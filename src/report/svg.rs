//! A small, dependency-free SVG plotting layer for the tool's figures.
//!
//! A [`Figure`] is a title and one or more [`Panel`]s stacked vertically, each
//! of equal height and the same width. A panel has its own y axis (linear or
//! [`Scale::Log10`]), an x axis, line / dashed / marker [`Series`], shaded
//! vertical [`Band`]s (e.g. arcs of a control coloured by kind), dashed grey
//! horizontal lines (bounds, the zero line), thin dashed vertical lines
//! (switching times) and a legend in its top-right corner listing every named
//! series and every distinct band label once. [`Figure::to_svg`] returns a
//! complete standalone SVG document; all text is SVG `<text>` with the generic
//! `sans-serif` family, so no fonts are needed to write it.
//!
//! # Conventions
//! - **One path per series**: each series is exactly one
//!   `<path class="series" data-name="…">` element (markers are circle
//!   subpaths of that same path), and no other element carries
//!   `class="series"`, so a test can count the plotted series.
//! - Points with a non-finite coordinate, or a non-positive one on a log axis,
//!   are skipped and break the line there (a new `M` subpath starts).
//! - Ranges come from the data (points, bands and vertical lines for x;
//!   points and horizontal lines for y) with a 5% margin on linear axes;
//!   log axes snap to whole decades. Degenerate ranges are widened, so the
//!   output never contains `NaN` or `inf`.
//! - Panels whose `x_label` and `x_scale` are equal share one x range, so the
//!   stacked panels of a solution figure line up in time. Every panel draws
//!   its own x tick labels and x label.
//! - Tick density follows the plot size (fewer ticks on short panels); a
//!   series with an empty `color` takes [`palette`] by its position and one
//!   with an empty `name` is left out of the legend (but still drawn).
//! - Coordinates are printed with at most two decimals, and every series is decimated in
//!   pixel space (first, lowest, highest and last point of each pixel column; markers a pixel
//!   apart), so a figure of a million nodes is as large as one of a thousand.

use super::svg_decimate::{decimate_line, decimate_markers};
use std::fmt::Write as _;

/// The scale of an axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear axis with "nice" 1/2/5 × 10^k ticks.
    #[default]
    Linear,
    /// Base-10 logarithmic axis snapped to whole decades, one tick per decade.
    Log10,
}

/// How a [`Series`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Style {
    /// A solid polyline.
    #[default]
    Line,
    /// A dashed polyline.
    Dashed,
    /// Filled circles at the points, no line.
    Markers,
    /// A solid polyline with hollow circles at the points.
    LineAndMarkers,
}

/// One plotted data set: always exactly one `<path class="series">`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend text and the path's `data-name`; an empty name is left out of the legend.
    pub name: String,
    /// The `(x, y)` points in data units, drawn in order.
    pub points: Vec<(f64, f64)>,
    /// Line and marker style.
    pub style: Style,
    /// Any SVG colour, e.g. `"#1f77b4"`; empty means [`palette`] by position.
    pub color: String,
}

impl Series {
    /// A series from its parts.
    pub fn new(
        name: impl Into<String>,
        points: Vec<(f64, f64)>,
        style: Style,
        color: impl Into<String>,
    ) -> Self {
        Series {
            name: name.into(),
            points,
            style,
            color: color.into(),
        }
    }
}

/// A shaded vertical band `x0..x1` over the panel's whole height.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band {
    /// One end of the band (data units; the order of `x0` and `x1` does not matter).
    pub x0: f64,
    /// The other end of the band.
    pub x1: f64,
    /// Legend text, listed once per distinct label; empty means no legend entry.
    pub label: String,
    /// Fill colour, drawn with opacity 0.15.
    pub color: String,
}

impl Band {
    /// A band from its parts.
    pub fn new(x0: f64, x1: f64, label: impl Into<String>, color: impl Into<String>) -> Self {
        Band {
            x0,
            x1,
            label: label.into(),
            color: color.into(),
        }
    }
}

/// One plot area with its axes, data and legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Optional title drawn above the plot area.
    pub title: Option<String>,
    /// Text under the x axis; panels with equal `x_label` and `x_scale` share the x range.
    pub x_label: String,
    /// Text beside the y axis (rotated).
    pub y_label: String,
    /// Scale of the x axis.
    pub x_scale: Scale,
    /// Scale of the y axis.
    pub y_scale: Scale,
    /// Data series, drawn in order over the bands and reference lines.
    pub series: Vec<Series>,
    /// Shaded vertical bands, drawn first.
    pub bands: Vec<Band>,
    /// Dashed grey horizontal lines at `y`, with an optional label (may be empty).
    pub horizontal_lines: Vec<(f64, String)>,
    /// Thin dashed vertical lines at `x`, with an optional label (may be empty).
    pub vertical_lines: Vec<(f64, String)>,
}

impl Panel {
    /// An empty panel with linear axes and the given axis labels.
    pub fn new(x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Panel {
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Panel::default()
        }
    }
}

/// A titled stack of panels rendered by [`Figure::to_svg`].
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title at the top; empty means none.
    pub title: String,
    /// Width in px (non-finite or non-positive means 800; at least 200).
    pub width: f64,
    /// Height in px (non-finite or non-positive means 500); grown so each panel gets at least 90 px.
    pub height: f64,
    /// Panels stacked top to bottom with equal heights.
    pub panels: Vec<Panel>,
}

impl Default for Figure {
    fn default() -> Self {
        Figure {
            title: String::new(),
            width: 800.0,
            height: 500.0,
            panels: Vec::new(),
        }
    }
}

/// The fixed colour cycle (matplotlib's "tab10"); `i` wraps around.
pub fn palette(i: usize) -> String {
    const COLORS: [&str; 10] = [
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
        "#bcbd22", "#17becf",
    ];
    COLORS[i % COLORS.len()].to_string()
}

/// Text for an SVG text node or attribute value, so that the document stays well-formed
/// XML whatever a name holds (a problem name is free text, and a hand-edited solution.json
/// may hold anything): `&`, `<`, `>`, `"` and `'` are escaped, and every control character
/// but tab and newline (XML 1.0 forbids most of them, even escaped), and the non-characters
/// U+FFFE and U+FFFF, become U+FFFD (the replacement character), so that it shows.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' => out.push(c),
            c if c.is_control() || c == '\u{FFFE}' || c == '\u{FFFF}' => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

#[path = "svg_axes.rs"]
mod axes;
use axes::*;

const FONT: &str = "sans-serif";
const BAND_OPACITY: f64 = 0.15;
const MARKER_R: f64 = 3.0;
const CHAR_W: f64 = 6.6;
const TITLE_H: f64 = 32.0;
const MIN_SLOT: f64 = 90.0;
const BOTTOM: f64 = 40.0;
const RIGHT: f64 = 16.0;
/// The axis-space values a panel needs on its x and y axes.
fn panel_extent(p: &Panel) -> (Vec<f64>, Vec<f64>) {
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for s in &p.series {
        for &(x, y) in &s.points {
            if let (Some(tx), Some(ty)) = (transform(p.x_scale, x), transform(p.y_scale, y)) {
                xs.push(tx);
                ys.push(ty);
            }
        }
    }
    for b in &p.bands {
        if let (Some(a), Some(c)) = (transform(p.x_scale, b.x0), transform(p.x_scale, b.x1)) {
            xs.extend([a, c]);
        }
    }
    let (vl, hl) = (&p.vertical_lines, &p.horizontal_lines);
    xs.extend(vl.iter().filter_map(|(x, _)| transform(p.x_scale, *x)));
    ys.extend(hl.iter().filter_map(|(y, _)| transform(p.y_scale, *y)));
    (xs, ys)
}

/// A plot area in px.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl Rect {
    const fn new(x: f64, y: f64, w: f64, h: f64) -> Self {
        Rect { x, y, w, h }
    }
    fn px(&self, fx: f64) -> f64 {
        self.x + fx * self.w
    }
    fn py(&self, fy: f64) -> f64 {
        self.y + (1.0 - fy) * self.h
    }
}

/// Presentation attributes of a series path (and its legend swatch).
fn style_attrs(style: Style, color: &str) -> String {
    let c = escape(color);
    match style {
        Style::Line => format!(r#"fill="none" stroke="{c}" stroke-width="1.6""#),
        Style::Dashed => {
            format!(r#"fill="none" stroke="{c}" stroke-width="1.6" stroke-dasharray="6 4""#)
        }
        Style::Markers => {
            format!(r#"fill="{c}" fill-opacity="0.85" stroke="{c}" stroke-width="1""#)
        }
        Style::LineAndMarkers => format!(r#"fill="none" stroke="{c}" stroke-width="1.4""#),
    }
}

/// Path data for px `points` (`None` breaks the line) in the given style, decimated in pixel
/// space ([`svg_decimate`](super::svg_decimate)): its size follows the pixels, not the points.
fn path_data(style: Style, points: &[Option<(f64, f64)>]) -> String {
    let mut d = String::new();
    let line = decimate_line(points);
    if style != Style::Markers {
        let mut run = 0;
        for p in line.iter().chain([&None]) {
            match p {
                Some((x, y)) => {
                    let _ = write!(d, "{}{} {}", if run == 0 { 'M' } else { 'L' }, N(*x), N(*y));
                    run += 1;
                }
                None => {
                    if run == 1 {
                        d.push_str("h0"); // a lone point: a dot with the round cap
                    }
                    run = 0;
                }
            }
        }
    }
    if matches!(style, Style::Markers | Style::LineAndMarkers) {
        let (r, r2) = (N(MARKER_R), N(2.0 * MARKER_R));
        for (x, y) in &decimate_markers(points) {
            let (x, y) = (N(x - MARKER_R), N(*y));
            let _ = write!(d, "M{x} {y}a{r} {r} 0 1 0 {r2} 0a{r} {r} 0 1 0 -{r2} 0");
        }
    }
    d
}

/// Appends a `<text>` element at `(x, y)` with attributes `attrs`; nothing if `body` is empty.
fn text(out: &mut String, (x, y): (f64, f64), attrs: &str, body: &str) {
    if !body.is_empty() {
        let (x, y, body) = (N(x), N(y), escape(body));
        let _ = writeln!(out, r#"<text x="{x}" y="{y}" {attrs}>{body}</text>"#);
    }
}

/// Appends a line segment with the given presentation attributes.
fn line(out: &mut String, (x1, y1): (f64, f64), (x2, y2): (f64, f64), attrs: &str) {
    let (x1, y1, x2, y2) = (N(x1), N(y1), N(x2), N(y2));
    let _ = writeln!(
        out,
        r#"<line x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}" {attrs}/>"#
    );
}

/// Appends a `<rect>` covering `r` with the given attributes.
fn rect(out: &mut String, r: Rect, attrs: &str) {
    let (x, y, w, h) = (N(r.x), N(r.y), N(r.w), N(r.h));
    let _ = writeln!(
        out,
        r#"<rect x="{x}" y="{y}" width="{w}" height="{h}" {attrs}/>"#
    );
}

const TICK_MID: &str = r#"font-size="11" text-anchor="middle""#;
const TICK_END: &str = r#"font-size="11" text-anchor="end""#;
/// Reference-line labels, with a white halo so they stay legible over data.
const SMALL: &str = r##"font-size="10" fill="#555555" stroke="white" stroke-width="3" stroke-linejoin="round" paint-order="stroke""##;
const LABEL: &str = r#"font-size="12" text-anchor="middle""#;
const TITLE: &str = r#"font-size="15" text-anchor="middle" font-weight="bold""#;
const BOLD: &str = r#"font-size="12" text-anchor="middle" font-weight="bold""#;

/// A legend row: label, the series style (`None` for a band) and colour.
type Entry<'a> = (&'a str, Option<Style>, String);

/// Draws the legend box in the top-right corner of `r`, if there is anything to list.
fn legend(out: &mut String, r: Rect, entries: &[Entry]) {
    if entries.is_empty() {
        return;
    }
    let chars = entries.iter().map(|e| e.0.chars().count()).max();
    let chars = chars.unwrap_or(0) as f64;
    let (w, h) = (44.0 + chars * CHAR_W, 6.0 + 15.0 * entries.len() as f64);
    let (x, y) = ((r.x + r.w - w - 6.0).max(r.x + 2.0), r.y + 6.0);
    out.push_str(r#"<g class="legend">"#);
    let frame = r##"fill="white" fill-opacity="0.85" stroke="#bbbbbb" stroke-width="0.8""##;
    rect(out, Rect::new(x, y, w, h), frame);
    for (i, (label, style, color)) in entries.iter().enumerate() {
        let (sx, cy) = (x + 8.0, y + 3.0 + 15.0 * (i as f64 + 0.5));
        let mid = [Some((sx + 11.0, cy))];
        let ends = [Some((sx, cy)), Some((sx + 22.0, cy))];
        if let Some(s) = *style {
            let d = match s {
                Style::Markers => path_data(s, &mid),
                Style::LineAndMarkers => {
                    path_data(Style::Line, &ends) + &path_data(Style::Markers, &mid)
                }
                _ => path_data(s, &ends),
            };
            let _ = writeln!(out, r#"<path d="{d}" {}/>"#, style_attrs(s, color));
        } else {
            let c = escape(color);
            let o = N(2.0 * BAND_OPACITY);
            let attrs = format!(r#"fill="{c}" fill-opacity="{o}" stroke="{c}" stroke-width="0.8""#);
            rect(out, Rect::new(sx, cy - 5.0, 22.0, 10.0), &attrs);
        }
        text(out, (sx + 28.0, cy + 4.0), r#"font-size="11""#, label);
    }
    out.push_str("</g>\n");
}

/// Draws one panel into the plot area `r` with the given axes.
fn draw_panel(out: &mut String, p: &Panel, r: Rect, xa: &Axis, ya: &Axis) {
    let grid = r##"stroke="#e6e6e6" stroke-width="0.8""##;
    let dark = r##"stroke="#333333" stroke-width="1""##;
    let (bottom, xs, ys) = (r.y + r.h, |t| r.px(xa.pos(t)), |t| r.py(ya.pos(t)));
    // The id depends only on the rectangle, so equal ids in one HTML page are harmless.
    let clip = format!("clip-{}-{}-{}-{}", N(r.x), N(r.y), N(r.w), N(r.h)).replace('.', "_");
    let _ = write!(out, r#"<g class="panel"><defs><clipPath id="{clip}">"#);
    let pad = MARKER_R + 1.5; // markers on the frame stay whole
    rect(
        out,
        Rect::new(r.x - pad, r.y - pad, r.w + 2.0 * pad, r.h + 2.0 * pad),
        "",
    );
    out.push_str("</clipPath></defs>\n");
    for (t, _) in &xa.major {
        line(out, (xs(*t), r.y), (xs(*t), bottom), grid);
    }
    for (t, _) in &ya.major {
        line(out, (r.x, ys(*t)), (r.x + r.w, ys(*t)), grid);
    }
    let _ = writeln!(out, r#"<g clip-path="url(#{clip})">"#);
    for b in &p.bands {
        if let (Some(a), Some(c)) = (xa.frac(b.x0), xa.frac(b.x1)) {
            let (x0, x1) = (r.px(a.min(c)), r.px(a.max(c)));
            let c = escape(&b.color);
            let fill = format!(r#"class="band" fill="{c}" fill-opacity="{BAND_OPACITY}""#);
            rect(out, Rect::new(x0, r.y, x1 - x0, r.h), &fill);
        }
    }
    let mut notes = String::new(); // line labels, drawn over the series
    let dash = r##"stroke="#888888" stroke-width="1" stroke-dasharray="5 4""##;
    for (y, label) in &p.horizontal_lines {
        if let Some(y) = ya.frac(*y).map(|f| r.py(f)) {
            line(out, (r.x, y), (r.x + r.w, y), dash);
            text(&mut notes, (r.x + 4.0, y - 3.0), SMALL, label);
        }
    }
    let thin = r##"stroke="#555555" stroke-width="0.8" stroke-dasharray="3 3""##;
    for (x, label) in &p.vertical_lines {
        if let Some(x) = xa.frac(*x).map(|f| r.px(f)) {
            line(out, (x, r.y), (x, bottom), thin);
            text(&mut notes, (x + 3.0, bottom - 4.0), SMALL, label);
        }
    }
    let mut entries: Vec<Entry> = Vec::new();
    for (i, s) in p.series.iter().enumerate() {
        let color = if s.color.trim().is_empty() {
            palette(i)
        } else {
            s.color.clone()
        };
        let at = |&(x, y): &(f64, f64)| Some((r.px(xa.frac(x)?), r.py(ya.frac(y)?)));
        let pts: Vec<_> = s.points.iter().map(at).collect();
        let _ = writeln!(
            out,
            r#"<path class="series" data-name="{}" d="{}" {} stroke-linejoin="round" stroke-linecap="round"/>"#,
            escape(&s.name),
            path_data(s.style, &pts),
            style_attrs(s.style, &color)
        );
        if !s.name.is_empty() {
            entries.push((&s.name, Some(s.style), color));
        }
    }
    out.push_str("</g>\n");
    out.push_str(&notes);
    rect(out, r, r##"fill="none" stroke="#333333" stroke-width="1""##);
    for (t, label) in &xa.major {
        line(out, (xs(*t), bottom), (xs(*t), bottom + 4.0), dark);
        text(out, (xs(*t), bottom + 15.0), TICK_MID, label);
    }
    for t in &xa.minor {
        line(out, (xs(*t), bottom), (xs(*t), bottom + 2.5), dark);
    }
    for (t, label) in &ya.major {
        line(out, (r.x - 4.0, ys(*t)), (r.x, ys(*t)), dark);
        text(out, (r.x - 6.0, ys(*t) + 3.8), TICK_END, label);
    }
    for t in &ya.minor {
        line(out, (r.x - 2.5, ys(*t)), (r.x, ys(*t)), dark);
    }
    let (cx, cy) = (r.x + r.w / 2.0, r.y + r.h / 2.0);
    text(out, (cx, bottom + 32.0), LABEL, &p.x_label);
    let rotated = format!(r#"{LABEL} transform="rotate(-90 16 {})""#, N(cy));
    text(out, (16.0, cy), &rotated, &p.y_label);
    text(out, (cx, r.y - 7.0), BOLD, p.title.as_deref().unwrap_or(""));
    for (i, b) in p.bands.iter().enumerate() {
        if !b.label.is_empty() && !p.bands[..i].iter().any(|o| o.label == b.label) {
            entries.push((&b.label, None, b.color.clone()));
        }
    }
    legend(out, r, &entries);
    out.push_str("</g>\n");
}

/// A size from the user, or `default` when it is not a positive finite number.
fn sane(v: f64, default: f64) -> f64 {
    if v.is_finite() && v > 0.0 {
        v.min(1e5)
    } else {
        default
    }
}

impl Figure {
    /// An empty 800×500 figure with the given title.
    pub fn new(title: impl Into<String>) -> Self {
        Figure {
            title: title.into(),
            ..Figure::default()
        }
    }

    /// Renders the figure as a complete standalone SVG document.
    ///
    /// Every panel gets its own y axis, x tick labels and x label; see the
    /// [module docs](self) for ranges, shared x axes and the path convention.
    pub fn to_svg(&self) -> String {
        let n = self.panels.len();
        let has_title = !self.title.trim().is_empty();
        let title_h = if has_title { TITLE_H } else { 8.0 };
        let width = sane(self.width, 800.0).max(200.0);
        let height = sane(self.height, 500.0).max(title_h + n as f64 * MIN_SLOT);
        let slot = (height - title_h) / n.max(1) as f64;
        // Top and height of each plot area; the tick density follows the height.
        let rows: Vec<(f64, f64)> = (self.panels.iter().enumerate())
            .map(|(i, p)| {
                let top = title_h + i as f64 * slot + if p.title.is_some() { 22.0 } else { 10.0 };
                (top, title_h + (i + 1) as f64 * slot - BOTTOM - top)
            })
            .collect();
        let extents: Vec<_> = self.panels.iter().map(panel_extent).collect();
        let yaxes: Vec<Axis> = (self.panels.iter().zip(&extents).zip(&rows))
            .map(|((p, (_, ys)), (_, h))| build_axis(p.y_scale, ys, (h / 32.0).clamp(2.0, 6.0)))
            .collect();
        let label_chars = (yaxes.iter())
            .flat_map(|a| a.major.iter().map(|(_, l)| l.chars().count()))
            .max()
            .unwrap_or(1) as f64;
        let left = (34.0 + label_chars * CHAR_W).min(width / 3.0);
        // x axes, shared among panels with equal x label and scale.
        let x_target = ((width - left) / 100.0).clamp(2.0, 6.0);
        let xaxes: Vec<Axis> = (self.panels.iter())
            .map(|pi| {
                let same = |pj: &&Panel| pj.x_label == pi.x_label && pj.x_scale == pi.x_scale;
                let xs: Vec<f64> = (self.panels.iter().zip(&extents))
                    .filter(|(pj, _)| same(pj))
                    .flat_map(|(_, (xs, _))| xs.iter().copied())
                    .collect();
                build_axis(pi.x_scale, &xs, x_target)
            })
            .collect();
        let right = (xaxes.iter().filter_map(|a| a.major.last()))
            .map(|(_, l)| l.chars().count() as f64 * CHAR_W / 2.0 + 6.0)
            .fold(RIGHT, f64::max)
            .min(width / 4.0);
        let (w, h) = (N(width), N(height));
        let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT}">"#
        );
        let page = Rect::new(0.0, 0.0, width, height);
        rect(&mut out, page, r#"fill="white""#);
        text(&mut out, (width / 2.0, 21.0), TITLE, self.title.trim());
        for (i, (p, &(top, h))) in self.panels.iter().zip(&rows).enumerate() {
            let r = Rect::new(left, top, width - left - right, h);
            draw_panel(&mut out, p, r, &xaxes[i], &yaxes[i]);
        }
        out.push_str("</svg>\n");
        out
    }
}

#[cfg(test)]
#[path = "svg_tests.rs"]
mod tests;
