//! `rigid-tmin transcribe`: the pipeline on one problem file, its progress display, summary
//! and files.

use super::output::OutputDir;
use super::progress::Progress;
use super::{emit, load, ControlStart, EXIT_FAILED, EXIT_INVALID_INPUT};
use crate::direct::{advice, Advice, Tried};
use crate::direct::{ControlGuess, DirectStatus};
use crate::pipeline::{Pipeline, PipelineSettings, Solution, StageError, Start};
use crate::portfolio::{
    check_asked_starts, solve_run, PortfolioReason, PortfolioSettings, PortfolioSummary,
};
use crate::problem::{parse_normalization, Problem};
use crate::report::direct::SolutionReport;
use crate::report::indirect::PolishOutputs;
use crate::report::structure_summary::StructureOutputs;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `transcribe`.
#[derive(Debug, Args)]
pub struct TranscribeArgs {
    /// The problem file (TOML).
    file: String,
    /// Intervals N of the final mesh (overrides `[transcription] intervals`; default 100).
    #[arg(long, allow_hyphen_values = true, value_parser = super::whole_number)]
    intervals: Option<usize>,
    /// Write solution.json, trajectory.csv, structure.json, structure.md, indirect.csv,
    /// certificate.md and the figures states.svg, costates.svg, controls.svg, switching.svg,
    /// hamiltonian.svg into this directory (docs/results-format.md).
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
    #[arg(long, allow_hyphen_values = true)]
    final_time: Option<f64>,
    /// Controls of the straight-line guess.
    #[arg(long, value_enum, default_value = "zero")]
    controls: ControlStart,
    /// Weight γ of the control-variation penalty γ Σ(û_{k+1} - û_k)² (scaled controls) that
    /// suppresses ringing on singular arcs; 0 turns it off.
    #[arg(long, allow_hyphen_values = true)]
    variation_weight: Option<f64>,
    /// Settings of every stage from a TOML file, laid over the problem file's `[solver]`
    /// table (tables `[direct]`, `[structure]`, `[shooting]`; every key optional).
    #[arg(long)]
    settings: Option<PathBuf>,
    /// Rescale the costates, e.g. "lambda_q1(3.1155) = -10" (default: λ0 = -1).
    #[arg(long)]
    normalize: Option<String>,
    /// Skip the structure stage (costates, arcs, subsystems, checks).
    #[arg(long)]
    no_structure: bool,
    /// Skip the indirect polish (multiple shooting on the detected structure) and its
    /// certificate.
    #[arg(long)]
    no_polish: bool,
    /// With --out: do not draw the SVG figures.
    #[arg(long)]
    no_figures: bool,
    /// Skip the refinement check of the structure on 2N intervals.
    #[arg(long)]
    no_refine: bool,
    /// Solve from K starts on threads (the start as given, T guess x2 and x0.5, bang-bang
    /// profiles, each bound, the midpoint, seeded random controls) and report every distinct
    /// extremal; the result is the best certified one. Without it, a portfolio of 8 starts is
    /// tried when the start as given gives no certified extremal; --starts 1 never does.
    #[arg(long, allow_hyphen_values = true, value_parser = super::whole_number)]
    starts: Option<usize>,
}

/// Every file `transcribe --out` writes (docs/results-format.md): the run's files and its
/// figures.
fn files() -> Vec<&'static str> {
    let figures = crate::report::figures::FIGURE_FILES;
    super::plot::RUN_FILES.into_iter().chain(figures).collect()
}

/// The start and the settings the arguments ask for; a message and exit 2 when they are not
/// usable.
fn inputs(args: &TranscribeArgs, problem: &Problem) -> Result<(Start, PipelineSettings), ExitCode> {
    let invalid = |message: String| {
        eprintln!("error: {message}");
        ExitCode::from(EXIT_INVALID_INPUT)
    };
    let intervals = args.intervals.or(problem.intervals).unwrap_or(100);
    if !(1..=super::MAX_INTERVALS).contains(&intervals) {
        return Err(invalid(format!(
            "--intervals must be from 1 to {}, found {intervals}",
            super::MAX_INTERVALS
        )));
    }
    if let Some(t) = args.final_time.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(invalid(format!(
            "--final-time must be a positive number, found {t}"
        )));
    }
    let guess = match &args.guess {
        None => None,
        Some(path) => {
            // The place of a reading error goes after the file's name, as in every message.
            let parsed = std::fs::read_to_string(path)
                .map_err(|e| (None, e.to_string()))
                .and_then(|text| {
                    crate::report::read::from_json::<SolutionReport>(&text)
                        .map_err(|mut e| (e.place.take(), e.to_string()))
                })
                .and_then(|report| {
                    report
                        .to_trajectory(problem)
                        .map_err(|e| (None, e.to_string()))
                });
            Some(parsed.map_err(|(place, e)| {
                let at = place.map_or(String::new(), |(l, c)| format!(":{l}:{c}"));
                invalid(format!(
                    "{}{at}: cannot use it as a guess: {e}",
                    path.display()
                ))
            })?)
        }
    };
    let mut settings = super::run_settings(problem, args.settings.as_deref())?;
    if let Some(gamma) = args.variation_weight {
        if !(gamma.is_finite() && gamma >= 0.0) {
            return Err(invalid(format!(
                "--variation-weight must be a non-negative number, found {gamma}"
            )));
        }
        settings.direct.control_variation_weight = gamma;
    }
    if let Err(e) = settings.validate() {
        return Err(invalid(e.to_string()));
    }
    if args.no_structure && args.normalize.is_some() {
        eprintln!(
            "warning: --normalize has no effect with --no-structure (no costates are estimated)"
        );
    }
    if let Some(text) = &args.normalize {
        let n =
            parse_normalization(text, problem).map_err(|e| invalid(format!("--normalize: {e}")))?;
        settings.structure.normalization = Some(n);
    }
    settings.run_structure &= !args.no_structure;
    // Without the structure stage there is no structure to polish.
    settings.run_polish &= !args.no_polish && !args.no_structure;
    settings.refinement_check &= !args.no_refine;
    // The largest mesh of the run (the refinement check solves on 2N), on as many threads as
    // a portfolio runs at once.
    let largest = match settings.run_structure && settings.refinement_check {
        true => 2 * intervals,
        false => intervals,
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let concurrent = cores.min(args.starts.unwrap_or(8));
    if let Err(e) = crate::direct::memory::check_intervals_fit(problem, largest, concurrent) {
        let check = match largest > intervals {
            true => " (the refinement check solves on 2N; --no-refine does not)",
            false => "",
        };
        return Err(invalid(format!("--intervals {intervals}{check}: {e}")));
    }
    let start = Start {
        intervals,
        guess,
        final_time: args.final_time,
        controls: match args.controls {
            ControlStart::Zero => ControlGuess::Zero,
            ControlStart::Midpoint => ControlGuess::Midpoint,
        },
    };
    Ok((start, settings))
}

/// What one run writes and prints.
struct Outputs {
    report: SolutionReport,
    structure: Option<StructureOutputs>,
    polish: Option<PolishOutputs>,
    failure: Option<StageError>,
}

impl Outputs {
    fn new(problem: &Problem, settings: &PipelineSettings, solution: &Solution) -> Outputs {
        let mut report = SolutionReport::new(problem, &solution.direct);
        let mut failure = None;
        let structure = match &solution.structure {
            Some(Ok(stage)) => Some(StructureOutputs::new(problem, stage, &settings.structure)),
            Some(Err(e)) => {
                failure = Some(e.clone());
                None
            }
            None => None,
        };
        let polish = match &solution.polish {
            Some(Ok(stage)) => Some(PolishOutputs::new(
                problem,
                stage,
                settings.shooting.integrator.rtol,
            )),
            Some(Err(e)) => {
                failure = Some(e.clone());
                None
            }
            None => None,
        };
        if let Some(s) = &structure {
            report.structure = Some(s.report.clone());
            report.costates = Some(s.costates.clone());
            report.switching_functions = Some(s.switching_functions.clone());
        }
        if let Some(p) = &polish {
            report.indirect = Some(p.report.clone());
            report.certificate = Some(p.certificate.clone());
            // An unconverged shooting point is not an extremal: it is reported (converged:
            // false, the unmet conditions) but neither tabulated nor drawn as one.
            if p.report.converged {
                report.indirect_trajectory = Some(p.trajectory.clone());
            }
        }
        Outputs {
            report,
            structure,
            polish,
            failure,
        }
    }

    /// Adds the portfolio's extremals and starts to the report and `structure.md`.
    fn add_portfolio(&mut self, summary: &PortfolioSummary, reason: PortfolioReason) {
        let (extremals, report) = crate::report::portfolio::reports(summary, reason);
        if let Some(s) = &mut self.structure {
            s.markdown
                .push_str(&crate::report::portfolio::markdown(&extremals, &report));
        }
        self.report.extremals = Some(extremals);
        self.report.portfolio = Some(report);
    }

    /// Every file of this run for `--out`, by name: those of stages that did not run are
    /// absent (and so removed from the directory by [`OutputDir::commit`]).
    fn files(&self, json: &str, figures: bool) -> Result<Vec<(String, String)>, serde_json::Error> {
        let report = &self.report;
        let mut files = vec![
            ("solution.json".to_string(), json.to_string()),
            ("trajectory.csv".to_string(), report.to_csv()),
        ];
        if let (Some(s), Some(structure)) = (&self.structure, &report.structure) {
            let structure_json = serde_json::to_string_pretty(&serde_json::json!({
                "structure": structure,
                "costates": report.costates,
                "switching_functions": report.switching_functions,
            }))?;
            files.push(("structure.json".into(), structure_json));
            files.push(("structure.md".into(), s.markdown.clone()));
        }
        if let Some(p) = &self.polish {
            if p.report.converged {
                files.push(("indirect.csv".into(), p.csv.clone()));
            }
            files.push(("certificate.md".into(), p.markdown.clone()));
        }
        if figures {
            files.extend(crate::report::figures::figures(report));
        }
        Ok(files)
    }

    /// The exit code, with the message of the first failure: a failed stage, an unconverged
    /// polish, a failed certificate check, an unconverged direct solve.
    fn exit_code(
        &self,
        args: &TranscribeArgs,
        direct: &DirectStatus,
        advice: &[Advice],
    ) -> ExitCode {
        let file = &args.file;
        if let Some(e) = &self.failure {
            eprintln!("error: {file}: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
        if let Some(p) = self.polish.as_ref().filter(|p| !p.report.converged) {
            eprintln!(
                "error: {file}: the indirect polish did not converge ({}); the direct solution stands, the shooting point is not an extremal",
                p.report.reason
            );
            return ExitCode::from(EXIT_FAILED);
        }
        let failures = self
            .polish
            .as_ref()
            .map_or(0, |p| p.certificate.iter().filter(|c| !c.passed).count());
        if failures > 0 {
            eprintln!(
                "error: {file}: {failures} check(s) of the certificate fail (listed above and in certificate.md): the solution is not certified"
            );
            return ExitCode::from(EXIT_FAILED);
        }
        if let Some(s) = self.structure.as_ref().filter(|_| self.polish.is_none()) {
            let failed: Vec<&str> = s
                .report
                .checks
                .iter()
                .filter(|c| c["passed"] == false)
                .map(|c| c["check"].as_str().unwrap_or("a check"))
                .collect();
            if !failed.is_empty() {
                eprintln!(
                    "error: {file}: {} check(s) of the maximum principle on the direct solution fail ({}); without the indirect polish nothing else certifies it",
                    failed.len(),
                    failed.join("; ")
                );
                return ExitCode::from(EXIT_FAILED);
            }
        }
        if let Some(line) = super::advice::infeasible(advice) {
            eprintln!("error: {file}: {line}");
            eprintln!("  the direct solve: {}", direct.describe());
            for a in advice {
                eprintln!("  what may help: {}", super::advice::words(a));
            }
            return ExitCode::from(EXIT_FAILED);
        }
        if *direct != DirectStatus::Converged {
            eprintln!(
                "error: {file}: the direct solve did not converge: {}{}",
                direct.describe(),
                if args.out.is_some() {
                    " (the last iterate was written, marked \"converged\": false)"
                } else {
                    ""
                }
            );
            for a in advice {
                eprintln!("  what may help: {}", super::advice::words(a));
            }
            return ExitCode::from(EXIT_FAILED);
        }
        ExitCode::SUCCESS
    }
}

pub(super) fn run(args: &TranscribeArgs) -> ExitCode {
    let problem = match load(&args.file) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let (start, settings) = match inputs(args, &problem) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let pipeline = match Pipeline::new(&problem, settings.clone()) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    };
    let out = match args.out.as_deref().map(|d| OutputDir::open(d, &files())) {
        None => None,
        Some(Ok(out)) => Some(out),
        Some(Err(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    };
    let (solution, portfolio) = match solve(args, &pipeline, &start) {
        Ok(x) => x,
        Err(code) => return code,
    };
    let mut outputs = Outputs::new(&problem, &settings, &solution);
    if let Some((summary, reason)) = &portfolio {
        outputs.add_portfolio(summary, *reason);
    }
    let json = match serde_json::to_string_pretty(&outputs.report) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: cannot serialise the solution: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    };
    if let Some(out) = &out {
        let written = outputs
            .files(&json, !args.no_figures)
            .map_err(|e| format!("cannot serialise the structure: {e}"))
            .and_then(|files| out.commit(&files).map_err(|e| e.to_string()));
        if let Err(e) = written {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    }
    if args.json {
        emit(&format!("{json}\n"));
    } else if !args.quiet {
        emit(&outputs.report.summary());
        if let Some(s) = &outputs.structure {
            emit(&s.summary);
        }
        if let Some(p) = &outputs.polish {
            emit(&p.summary);
        }
        if let (Some(e), Some(p)) = (&outputs.report.extremals, &outputs.report.portfolio) {
            emit(&crate::report::portfolio::summary_lines(e, p));
        }
    }
    let tried = Tried {
        controls: start.controls,
        guess: start.guess.is_some(),
        portfolio: portfolio.is_some(),
    };
    let advice = advice(&solution.direct, &problem, &settings.direct, tried);
    outputs.exit_code(args, &solution.direct.status, &advice)
}

/// The run's solution: from the start as given, or from a portfolio of starts (asked for with
/// `--starts K`, or by the default policy of [`crate::portfolio::solve_run`]).
fn solve(
    args: &TranscribeArgs,
    pipeline: &Pipeline,
    start: &Start,
) -> Result<(Solution, Option<(PortfolioSummary, PortfolioReason)>), ExitCode> {
    let mut portfolio = PortfolioSettings::default();
    if let Some(k) = args.starts {
        portfolio.starts = k;
        let stages = pipeline.settings();
        let fits = portfolio.validate();
        if let Err(e) = fits.and_then(|_| check_asked_starts(args.starts, stages)) {
            eprintln!(
                "error: --starts must be {}, found {}",
                e.requirement, e.value
            );
            return Err(ExitCode::from(EXIT_INVALID_INPUT));
        }
    }
    let talk = !args.json && !args.quiet;
    if talk && args.starts.is_some_and(|k| k > 1) {
        eprintln!(
            "solving from {} starts on threads (no progress per start)",
            portfolio.starts
        );
    }
    let mut announce = |line: &str| {
        if talk {
            eprintln!("{line}");
        }
    };
    let result = if talk {
        let mut progress = Progress::new();
        let r = solve_run(
            pipeline,
            start,
            &portfolio,
            args.starts,
            &mut progress,
            &mut announce,
        );
        progress.finish();
        r
    } else {
        solve_run(
            pipeline,
            start,
            &portfolio,
            args.starts,
            &mut (),
            &mut announce,
        )
    };
    result.map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(EXIT_INVALID_INPUT)
    })
}
