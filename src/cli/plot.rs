//! `rigid-tmin plot solution.json --out DIR`: the figures of a saved solution, without solving.

use super::{write_atomically, EXIT_FAILED, EXIT_INVALID_INPUT};
use crate::report::direct::SolutionReport;
use crate::report::figures::figures;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// A solution.json written by `transcribe --out` or `transcribe --json`.
    pub solution: PathBuf,
    /// Directory for states.svg, costates.svg, controls.svg, switching.svg, hamiltonian.svg.
    #[arg(long)]
    pub out: PathBuf,
}

pub(super) fn run(args: &PlotArgs) -> ExitCode {
    let text = match std::fs::read_to_string(&args.solution) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {}: cannot read it: {e}", args.solution.display());
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    };
    let report: SolutionReport = match serde_json::from_str(&text) {
        Ok(r) => r,
        Err(e) => {
            eprintln!(
                "error: {}:{}:{}: not a solution written by rigid-tmin transcribe: {e}",
                args.solution.display(),
                e.line(),
                e.column()
            );
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    };
    if report.trajectory.t.is_empty() {
        eprintln!(
            "error: {}: the solution has no trajectory",
            args.solution.display()
        );
        return ExitCode::from(EXIT_INVALID_INPUT);
    }
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        eprintln!("error: cannot create {}: {e}", args.out.display());
        return ExitCode::from(EXIT_INVALID_INPUT);
    }
    if !report.direct.converged {
        eprintln!(
            "warning: {}: the direct solve of this solution did not converge; the figures show its last iterate (marked in their titles)",
            args.solution.display()
        );
    }
    for (name, svg) in figures(&report) {
        if let Err(e) = write_atomically(&args.out, &name, &svg) {
            eprintln!(
                "error: cannot write {name} into {}: {e}",
                args.out.display()
            );
            return ExitCode::from(EXIT_FAILED);
        }
        super::emit(&format!("{}\n", args.out.join(&name).display()));
    }
    ExitCode::SUCCESS
}
