//! `rigid-tmin bench`: the direct method on a list of meshes against the indirect polish,
//! and with `--all` the one-row-per-problem dashboard of a directory of problem files.

use super::{emit, load, write_atomically, EXIT_FAILED, EXIT_INVALID_INPUT};
use crate::benchmark::{
    convergence_order, median, memory_peak_mib, reset_memory_peak, switching_error, time_exponent,
    MeshRun,
};
use crate::pipeline::{Pipeline, PipelineSettings, Solution, Start};
use crate::problem::Problem;
use crate::report::bench::{
    dashboard_markdown, BenchReport, CrossCheck, DashboardRow, Headline, Orders, PolishSummary,
};
use crate::scp::{solve_direct, DirectSolution, Silent};
use crate::shooting::IndirectSolution;
use indexmap::IndexMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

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
        default_value = "25,50,100,200,400,800,1600"
    )]
    pub intervals: Vec<usize>,
    /// Repeats of every timed run; medians are reported.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// N of the direct solve the pipeline (direct + structure + polish) starts from.
    #[arg(long, default_value_t = 100)]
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

/// The pipeline as the bench runs it: the structure read on the direct solution's own mesh
/// (no junction re-solve, no 2N check) and the polish without the check of a published
/// structure, which is not part of finding the extremal.
fn bench_settings() -> PipelineSettings {
    let mut settings = PipelineSettings::default();
    settings.structure.junction_refinement = 1;
    settings.refinement_check = false;
    settings.shooting.check_reference = false;
    settings
}

/// One timed run of the pipeline from the straight line to N intervals.
struct Run {
    solution: Solution,
    wall_time: f64,
}

impl Run {
    fn new(pipeline: &Pipeline, n: usize) -> Run {
        let started = Instant::now();
        let solution = pipeline.solve(&Start::intervals(n), &mut ());
        Run {
            solution,
            wall_time: started.elapsed().as_secs_f64(),
        }
    }

    /// The polished extremal, or why there is none.
    fn polished(&self) -> Result<&IndirectSolution, String> {
        polished(&self.solution)
    }
}

/// The polished extremal of a pipeline run, or why there is none.
fn polished(solution: &Solution) -> Result<&IndirectSolution, String> {
    match (&solution.structure, &solution.polish) {
        (_, Some(Ok(p))) => Ok(&p.indirect),
        (_, Some(Err(e))) | (Some(Err(e)), _) => Err(e.to_string()),
        _ => Err(format!(
            "the direct solve at N = {} did not converge: {}",
            solution.direct.intervals,
            solution.direct.status.describe()
        )),
    }
}

/// The arcs of the polished solution in words, controls separated by `;`.
fn structure_text(problem: &Problem, indirect: &IndirectSolution) -> String {
    let mut parts = Vec::new();
    for (k, c) in problem.controls.iter().enumerate() {
        let text = match indirect.shot.controls.iter().position(|&j| j == k) {
            Some(local) => indirect
                .sequence
                .control_arcs(local)
                .iter()
                .map(|(mode, _, _)| mode.describe())
                .collect::<Vec<_>>()
                .join(" → "),
            None => "free".into(),
        };
        parts.push(format!("{} {text}", c.name));
    }
    parts.join("; ")
}

/// Switching times per problem control (empty for controls not shot).
fn polished_switches(problem: &Problem, indirect: &IndirectSolution) -> Vec<Vec<f64>> {
    (0..problem.controls.len())
        .map(|k| {
            indirect
                .shot
                .controls
                .iter()
                .position(|&j| j == k)
                .map_or(Vec::new(), |local| indirect.switching_times(local))
        })
        .collect()
}

pub(super) fn run(args: &BenchArgs) -> ExitCode {
    let in_range = |n: usize| (1..=super::MAX_INTERVALS).contains(&n);
    if args.repeat == 0
        || args.intervals.is_empty()
        || !args.intervals.iter().all(|&n| in_range(n))
        || !in_range(args.polish_intervals)
    {
        eprintln!(
            "error: --repeat must be at least 1, and every --intervals value and --polish-intervals from 1 to {}",
            super::MAX_INTERVALS
        );
        return ExitCode::from(EXIT_INVALID_INPUT);
    }
    if let Some(dir) = &args.out {
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!("error: cannot create {}: {e}", dir.display());
            return ExitCode::from(EXIT_INVALID_INPUT);
        }
    }
    if args.all {
        return run_all(args);
    }
    let problem = match load(&args.path) {
        Ok(p) => p,
        Err(code) => return code,
    };
    let pipeline = match Pipeline::new(&problem, bench_settings()) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    };
    let model = pipeline.model();
    let mut report = BenchReport {
        problem: problem.name.clone(),
        repeat: args.repeat,
        meshes: Vec::new(),
        polish: None,
        cross_check: None,
        orders: Orders {
            final_time: None,
            switching_times: None,
            wall_time: None,
        },
        headline: None,
        polish_failure: None,
        cpus: std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    // The pipeline first: its T* is the reference of every direct error.
    let mut runs: Vec<Run> = Vec::new();
    for _ in 0..args.repeat {
        eprintln!("bench: pipeline from N = {}", args.polish_intervals);
        runs.push(Run::new(&pipeline, args.polish_intervals));
    }
    let pipeline_time = median(&runs.iter().map(|r| r.wall_time).collect::<Vec<_>>());
    let last = runs.pop().expect("repeat ≥ 1");
    let (system, subsystems) = match &last.solution.structure {
        Some(Ok(stage)) => (Some(&stage.system), stage.subsystems.clone()),
        _ => (None, Vec::new()),
    };
    let reference = match last.polished() {
        Ok(indirect) => {
            let polish_times: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.polished().ok().map(|p| p.wall_time))
                .chain([indirect.wall_time])
                .collect();
            let mut switching_times = IndexMap::new();
            for (k, t) in polished_switches(&problem, indirect)
                .into_iter()
                .enumerate()
            {
                switching_times.insert(problem.controls[k].name.clone(), t);
            }
            report.polish = Some(PolishSummary {
                intervals: args.polish_intervals,
                converged: indirect.converged,
                certified: indirect.certified(),
                final_time: indirect.final_time,
                switching_times,
                residual: indirect.residual,
                newton_iterations: indirect.newton_iterations,
                polish_time_s: median(&polish_times),
                pipeline_time_s: pipeline_time,
                structure: structure_text(&problem, indirect),
                repairs: indirect.repairs.clone(),
            });
            indirect
                .converged
                .then(|| (indirect.final_time, polished_switches(&problem, indirect)))
        }
        Err(e) => {
            report.polish_failure = Some(e);
            None
        }
    };
    let mut finest: Option<DirectSolution> = None;
    for &n in &args.intervals {
        eprintln!("bench: direct N = {n}");
        let mut times = Vec::new();
        let mut memory = None;
        let mut solution = None;
        for r in 0..args.repeat {
            let tracked = r == 0 && reset_memory_peak();
            let options = pipeline.direct_options(&Start::intervals(n));
            let s = solve_direct(&problem, model, &options, &mut Silent);
            if tracked {
                memory = memory_peak_mib();
            }
            times.push(s.wall_time);
            solution = Some(s);
        }
        let solution = solution.expect("repeat ≥ 1");
        let mut run = MeshRun::new(&solution, times, memory);
        if let (Some((t_star, switches)), Some(system)) = (&reference, system) {
            run.error = Some(solution.trajectory.final_time - t_star);
            if run.converged {
                let analysis = crate::structure::StructureAnalysis::new(
                    &problem,
                    model,
                    system,
                    &solution,
                    subsystems.clone(),
                    &pipeline.settings().structure,
                );
                if let Ok(a) = analysis {
                    let direct: Vec<Vec<f64>> = a
                        .controls
                        .iter()
                        .map(|c| c.switching_times.clone())
                        .collect();
                    run.switching_error = switching_error(&direct, switches);
                    run.structure = Some(describe_structure(&a.controls));
                }
            }
        }
        report.meshes.push(run);
        if solution.status == crate::scp::DirectStatus::Converged
            && finest
                .as_ref()
                .is_none_or(|f| solution.intervals > f.intervals)
        {
            finest = Some(solution);
        }
    }
    // Fits and the headline use converged meshes only.
    let converged = || report.meshes.iter().filter(|m| m.converged);
    let errors: Vec<(usize, f64)> = converged()
        .filter_map(|m| m.error.map(|e| (m.intervals, e.abs())))
        .collect();
    let switch_errors: Vec<(usize, f64)> = converged()
        .filter_map(|m| m.switching_error.map(|e| (m.intervals, e)))
        .collect();
    let times: Vec<(usize, f64)> = converged().map(|m| (m.intervals, m.wall_time_s)).collect();
    report.orders = Orders {
        final_time: convergence_order(&errors),
        switching_times: convergence_order(&switch_errors),
        wall_time: time_exponent(&times),
    };
    if let (Some((t_star, switches)), Some(fine)) = (&reference, &finest) {
        eprintln!("bench: polish from N = {}", fine.intervals);
        let cross_run =
            pipeline.after_direct(&Start::intervals(fine.intervals), fine.clone(), &mut ());
        let cross = polished(&cross_run).and_then(|p| {
            if p.converged {
                Ok(p)
            } else {
                Err(format!("the shooting did not converge: {}", p.reason))
            }
        });
        if let Err(e) = &cross {
            report.polish_failure = Some(format!(
                "the cross-check polish from N = {} failed: {e}",
                fine.intervals
            ));
        }
        if let Ok(p) = cross {
            let other = polished_switches(&problem, p);
            let switching_difference = other
                .iter()
                .zip(switches)
                .flat_map(|(a, b)| {
                    if a.len() == b.len() {
                        a.iter()
                            .zip(b)
                            .map(|(x, y)| (x - y).abs())
                            .collect::<Vec<_>>()
                    } else {
                        vec![f64::INFINITY]
                    }
                })
                .fold(0.0f64, f64::max);
            report.cross_check = Some(CrossCheck {
                intervals: fine.intervals,
                final_time: p.final_time,
                difference: (p.final_time - t_star).abs(),
                switching_difference,
            });
        }
        let tolerance = 1e-6;
        // The smallest converged N within the tolerance (the list need not be sorted).
        let first = report
            .meshes
            .iter()
            .filter(|m| m.converged && m.error.is_some_and(|e| e.abs() <= tolerance))
            .min_by_key(|m| m.intervals);
        report.headline = Some(Headline {
            tolerance,
            smallest_intervals: first.map(|m| m.intervals),
            direct_time_s: first.map(|m| m.wall_time_s),
            pipeline_time_s: pipeline_time,
            pipeline_accuracy: report
                .cross_check
                .as_ref()
                .map_or(f64::NAN, |c| c.difference),
        });
    }
    let markdown = report.to_markdown();
    let json = match serde_json::to_string_pretty(&report) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: cannot serialise the benchmark: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    };
    if let Some(dir) = &args.out {
        let written = write_atomically(dir, "bench.json", &json)
            .and_then(|_| write_atomically(dir, "bench.md", &markdown))
            .and_then(|_| write_atomically(dir, "bench.svg", &report.to_svg()));
        if let Err(e) = written {
            eprintln!("error: cannot write into {}: {e}", dir.display());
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

/// `[reference]` values of a problem against its polished extremal: (met, total, failures).
fn check_reference(problem: &Problem, indirect: &IndirectSolution) -> (usize, usize, Vec<String>) {
    let Some(r) = &problem.reference else {
        return (0, 0, Vec::new());
    };
    let mut met = 0;
    let mut failures = Vec::new();
    let mut total = 0;
    let mut check = |what: String, reference: f64, ours: f64| {
        total += 1;
        let tolerance = r.tolerance.unwrap_or(1e-8 * (1.0 + reference.abs()));
        if (ours - reference).abs() <= tolerance {
            met += 1;
        } else {
            failures.push(format!(
                "{what}: reference {reference}, polished {ours:.12} (difference {:+.2e}, tolerance {tolerance:.1e})",
                ours - reference
            ));
        }
    };
    if let Some(t) = r.final_time {
        check("T".into(), t, indirect.final_time);
    }
    let switches = polished_switches(problem, indirect);
    for (name, times) in &r.switching_times {
        let k = problem.controls.iter().position(|c| &c.name == name);
        let ours = k.map(|k| switches[k].clone()).unwrap_or_default();
        for &t in times {
            let nearest = ours
                .iter()
                .copied()
                .min_by(|a, b| (a - t).abs().total_cmp(&(b - t).abs()))
                .unwrap_or(f64::NAN);
            check(format!("switch of {name} near {t}"), t, nearest);
        }
    }
    (met, total, failures)
}

fn run_all(args: &BenchArgs) -> ExitCode {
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
    let mut failed = false;
    for file in &files {
        let path = file.display().to_string();
        let problem = match Problem::load(&path) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(EXIT_INVALID_INPUT);
            }
        };
        let n = if given {
            args.intervals[0]
        } else {
            problem.intervals.unwrap_or(100)
        };
        eprintln!("bench: {path} at N = {n}");
        let pipeline = match Pipeline::new(&problem, bench_settings()) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(EXIT_FAILED);
            }
        };
        let run = Run::new(&pipeline, n);
        let direct = &run.solution.direct;
        let mut row = DashboardRow {
            file: path.clone(),
            problem: problem.name.clone(),
            states: problem.states.len(),
            controls: problem.controls.len(),
            intervals: n,
            direct_final_time: Some(direct.trajectory.final_time),
            direct_converged: direct.status == crate::scp::DirectStatus::Converged,
            polished_final_time: None,
            difference: None,
            structure: String::new(),
            certified: false,
            reference: (0, 0),
            reference_failures: Vec::new(),
            direct_time_s: direct.wall_time,
            pipeline_time_s: run.wall_time,
            failure: None,
        };
        match run.polished() {
            Ok(p) if p.converged => {
                let t = p.final_time;
                row.polished_final_time = Some(t);
                row.difference = Some((direct.trajectory.final_time - t).abs());
                row.structure = structure_text(&problem, p);
                row.certified = p.certified();
                let (met, total, failures) = check_reference(&problem, p);
                row.reference = (met, total);
                row.reference_failures = failures;
            }
            Ok(p) => row.failure = Some(format!("the polish did not converge: {}", p.reason)),
            Err(e) => row.failure = Some(e),
        }
        failed |= row.failure.is_some() || !row.certified || !row.reference_failures.is_empty();
        rows.push(row);
    }
    let markdown = dashboard_markdown(&rows);
    let json = serde_json::to_string_pretty(&rows).unwrap_or_else(|e| format!("\"{e}\""));
    if let Some(dir) = &args.out {
        let written = write_atomically(dir, "dashboard.json", &json)
            .and_then(|_| write_atomically(dir, "dashboard.md", &markdown));
        if let Err(e) = written {
            eprintln!("error: cannot write into {}: {e}", dir.display());
            return ExitCode::from(EXIT_FAILED);
        }
    }
    emit(&if args.json {
        format!("{json}\n")
    } else {
        markdown
    });
    if failed {
        eprintln!("error: some problems are not certified or miss their [reference] (see above)");
        return ExitCode::from(EXIT_FAILED);
    }
    ExitCode::SUCCESS
}

/// The arcs of a direct structure with their switching times, controls separated by `;`.
fn describe_structure(controls: &[crate::structure::ControlStructure]) -> String {
    controls
        .iter()
        .map(|c| {
            let arcs: Vec<String> = c
                .arcs
                .iter()
                .map(|arc| match arc.bound {
                    Some(b) => format!("{}({})", arc.kind.name(), crate::expr::format_number(b)),
                    None => arc.kind.name().to_string(),
                })
                .collect();
            let times: Vec<String> = c
                .switching_times
                .iter()
                .map(|t| format!("{t:.5}"))
                .collect();
            format!("{} {} [{}]", c.name, arcs.join(" → "), times.join(", "))
        })
        .collect::<Vec<_>>()
        .join("; ")
}
