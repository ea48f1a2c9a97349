//! Why a direct solve with state constraints could not close its defects: the state
//! constraints, or something else (docs/numerics.md §18, "Infeasible limits").
//!
//! A search for a feasible start can succeed on a coarse mesh and mislead: with a step h the
//! trapezoid may stop a motion within `h·v/2` of where the continuum needs `v²/2`, so a limit
//! no admissible motion meets is met discretely on the coarsest mesh. The diagnosis does not
//! rest on one mesh: after the solve failed on its final mesh, the same problem without its
//! state constraints (path constraints and state bounds) is solved on that mesh from the same
//! start. When that relaxed problem reaches the target and the constrained one does not, the
//! failure is the constraints': the relaxed optimum shows which of them it crosses and by how
//! much, and the failed iterate shows which of them it rides at their limit.

use crate::direct::mesh::solve_from_start;
use crate::direct::{DirectOptions, DirectSolution, DirectStatus, Silent};
use crate::model::Model;
use crate::problem::{Problem, StateBound};

/// A state constraint `g(x) ≤ 0` at the two solutions of the diagnosis.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstraintVerdict {
    /// The constraint as the user wrote it (`v - vmax`, or a bound as `q1 <= 2.6`).
    pub constraint: String,
    /// Largest `g` over the nodes of the relaxed optimum (positive: that motion crosses it).
    pub relaxed_violation: f64,
    /// The time of that largest value.
    pub relaxed_at: f64,
    /// Whether the failed iterate of the constrained solve holds it at its limit at some node.
    pub active_at_failure: bool,
}

/// The outcome of the diagnosis.
#[derive(Clone, Debug, PartialEq)]
pub enum ConstraintDiagnosis {
    /// Without the state constraints the target is reached: the failure is theirs.
    Constraints {
        /// The relaxed problem's T on the same mesh.
        relaxed_time: f64,
        /// Every state constraint, those the relaxed optimum crosses first.
        verdicts: Vec<ConstraintVerdict>,
    },
    /// Without them the target is not reached either: the failure is not the constraints'.
    NotTheConstraints {
        /// How the relaxed solve ended.
        relaxed_status: DirectStatus,
    },
}

impl ConstraintDiagnosis {
    /// The constraints the failure is attributed to: those the relaxed optimum crosses (or,
    /// when it crosses none, those the failed iterate rides), in the problem's order.
    pub fn culprits(&self) -> Vec<&ConstraintVerdict> {
        let ConstraintDiagnosis::Constraints { verdicts, .. } = self else {
            return Vec::new();
        };
        let crossed: Vec<_> = verdicts
            .iter()
            .filter(|v| v.relaxed_violation > 0.0)
            .collect();
        match crossed.is_empty() {
            true => verdicts.iter().filter(|v| v.active_at_failure).collect(),
            false => crossed,
        }
    }
}

/// Whether `status` is a failure to close the defects, which the state constraints may cause.
pub(in crate::direct) fn open_defects(status: &DirectStatus) -> bool {
    matches!(
        status,
        DirectStatus::Unreachable { .. }
            | DirectStatus::NotReachedInTime { .. }
            | DirectStatus::IterationLimit { .. }
            | DirectStatus::LineSearchFailed { .. }
    )
}

/// Whether the problem has state constraints (path constraints or a finite state bound).
pub fn has_state_constraints(problem: &Problem) -> bool {
    !problem.path_constraints.is_empty()
        || problem
            .state_bounds
            .iter()
            .any(|b| b.min.is_some() || b.max.is_some())
}

/// The diagnosis of `failed`, the solve of `problem` with `options` (see the module
/// documentation).
pub(in crate::direct) fn diagnose(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    failed: &DirectSolution,
) -> ConstraintDiagnosis {
    let mut relaxed = problem.clone();
    relaxed.path_constraints.clear();
    relaxed.state_bounds = vec![
        StateBound {
            min: None,
            max: None
        };
        problem.states.len()
    ];
    let relaxed_model = Model::new(&relaxed);
    let free = solve_from_start(&relaxed, &relaxed_model, options, &mut Silent);
    if free.status != DirectStatus::Converged {
        return ConstraintDiagnosis::NotTheConstraints {
            relaxed_status: free.status,
        };
    }
    let verdicts = (0..count(problem))
        .map(|c| {
            let at = |s: &DirectSolution| largest(problem, model, c, s);
            let (relaxed_violation, relaxed_at) = at(&free);
            let (at_failure, _) = at(failed);
            ConstraintVerdict {
                constraint: name(problem, c),
                relaxed_violation,
                relaxed_at,
                active_at_failure: at_failure >= -1e-9 * scale(problem, c),
            }
        })
        .collect();
    ConstraintDiagnosis::Constraints {
        relaxed_time: free.trajectory.final_time,
        verdicts,
    }
}

/// The state bounds as constraints `x − max ≤ 0`, `min − x ≤ 0`: (state, sign, limit).
fn bounds(problem: &Problem) -> Vec<(usize, f64, f64)> {
    let mut out = Vec::new();
    for (i, b) in problem.state_bounds.iter().enumerate() {
        if let Some(max) = b.max {
            out.push((i, 1.0, max));
        }
        if let Some(min) = b.min {
            out.push((i, -1.0, min));
        }
    }
    out
}

/// The path constraints, then the bounds.
fn count(problem: &Problem) -> usize {
    problem.path_constraints.len() + bounds(problem).len()
}

fn name(problem: &Problem, c: usize) -> String {
    let paths = problem.path_constraints.len();
    if c < paths {
        return format!("{} <= 0", problem.path_constraints[c].text);
    }
    let (i, sign, limit) = bounds(problem)[c - paths];
    let op = if sign > 0.0 { "<=" } else { ">=" };
    format!("{} {op} {limit}", problem.states[i].name)
}

/// A magnitude of constraint c for its activity test (the limit of a bound, 1 for a path
/// constraint, whose rows are scaled in the transcription).
fn scale(problem: &Problem, c: usize) -> f64 {
    let paths = problem.path_constraints.len();
    match c < paths {
        true => 1.0,
        false => bounds(problem)[c - paths].2.abs().max(1.0),
    }
}

/// The largest value of constraint c over the nodes of `s`, and its time.
fn largest(problem: &Problem, model: &Model, c: usize, s: &DirectSolution) -> (f64, f64) {
    let traj = &s.trajectory;
    let paths = problem.path_constraints.len();
    let bound = c.checked_sub(paths).map(|b| bounds(problem)[b]);
    let mut best = (f64::NEG_INFINITY, 0.0);
    for (k, x) in traj.states.iter().enumerate() {
        let g = match bound {
            None => model.path.evaluate(x).0[c],
            Some((i, sign, limit)) => sign * (x[i] - limit),
        };
        if g > best.0 {
            best = (g, traj.s[k] * traj.final_time);
        }
    }
    best
}
