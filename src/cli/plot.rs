//! `rigid-tmin plot solution.json --out DIR`: the figures of a saved solution, without solving.
//!
//! The solution is checked before anything is drawn ([`read_solution`]): a file whose parts
//! do not agree is exit 2, naming the field. The figures are written as one run
//! ([`OutputDir::commit`]): those the solution does not have are removed, so `DIR` holds the
//! figures of this solution alone. `DIR` must not hold another run's files, which figures of
//! this solution would be mistaken for: it is the solution's own `transcribe --out` directory
//! or a directory of figures (and files of no run).

use super::output::{OutputDir, OutputError};
use super::{EXIT_FAILED, EXIT_INVALID_INPUT};
use crate::report::figures::{figures, FIGURE_FILES};
use crate::report::read::{read_solution, SolutionUse};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// A solution.json written by `transcribe --out` or `transcribe --json`.
    pub solution: PathBuf,
    /// Directory for states.svg, costates.svg, controls.svg, switching.svg, hamiltonian.svg:
    /// the solution's own directory, or one that holds no other run's files.
    #[arg(long)]
    pub out: PathBuf,
}

/// The files `transcribe --out` writes besides the figures: a directory holding one of them
/// holds a run.
pub(super) const RUN_FILES: [&str; 6] = [
    "solution.json",
    "trajectory.csv",
    "structure.json",
    "structure.md",
    "indirect.csv",
    "certificate.md",
];

pub(super) fn run(args: &PlotArgs) -> ExitCode {
    let invalid = |e: &dyn std::fmt::Display| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_INVALID_INPUT)
    };
    let report = match read_solution(&args.solution, SolutionUse::Figures) {
        Ok(r) => r,
        Err(e) => return invalid(&e),
    };
    let out = match OutputDir::open(&args.out, &FIGURE_FILES) {
        Ok(out) => out,
        Err(e) => return invalid(&e),
    };
    if let Err(e) = refuse_another_run(&args.out, &args.solution) {
        return invalid(&e);
    }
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

/// Refuses an `--out` that holds the files of a run other than `solution`'s: figures written
/// there would sit beside another solution's files, one directory mixing two runs. The
/// solution's own directory is its run (its `solution.json` is the file plotted, or a copy
/// of it byte for byte); a directory without run files holds figures at most, all of which
/// the commit replaces.
fn refuse_another_run(dir: &Path, solution: &Path) -> Result<(), OutputError> {
    let saved = dir.join("solution.json");
    let same_file = match (saved.canonicalize(), solution.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    let same_run = same_file
        || matches!(
            (std::fs::read(&saved), std::fs::read(solution)),
            (Ok(a), Ok(b)) if a == b
        );
    if same_run {
        return Ok(());
    }
    match RUN_FILES
        .iter()
        .find(|name| std::fs::symlink_metadata(dir.join(name)).is_ok())
    {
        Some(name) => Err(OutputError::AnotherRun {
            dir: dir.display().to_string(),
            file: name.to_string(),
            solution: solution.display().to_string(),
        }),
        None => Ok(()),
    }
}
