//! `rigid-tmin plot solution.json --out DIR`: the figures of a saved solution, without solving.

use super::output::OutputDir;
use super::{EXIT_FAILED, EXIT_INVALID_INPUT};
use crate::report::direct::SolutionReport;
use crate::report::figures::{figures, FIGURE_FILES};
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
    let report: SolutionReport = match crate::report::read::from_json(&text) {
        Ok(r) => r,
        Err(e) => {
            let place = e.place.map_or(String::new(), |(l, c)| format!(":{l}:{c}"));
            eprintln!(
                "error: {}{place}: not a solution written by rigid-tmin transcribe: {}",
                args.solution.display(),
                e.message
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
    let out = match OutputDir::open(&args.out, &FIGURE_FILES) {
        Ok(out) => out,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    };
    if !report.direct.converged {
        eprintln!(
            "warning: {}: the direct solve of this solution did not converge; the figures show its last iterate (marked in their titles)",
            args.solution.display()
        );
    }
    let drawn = figures(&report);
    if let Err(e) = out.commit(&drawn) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_FAILED);
    }
    for (name, _) in &drawn {
        super::emit(&format!("{}\n", args.out.join(name).display()));
    }
    ExitCode::SUCCESS
}
