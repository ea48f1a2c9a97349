//! The structure report: arcs and switching times per control, subsystem times, the checks
//! of the maximum principle, the refinement check and the comparison with `[reference]`, as
//! JSON (`structure.json`, the `structure` object of `--json`) and Markdown (`structure.md`).

use crate::pmp::costate_name;
use crate::problem::Problem;
use crate::structure::{
    Check, ReferenceComparison, RefinementCheck, StructureAnalysis, StructureSettings,
};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::fmt::Write;

/// One arc as reported.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArcReport {
    /// `bang`, `singular`, `interior`, `free`, `saturated`, `coast` or `boundary`.
    pub kind: crate::structure::ArcKind,
    /// The bound of a bang arc.
    pub bound: Option<f64>,
    /// Start time.
    pub start: f64,
    /// End time.
    pub end: f64,
    /// On a boundary arc, the state constraint it rides (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constraint: Option<String>,
}

/// One subsystem as reported.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubsystemReport {
    /// State names.
    pub states: Vec<String>,
    /// Control names.
    pub controls: Vec<String>,
    /// Its own minimum time (null when not solved).
    pub final_time: Option<f64>,
    /// Whether it sets the time of the whole problem.
    pub critical: bool,
    /// How its solve went.
    pub status: String,
    /// SCP iterations of its solve.
    pub scp_iterations: usize,
    /// Newton steps of its solve.
    pub newton_iterations: usize,
    /// Wall time of its solve.
    pub wall_time_s: f64,
}

/// The mesh the structure was read from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JunctionMesh {
    /// Intervals of the uniform direct solution.
    pub uniform: usize,
    /// Intervals after the junction refinement (null when it was not run or failed).
    pub refined: Option<usize>,
    /// T on the mesh the structure was read from.
    pub final_time: f64,
    /// Why the refinement failed, if it did.
    pub failure: Option<String>,
}

/// The `structure` object.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StructureReport {
    /// Arcs per control.
    pub controls: IndexMap<String, Vec<ArcReport>>,
    /// Junction times per control.
    pub switching_times: IndexMap<String, Vec<f64>>,
    /// Independent subsystems.
    pub subsystems: Vec<SubsystemReport>,
    /// The isolated contacts of the state constraints (`constraint`, `time`); absent without.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub touch_points: Vec<crate::structure::boundary::TouchPoint>,
    /// The checks, failed first (`check`, `value`, `tolerance`, `passed`, `note`).
    pub checks: Vec<Value>,
    /// Whether every check passed.
    pub all_checks_passed: bool,
    /// `max |H|` on the mesh.
    pub max_abs_hamiltonian: f64,
    /// `∫ H dt`.
    pub hamiltonian_integral: f64,
    /// λ0 after the normalisation.
    pub lambda0: f64,
    /// The normalisation applied to the costates, in words.
    pub normalization: String,
    /// Intervals of the solution analysed.
    pub intervals: usize,
    /// The uniform mesh and its junction refinement.
    pub mesh: JunctionMesh,
    /// The thresholds used.
    pub settings: IndexMap<String, f64>,
    /// N against 2N (null when not run).
    pub refinement: Option<Value>,
    /// Against the file's `[reference]` (null without one).
    pub reference: Option<Value>,
    /// Where `inverse_mass` is not positive definite along the solution (absent where it is).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub indefinite_metric: Option<crate::structure::IndefiniteMetric>,
}

/// Node series keyed by name, with their times (`costates`, `switching_functions`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SeriesReport {
    /// Node times.
    pub t: Vec<f64>,
    /// Values per name (`null` read back as NaN).
    #[serde(flatten, deserialize_with = "super::read::nan_series")]
    pub series: IndexMap<String, Vec<f64>>,
}

fn to_value<T: Serialize>(v: &T) -> Value {
    serde_json::to_value(v).unwrap_or(Value::Null)
}

/// The thresholds of the reading, by name.
fn thresholds(settings: &StructureSettings) -> IndexMap<String, f64> {
    let mut thresholds = IndexMap::new();
    thresholds.insert("bound_tolerance".into(), settings.arcs.bound_tolerance);
    thresholds.insert(
        "singular_min_intervals".into(),
        settings.arcs.singular_min_intervals as f64,
    );
    thresholds.insert(
        "transition_fraction".into(),
        settings.arcs.transition_fraction,
    );
    thresholds.insert(
        "junction_fit_points".into(),
        settings.arcs.junction_fit_points as f64,
    );
    thresholds.insert(
        "junction_guard_intervals".into(),
        settings.arcs.junction_guard_intervals as f64,
    );
    thresholds.insert("switching_tolerance".into(), settings.switching_tolerance);
    thresholds.insert(
        "hamiltonian_tolerance".into(),
        settings.hamiltonian_tolerance,
    );
    thresholds
}

/// The arcs of each control: kind, bound, start and end.
fn control_arcs(analysis: &StructureAnalysis) -> IndexMap<String, Vec<ArcReport>> {
    analysis
        .controls
        .iter()
        .map(|c| {
            let arcs = c
                .arcs
                .iter()
                .map(|a| ArcReport {
                    kind: a.kind,
                    bound: a.bound,
                    start: a.start,
                    end: a.end,
                    constraint: a.constraint.clone(),
                })
                .collect();
            (c.name.clone(), arcs)
        })
        .collect()
}

/// Each independent subsystem: its states and controls by name, own minimum time and solve.
fn subsystem_reports(problem: &Problem, analysis: &StructureAnalysis) -> Vec<SubsystemReport> {
    let names = |idx: &[usize], controls: bool| -> Vec<String> {
        idx.iter()
            .map(|&i| {
                if controls {
                    problem.controls[i].name.clone()
                } else {
                    problem.states[i].name.clone()
                }
            })
            .collect()
    };
    analysis
        .subsystems
        .iter()
        .map(|s| SubsystemReport {
            states: names(&s.states, false),
            controls: names(&s.controls, true),
            final_time: s.final_time,
            critical: s.critical,
            status: s.status.clone(),
            scp_iterations: s.iterations.0,
            newton_iterations: s.iterations.1,
            wall_time_s: s.wall_time,
        })
        .collect()
}

impl StructureReport {
    /// The report of an analysis.
    pub fn new(
        problem: &Problem,
        analysis: &StructureAnalysis,
        settings: &StructureSettings,
        refinement: Option<&RefinementCheck>,
        reference: Option<&ReferenceComparison>,
        mesh: JunctionMesh,
    ) -> StructureReport {
        StructureReport {
            controls: control_arcs(analysis),
            switching_times: analysis
                .controls
                .iter()
                .map(|c| (c.name.clone(), c.switching_times.clone()))
                .collect(),
            subsystems: subsystem_reports(problem, analysis),
            touch_points: analysis.touch_points.clone(),
            checks: analysis.checks.iter().map(to_value).collect(),
            all_checks_passed: analysis.all_passed(),
            max_abs_hamiltonian: analysis.max_abs_hamiltonian,
            hamiltonian_integral: analysis.hamiltonian_integral,
            lambda0: analysis.costates.lambda0,
            normalization: match &settings.normalization {
                Some(n) => format!("{}({}) = {}", n.name, n.time, n.value),
                None => "λ0 = -1".into(),
            },
            intervals: analysis.costates.node_times.len() - 1,
            mesh,
            settings: thresholds(settings),
            refinement: refinement.map(to_value),
            reference: reference.map(to_value),
            indefinite_metric: None,
        }
    }

    /// `costates` object: node values per costate name.
    pub fn costates(problem: &Problem, analysis: &StructureAnalysis) -> SeriesReport {
        SeriesReport {
            t: analysis.costates.node_times.clone(),
            series: problem
                .states
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    (
                        costate_name(&s.name, s.kind),
                        analysis.costates.nodes.iter().map(|l| l[i]).collect(),
                    )
                })
                .collect(),
        }
    }

    /// `switching_functions` object: νᵏ per control name, and `H`.
    pub fn switching_functions(problem: &Problem, analysis: &StructureAnalysis) -> SeriesReport {
        let mut series: IndexMap<String, Vec<f64>> = problem
            .controls
            .iter()
            .zip(&analysis.switching)
            .map(|(c, v)| (c.name.clone(), v.clone()))
            .collect();
        series.insert("H".into(), analysis.hamiltonian.clone());
        SeriesReport {
            t: analysis.costates.node_times.clone(),
            series,
        }
    }
}

fn arc_text(a: &ArcReport) -> String {
    match &a.constraint {
        Some(c) => format!("boundary({c})"),
        None => crate::structure::arc_label(a.kind.name(), a.bound),
    }
}

fn number(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x_fixed}", x_fixed = crate::numbers::Fixed(x, 6)),
        Some(x) => format!("{x}"),
        None => "—".into(),
    }
}

fn check_line(out: &mut String, c: &Check) {
    let _ = writeln!(
        out,
        "| {} | {} | {} | {:.1e} | {} |",
        if c.passed { "pass" } else { "**FAIL**" },
        super::markdown_cell(&c.check),
        super::finite_or(c.value, "not defined", |v| format!("{v:.3e}")),
        c.tolerance,
        super::markdown_cell(&c.note)
    );
}

/// `structure.md`.
pub fn to_markdown(
    problem: &Problem,
    report: &StructureReport,
    analysis: &StructureAnalysis,
    refinement: Option<&RefinementCheck>,
    reference: Option<&ReferenceComparison>,
) -> String {
    let mut s = String::new();
    let m = &report.mesh;
    let _ = writeln!(
        s,
        "# Structure of {} (T = {})\n\nRead from the direct solution on {} intervals{}.\n",
        problem.name,
        crate::numbers::Fixed(m.final_time, 9),
        report.intervals,
        match (m.refined, &m.failure) {
            (Some(_), _) => format!(
                " (the uniform mesh of {} intervals refined around every junction)",
                m.uniform
            ),
            (None, Some(why)) =>
                format!(" (uniform; the junction refinement did not converge: {why})"),
            (None, None) => " (uniform)".to_string(),
        }
    );
    arcs_markdown(&mut s, report);
    subsystems_markdown(&mut s, report);
    checks_markdown(&mut s, report, analysis);
    if let Some(r) = refinement {
        refinement_markdown(&mut s, r);
    }
    if let Some(r) = reference {
        reference_markdown(&mut s, r);
    }
    s
}

/// The arcs of each control with their switching times.
fn arcs_markdown(s: &mut String, report: &StructureReport) {
    let _ = writeln!(s, "## Arcs\n");
    let _ = writeln!(s, "| control | arcs | switching times |");
    let _ = writeln!(s, "|---|---|---|");
    for (name, arcs) in &report.controls {
        let text: Vec<String> = arcs
            .iter()
            .map(|a| {
                format!(
                    "{} [{}, {}]",
                    arc_text(a),
                    crate::numbers::Fixed(a.start, 4),
                    crate::numbers::Fixed(a.end, 4)
                )
            })
            .collect();
        let times: Vec<String> = report.switching_times[name]
            .iter()
            .map(|t| format!("{t_fixed}", t_fixed = crate::numbers::Fixed(*t, 6)))
            .collect();
        let _ = writeln!(
            s,
            "| {name} | {} | {} |",
            text.join(" → "),
            times.join(", ")
        );
    }
}

/// The independent subsystems: their states, controls, own minimum times and which is critical.
fn subsystems_markdown(s: &mut String, report: &StructureReport) {
    let _ = writeln!(s, "\n## Independent subsystems\n");
    let _ = writeln!(
        s,
        "| states | controls | own minimum time | critical | solve |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|");
    for g in &report.subsystems {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            g.states.join(", "),
            g.controls.join(", "),
            number(g.final_time),
            if g.critical {
                "yes"
            } else {
                "no (controls free)"
            },
            g.status
        );
    }
}

/// The checks of the reading (H = 0, λ0 < 0, the sign of ν, Kelley's L), failed first.
fn checks_markdown(s: &mut String, report: &StructureReport, analysis: &StructureAnalysis) {
    let _ = writeln!(
        s,
        "\n## Checks (failed first)\n\nCostates normalised by {}; λ0 = {}; max |H| = {:.3e}; ∫H dt = {:.3e}.\n",
        report.normalization, crate::numbers::Fixed(report.lambda0, 6), report.max_abs_hamiltonian, report.hamiltonian_integral
    );
    let _ = writeln!(s, "| result | check | value | tolerance | meaning |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for c in &analysis.checks {
        check_line(s, c);
    }
}

/// The structure on N intervals against 2N: same arcs, switches and their shifts.
fn refinement_markdown(s: &mut String, r: &RefinementCheck) {
    let _ = writeln!(
        s,
        "\n## Refinement: N = {} against 2N = {}\n\nVerdict: **{}**. T = {} → {}.\n",
        r.intervals.0,
        r.intervals.1,
        r.verdict.describe(),
        crate::numbers::Fixed(r.final_times.0, 9),
        crate::numbers::Fixed(r.final_times.1, 9)
    );
    let _ = writeln!(
        s,
        "| control | same arcs | switches N → 2N | switching times on 2N | shifts |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|");
    for c in &r.controls {
        let fmt = |v: &[f64], p: usize| {
            v.iter()
                .map(|x| format!("{x:.p$e}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} → {} | {} | {} |",
            c.name,
            if c.same_arcs { "yes" } else { "no" },
            c.switches.0,
            c.switches.1,
            fmt(&c.fine_switching_times, 6),
            fmt(&c.shifts, 2)
        );
    }
}

/// The published arcs of each control against ours.
fn published_arcs_markdown(s: &mut String, r: &ReferenceComparison) {
    for m in &r.structure {
        let verdict = if m.matches {
            "the same"
        } else {
            "**they differ**"
        };
        let _ = writeln!(
            s,
            "\nPublished arcs of {}: {}; ours: {}: {verdict}.",
            m.control,
            crate::structure::arc_sequence(m.reference.iter().cloned()),
            crate::structure::arc_sequence(m.ours.iter().cloned()),
        );
    }
}

fn reference_markdown(s: &mut String, r: &ReferenceComparison) {
    let _ = writeln!(s, "\n## Against the reference\n\nSource: {}\n", r.source);
    let _ = writeln!(
        s,
        "| quantity | reference | ours | difference | within tolerance |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|");
    for v in &r.values {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} (±{}) |",
            v.quantity,
            v.reference,
            super::finite_or(v.ours, "not found", |x| crate::numbers::fixed(x, 6)
                .to_string()),
            super::finite_or(v.difference, "—", |d| format!("{d:+.2e}")),
            if v.within { "yes" } else { "**no**" },
            v.tolerance
        );
    }
    published_arcs_markdown(s, r);
    if let Some(t) = &r.table {
        let _ = writeln!(
            s,
            "\n### Published table ({})\n\nOur costates rescaled by {}. An entry printed with {} decimals may differ from ours by half a unit of its last digit, times (1 + |slope|) for its printed time, plus our own error estimate (the change from N to 2N).\n",
            t.source,
            t.normalization.as_deref().unwrap_or("λ0 = -1"),
            t.decimals
        );
        if let Some(why) = &t.normalization_failure {
            let _ = writeln!(
                s,
                "**The table's normalisation could not be applied** ({why}): our costates are compared unscaled.\n"
            );
        }
        let _ = writeln!(s, "| column | max deviation | max deviation of agreeing entries | entries that disagree |");
        let _ = writeln!(s, "|---|---|---|---|");
        for c in &t.columns {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} |",
                c.column,
                crate::numbers::Fixed(c.max_deviation, 4),
                crate::numbers::Fixed(c.max_deviation_unflagged, 4),
                c.flagged
            );
        }
        if t.flagged.is_empty() {
            let _ = writeln!(s, "\nEvery entry agrees within its printed precision.");
        } else {
            let _ = writeln!(
                s,
                "\nEntries that disagree by more than their printed precision allows (the first {} of every column):\n",
                crate::structure::LISTED_PER_COLUMN
            );
            let _ = writeln!(s, "| t | column | printed | ours | deviation | allowed |");
            let _ = writeln!(s, "|---|---|---|---|---|---|");
            for e in &t.flagged {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {:+.4} | {} |",
                    e.t,
                    e.column,
                    e.printed,
                    crate::numbers::Fixed(e.ours, 4),
                    e.deviation,
                    crate::numbers::Fixed(e.allowed, 4)
                );
            }
        }
    }
    if let Some(n) = &r.note {
        let _ = writeln!(s, "\nNote from the problem file: {}", n.replace('\n', " "));
    }
}
