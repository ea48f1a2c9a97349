//! Command-line interface: argument parsing, file I/O, progress and exit codes. The only
//! layer that prints; the numerical layers report through return values and observers.

mod advice;
mod analyze;
mod bench;
pub mod output;
mod plot;
mod progress;
mod shard_choice;
mod sweep;
mod transcribe;

use crate::problem::Problem;
use clap::{Parser, Subcommand, ValueEnum};
use std::process::ExitCode;

/// Exit code for invalid input (a problem file or arguments that cannot be used).
pub const EXIT_INVALID_INPUT: u8 = 2;
/// Exit code for a computation that ran but failed (no convergence, solver failure).
pub const EXIT_FAILED: u8 = 1;

/// A whole-number option's value, with a message in the user's words (not Rust's "invalid
/// digit found in string") when it is not one.
pub fn whole_number(text: &str) -> Result<usize, String> {
    text.trim()
        .parse()
        .map_err(|_| format!("must be a whole number (0 or more), found {text}"))
}

/// The largest mesh the command line accepts (the problem format's limit too).
pub const MAX_INTERVALS: usize = 10_000_000;

/// Minimum-time controls for rigid-body and mechanical systems, found and verified.
#[derive(Debug, Parser)]
#[command(name = "rigid-tmin", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Initial controls of the straight-line guess.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ControlStart {
    /// Zero (clamped into the bounds).
    Zero,
    /// The middle of the bounds.
    Midpoint,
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
    /// Solve the problem by trapezoidal collocation with free final time (sequential convex
    /// programming on Clarabel, then an interior-point method and an active-set crossover to the
    /// discrete optimum).
    Transcribe(transcribe::TranscribeArgs),
    /// Benchmark the direct method on a list of meshes against the indirect polish
    /// (convergence orders, cost, accuracy per second); with --all, one row per problem file.
    Bench(bench::BenchArgs),
    /// Redraw the figures (states, costates, controls, switching functions, H) of a saved
    /// solution.json without solving again.
    Plot(plot::PlotArgs),
    /// Solve a problem over a grid of values of some of its numbers (parameters, boundary
    /// values, control bounds) with continuation, locate every change of the arc structure,
    /// and write the table and the structure diagram; `sweep merge DIR` assembles shards.
    Sweep(sweep::SweepArgs),
}

/// Runs the command line; returns the process exit code.
pub fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Analyze { file, json } => analyze::run(&file, json),
        Command::Transcribe(args) => transcribe::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Plot(args) => plot::run(&args),
        Command::Sweep(args) => sweep::run(&args),
    }
}

/// Writes `text` to standard output. A reader that has gone away (`| head`) is not an error
/// of the solve: the text is dropped instead of panicking as `print!` would. Any other write
/// error (a full disk) ends the process with exit code 1: the result did not reach its reader.
fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("error: cannot write to standard output: {e}");
            std::process::exit(i32::from(EXIT_FAILED));
        }
    }
}

/// The settings of a run on `problem`: its `[solver]` table with the `--settings` file laid
/// over it; a message naming the file (and place) and the exit code of invalid input when
/// either cannot be used.
fn run_settings(
    problem: &Problem,
    file: Option<&std::path::Path>,
) -> Result<crate::pipeline::PipelineSettings, ExitCode> {
    let text = match file {
        None => None,
        Some(path) => Some((
            path.display().to_string(),
            std::fs::read_to_string(path).map_err(|e| {
                eprintln!("error: {}: {e}", path.display());
                ExitCode::from(EXIT_INVALID_INPUT)
            })?,
        )),
    };
    let file = text.as_ref().map(|(p, t)| (p.as_str(), t.as_str()));
    crate::pipeline::PipelineSettings::for_problem(problem, file).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_INVALID_INPUT)
    })
}

fn load(file: &str) -> Result<Problem, ExitCode> {
    Problem::load(file).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_INVALID_INPUT)
    })
}
