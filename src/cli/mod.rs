//! Command-line interface: argument parsing, file I/O and exit codes. The only layer that
//! prints; the numerical layers report through return values.

use crate::model::Model;
use crate::pmp::PontryaginSystem;
use crate::problem::Problem;
use crate::report::analysis::AnalysisReport;
use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Exit code for invalid input (a problem file or arguments that cannot be used).
pub const EXIT_INVALID_INPUT: u8 = 2;
/// Exit code for a computation that ran but failed (no convergence, solver failure).
pub const EXIT_FAILED: u8 = 1;

/// Minimum-time controls for rigid-body and mechanical systems, found and verified.
#[derive(Debug, Parser)]
#[command(name = "rigid-tmin", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Derive the Pontryagin system of a problem: H, costate equations, switching functions,
    /// singular arcs (order, law, Kelley's L) and independent subsystems.
    Analyze {
        /// The problem file (TOML).
        file: String,
        /// Print one JSON object instead of Markdown.
        #[arg(long)]
        json: bool,
    },
}

/// Runs the command line; returns the process exit code.
pub fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Analyze { file, json } => analyze(&file, json),
    }
}

fn load(file: &str) -> Result<Problem, ExitCode> {
    Problem::load(file).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_INVALID_INPUT)
    })
}

fn analyze(file: &str, json: bool) -> ExitCode {
    let problem = match load(file) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let model = Model::new(&problem);
    let system = PontryaginSystem::derive(&problem, &model);
    let report = AnalysisReport::new(&problem, &system);
    if json {
        match serde_json::to_string_pretty(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                eprintln!("error: cannot serialise the report: {e}");
                return ExitCode::from(EXIT_FAILED);
            }
        }
    } else {
        print!("{}", report.to_markdown());
    }
    ExitCode::SUCCESS
}
