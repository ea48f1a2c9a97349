//! The solution figures (the paper's Fig. 2 and Fig. 3, and more): `states.svg`,
//! `costates.svg`, `controls.svg`, `switching.svg`, `hamiltonian.svg`, drawn from a
//! [`SolutionReport`] alone, so that `rigid-tmin plot solution.json` redraws them without
//! solving again.
//!
//! The direct solution is drawn as markers at its nodes, the polished extremal as a line, so
//! that their agreement is visible. States and costates are grouped one panel per
//! coordinate/momentum pair `(qᵢ, pᵢ)` for a mechanical system (recognised by the momentum
//! costates `nu_*`), else one panel per independent subsystem. Controls carry their bounds as
//! dashed lines and their arcs as shaded bands; switching functions carry the zero line and
//! the switching times. The indirect costates (λ0 = -1) are rescaled to the report's
//! normalisation. State panels carry the limits of `[state_bounds]` as dashed lines, and state
//! and control panels shade the boundary arcs of the state constraints (`[path]` and
//! `[state_bounds]`, from the structure stage); a path constraint has no line of its own.

use super::direct::SolutionReport;
use super::svg::{palette, Band, Figure, Panel, Scale, Series, Style};
use indexmap::IndexMap;

/// Colour of the bands of boundary arcs (a state constraint active).
const BOUNDARY_COLOR: &str = "#ff7f0e";

/// Legend label of a boundary arc's band: the constraint it rides, when named.
fn boundary_label(constraint: Option<&str>) -> String {
    match constraint {
        Some(c) => format!("boundary: {c}"),
        None => "boundary".into(),
    }
}

/// Label and colour of an arc's band: bang arcs at the upper and lower bound differ, a
/// boundary arc names its constraint.
fn arc_band(
    (kind, bound, constraint): (&str, Option<f64>, Option<&str>),
    bounds: Option<(f64, f64)>,
) -> (String, &'static str) {
    match kind {
        "bang" => {
            let upper = match (bound, bounds) {
                (Some(b), Some(box_)) => crate::problem::at_upper_bound(b, box_),
                (Some(b), None) => b >= 0.0,
                _ => true,
            };
            if upper {
                ("bang at max".into(), "#1f77b4")
            } else {
                ("bang at min".into(), "#9467bd")
            }
        }
        "singular" => ("singular".into(), "#d62728"),
        "interior" => ("interior".into(), "#2ca02c"),
        "boundary" => (boundary_label(constraint), BOUNDARY_COLOR),
        other => (other.to_string(), "#7f7f7f"),
    }
}

fn pairs(t: &[f64], v: &[f64]) -> Vec<(f64, f64)> {
    t.iter().copied().zip(v.iter().copied()).collect()
}

fn panel(title: String, y_label: &str, series: Vec<Series>) -> Panel {
    Panel {
        title: Some(title),
        x_label: "t".into(),
        y_label: y_label.into(),
        x_scale: Scale::Linear,
        y_scale: Scale::Linear,
        series,
        bands: Vec::new(),
        horizontal_lines: Vec::new(),
        vertical_lines: Vec::new(),
    }
}

/// The extremal's side of an overlay: its times, its series by name, and the factor that
/// brings them to the report's normalisation.
type Extremal<'a> = Option<(&'a [f64], &'a IndexMap<String, Vec<f64>>, f64)>;

/// Direct markers and, where the extremal has the same quantity, its line, for each name.
fn overlay(
    names: &[String],
    direct_t: &[f64],
    direct: &IndexMap<String, Vec<f64>>,
    indirect: Extremal,
) -> Vec<Series> {
    overlay_labelled(names, &|n| n.to_string(), direct_t, direct, indirect)
}

/// [`overlay`] with the legend showing `label(name)`.
fn overlay_labelled(
    names: &[String],
    label: &dyn Fn(&str) -> String,
    direct_t: &[f64],
    direct: &IndexMap<String, Vec<f64>>,
    indirect: Extremal,
) -> Vec<Series> {
    let mut out = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let color = palette(i);
        let shown = label(name);
        if let Some(v) = direct.get(name) {
            out.push(Series {
                name: format!("{shown} (direct)"),
                points: pairs(direct_t, v),
                style: Style::Markers,
                color: color.clone(),
            });
        }
        if let Some((t, values, scale)) = indirect {
            if let Some(v) = values.get(name) {
                let scaled: Vec<f64> = v.iter().map(|x| x * scale).collect();
                out.push(Series {
                    name: format!("{shown} (indirect)"),
                    points: pairs(t, &scaled),
                    style: Style::Line,
                    color,
                });
            }
        }
    }
    out
}

/// Groups of states to draw together, with the costate name of each state.
fn groups(report: &SolutionReport) -> Vec<Vec<String>> {
    let states: Vec<String> = report.trajectory.states.keys().cloned().collect();
    let costate_names: Vec<String> = report
        .costates
        .as_ref()
        .map(|c| c.series.keys().cloned().collect())
        .unwrap_or_default();
    let momenta: Vec<&String> = states
        .iter()
        .filter(|s| costate_names.contains(&format!("nu_{s}")))
        .collect();
    let coordinates: Vec<&String> = states.iter().filter(|s| !momenta.contains(s)).collect();
    if !momenta.is_empty() && momenta.len() == coordinates.len() {
        return coordinates
            .iter()
            .zip(&momenta)
            .map(|(q, p)| vec![(*q).clone(), (*p).clone()])
            .collect();
    }
    match report.structure.as_ref().map(|s| &s.subsystems) {
        Some(subsystems) if !subsystems.is_empty() => {
            subsystems.iter().map(|g| g.states.clone()).collect()
        }
        _ => vec![states],
    }
}

fn costate_of(report: &SolutionReport, state: &str) -> String {
    let nu = format!("nu_{state}");
    let has_nu = report
        .costates
        .as_ref()
        .is_some_and(|c| c.series.contains_key(&nu));
    if has_nu {
        nu
    } else {
        format!("lambda_{state}")
    }
}

/// The names of every figure [`figures`] can draw (a solution without costates has fewer).
pub const FIGURE_FILES: [&str; 5] = [
    "states.svg",
    "costates.svg",
    "controls.svg",
    "switching.svg",
    "hamiltonian.svg",
];

/// Every figure as `(file name, SVG)`; figures without data (no costates without the
/// structure stage) are left out.
pub fn figures(report: &SolutionReport) -> Vec<(String, String)> {
    let frame = Frame::new(report);
    let groups = groups(report);
    let mut out = vec![frame.draw("states", state_panels(report, &groups))];
    if let Some(panels) = costate_panels(report, &groups) {
        out.push(frame.draw("costates", panels));
    }
    out.push(frame.draw("controls", control_panels(report)));
    if let Some(panels) = switching_panels(report) {
        out.push(frame.draw("switching", panels));
    }
    if let Some(panel) = hamiltonian_panel(report) {
        out.push(frame.draw("hamiltonian", vec![panel]));
    }
    out
}

/// What every figure of one report shares: its problem, final time and legend of markers.
struct Frame<'a> {
    report: &'a SolutionReport,
    t_final: f64,
}

impl<'a> Frame<'a> {
    /// The frame of `report`, timed by the extremal's final time if there is one.
    fn new(report: &'a SolutionReport) -> Self {
        let t_final = report
            .indirect
            .as_ref()
            .map_or(report.direct.final_time, |i| i.final_time);
        Self { report, t_final }
    }

    /// The figure title: problem, quantity, final time and what the markers and lines are.
    fn title(&self, what: &str) -> String {
        format!(
            "{}: {what}, T = {}{}",
            self.report.problem,
            crate::numbers::Fixed(self.t_final, 10),
            if !self.report.direct.converged {
                " (direct solve NOT converged: last iterate)"
            } else if self.report.indirect_trajectory.is_some() {
                " (markers: direct, lines: indirect)"
            } else {
                " (direct)"
            }
        )
    }

    /// The figure `name.svg` of stacked `panels`, 250 px a panel and at least 500 px high.
    fn draw(&self, name: &str, panels: Vec<Panel>) -> (String, String) {
        let height = (250.0 * panels.len() as f64).max(500.0);
        let what = match name {
            "states" => "state variables",
            "costates" => "costate variables",
            "switching" => "switching functions",
            "hamiltonian" => "Pontryagin's function H",
            other => other,
        };
        let figure = Figure {
            title: self.title(what),
            width: 800.0,
            height,
            panels,
        };
        (format!("{name}.svg"), figure.to_svg())
    }
}

/// The factor `-λ0` that brings the extremal's costates (λ0 = -1) to the report's normalisation.
fn costate_scale(report: &SolutionReport) -> f64 {
    report.structure.as_ref().map_or(1.0, |s| -s.lambda0)
}

/// `states.svg`: one panel per group of states, direct markers and extremal lines.
fn state_panels(report: &SolutionReport, groups: &[Vec<String>]) -> Vec<Panel> {
    let tr = &report.trajectory;
    let indirect = report.indirect_trajectory.as_ref();
    let bands = boundary_bands(report);
    groups
        .iter()
        .map(|g| {
            let mut p = panel(
                g.join(", "),
                "state",
                overlay(
                    g,
                    &tr.t,
                    &tr.states,
                    indirect.map(|i| (i.t.as_slice(), &i.states, 1.0)),
                ),
            );
            p.horizontal_lines = state_bound_lines(report, g);
            p.bands = bands.clone();
            p.vertical_lines = touch_lines(report);
            p
        })
        .collect()
}

/// The touch points of the state constraints (structure stage), as `(t, "touch: CONSTRAINT")`.
fn touch_lines(report: &SolutionReport) -> Vec<(f64, String)> {
    report.structure.as_ref().map_or_else(Vec::new, |s| {
        (s.touch_points.iter())
            .map(|p| (p.time, format!("touch: {}", p.constraint)))
            .collect()
    })
}

/// The finite `[state_bounds]` of the states of one panel, as `(value, "NAME min|max")`.
fn state_bound_lines(report: &SolutionReport, group: &[String]) -> Vec<(f64, String)> {
    let Some(bounds) = report.state_bounds.as_ref() else {
        return Vec::new();
    };
    let mut lines = Vec::new();
    for name in group {
        if let Some((lo, hi)) = bounds.get(name) {
            for (value, side) in [(lo, "min"), (hi, "max")] {
                if let Some(v) = value.filter(|v| v.is_finite()) {
                    lines.push((v, format!("{name} {side}")));
                }
            }
        }
    }
    lines
}

/// The boundary arcs of the structure stage, once each (a boundary arc of a constraint of
/// order q is an arc of every control in g⁽q⁾): the intervals where a state constraint is
/// active, shaded on every state panel.
fn boundary_bands(report: &SolutionReport) -> Vec<Band> {
    let Some(structure) = report.structure.as_ref() else {
        return Vec::new();
    };
    let mut bands: Vec<Band> = Vec::new();
    for a in structure.controls.values().flatten() {
        if a.kind != crate::structure::ArcKind::Boundary
            || a.start.partial_cmp(&a.end) != Some(std::cmp::Ordering::Less)
        {
            continue;
        }
        let label = boundary_label(a.constraint.as_deref());
        let seen = bands
            .iter()
            .any(|b| b.x0 == a.start && b.x1 == a.end && b.label == label);
        if !seen {
            bands.push(Band::new(a.start, a.end, label, BOUNDARY_COLOR));
        }
    }
    bands
}

/// `costates.svg`: the costates λ (or ν for momenta) of each state group, if the report has them.
fn costate_panels(report: &SolutionReport, groups: &[Vec<String>]) -> Option<Vec<Panel>> {
    let costates = report.costates.as_ref()?;
    let indirect = report.indirect_trajectory.as_ref();
    let scale = costate_scale(report);
    let panels = groups
        .iter()
        .map(|g| {
            let names: Vec<String> = g.iter().map(|s| costate_of(report, s)).collect();
            panel(
                names.join(", "),
                "costate",
                overlay(
                    &names,
                    &costates.t,
                    &costates.series,
                    indirect.map(|i| (i.t.as_slice(), &i.costates, scale)),
                ),
            )
        })
        .collect();
    Some(panels)
}

/// One arc as drawn: kind name, bound it rides (if bang), start and end time, and the
/// state constraint it rides (if boundary).
type ArcSpan = (String, Option<f64>, f64, f64, Option<String>);

/// The arcs of each control, from the extremal if polished, else from the structure stage.
/// The constraint a polished boundary arc of `control` rides: that of the structure stage's
/// boundary arc of the control overlapping it (the polish keeps modes, not names).
fn ridden_constraint(
    report: &SolutionReport,
    control: &str,
    (kind, start, end): (crate::structure::ArcKind, f64, f64),
) -> Option<String> {
    if kind != crate::structure::ArcKind::Boundary {
        return None;
    }
    let arcs = report.structure.as_ref()?.controls.get(control)?;
    arcs.iter()
        .filter(|a| a.kind == kind && a.start < end && a.end > start)
        .find_map(|a| a.constraint.clone())
}

fn control_arcs(report: &SolutionReport) -> IndexMap<String, Vec<ArcSpan>> {
    report
        .indirect
        .as_ref()
        .map(|i| {
            i.arcs
                .iter()
                .map(|(k, v)| {
                    let list: Vec<ArcSpan> = v
                        .iter()
                        .map(|a| {
                            let c = ridden_constraint(report, k, (a.kind, a.start, a.end));
                            (a.kind.name().to_string(), a.bound, a.start, a.end, c)
                        })
                        .collect();
                    (k.clone(), list)
                })
                .collect::<IndexMap<_, _>>()
        })
        .or_else(|| {
            report.structure.as_ref().map(|s| {
                s.controls
                    .iter()
                    .map(|(k, v)| {
                        let list: Vec<ArcSpan> = v
                            .iter()
                            .map(|a| {
                                let c = a.constraint.clone();
                                (a.kind.name().to_string(), a.bound, a.start, a.end, c)
                            })
                            .collect();
                        (k.clone(), list)
                    })
                    .collect()
            })
        })
        .unwrap_or_default()
}

/// The switching times of each control, from the extremal if polished, else the structure stage.
fn switching_times(report: &SolutionReport) -> IndexMap<String, Vec<f64>> {
    report
        .indirect
        .as_ref()
        .map(|i| i.switching_times.clone())
        .or_else(|| report.structure.as_ref().map(|s| s.switching_times.clone()))
        .unwrap_or_default()
}

/// `controls.svg`: one panel per control, with its bounds as lines and its arcs as bands.
fn control_panels(report: &SolutionReport) -> Vec<Panel> {
    let tr = &report.trajectory;
    let indirect = report.indirect_trajectory.as_ref();
    let arcs = control_arcs(report);
    tr.controls
        .keys()
        .map(|name| {
            let names = vec![name.clone()];
            let mut p = panel(
                name.clone(),
                name,
                overlay(
                    &names,
                    &tr.t,
                    &tr.controls,
                    indirect.map(|i| (i.t.as_slice(), &i.controls, 1.0)),
                ),
            );
            let bounds = report
                .control_bounds
                .as_ref()
                .and_then(|b| b.get(name).copied());
            if let Some((lo, hi)) = bounds {
                p.horizontal_lines = vec![(lo, format!("{name} min")), (hi, format!("{name} max"))];
            }
            p.bands = arcs
                .get(name)
                .map(|list| arc_bands(list, bounds))
                .unwrap_or_default();
            p
        })
        .collect()
}

/// The shaded bands of a control's arcs, coloured by kind and by the bound a bang arc rides.
fn arc_bands(arcs: &[ArcSpan], bounds: Option<(f64, f64)>) -> Vec<Band> {
    arcs.iter()
        .map(|(kind, bound, a, b, constraint)| {
            let (label, color) = arc_band((kind, *bound, constraint.as_deref()), bounds);
            Band {
                x0: *a,
                x1: *b,
                label,
                color: color.into(),
            }
        })
        .collect()
}

/// `switching.svg`: the switching function ν(u) = ∂H/∂u of each control, its zero line and
/// switching times, if the report has switching functions.
fn switching_panels(report: &SolutionReport) -> Option<Vec<Panel>> {
    let sf = report.switching_functions.as_ref()?;
    let indirect = report.indirect_trajectory.as_ref();
    let times = switching_times(report);
    let scale = costate_scale(report);
    let panels = report
        .trajectory
        .controls
        .keys()
        .filter(|name| sf.series.contains_key(*name))
        .map(|name| {
            let names = vec![name.clone()];
            let mut p = panel(
                format!("ν({name}) = ∂H/∂{name}"),
                "switching function",
                overlay_labelled(
                    &names,
                    &|n| format!("ν({n})"),
                    &sf.t,
                    &sf.series,
                    indirect.map(|i| (i.t.as_slice(), &i.switching_functions, scale)),
                ),
            );
            p.horizontal_lines = vec![(0.0, String::new())];
            p.vertical_lines = times
                .get(name)
                .map(|ts| {
                    ts.iter()
                        .map(|&t| (t, crate::numbers::fixed(t, 4).to_string()))
                        .collect()
                })
                .unwrap_or_default();
            p
        })
        .collect();
    Some(panels)
}

/// `hamiltonian.svg`: Pontryagin's function H(t) and its zero line (drawn with the switching
/// functions, so only if the report has them).
fn hamiltonian_panel(report: &SolutionReport) -> Option<Panel> {
    let sf = report.switching_functions.as_ref()?;
    let indirect = report.indirect_trajectory.as_ref();
    let mut hamiltonian = IndexMap::new();
    if let Some(h) = sf.series.get("H") {
        hamiltonian.insert("H".to_string(), h.clone());
    }
    let mut extremal = IndexMap::new();
    if let Some(i) = indirect {
        extremal.insert("H".to_string(), i.hamiltonian.clone());
    }
    let scale = costate_scale(report);
    let mut p = panel(
        "H(t), zero along a minimum-time extremal".into(),
        "H",
        overlay(
            &["H".to_string()],
            &sf.t,
            &hamiltonian,
            indirect.map(|i| (i.t.as_slice(), &extremal, scale)),
        ),
    );
    p.horizontal_lines = vec![(0.0, String::new())];
    Some(p)
}
