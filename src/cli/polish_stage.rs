//! The polish stage of `rigid-tmin transcribe`: indirect multiple shooting on the detected
//! structure, the structure repair and the certificate.

use super::structure_stage::StructureOutcome;
use crate::problem::Problem;
use crate::report::indirect::{self, IndirectReport};
use crate::shooting::certificate::CertificateCheck;
use crate::shooting::reference::IndirectSource;
use crate::shooting::{polish, DirectGuess, ShootingSettings};
use crate::structure::compare_reference;
use std::fmt::Write;

/// What the stage produces for the outputs.
pub(super) struct PolishOutcome {
    pub report: IndirectReport,
    pub certificate: Vec<CertificateCheck>,
    pub markdown: String,
    pub csv: String,
    pub summary: String,
    pub trajectory: crate::report::figures::IndirectTrajectory,
}

/// Runs the stage after a structure stage.
pub(super) fn run(
    problem: &Problem,
    structure: &StructureOutcome,
    progress: bool,
) -> Result<PolishOutcome, String> {
    let settings = ShootingSettings::default();
    let guess = DirectGuess {
        trajectory: &structure.trajectory,
        costates: &structure.analysis.costates,
    };
    let mut print = |r: &crate::shooting::newton::NewtonRecord| {
        if progress {
            super::emit(&format!(
                "shooting LM {:>2}  T={:.13}  residual={:.2e}  step={:.2e}  μ={:.1e}  {}  {:.1} ms\n",
                r.iteration,
                r.final_time,
                r.residual,
                r.step,
                r.damping,
                if r.accepted { "accepted" } else { "rejected" },
                1e3 * r.wall_time
            ));
        }
    };
    let solution = polish(
        problem,
        &structure.system,
        &structure.analysis,
        &guess,
        &settings,
        &mut print,
    )?;
    let mut report = IndirectReport::new(problem, &solution, settings.integrator.rtol);
    if solution.converged {
        let source = IndirectSource::new(problem, &solution, &structure.analysis.subsystems);
        report.reference = compare_reference(problem, &source);
    }
    let certificate = solution.certificate.clone();
    let markdown = indirect::to_markdown(problem, &report, &certificate);
    let csv = indirect::to_csv(problem, &solution);
    let mut summary = summary(&report, &certificate);
    summary.push_str(&crate::report::reference_check::summary(
        report.reference_structure.as_ref(),
        report.reference.as_ref(),
        report.reference_structure_failure.as_deref(),
    ));
    let trajectory = indirect::trajectory(problem, &solution);
    Ok(PolishOutcome {
        trajectory,
        report,
        certificate,
        markdown,
        csv,
        summary,
    })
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
    let _ = writeln!(s, "  final time T      {:.12}", report.final_time);
    for (name, arcs) in &report.arcs {
        let text: Vec<String> = arcs
            .iter()
            .map(|a| match a.bound {
                Some(b) => format!("{}({})", a.kind, crate::expr::format_number(b)),
                None => a.kind.clone(),
            })
            .collect();
        let times: Vec<String> = report.switching_times[name]
            .iter()
            .map(|t| format!("{t:.12}"))
            .collect();
        let _ = write!(s, "  {name:<6} {}", text.join(" → "));
        if !times.is_empty() {
            let _ = write!(s, "   switches at {}", times.join(", "));
        }
        s.push('\n');
    }
    for r in &report.repairs {
        let _ = writeln!(s, "  repair: {r}");
    }
    if !certificate.is_empty() {
        let failed: Vec<&CertificateCheck> = certificate.iter().filter(|c| !c.passed).collect();
        let _ = writeln!(
            s,
            "  certificate {} of {} checks pass{}",
            certificate.len() - failed.len(),
            certificate.len(),
            if failed.is_empty() { "" } else { "; FAILED:" }
        );
        for c in failed {
            let _ = writeln!(
                s,
                "    {}: {:.3e} (tolerance {:.1e})",
                c.check, c.value, c.tolerance
            );
        }
        let h = certificate.iter().find(|c| c.check.starts_with("max |H|"));
        if let Some(h) = h {
            let _ = writeln!(s, "  max |H| on the grid {:.2e}", h.value);
        }
    }
    s
}
