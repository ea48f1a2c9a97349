//! The outputs of the structure stage: its JSON report, the costate and switching-function
//! series, `structure.md` and the summary lines of `transcribe`.

use super::structure::{to_markdown, JunctionMesh, SeriesReport, StructureReport};
use crate::pipeline::{JunctionRefinement, RefinementOutcome, StructureStage};
use crate::pmp::SingularAnalysis;
use crate::problem::Problem;
use crate::structure::{
    ReferenceComparison, RefinementCheck, StructureAnalysis, StructureSettings,
};
use std::fmt::Write;

/// Everything written and printed of one structure stage.
pub struct StructureOutputs {
    /// The `structure` object.
    pub report: StructureReport,
    /// `costates`.
    pub costates: SeriesReport,
    /// `switching_functions`.
    pub switching_functions: SeriesReport,
    /// `structure.md`.
    pub markdown: String,
    /// The summary lines.
    pub summary: String,
}

impl StructureOutputs {
    /// The outputs of `stage`, run with `settings`.
    pub fn new(
        problem: &Problem,
        stage: &StructureStage,
        settings: &StructureSettings,
    ) -> StructureOutputs {
        let (refinement, refinement_failure) = match &stage.refinement {
            RefinementOutcome::Checked { check, .. } => (Some(check), None),
            RefinementOutcome::Failed(status) => (None, Some(status.describe())),
            RefinementOutcome::NotRun => (None, None),
        };
        let (refined, failure) = match &stage.junction {
            JunctionRefinement::Converged(n) => (Some(*n), None),
            JunctionRefinement::Failed(status) => (None, Some(status.describe())),
            JunctionRefinement::NotRun => (None, None),
        };
        let analysis = &stage.analysis;
        let reference = stage.reference.as_ref();
        let report = StructureReport::new(
            problem,
            analysis,
            settings,
            refinement,
            reference,
            JunctionMesh {
                uniform: stage.uniform_intervals,
                refined,
                final_time: stage.trajectory.final_time,
                failure,
            },
        );
        let mut report = report;
        report.indefinite_metric = stage.indefinite_metric.clone();
        let mut markdown = to_markdown(problem, &report, analysis, refinement, reference);
        let mut summary = summary(&report, analysis, refinement, refinement_failure, reference);
        let too_large = problem
            .controls
            .iter()
            .zip(&stage.system.singular)
            .filter_map(|(c, a)| match a {
                SingularAnalysis::TooLarge { derivatives, limit } => Some(format!(
                    "the singular analysis of {} stopped at d^{m} nu/dt^{m}, which grows past {limit} nodes: a singular arc of {} is not analysed or shot",
                    c.name,
                    c.name,
                    m = derivatives.len()
                )),
                _ => None,
            });
        let metric = stage.indefinite_metric.iter().map(|w| w.to_string());
        for w in metric.chain(too_large) {
            summary.push_str(&format!("  warning: {w}\n"));
            markdown.push_str(&format!("\n**Warning:** {w}.\n"));
        }
        StructureOutputs {
            costates: StructureReport::costates(problem, analysis),
            switching_functions: StructureReport::switching_functions(problem, analysis),
            report,
            markdown,
            summary,
        }
    }
}

pub fn summary(
    report: &StructureReport,
    analysis: &StructureAnalysis,
    refinement: Option<&RefinementCheck>,
    refinement_failure: Option<String>,
    reference: Option<&ReferenceComparison>,
) -> String {
    let mut s = String::new();
    mesh_line(&mut s, report);
    arc_lines(&mut s, report);
    subsystem_lines(&mut s, report);
    check_lines(&mut s, report, analysis);
    refinement_lines(&mut s, refinement, refinement_failure);
    reference_lines(&mut s, reference);
    s
}

/// The mesh the structure was read from.
fn mesh_line(s: &mut String, report: &StructureReport) {
    let mesh = &report.mesh;
    match (mesh.refined, &mesh.failure) {
        (Some(n), _) => {
            let _ = writeln!(
                s,
                "structure (N = {} refined at the junctions to {n} intervals, T = {}):",
                mesh.uniform,
                crate::numbers::Fixed(mesh.final_time, 9)
            );
        }
        (None, Some(why)) => {
            let _ = writeln!(
                s,
                "structure (N = {}; the junction refinement did not converge: {why}):",
                mesh.uniform
            );
        }
        (None, None) => {
            let _ = writeln!(s, "structure (N = {}):", mesh.uniform);
        }
    }
}

/// One line per control: its arcs and switching times.
fn arc_lines(s: &mut String, report: &StructureReport) {
    for (name, arcs) in &report.controls {
        let kinds = arcs.iter().map(|a| (a.kind, a.bound));
        s.push_str(&super::control_line(
            name,
            kinds,
            &report.switching_times[name],
            6,
        ));
    }
}

/// The independent subsystems' own minimum times, and the touch points of the state
/// constraints.
fn subsystem_lines(s: &mut String, report: &StructureReport) {
    for p in &report.touch_points {
        let _ = writeln!(
            s,
            "  touch point  {} at t = {}",
            p.constraint,
            crate::numbers::Fixed(p.time, 6)
        );
    }
    if report.subsystems.len() > 1 {
        for g in &report.subsystems {
            let time = g.final_time.map_or_else(
                || "not solved".to_string(),
                |t| format!("{t_fixed}", t_fixed = crate::numbers::Fixed(t, 9)),
            );
            let _ = writeln!(
                s,
                "  subsystem {{{}}}: own minimum time {time}{}",
                g.states.join(", "),
                if g.critical {
                    " (critical)"
                } else {
                    " (controls free)"
                }
            );
        }
    }
}

/// The checks and H.
fn check_lines(s: &mut String, report: &StructureReport, analysis: &StructureAnalysis) {
    let failed: Vec<&str> = analysis
        .checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.check.as_str())
        .collect();
    let _ = writeln!(
        s,
        "  checks  {} of {} passed{}",
        analysis.checks.len() - failed.len(),
        analysis.checks.len(),
        if failed.is_empty() {
            String::new()
        } else {
            format!("; FAILED: {}", failed.join("; "))
        }
    );
    let _ = writeln!(
        s,
        "  max |H| {:.3e}, λ0 = {} ({})",
        report.max_abs_hamiltonian, report.lambda0, report.normalization
    );
}

/// The refinement check on 2N.
fn refinement_lines(
    s: &mut String,
    refinement: Option<&RefinementCheck>,
    refinement_failure: Option<String>,
) {
    if let Some(r) = refinement {
        let largest = r
            .controls
            .iter()
            .flat_map(|c| c.shifts.iter())
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let _ = writeln!(
            s,
            "  refinement N = {} → {}: {} (largest switching-time shift {largest:.2e}, T {} → {})",
            r.intervals.0,
            r.intervals.1,
            r.verdict.describe(),
            crate::numbers::Fixed(r.final_times.0, 9),
            crate::numbers::Fixed(r.final_times.1, 9)
        );
    }
    if let Some(why) = refinement_failure {
        let _ = writeln!(s, "  refinement on 2N did not converge: {why}");
    }
}

/// `[reference]` against the direct solution.
fn reference_lines(s: &mut String, reference: Option<&ReferenceComparison>) {
    reference_values(s, reference);
    for m in reference.iter().flat_map(|r| &r.structure) {
        let verdict = if m.matches {
            "the published arcs".to_string()
        } else {
            format!(
                "differs: published {}, ours {}",
                m.reference.join(" "),
                m.ours.join(" ")
            )
        };
        let _ = writeln!(s, "  reference structure of {}: {verdict}", m.control);
    }
}

/// The values of `[reference]` (T, switching and subsystem times, the table) against the
/// direct solution.
fn reference_values(s: &mut String, reference: Option<&ReferenceComparison>) {
    if let Some(r) = reference.filter(|r| r.values.iter().all(|v| v.tolerance == 0.0)) {
        let list: Vec<String> = r
            .values
            .iter()
            .map(|v| {
                let d = super::finite_or(v.difference, "not found", |d| format!("{d:+.2e}"));
                format!("{} {d}", v.quantity)
            })
            .collect();
        if !list.is_empty() {
            let _ = writeln!(s, "  reference (no tolerance given): {}", list.join(", "));
        }
    } else if let Some(r) = reference {
        let outside: Vec<String> = r
            .values
            .iter()
            .filter(|v| !v.within)
            .map(|v| {
                let d = super::finite_or(v.difference, "not found", |d| format!("{d:+.2e}"));
                format!("{} ({d})", v.quantity)
            })
            .collect();
        let _ = writeln!(
            s,
            "  reference: {} of {} values within ±{}{}",
            r.values.len() - outside.len(),
            r.values.len(),
            r.values.first().map_or(0.0, |v| v.tolerance),
            if outside.is_empty() {
                String::new()
            } else {
                format!("; outside: {}", outside.join(", "))
            }
        );
        if let Some(t) = &r.table {
            let _ = writeln!(
                s,
                "  reference table: {} of {} entries disagree beyond their printed precision (see structure.md)",
                t.columns.iter().map(|c| c.flagged).sum::<usize>(),
                t.columns.iter().map(|c| c.entries).sum::<usize>()
            );
        }
    }
}
