//! One point of a sweep: the whole pipeline from the straight line, or the indirect
//! continuation from a neighbour's extremal, turned into a [`PointRecord`].

use super::record::{PointRecord, PointStart, Verdict};
use super::SweepSettings;
use crate::direct::{solve_validated, DirectOptions, DirectStatus, Silent};
use crate::model::Model;
use crate::pipeline::arcs::{direct_structure, indirect_structure};
use crate::pipeline::{Pipeline, PipelineSettings, Solution, Start};
use crate::pmp::subsystems::Subsystem;
use crate::pmp::PontryaginSystem;
use crate::problem::Problem;
use crate::shooting::{continue_extremal, Continued, ExtremalStart, IndirectSolution};
use crate::structure::{restrict, Check};
use std::time::Instant;

/// A certified extremal and what its neighbours need: the continuation start and the groups
/// of states whose controls are free (not shot), with the critical time they must stay below.
#[derive(Clone, Debug)]
pub struct Branch {
    /// The continuation start.
    pub start: ExtremalStart,
    /// The independent subsystems that are not shot.
    pub free: Vec<Subsystem>,
    /// The value of the continuation key (the last key) at this extremal.
    pub value: f64,
    /// The extremal before it on the same branch and its key value: with it the next start
    /// is predicted by the secant through both.
    pub previous: Option<(f64, ExtremalStart)>,
}

/// A solved point: its record and, when certified, the branch it continues.
pub struct Solved {
    /// The row.
    pub record: PointRecord,
    /// The branch to continue (certified points only).
    pub branch: Option<Branch>,
}

impl Solved {
    /// A point whose problem is invalid.
    pub fn invalid(index: usize, values: &[f64], reason: String) -> Solved {
        let mut record = empty_record(index, values, PointStart::Direct);
        record.reason = Some(reason);
        Solved {
            record,
            branch: None,
        }
    }
}

fn failed_checks(checks: &[Check]) -> String {
    let failed: Vec<&str> = checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.check.as_str())
        .collect();
    format!("failed: {}", failed.join("; "))
}

/// A record with everything unknown; the callers fill in what they have.
fn empty_record(index: usize, values: &[f64], start: PointStart) -> PointRecord {
    PointRecord {
        index,
        values: values.to_vec(),
        verdict: Verdict::Invalid,
        reason: None,
        start,
        final_time: None,
        direct_final_time: None,
        structure: Vec::new(),
        shooting_residual: None,
        checks: (0, 0),
        shooting_iterations: 0,
        direct_iterations: (0, 0),
        wall_time: 0.0,
    }
}

/// Fills the polish part of a record from an indirect solution; its branch when certified.
/// T is the polished one only when the shooting converged: an unconverged shooting's T is its
/// last iterate, no answer (the direct T, when there is one, stays).
fn polished(record: &mut PointRecord, problem: &Problem, indirect: &IndirectSolution) -> bool {
    if indirect.converged {
        record.final_time = Some(indirect.final_time);
    }
    record.structure = indirect_structure(problem, indirect);
    record.shooting_residual = Some(indirect.residual);
    record.shooting_iterations += indirect.newton_iterations;
    let passed = indirect.certificate.iter().filter(|c| c.passed).count();
    record.checks = (passed, indirect.certificate.len());
    if !indirect.converged {
        record.verdict = Verdict::PolishFailed;
        record.reason = Some(format!(
            "the shooting did not converge ({}; residual {:.2e})",
            indirect.reason, indirect.residual
        ));
        false
    } else if !indirect.certified() {
        record.verdict = Verdict::CertificateFailed;
        record.reason = Some(failed_checks(&indirect.certificate));
        false
    } else {
        record.verdict = Verdict::Certified;
        record.reason = None;
        true
    }
}

/// The whole pipeline at one point.
pub fn solve_direct_point(
    problem: &Problem,
    settings: &PipelineSettings,
    intervals: usize,
    (index, values): (usize, &[f64]),
    start: PointStart,
) -> Solved {
    let started = Instant::now();
    let mut record = empty_record(index, values, start);
    let solution = match Pipeline::new(problem, settings.clone()) {
        Ok(p) => p.solve(&Start::intervals(intervals), &mut ()),
        Err(e) => {
            record.reason = Some(e.to_string());
            return Solved {
                record,
                branch: None,
            };
        }
    };
    let branch = fill_from_solution(&mut record, problem, &solution);
    record.wall_time = started.elapsed().as_secs_f64();
    Solved { record, branch }
}

/// The point solved from a portfolio of `settings.starts` starts (one thread: the sweep's
/// chunks run in parallel already), its best certified extremal the record.
pub fn solve_portfolio_point(
    problem: &Problem,
    pipeline_settings: &PipelineSettings,
    portfolio: &crate::portfolio::PortfolioSettings,
    intervals: usize,
    (index, values): (usize, &[f64]),
) -> Solved {
    let started = Instant::now();
    let mut record = empty_record(index, values, PointStart::Portfolio);
    let settings = crate::portfolio::PortfolioSettings {
        threads: 1,
        ..portfolio.clone()
    };
    let solved = Pipeline::new(problem, pipeline_settings.clone()).and_then(|p| {
        crate::portfolio::solve_portfolio(&p, &Start::intervals(intervals), &settings)
    });
    let branch = match solved {
        Ok(portfolio) => {
            let (solution, _) = portfolio.into_result();
            fill_from_solution(&mut record, problem, &solution)
        }
        Err(e) => {
            record.reason = Some(e.to_string());
            None
        }
    };
    record.wall_time = started.elapsed().as_secs_f64();
    Solved { record, branch }
}

fn fill_from_solution(
    record: &mut PointRecord,
    problem: &Problem,
    solution: &Solution,
) -> Option<Branch> {
    let direct = &solution.direct;
    record.direct_iterations = (direct.scp_iterations, direct.newton_iterations);
    // A direct solve that did not converge has no T: its last iterate is not a trajectory.
    if direct.status == DirectStatus::Converged {
        record.direct_final_time = Some(direct.trajectory.final_time);
        record.final_time = Some(direct.trajectory.final_time);
    }
    if direct.status != DirectStatus::Converged {
        record.verdict = Verdict::DirectFailed;
        record.reason = Some(direct.status.describe());
        return None;
    }
    let stage = match &solution.structure {
        Some(Ok(stage)) => stage,
        Some(Err(e)) => {
            record.verdict = Verdict::StructureFailed;
            record.reason = Some(e.to_string());
            return None;
        }
        None => {
            record.verdict = Verdict::StructureFailed;
            record.reason = Some("the structure stage did not run".into());
            return None;
        }
    };
    record.structure = direct_structure(problem, &stage.analysis);
    let indirect = match &solution.polish {
        Some(Ok(p)) => &p.indirect,
        Some(Err(e)) => {
            record.verdict = Verdict::PolishFailed;
            record.reason = Some(e.to_string());
            return None;
        }
        None => {
            record.verdict = Verdict::StructureFailed;
            record.reason = Some(failed_checks(&stage.analysis.checks));
            return None;
        }
    };
    if !polished(record, problem, indirect) {
        return None;
    }
    let shot = &indirect.shot.states;
    Some(Branch {
        start: indirect.continuation_start(problem),
        value: record.values.last().copied().unwrap_or(0.0),
        previous: None,
        free: stage
            .analysis
            .subsystems
            .iter()
            .filter(|s| !s.states.iter().any(|i| shot.contains(i)))
            .map(|s| Subsystem {
                states: s.states.clone(),
                controls: s.controls.clone(),
            })
            .collect(),
    })
}

/// The indirect continuation at one point from a neighbour's branch: `None` unless it gives
/// a certified extremal of the same structure whose free subsystems stay clearly faster than
/// it (their own minimum times, solved directly on `intervals`, below `T (1 - tie)`).
pub fn solve_continued(
    problem: &Problem,
    sweep: &SweepSettings,
    (index, values): (usize, &[f64]),
    from: &Branch,
) -> Option<Solved> {
    let (settings, intervals) = (&sweep.pipeline, sweep.intervals);
    let started = Instant::now();
    let model = Model::new(problem);
    let system = PontryaginSystem::derive(problem, &model);
    // A continuation from a neighbour converges in a few iterations or not at all (the
    // structure has changed): its iterations are capped.
    let mut shooting = settings.shooting.clone();
    shooting.newton.max_iterations = shooting
        .newton
        .max_iterations
        .min(sweep.continuation_iterations);
    // The secant predictor first (when the branch has two points), then the extremal itself.
    let value = values.last().copied().unwrap_or(0.0);
    let predicted = from.previous.as_ref().and_then(|(v, prev)| {
        let ratio = (value - from.value) / (from.value - v);
        from.start.extrapolated(prev, ratio)
    });
    let indirect = predicted
        .iter()
        .chain(std::iter::once(&from.start))
        .find_map(|start| {
            match continue_extremal(problem, &system, start, &shooting, &mut |_| {}) {
                Ok(Continued::Converged(s)) => Some(s),
                _ => None,
            }
        })?;
    // A phase that collapsed is an arc that died: not the same structure. One that shrank
    // by more than the limit in one step has jumped past the value where it dies onto a
    // spurious short solution of the same phase order (a junction the shooting equations do
    // not pin, certified only because the arc is too short to show its wrong sign).
    let collapse = settings.shooting.collapse * indirect.final_time;
    let before = from.start.sequence.durations();
    let shrank = |(d, b): (&f64, &f64)| *d <= collapse || *d < sweep.phase_shrink_limit * b;
    if indirect
        .sequence
        .durations()
        .iter()
        .zip(&before)
        .any(shrank)
    {
        return None;
    }
    if breaches_state_bound(problem, &indirect) {
        return None;
    }
    let mut record = empty_record(index, values, PointStart::Continuation);
    if !polished(&mut record, problem, &indirect) {
        return None;
    }
    let limit = indirect.final_time * (1.0 - settings.structure.critical_tie);
    for group in &from.free {
        let sub = restrict(problem, &model, group);
        let options = DirectOptions::straight_line(intervals, settings.direct.clone());
        let own = solve_validated(&sub, &Model::new(&sub), &options, &mut Silent);
        record.direct_iterations.0 += own.scp_iterations;
        record.direct_iterations.1 += own.newton_iterations;
        if own.status != DirectStatus::Converged || own.trajectory.final_time >= limit {
            return None;
        }
    }
    record.wall_time = started.elapsed().as_secs_f64();
    Some(Solved {
        record,
        branch: Some(Branch {
            start: indirect.continuation_start(problem),
            free: from.free.clone(),
            value: values.last().copied().unwrap_or(0.0),
            previous: Some((from.value, from.start.clone())),
        }),
    })
}

/// Whether the continued extremal leaves a `[state_bounds]` interval anywhere on its sample
/// grid (beyond rounding), or bounds a state it does not shoot (so that the bound cannot be
/// seen). The shooting equations know nothing of state bounds: continued from a neighbour
/// where a bound was inactive to one where it bites, the free extremal goes straight through
/// it, and its certificate (which checks only the PMP of the free flow) would pass. A breach
/// means a boundary arc or touch point is born: the structure changed, the whole pipeline
/// re-detects it.
fn breaches_state_bound(problem: &Problem, indirect: &IndirectSolution) -> bool {
    const ROUNDING: f64 = 1e-8;
    problem.state_bounds.iter().enumerate().any(|(i, b)| {
        if b.min.is_none() && b.max.is_none() {
            return false;
        }
        let Some(k) = indirect.shot.states.iter().position(|&s| s == i) else {
            return true;
        };
        let out = |x: f64| {
            b.min.is_some_and(|m| x < m - ROUNDING * (1.0 + m.abs()))
                || b.max.is_some_and(|m| x > m + ROUNDING * (1.0 + m.abs()))
                || !x.is_finite()
        };
        indirect
            .samples
            .iter()
            .flat_map(|phase| &phase.values)
            .any(|z| z.get(k).is_none_or(|&x| out(x)))
    })
}
