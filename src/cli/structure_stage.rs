//! The structure stage of `rigid-tmin transcribe`: after a converged direct solve, the
//! Pontryagin system, the subsystem times, the arc structure and its checks, the refinement
//! check on 2N, and the comparison with `[reference]`.

use crate::model::Model;
use crate::pmp::PontryaginSystem;
use crate::problem::Problem;
use crate::report::structure::JunctionMesh;
use crate::report::structure::{to_markdown, SeriesReport, StructureReport};
use crate::scp::{
    solve_direct, solve_direct_on_mesh, DirectOptions, DirectSolution, DirectStatus, Silent,
};
use crate::structure::{
    compare_reference, compare_refinement, solve_subsystems, DirectSource, ReferenceComparison,
    RefinementCheck, StructureAnalysis, StructureSettings,
};
use crate::transcription::Mesh;
use std::fmt::Write;

/// What the stage produces for the outputs.
pub(super) struct StructureOutcome {
    pub report: StructureReport,
    pub costates: SeriesReport,
    pub switching_functions: SeriesReport,
    pub markdown: String,
    pub summary: String,
    /// The analysis the report was made from, for the polish.
    pub analysis: StructureAnalysis,
    /// The direct solution it was read from (junction-refined when that converged).
    pub trajectory: crate::scp::Trajectory,
    /// The Pontryagin system.
    pub system: PontryaginSystem,
}

/// Runs the stage on a converged `solution` of `options`.
pub(super) fn run(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    solution: &DirectSolution,
    settings: &StructureSettings,
    refine: bool,
) -> Result<StructureOutcome, String> {
    let system = PontryaginSystem::derive(problem, model);
    let t_final = solution.trajectory.final_time;
    let subsystems = solve_subsystems(problem, model, &system.subsystems, options, t_final);
    let uniform = StructureAnalysis::new(
        problem,
        model,
        &system,
        solution,
        subsystems.clone(),
        settings,
    )?;
    // Junction refinement: the discrete solution resolves a switch only to O(h), so the
    // intervals around every junction are split and the problem solved again from the
    // uniform solution; the structure is read from that solution.
    let junctions: Vec<f64> = uniform
        .controls
        .iter()
        .flat_map(|c| c.switching_times.iter().map(|t| t / t_final))
        .collect();
    let mut junction_mesh = None;
    let mut junction_failure = None;
    let mut refined_solution = None;
    if !junctions.is_empty() && settings.junction_refinement > 1 {
        let mesh = Mesh::uniform(solution.intervals).refined_at(
            &junctions,
            settings.junction_reach,
            settings.junction_refinement,
        );
        let refined_options = DirectOptions {
            guess: Some(solution.trajectory.clone()),
            ..options.clone()
        };
        let refined = solve_direct_on_mesh(problem, model, &refined_options, mesh, &mut Silent);
        if refined.status == DirectStatus::Converged {
            junction_mesh = Some(refined.intervals);
            refined_solution = Some(refined);
        } else {
            junction_failure = Some(refined.status.describe());
        }
    }
    let (analysis, solution_used) = match &refined_solution {
        Some(r) => (
            StructureAnalysis::new(problem, model, &system, r, subsystems.clone(), settings)?,
            r,
        ),
        None => (uniform.clone(), solution),
    };
    let mut refinement: Option<RefinementCheck> = None;
    let mut fine: Option<(DirectSolution, StructureAnalysis)> = None;
    let mut refinement_failure = None;
    if refine {
        let fine_options = DirectOptions {
            intervals: 2 * solution.intervals,
            guess: Some(solution.trajectory.clone()),
            ..options.clone()
        };
        let fine_solution = solve_direct(problem, model, &fine_options, &mut Silent);
        if fine_solution.status == DirectStatus::Converged {
            let fine_analysis = StructureAnalysis::new(
                problem,
                model,
                &system,
                &fine_solution,
                subsystems,
                settings,
            )?;
            refinement = Some(compare_refinement(
                &uniform,
                solution.intervals,
                t_final,
                &fine_analysis,
                fine_solution.intervals,
                fine_solution.trajectory.final_time,
            ));
            fine = Some((fine_solution, fine_analysis));
        } else {
            refinement_failure = Some(fine_solution.status.describe());
        }
    }
    let reference = compare_reference(
        problem,
        &DirectSource::new(
            problem,
            solution_used,
            &analysis,
            fine.as_ref().map(|(s, a)| (s, a)),
        ),
    );
    let report = StructureReport::new(
        problem,
        &analysis,
        settings,
        refinement.as_ref(),
        reference.as_ref(),
        JunctionMesh {
            uniform: solution.intervals,
            refined: junction_mesh,
            final_time: solution_used.trajectory.final_time,
            failure: junction_failure.clone(),
        },
    );
    let markdown = to_markdown(
        problem,
        &report,
        &analysis,
        refinement.as_ref(),
        reference.as_ref(),
    );
    let summary = summary(
        &report,
        &analysis,
        refinement.as_ref(),
        refinement_failure,
        reference.as_ref(),
    );
    Ok(StructureOutcome {
        costates: StructureReport::costates(problem, &analysis),
        switching_functions: StructureReport::switching_functions(problem, &analysis),
        report,
        markdown,
        summary,
        trajectory: solution_used.trajectory.clone(),
        analysis,
        system,
    })
}

fn summary(
    report: &StructureReport,
    analysis: &StructureAnalysis,
    refinement: Option<&RefinementCheck>,
    refinement_failure: Option<String>,
    reference: Option<&ReferenceComparison>,
) -> String {
    let mut s = String::new();
    let mesh = &report.mesh;
    match (mesh.refined, &mesh.failure) {
        (Some(n), _) => {
            let _ = writeln!(
                s,
                "structure (N = {} refined at the junctions to {n} intervals, T = {:.9}):",
                mesh.uniform, mesh.final_time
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
    for (name, arcs) in &report.controls {
        let text: Vec<String> = arcs
            .iter()
            .map(|a| match a.bound {
                Some(b) => format!("{}({b})", a.kind),
                None => a.kind.clone(),
            })
            .collect();
        let times: Vec<String> = report.switching_times[name]
            .iter()
            .map(|t| format!("{t:.6}"))
            .collect();
        let _ = write!(s, "  {name:<6} {}", text.join(" → "));
        if !times.is_empty() {
            let _ = write!(s, "   switches at {}", times.join(", "));
        }
        s.push('\n');
    }
    if report.subsystems.len() > 1 {
        for g in &report.subsystems {
            let time = g
                .final_time
                .map_or_else(|| "not solved".to_string(), |t| format!("{t:.9}"));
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
    if let Some(r) = refinement {
        let largest = r
            .controls
            .iter()
            .flat_map(|c| c.shifts.iter())
            .fold(0.0f64, |m, x| m.max(x.abs()));
        let _ = writeln!(
            s,
            "  refinement N = {} → {}: {} (largest switching-time shift {largest:.2e}, T {:.9} → {:.9})",
            r.intervals.0,
            r.intervals.1,
            r.verdict.describe(),
            r.final_times.0,
            r.final_times.1
        );
    }
    if let Some(why) = refinement_failure {
        let _ = writeln!(s, "  refinement on 2N did not converge: {why}");
    }
    if let Some(r) = reference.filter(|r| r.values.iter().all(|v| v.tolerance == 0.0)) {
        let list: Vec<String> = r
            .values
            .iter()
            .map(|v| format!("{} {:+.2e}", v.quantity, v.difference))
            .collect();
        if !list.is_empty() {
            let _ = writeln!(s, "  reference (no tolerance given): {}", list.join(", "));
        }
    } else if let Some(r) = reference {
        let outside: Vec<String> = r
            .values
            .iter()
            .filter(|v| !v.within)
            .map(|v| format!("{} ({:+.2e})", v.quantity, v.difference))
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
                t.flagged.len(),
                t.columns.iter().map(|c| c.entries).sum::<usize>()
            );
        }
    }
    s
}
