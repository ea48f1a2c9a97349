//! The indirect polish in the results: JSON (`indirect`, `certificate`), the fine-grid CSV
//! (`indirect.csv`) and the certificate in Markdown (`certificate.md`).

use crate::pipeline::PolishStage;
use crate::pmp::costate_name;
use crate::problem::Problem;
use crate::shooting::certificate::CertificateCheck;
use crate::shooting::newton::NewtonRecord;
use crate::shooting::reference::ReferenceStructureCheck;
use crate::shooting::{IndirectSolution, LmStop};
use crate::structure::{ArcKind, ReferenceComparison};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// The polished extremal on its fine grid, as stored in `solution.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IndirectTrajectory {
    /// Grid times (a phase boundary appears twice).
    pub t: Vec<f64>,
    /// Shot states.
    pub states: IndexMap<String, Vec<f64>>,
    /// Their costates (λ0 = -1).
    pub costates: IndexMap<String, Vec<f64>>,
    /// Shot controls.
    pub controls: IndexMap<String, Vec<f64>>,
    /// Their switching functions.
    pub switching_functions: IndexMap<String, Vec<f64>>,
    /// H.
    pub hamiltonian: Vec<f64>,
}

/// One arc in the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IndirectArc {
    /// `bang`, `singular`, `interior` or `free`.
    pub kind: ArcKind,
    /// The bound of a bang arc.
    pub bound: Option<f64>,
    /// Start time.
    pub start: f64,
    /// End time.
    pub end: f64,
}

/// Integrator statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IntegratorReport {
    /// Relative tolerance.
    pub rtol: f64,
    /// Accepted steps over all integrations.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

/// One condition's residual.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionReport {
    /// In words.
    pub condition: String,
    /// Scaled residual at the end.
    pub residual: f64,
}

/// The `indirect` member of the JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IndirectReport {
    /// Solved to the tolerance.
    pub converged: bool,
    /// Why Levenberg–Marquardt stopped, in words.
    pub reason: String,
    /// The same, typed: `{"kind": "converged" | "iteration_limit" | "stalled" |
    /// "damping_exhausted"}` (absent in files written before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop: Option<LmStop>,
    /// T.
    pub final_time: f64,
    /// Per control.
    pub switching_times: IndexMap<String, Vec<f64>>,
    /// Per control.
    pub arcs: IndexMap<String, Vec<IndirectArc>>,
    /// Largest scaled residual.
    pub residual: f64,
    /// Levenberg–Marquardt iterations over all attempts.
    pub newton_iterations: usize,
    /// Wall time of the polish.
    pub wall_time_s: f64,
    /// Unknowns of the final shooting problem.
    pub unknowns: usize,
    /// Conditions of the final shooting problem.
    pub conditions: usize,
    /// The states that were shot (the critical subsystem).
    pub shot_states: Vec<String>,
    /// Controls not shot: free (any admissible control meeting their subsystem's data).
    pub free_controls: Vec<String>,
    /// Structure changes made by the repair.
    pub repairs: Vec<String>,
    /// The same, typed: `{"kind": "removed_phase" | "initial_bang" | "inserted_arc", ...}`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub repair_details: Vec<crate::shooting::repair::Repair>,
    /// The multipliers `μ` of the terminal constraints in `λ(T) = Σ μⱼ ∇gⱼ` (λ0 = -1;
    /// absent without a target manifold).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub terminal_multipliers: Vec<f64>,
    /// Residual of every condition, largest first.
    pub condition_residuals: Vec<ConditionReport>,
    /// Integrator statistics.
    pub integrator: IntegratorReport,
    /// Iterations of the last attempt.
    pub iterations: Vec<NewtonRecord>,
    /// The polished extremal against `[reference]` (values with the file's tolerance, table
    /// entries with their printed precision).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceComparison>,
    /// The published structure, shot as it stands.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_structure: Option<ReferenceStructureCheck>,
    /// Why the published structure could not be checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_structure_failure: Option<String>,
    /// The readings of the structure polished, in order, with their verdicts (the last is
    /// this extremal's when it is certified).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub readings: Vec<crate::pipeline::ReadingOutcome>,
}

/// Per control its switching times and arcs, and the controls left free.
type ControlArcs = (
    IndexMap<String, Vec<f64>>,
    IndexMap<String, Vec<IndirectArc>>,
    Vec<String>,
);

/// The switching times and arcs of every control; a control that is not shot is free over
/// `[0, T]` (a non-critical subsystem), and listed as such.
fn shot_arcs(problem: &Problem, solution: &IndirectSolution) -> ControlArcs {
    let t_final = solution.final_time;
    let mut switching_times = IndexMap::new();
    let mut arcs = IndexMap::new();
    let mut free_controls = Vec::new();
    for (k, control) in problem.controls.iter().enumerate() {
        match solution.shot.controls.iter().position(|&c| c == k) {
            Some(local) => {
                switching_times.insert(control.name.clone(), solution.switching_times(local));
                let list = (solution.arcs(problem, local).into_iter())
                    .map(|(kind, bound, start, end)| IndirectArc {
                        kind,
                        bound,
                        start,
                        end,
                    })
                    .collect();
                arcs.insert(control.name.clone(), list);
            }
            None => {
                free_controls.push(control.name.clone());
                switching_times.insert(control.name.clone(), Vec::new());
                arcs.insert(
                    control.name.clone(),
                    vec![IndirectArc {
                        kind: ArcKind::Free,
                        bound: None,
                        start: 0.0,
                        end: t_final,
                    }],
                );
            }
        }
    }
    (switching_times, arcs, free_controls)
}

impl IndirectReport {
    /// From the solution.
    pub fn new(problem: &Problem, solution: &IndirectSolution, rtol: f64) -> IndirectReport {
        let t_final = solution.final_time;
        let (switching_times, arcs, free_controls) = shot_arcs(problem, solution);
        IndirectReport {
            converged: solution.converged,
            reason: solution.reason.to_string(),
            stop: Some(solution.reason),
            final_time: t_final,
            switching_times,
            arcs,
            residual: solution.residual,
            newton_iterations: solution.newton_iterations,
            wall_time_s: solution.wall_time,
            unknowns: solution.size.0,
            conditions: solution.size.1,
            shot_states: solution
                .shot
                .states
                .iter()
                .map(|&i| problem.states[i].name.clone())
                .collect(),
            free_controls,
            repairs: solution.repairs.iter().map(ToString::to_string).collect(),
            repair_details: solution.repairs.clone(),
            terminal_multipliers: solution.terminal_multipliers.clone(),
            condition_residuals: solution
                .conditions
                .iter()
                .map(|c| ConditionReport {
                    condition: c.condition.clone(),
                    residual: c.residual,
                })
                .collect(),
            integrator: IntegratorReport {
                rtol,
                steps: solution.integrator.steps,
                rejected: solution.integrator.rejected,
                evaluations: solution.integrator.evaluations,
            },
            iterations: solution.records.clone(),
            reference: None,
            reference_structure: solution
                .reference_structure
                .as_ref()
                .and_then(|r| r.as_ref().ok().cloned()),
            reference_structure_failure: solution
                .reference_structure
                .as_ref()
                .and_then(|r| r.as_ref().err().map(|e| e.to_string())),
            readings: Vec::new(),
        }
    }
}

/// `indirect.csv`: t, the shot states, their costates, the shot controls, their switching
/// functions and H on the fine grid (phase boundaries appear twice, once from each side).
pub fn to_csv(problem: &Problem, solution: &IndirectSolution) -> String {
    let mut s = String::from("t");
    for &i in &solution.shot.states {
        let _ = write!(s, ",{}", problem.states[i].name);
    }
    for &i in &solution.shot.states {
        let st = &problem.states[i];
        let _ = write!(s, ",{}", costate_name(&st.name, st.kind));
    }
    for &k in &solution.shot.controls {
        let _ = write!(s, ",{}", problem.controls[k].name);
    }
    for &k in &solution.shot.controls {
        let _ = write!(s, ",nu_{}", problem.controls[k].name);
    }
    s.push_str(",H\n");
    for (j, phase) in solution.samples.iter().enumerate() {
        for (i, t) in phase.times.iter().enumerate() {
            let _ = write!(s, "{t:.17e}");
            for v in &phase.values[i] {
                let _ = write!(s, ",{v:.17e}");
            }
            for v in &solution.sample_controls[j][i] {
                let _ = write!(s, ",{v:.17e}");
            }
            for v in &solution.sample_switching[j][i] {
                let _ = write!(s, ",{v:.17e}");
            }
            let _ = writeln!(s, ",{:.17e}", solution.sample_hamiltonian[j][i]);
        }
    }
    s
}

/// The certificate as a Markdown table, failed checks first.
pub fn certificate_table(certificate: &[CertificateCheck]) -> String {
    let mut s = String::from("| check | value | tolerance | verdict |\n|---|---|---|---|\n");
    for c in certificate {
        let _ = writeln!(
            s,
            "| {} | {} | {:.1e} | {} |",
            super::markdown_cell(&c.check),
            super::finite_or(c.value, "not defined", |v| format!("{v:.3e}")),
            c.tolerance,
            match (c.passed, c.undetermined) {
                (true, true) => "undetermined",
                (true, false) => "pass",
                (false, _) => "**FAIL**",
            }
        );
    }
    s
}

/// The verdict in words: not converged (why), converged but failing checks, or certified.
fn verdict(report: &IndirectReport, certificate: &[CertificateCheck]) -> String {
    let failed = certificate.iter().filter(|c| !c.passed).count();
    if !report.converged {
        format!(
            "NOT CONVERGED ({}); largest residual {:.3e}",
            report.reason, report.residual
        )
    } else if failed > 0 {
        format!(
            "converged, but {failed} of {} certificate checks FAIL",
            certificate.len()
        )
    } else {
        format!(
            "converged and certified ({} checks pass)",
            certificate.len()
        )
    }
}

/// T, the shooting problem's size and solve, the integrator's work, the shot states and the
/// free controls.
fn facts_markdown(s: &mut String, report: &IndirectReport) {
    let _ = writeln!(
        s,
        "- final time T = {}",
        crate::numbers::Fixed(report.final_time, 12)
    );
    let _ = writeln!(
        s,
        "- shooting problem: {} unknowns, {} conditions, largest scaled residual {:.3e}, {} Levenberg–Marquardt iterations, {:.3} s",
        report.unknowns, report.conditions, report.residual, report.newton_iterations, report.wall_time_s
    );
    let _ = writeln!(
        s,
        "- integrator: DOP853, rtol {:.0e}, {} steps ({} rejected), {} evaluations",
        report.integrator.rtol,
        report.integrator.steps,
        report.integrator.rejected,
        report.integrator.evaluations
    );
    let _ = writeln!(s, "- shot states: {}", report.shot_states.join(", "));
    if !report.free_controls.is_empty() {
        let _ = writeln!(
            s,
            "- free controls (non-critical subsystems, not shot; any admissible control that meets their boundary data in T): {}",
            report.free_controls.join(", ")
        );
    }
}

/// The arcs of each control with their junction (switching) times.
fn arcs_markdown(s: &mut String, report: &IndirectReport) {
    s.push_str("\n## Arcs\n\n| control | arcs | switching times |\n|---|---|---|\n");
    for (name, arcs) in &report.arcs {
        let text: Vec<String> = arcs
            .iter()
            .map(|a| {
                let label = crate::structure::arc_label(a.kind.name(), a.bound);
                format!(
                    "{label} [{}, {}]",
                    crate::numbers::Fixed(a.start, 10),
                    crate::numbers::Fixed(a.end, 10)
                )
            })
            .collect();
        let times: Vec<String> = report.switching_times[name]
            .iter()
            .map(|t| format!("{t_fixed}", t_fixed = crate::numbers::Fixed(*t, 12)))
            .collect();
        let _ = writeln!(
            s,
            "| {name} | {} | {} |",
            text.join(" → "),
            times.join(", ")
        );
    }
}

/// `certificate.md`.
pub fn to_markdown(
    problem: &Problem,
    report: &IndirectReport,
    certificate: &[CertificateCheck],
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Indirect polish and certificate: {}\n", problem.name);
    let verdict = verdict(report, certificate);
    let _ = writeln!(s, "**{verdict}**\n");
    facts_markdown(&mut s, report);
    arcs_markdown(&mut s, report);
    if !report.repairs.is_empty() {
        s.push_str("\n## Structure repair\n\n");
        for r in &report.repairs {
            let _ = writeln!(s, "- {r}");
        }
    }
    s.push_str("\n## Certificate (failed checks first)\n\n");
    s.push_str(&certificate_table(certificate));
    s.push_str("\n## Shooting conditions (largest residual first)\n\n| condition | residual |\n|---|---|\n");
    for c in &report.condition_residuals {
        let _ = writeln!(
            s,
            "| {} | {:.3e} |",
            super::markdown_cell(&c.condition),
            c.residual
        );
    }
    s.push_str(&super::reference_check::to_markdown(
        problem,
        report.reference.as_ref(),
        report.reference_structure.as_ref(),
        report.reference_structure_failure.as_deref(),
    ));
    s
}

/// The fine grid of the extremal for `solution.json` (what `indirect.csv` holds, by name).
pub fn trajectory(problem: &Problem, solution: &IndirectSolution) -> IndirectTrajectory {
    let mut out = IndirectTrajectory::default();
    let n = solution.shot.n();
    let mut states: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut costates: Vec<Vec<f64>> = vec![Vec::new(); n];
    let m = solution.shot.m();
    let mut controls: Vec<Vec<f64>> = vec![Vec::new(); m];
    let mut switching: Vec<Vec<f64>> = vec![Vec::new(); m];
    for (j, phase) in solution.samples.iter().enumerate() {
        for (i, t) in phase.times.iter().enumerate() {
            out.t.push(*t);
            for c in 0..n {
                states[c].push(phase.values[i][c]);
                costates[c].push(phase.values[i][n + c]);
            }
            for k in 0..m {
                controls[k].push(solution.sample_controls[j][i][k]);
                switching[k].push(solution.sample_switching[j][i][k]);
            }
            out.hamiltonian.push(solution.sample_hamiltonian[j][i]);
        }
    }
    for (c, &i) in solution.shot.states.iter().enumerate() {
        let st = &problem.states[i];
        out.states
            .insert(st.name.clone(), std::mem::take(&mut states[c]));
        out.costates.insert(
            costate_name(&st.name, st.kind),
            std::mem::take(&mut costates[c]),
        );
    }
    for (k, &j) in solution.shot.controls.iter().enumerate() {
        let name = problem.controls[j].name.clone();
        out.controls
            .insert(name.clone(), std::mem::take(&mut controls[k]));
        out.switching_functions
            .insert(name, std::mem::take(&mut switching[k]));
    }
    out
}

/// Everything written and printed of one polish.
pub struct PolishOutputs {
    /// The `indirect` object.
    pub report: IndirectReport,
    /// The `certificate` array.
    pub certificate: Vec<CertificateCheck>,
    /// `certificate.md`.
    pub markdown: String,
    /// `indirect.csv`.
    pub csv: String,
    /// The summary lines.
    pub summary: String,
    /// The polished trajectory for the figures.
    pub trajectory: IndirectTrajectory,
}

impl PolishOutputs {
    /// The outputs of `stage`, whose integration used the relative tolerance `rtol`.
    pub fn new(problem: &Problem, stage: &PolishStage, rtol: f64) -> PolishOutputs {
        let solution = &stage.indirect;
        let mut report = IndirectReport::new(problem, solution, rtol);
        report.reference = stage.reference.clone();
        report.readings = stage.readings.clone();
        let certificate = solution.certificate.clone();
        let markdown = to_markdown(problem, &report, &certificate);
        let csv = to_csv(problem, solution);
        let mut summary = summary(&report, &certificate);
        summary.push_str(&super::reference_check::summary(
            report.reference_structure.as_ref(),
            report.reference.as_ref(),
            report.reference_structure_failure.as_deref(),
        ));
        PolishOutputs {
            trajectory: trajectory(problem, solution),
            report,
            certificate,
            markdown,
            csv,
            summary,
        }
    }
}

fn summary(report: &IndirectReport, certificate: &[CertificateCheck]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "indirect polish: {} (largest residual {:.2e}, {} LM iterations, {} × {} shooting problem, {:.3} s)",
        if report.converged { "converged" } else { "NOT converged" },
        report.residual,
        report.newton_iterations,
        report.conditions,
        report.unknowns,
        report.wall_time_s
    );
    if !report.converged {
        let _ = writeln!(s, "  {}", report.reason);
        for c in report.condition_residuals.iter().take(3) {
            let _ = writeln!(s, "  unmet: {} (residual {:+.3e})", c.condition, c.residual);
        }
    }
    let _ = writeln!(
        s,
        "  final time T      {}",
        crate::numbers::Fixed(report.final_time, 12)
    );
    for (name, arcs) in &report.arcs {
        let kinds = arcs.iter().map(|a| (a.kind, a.bound));
        s.push_str(&super::control_line(
            name,
            kinds,
            &report.switching_times[name],
            12,
        ));
    }
    for r in &report.repairs {
        let _ = writeln!(s, "  repair: {r}");
    }
    readings_summary(&mut s, report);
    certificate_summary(&mut s, certificate);
    s
}

/// The readings of the structure tried, unless only the classification's own was.
fn readings_summary(s: &mut String, report: &IndirectReport) {
    // The classification's reading alone needs no list.
    let alternative =
        |r: &crate::pipeline::ReadingOutcome| r.reading != crate::structure::Reading::AsClassified;
    if report.readings.len() > 1 || report.readings.iter().any(alternative) {
        let _ = writeln!(
            s,
            "  readings of the structure tried: {}",
            report.readings.len()
        );
        for r in &report.readings {
            let _ = writeln!(
                s,
                "    {} (N = {}): {}",
                r.reading.describe(),
                r.intervals,
                r.verdict.describe()
            );
        }
    }
}

/// The certificate: how many checks pass, the undetermined and the failed ones, and max |H|.
fn certificate_summary(s: &mut String, certificate: &[CertificateCheck]) {
    if certificate.is_empty() {
        return;
    }
    let failed: Vec<&CertificateCheck> = certificate.iter().filter(|c| !c.passed).collect();
    let undetermined = certificate.iter().filter(|c| c.undetermined).count();
    let _ = writeln!(
        s,
        "  certificate {} of {} checks pass{}{}",
        certificate.len() - failed.len(),
        certificate.len(),
        match undetermined {
            0 => String::new(),
            n => format!(" ({n} undetermined: the quantity it tests vanishes)"),
        },
        if failed.is_empty() { "" } else { "; FAILED:" }
    );
    for c in certificate.iter().filter(|c| c.undetermined) {
        let _ = writeln!(s, "    {}: {}", c.check, c.note);
    }
    for c in failed {
        let _ = writeln!(
            s,
            "    {}: {} (tolerance {:.1e})",
            c.check,
            super::finite_or(c.value, "not defined", |v| format!("{v:.3e}")),
            c.tolerance
        );
    }
    let h = certificate
        .iter()
        .find(|c| c.kind == crate::structure::CheckKind::Hamiltonian);
    if let Some(h) = h {
        let _ = writeln!(s, "  max |H| on the grid {:.2e}", h.value);
    }
}
