//! `rigid-tmin bench`: the direct method on a list of meshes against the indirect polish,
//! and with `--all` the one-row-per-problem dashboard of a directory of problem files.

use super::output::OutputDir;
use super::{emit, load, EXIT_FAILED, EXIT_INVALID_INPUT};
use crate::benchmark::results::DashboardRow;
use crate::benchmark::{dashboard_row, study, StudyOptions};
use crate::problem::Problem;
use crate::report::bench::dashboard_markdown;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// The problem file (TOML), or with `--all` a directory of problem files.
    pub path: String,
    /// Meshes of the direct method, comma-separated (with `--all`: the first one is used for
    /// every problem; default there: each file's `[transcription] intervals`, else 100).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "25,50,100,200,400,800,1600",
        allow_hyphen_values = true,
        value_parser = super::whole_number
    )]
    pub intervals: Vec<usize>,
    /// Repeats of every timed run; medians are reported.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true, value_parser = super::whole_number)]
    pub repeat: usize,
    /// N of the direct solve the pipeline (direct + structure + polish) starts from.
    #[arg(long, default_value_t = 100, allow_hyphen_values = true, value_parser = super::whole_number)]
    pub polish_intervals: usize,
    /// Every `*.toml` file of the directory `PATH`, one row each.
    #[arg(long)]
    pub all: bool,
    /// Print JSON instead of Markdown.
    #[arg(long)]
    pub json: bool,
    /// Write bench.json, bench.md and bench.svg (with --all: dashboard.json, dashboard.md).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub(super) fn run(args: &BenchArgs) -> ExitCode {
    if let Err(message) = check_arguments(args) {
        eprintln!("error: {message}");
        return ExitCode::from(EXIT_INVALID_INPUT);
    }
    let owned: &[&str] = if args.all {
        &["dashboard.json", "dashboard.md"]
    } else {
        &["bench.json", "bench.md", "bench.svg"]
    };
    let out = match args.out.as_deref().map(|d| OutputDir::open(d, owned)) {
        None => None,
        Some(Ok(out)) => Some(out),
        Some(Err(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    };
    if args.all {
        return run_all(args, out.as_ref());
    }
    let problem = match load(&args.path) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let settings = match super::run_settings(&problem, None) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let options = StudyOptions {
        intervals: args.intervals.clone(),
        repeat: args.repeat,
        polish_intervals: args.polish_intervals,
        settings,
    };
    let report = match study(&problem, &options, &mut |what| eprintln!("bench: {what}")) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    };
    let reference = report.polish.as_ref().filter(|p| p.converged);
    let markdown = report.to_markdown();
    let json = match serde_json::to_string_pretty(&report) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: cannot serialise the benchmark: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    };
    if let Some(out) = &out {
        let files = [
            ("bench.json".to_string(), json.clone()),
            ("bench.md".to_string(), markdown.clone()),
            ("bench.svg".to_string(), report.to_svg()),
        ];
        if let Err(e) = out.commit(&files) {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    }
    emit(&if args.json {
        format!("{json}\n")
    } else {
        markdown
    });
    if reference.is_none() {
        eprintln!(
            "error: {}: no polished extremal to measure the direct errors against{}",
            args.path,
            report
                .polish_failure
                .as_deref()
                .map_or(String::new(), |w| format!(": {w}"))
        );
        return ExitCode::from(EXIT_FAILED);
    }
    ExitCode::SUCCESS
}

/// The numbers of the arguments in their ranges; a message naming the option otherwise.
fn check_arguments(args: &BenchArgs) -> Result<(), String> {
    let max = super::MAX_INTERVALS;
    let in_range = |n: usize| (1..=max).contains(&n);
    if args.repeat == 0 {
        return Err("--repeat must be at least 1, found 0".into());
    }
    if let Some(n) = args.intervals.iter().find(|&&n| !in_range(n)) {
        return Err(format!(
            "--intervals: every value must be from 1 to {max}, found {n}"
        ));
    }
    if !in_range(args.polish_intervals) {
        return Err(format!(
            "--polish-intervals must be from 1 to {max}, found {}",
            args.polish_intervals
        ));
    }
    Ok(())
}

fn run_all(args: &BenchArgs, out: Option<&OutputDir>) -> ExitCode {
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&args.path) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect(),
        Err(e) => {
            eprintln!("error: {}: cannot read the directory: {e}", args.path);
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    };
    files.sort();
    if files.is_empty() {
        eprintln!("error: {}: no *.toml problem files", args.path);
        return ExitCode::from(EXIT_INVALID_INPUT);
    }
    let given = args.intervals != [25, 50, 100, 200, 400, 800, 1600];
    let mut rows = Vec::new();
    let (mut failed, mut unusable) = (false, 0);
    for file in &files {
        let path = file.display().to_string();
        let row = match prepare(&path) {
            Ok((problem, settings)) => {
                let n = if given {
                    args.intervals[0]
                } else {
                    problem.intervals.unwrap_or(100)
                };
                eprintln!("bench: {path} at N = {n}");
                dashboard_row(&path, &problem, n, &settings)
                    .unwrap_or_else(|e| DashboardRow::unusable(&path, e.to_string()))
            }
            Err(message) => DashboardRow::unusable(&path, message),
        };
        if row.problem.is_empty() {
            eprintln!("error: {}", row.failure.as_deref().unwrap_or_default());
            unusable += 1;
        }
        failed |= row.failure.is_some() || !row.certified || !row.reference_failures.is_empty();
        rows.push(row);
    }
    let markdown = dashboard_markdown(&rows);
    let json = serde_json::to_string_pretty(&rows).unwrap_or_else(|e| format!("\"{e}\""));
    if let Some(out) = out {
        let files = [
            ("dashboard.json".to_string(), json.clone()),
            ("dashboard.md".to_string(), markdown.clone()),
        ];
        if let Err(e) = out.commit(&files) {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    }
    emit(&if args.json {
        format!("{json}\n")
    } else {
        markdown
    });
    if unusable > 0 {
        eprintln!(
            "error: {unusable} of {} files could not be used (their rows say why)",
            rows.len()
        );
        return ExitCode::from(EXIT_INVALID_INPUT);
    }
    if failed {
        eprintln!("error: some problems are not certified or miss their [reference] (see above)");
        return ExitCode::from(EXIT_FAILED);
    }
    ExitCode::SUCCESS
}

/// The problem of one dashboard file and its settings, or why they cannot be used.
fn prepare(path: &str) -> Result<(Problem, crate::pipeline::PipelineSettings), String> {
    let problem = Problem::load(path).map_err(|e| e.to_string())?;
    let settings = crate::pipeline::PipelineSettings::for_problem(&problem, None)
        .map_err(|e| e.to_string())?;
    Ok((problem, settings))
}
