//! `rigid-tmin transcribe`: the direct solve, its progress display, summary and files.

use super::progress::Progress;
use super::{emit, load, write_atomically, ControlStart, EXIT_FAILED, EXIT_INVALID_INPUT};
use crate::model::Model;
use crate::report::direct::SolutionReport;
use crate::scp::{solve_direct, ControlGuess, DirectOptions, DirectStatus, ScpSettings, Silent};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `transcribe`.
#[derive(Debug, Args)]
pub struct TranscribeArgs {
    /// The problem file (TOML).
    file: String,
    /// Intervals N of the final mesh (overrides `[transcription] intervals`; default 100).
    #[arg(long)]
    intervals: Option<usize>,
    /// Write solution.json and trajectory.csv into this directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object on standard output (no progress display).
    #[arg(long)]
    json: bool,
    /// No progress display and no summary.
    #[arg(long)]
    quiet: bool,
    /// Start from a previous solution.json instead of the straight line.
    #[arg(long)]
    guess: Option<PathBuf>,
    /// Final time of the straight-line guess (overrides `[guess] final_time`).
    #[arg(long)]
    final_time: Option<f64>,
    /// Controls of the straight-line guess.
    #[arg(long, value_enum, default_value = "zero")]
    controls: ControlStart,
}

pub(super) fn run(args: &TranscribeArgs) -> ExitCode {
    let problem = match load(&args.file) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let intervals = args.intervals.or(problem.intervals).unwrap_or(100);
    if intervals == 0 {
        eprintln!("error: --intervals must be at least 1");
        return ExitCode::from(EXIT_INVALID_INPUT);
    }
    if let Some(t) = args.final_time {
        if !(t.is_finite() && t > 0.0) {
            eprintln!("error: --final-time must be a positive number, found {t}");
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    }
    let guess = match &args.guess {
        None => None,
        Some(path) => {
            let parsed = std::fs::read_to_string(path)
                .map_err(|e| e.to_string())
                .and_then(|text| {
                    serde_json::from_str::<SolutionReport>(&text).map_err(|e| e.to_string())
                })
                .and_then(|report| report.to_trajectory(&problem));
            match parsed {
                Ok(t) => Some(t),
                Err(e) => {
                    eprintln!("error: {}: cannot use it as a guess: {e}", path.display());
                    return ExitCode::from(EXIT_INVALID_INPUT);
                }
            }
        }
    };
    if let Some(dir) = &args.out {
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!(
                "error: cannot create the output directory {}: {e}",
                dir.display()
            );
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    }
    let model = Model::new(&problem);
    let options = DirectOptions {
        intervals,
        settings: ScpSettings::default(),
        guess,
        final_time: args.final_time,
        controls: match args.controls {
            ControlStart::Zero => ControlGuess::Zero,
            ControlStart::Midpoint => ControlGuess::Midpoint,
        },
    };
    let show_progress = !args.json && !args.quiet;
    let solution = if show_progress {
        let mut progress = Progress::new();
        let s = solve_direct(&problem, &model, &options, &mut progress);
        progress.finish();
        s
    } else {
        solve_direct(&problem, &model, &options, &mut Silent)
    };
    let report = SolutionReport::new(&problem, &solution);
    let json = match serde_json::to_string_pretty(&report) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: cannot serialise the solution: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    };
    if let Some(dir) = &args.out {
        let written = write_atomically(dir, "solution.json", &json)
            .and_then(|_| write_atomically(dir, "trajectory.csv", &report.to_csv()));
        if let Err(e) = written {
            eprintln!("error: cannot write into {}: {e}", dir.display());
            return ExitCode::from(EXIT_FAILED);
        }
    }
    if args.json {
        emit(&format!("{json}\n"));
    } else if !args.quiet {
        emit(&report.summary());
    }
    if solution.status != DirectStatus::Converged {
        eprintln!(
            "error: {}: the direct solve did not converge: {}{}",
            args.file,
            solution.status.describe(),
            if args.out.is_some() {
                " (the last iterate was written, marked \"converged\": false)"
            } else {
                ""
            }
        );
        return ExitCode::from(EXIT_FAILED);
    }
    ExitCode::SUCCESS
}
