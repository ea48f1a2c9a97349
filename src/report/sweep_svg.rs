//! The structure diagram of a sweep, `sweep.svg`.
//!
//! One key: T and every switching time against the key, the regions of each structure shaded
//! (their boundaries at the located changes, else halfway between the neighbours), each change
//! marked by a vertical line. Two or more keys: T over the first two keys as a heat map (the
//! other keys at their first value), non-certified points grey, and a thick line on every cell
//! edge across which the structure changes.

use super::svg::{escape, palette, Band, Figure, Panel, Series, Style};
use super::sweep::{distinct_structures, structure_label};
use crate::sweep::{same_arcs, structure_text, PointRecord, SweepResult, Verdict};
use std::fmt::Write as _;

/// `sweep.svg`.
pub fn svg(result: &SweepResult) -> String {
    if result.spec.keys.len() >= 2 {
        heat_map(result)
    } else {
        diagram(result)
    }
}

fn key_value(p: &PointRecord) -> f64 {
    p.values.last().copied().unwrap_or(f64::NAN)
}

/// Regions of consecutive certified points with one structure: (x0, x1, structure index).
fn regions(result: &SweepResult) -> Vec<(f64, f64, usize)> {
    let distinct = distinct_structures(result);
    let points = &result.points;
    let boundary = |i: usize| -> f64 {
        // Between points i and i + 1.
        let (a, b) = (&points[i], &points[i + 1]);
        result
            .changes
            .iter()
            .find(|c| c.between == (a.index, b.index))
            .map_or(0.5 * (key_value(a) + key_value(b)), |c| c.located)
    };
    let mut out: Vec<(f64, f64, usize)> = Vec::new();
    let mut i = 0;
    while i < points.len() {
        let p = &points[i];
        let Some(s) = (p.verdict == Verdict::Certified)
            .then(|| distinct.iter().position(|d| same_arcs(d, &p.structure)))
            .flatten()
        else {
            i += 1;
            continue;
        };
        let mut j = i;
        while j + 1 < points.len()
            && points[j + 1].verdict == Verdict::Certified
            && same_arcs(&points[j + 1].structure, &p.structure)
        {
            j += 1;
        }
        let x0 = if i > 0 { boundary(i - 1) } else { key_value(p) };
        let x1 = if j + 1 < points.len() {
            boundary(j)
        } else {
            key_value(&points[j])
        };
        out.push((x0, x1, s));
        i = j + 1;
    }
    out
}

/// Structure `s` in words, naming only the controls whose arcs differ between the
/// structures (all controls when there is one structure).
fn differing_text(distinct: &[&crate::sweep::Structure], s: &usize) -> String {
    let own = distinct[*s];
    let differs = |k: usize| {
        distinct
            .iter()
            .any(|d| d.get(k).map(|c| &c.arcs) != own.get(k).map(|c| &c.arcs))
    };
    let shown: Vec<String> = own
        .iter()
        .enumerate()
        .filter(|&(k, _)| distinct.len() == 1 || differs(k))
        .map(|(_, c)| format!("{}: {}", c.control, c.arcs.join(" ")))
        .collect();
    shown.join("; ")
}

fn diagram(result: &SweepResult) -> String {
    let key = result.spec.keys.first().cloned().unwrap_or_default();
    let distinct = distinct_structures(result);
    let bands: Vec<Band> = regions(result)
        .into_iter()
        .map(|(x0, x1, s)| {
            let label = format!("S{}: {}", s + 1, differing_text(&distinct, &s));
            Band::new(x0, x1, label, palette(s + 2))
        })
        .collect();
    let verticals: Vec<(f64, String)> = result
        .changes
        .iter()
        .map(|c| (c.located, format!("{:.6}", c.located)))
        .collect();
    let certified = |p: &&PointRecord| p.verdict == Verdict::Certified;
    let mut time = Panel::new(key.clone(), "T");
    time.title = Some(format!("minimum time T of {}", result.spec.problem));
    time.series.push(Series::new(
        "T (certified)",
        result
            .points
            .iter()
            .filter(certified)
            .filter_map(|p| Some((key_value(p), p.final_time?)))
            .collect(),
        Style::LineAndMarkers,
        palette(0),
    ));
    let failed: Vec<(f64, f64)> = result
        .points
        .iter()
        .filter(|p| p.verdict != Verdict::Certified)
        .filter_map(|p| Some((key_value(p), p.final_time?)))
        .collect();
    if !failed.is_empty() {
        time.series.push(Series::new(
            "T (not certified)",
            failed,
            Style::Markers,
            "#d62728",
        ));
    }
    time.bands = bands.clone();
    time.vertical_lines = verticals.clone();
    let mut switches = Panel::new(key, "switching times");
    switches.title = Some("switching times; shaded: the structures S1, S2, …".into());
    for (k, control) in result.spec.controls.iter().enumerate() {
        let points: Vec<(f64, f64)> = result
            .points
            .iter()
            .filter(certified)
            .flat_map(|p| {
                let x = key_value(p);
                p.structure
                    .get(k)
                    .map(|c| c.switching_times.iter().map(move |&t| (x, t)).collect())
                    .unwrap_or_else(Vec::new)
            })
            .collect();
        if !points.is_empty() {
            switches.series.push(Series::new(
                control.clone(),
                points,
                Style::Markers,
                palette(k + 5),
            ));
        }
    }
    switches.bands = bands;
    switches.vertical_lines = verticals;
    let mut figure = Figure::new(format!(
        "Sweep of {} over {}",
        result.spec.problem,
        result.spec.keys.join(", ")
    ));
    figure.height = 720.0;
    figure.panels = vec![time, switches];
    figure.to_svg()
}

/// A colour for `f` in [0, 1]: from dark blue through green to yellow.
fn ramp(f: f64) -> String {
    let f = if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let stops = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let x = f * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let t = x - i as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    let (a, b) = (stops[i], stops[i + 1]);
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

/// The layout of a heat map: the grid of the first two keys and its cells.
struct HeatMap<'a> {
    result: &'a SweepResult,
    distinct: Vec<&'a crate::sweep::Structure>,
    /// Rows (first key), columns (second key), and the index stride of the other keys.
    shape: (usize, usize, usize),
    /// Left and top of the grid, cell width and height.
    frame: (f64, f64, f64, f64),
    /// The range of the certified T.
    range: (f64, f64),
}

impl<'a> HeatMap<'a> {
    fn new(result: &'a SweepResult) -> Self {
        let spec = &result.spec;
        let (nx, ny) = (spec.axes[0].len(), spec.axes[1].len());
        let times = result
            .points
            .iter()
            .filter(|p| p.verdict == Verdict::Certified)
            .filter_map(|p| p.final_time);
        let range = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(t), hi.max(t))
        });
        HeatMap {
            result,
            distinct: distinct_structures(result),
            shape: (nx, ny, spec.axes[2..].iter().map(Vec::len).product()),
            frame: (
                90.0,
                50.0,
                (560.0 / ny as f64).min(60.0),
                (400.0 / nx as f64).min(60.0),
            ),
            range,
        }
    }

    /// Point (i, j) of the first two keys, the other keys at their first value.
    fn at(&self, i: usize, j: usize) -> Option<&'a PointRecord> {
        let (_, ny, stride) = self.shape;
        self.result
            .points
            .iter()
            .find(|p| p.index == (i * ny + j) * stride)
    }

    fn cells(&self, s: &mut String) {
        let ((nx, ny, _), (left, top, w, h)) = (self.shape, self.frame);
        let (lo, hi) = self.range;
        let span = if hi > lo { hi - lo } else { 1.0 };
        for i in 0..nx {
            for j in 0..ny {
                let (x, y) = (left + j as f64 * w, top + i as f64 * h);
                let p = self.at(i, j);
                let fill = match p {
                    Some(p) if p.verdict == Verdict::Certified => {
                        ramp((p.final_time.unwrap_or(lo) - lo) / span)
                    }
                    _ => "#bbbbbb".into(),
                };
                let title = p.map_or(String::new(), |p| {
                    format!(
                        "{}: T = {}, {}, {}",
                        escape(&format!("{:?}", p.values)),
                        number(p.final_time),
                        structure_label(&self.distinct, &p.structure),
                        p.verdict.word()
                    )
                });
                let _ = writeln!(s, "<rect x=\"{x:.2}\" y=\"{y:.2}\" width=\"{w:.2}\" height=\"{h:.2}\" fill=\"{fill}\"><title>{title}</title></rect>");
            }
        }
    }

    /// Thick lines on the cell edges between different certified structures.
    fn boundaries(&self, s: &mut String) {
        let ((nx, ny, _), (left, top, w, h)) = (self.shape, self.frame);
        let differs = |a: Option<&PointRecord>, b: Option<&PointRecord>| match (a, b) {
            (Some(a), Some(b)) => {
                a.verdict == Verdict::Certified
                    && b.verdict == Verdict::Certified
                    && !same_arcs(&a.structure, &b.structure)
            }
            _ => false,
        };
        let mut line = |(x1, y1): (f64, f64), (x2, y2): (f64, f64)| {
            let _ = writeln!(s, "<line class=\"boundary\" x1=\"{x1:.2}\" y1=\"{y1:.2}\" x2=\"{x2:.2}\" y2=\"{y2:.2}\" stroke=\"black\" stroke-width=\"3\"/>");
        };
        for i in 0..nx {
            for j in 0..ny {
                let (x, y) = (left + j as f64 * w, top + i as f64 * h);
                if j + 1 < ny && differs(self.at(i, j), self.at(i, j + 1)) {
                    line((x + w, y), (x + w, y + h));
                }
                if i + 1 < nx && differs(self.at(i, j), self.at(i + 1, j)) {
                    line((x, y + h), (x + w, y + h));
                }
            }
        }
    }

    /// The keys' values beside the rows and under the columns, and the legend.
    fn labels(&self, s: &mut String) {
        let ((nx, ny, _), (left, top, w, h)) = (self.shape, self.frame);
        let spec = &self.result.spec;
        for (i, v) in spec.axes[0].iter().enumerate() {
            let y = top + (i as f64 + 0.5) * h + 4.0;
            let x = left - 6.0;
            let _ = writeln!(
                s,
                "<text x=\"{x:.2}\" y=\"{y:.2}\" font-size=\"11\" text-anchor=\"end\">{}</text>",
                short(*v)
            );
        }
        for (j, v) in spec.axes[1].iter().enumerate() {
            let (x, y) = (left + (j as f64 + 0.5) * w, top + nx as f64 * h + 16.0);
            let _ = writeln!(
                s,
                "<text x=\"{x:.2}\" y=\"{y:.2}\" font-size=\"11\" text-anchor=\"middle\">{}</text>",
                short(*v)
            );
        }
        let x = left + ny as f64 * w + 20.0;
        let (lo, hi) = self.range;
        let _ = writeln!(
            s,
            "<text x=\"{x:.2}\" y=\"{:.2}\" font-size=\"12\">T from {} (dark) to {} (light)</text>",
            top + 10.0,
            number(Some(lo)),
            number(Some(hi))
        );
        let _ = writeln!(s, "<text x=\"{x:.2}\" y=\"{:.2}\" font-size=\"12\">grey: not certified; black lines: structure changes</text>", top + 28.0);
        for (k, d) in self.distinct.iter().enumerate() {
            let y = top + 50.0 + 16.0 * k as f64;
            let _ = writeln!(
                s,
                "<text x=\"{x:.2}\" y=\"{y:.2}\" font-size=\"11\">S{}: {}</text>",
                k + 1,
                escape(&structure_text(d))
            );
        }
    }
}

fn heat_map(result: &SweepResult) -> String {
    let map = HeatMap::new(result);
    let ((nx, ny, _), (left, top, w, h)) = (map.shape, map.frame);
    let (width, height) = (left + w * ny as f64 + 260.0, top + h * nx as f64 + 70.0);
    let spec = &result.spec;
    let mut s = String::new();
    let _ = write!(s, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    let _ = writeln!(s, "<text x=\"{left}\" y=\"24\" font-size=\"15\">T of {} over {} (rows) and {} (columns)</text>", escape(&spec.problem), escape(&spec.keys[0]), escape(&spec.keys[1]));
    map.cells(&mut s);
    map.boundaries(&mut s);
    map.labels(&mut s);
    s.push_str("</svg>\n");
    s
}

fn short(v: f64) -> String {
    format!("{v:.4}")
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string()
}

fn number(v: Option<f64>) -> String {
    v.map_or_else(|| "—".into(), |t| format!("{t:.6}"))
}
