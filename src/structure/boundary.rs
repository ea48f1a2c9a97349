//! Boundary arcs and touch points of the state constraints, read from the direct solution
//! (docs/numerics.md §18, "In the structure").
//!
//! A constraint `g ≤ 0` is active on mesh interval k when `g` at one of its two nodes is within
//! `bound_tolerance` of its range along the motion from 0 — one node, because the trapezoid's
//! nodes alternate along a boundary arc between `g = 0` and slightly below. A run of active
//! intervals lasting at least `singular_min_intervals` of the mesh's largest interval is a
//! boundary arc; a shorter one a touch point at the run's middle. On a boundary arc the
//! controls that appear in the constraint's derivative `g⁽q⁾` follow the boundary law: the
//! arcs of each such control there become one arc of kind `boundary`, the intervals at the
//! run's ends where it sits at a bound excepted (there its bang arc meets the boundary arc),
//! unless it sits at a bound over most of the run (with several controls in `g⁽q⁾`, another
//! one follows the law).

use crate::direct::Trajectory;
use crate::model::Model;
use crate::pmp::{BoundaryLaw, ConstraintOrder, ConstraintSource, StateConstraintAnalysis};
use crate::problem::Problem;
use crate::structure::arcs::{Arc, ArcKind, ArcSettings};
use crate::structure::ControlStructure;
use serde::{Deserialize, Serialize};

/// An isolated contact of a state constraint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TouchPoint {
    /// The constraint as written.
    pub constraint: String,
    /// The time of the contact (the middle of the active run).
    pub time: f64,
}

/// A constraint as the user wrote it: `g <= 0`, a bound as `x <= max` or `x >= min`.
pub fn constraint_name(problem: &Problem, source: &ConstraintSource) -> String {
    match *source {
        ConstraintSource::Path(j) => format!("{} <= 0", problem.path_constraints[j].text),
        ConstraintSource::StateBound { state, upper } => {
            let b = problem.state_bounds[state];
            let (op, limit) = match upper {
                true => ("<=", b.max),
                false => (">=", b.min),
            };
            let limit = crate::expr::format_number(limit.unwrap_or(f64::NAN));
            format!("{} {op} {limit}", problem.states[state].name)
        }
    }
}

/// `g` of a constraint at the state `x`.
fn value(problem: &Problem, model: &Model, source: &ConstraintSource, x: &[f64]) -> f64 {
    match *source {
        ConstraintSource::Path(j) => model.path.evaluate(x).0[j],
        ConstraintSource::StateBound { state, upper } => {
            let b = problem.state_bounds[state];
            match upper {
                true => x[state] - b.max.unwrap_or(f64::INFINITY),
                false => b.min.unwrap_or(f64::NEG_INFINITY) - x[state],
            }
        }
    }
}

/// The controls a boundary arc of the constraint fixes (those in `g⁽q⁾`).
fn boundary_controls(analysis: &StateConstraintAnalysis) -> Vec<usize> {
    match &analysis.order {
        ConstraintOrder::Order(arc) => match &arc.law {
            BoundaryLaw::Feedback { control, .. } => vec![*control],
            _ => arc.controls.clone(),
        },
        _ => Vec::new(),
    }
}

/// The runs `(first, last)` of intervals on which the constraint is active.
fn active_runs(g: &[f64], tolerance: f64) -> Vec<(usize, usize)> {
    let range = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let near = |v: f64| v >= -tolerance * range.max(f64::MIN_POSITIVE);
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for k in 0..g.len().saturating_sub(1) {
        if !(near(g[k]) || near(g[k + 1])) {
            continue;
        }
        match runs.last_mut() {
            Some(run) if run.1 + 1 == k => run.1 = k,
            _ => runs.push((k, k)),
        }
    }
    runs
}

/// Marks the boundary arcs of every state constraint on the controls' arcs and returns the
/// touch points (module documentation).
pub(super) fn mark(
    (problem, model, constraints): (&Problem, &Model, &[StateConstraintAnalysis]),
    traj: &Trajectory,
    controls: &mut [ControlStructure],
    settings: &ArcSettings,
) -> Vec<TouchPoint> {
    let times: Vec<f64> = traj.s.iter().map(|s| s * traj.final_time).collect();
    // The shortest boundary arc, in units of the mesh's largest interval (as for singular
    // arcs): a refined mesh resolves a contact with many small intervals.
    let largest = times.windows(2).fold(0.0f64, |m, w| m.max(w[1] - w[0]));
    let shortest = settings.singular_min_intervals as f64 * largest;
    let mut touches = Vec::new();
    for analysis in constraints {
        let g: Vec<f64> = (traj.states.iter())
            .map(|x| value(problem, model, &analysis.source, x))
            .collect();
        let name = constraint_name(problem, &analysis.source);
        for (first, last) in active_runs(&g, settings.bound_tolerance) {
            if times[last + 1] - times[first] < shortest {
                let time = 0.5 * (times[first] + times[last + 1]);
                touches.push(TouchPoint {
                    constraint: name.clone(),
                    time,
                });
                continue;
            }
            for &j in &boundary_controls(analysis) {
                let c = &problem.controls[j];
                let at_bound = |k: usize| {
                    let u = 0.5 * (traj.controls[k][j] + traj.controls[k + 1][j]);
                    let tol = settings.bound_tolerance * (c.max - c.min);
                    u <= c.min + tol || u >= c.max - tol
                };
                let (mut a, mut b) = (first, last);
                while a < b && at_bound(a) {
                    a += 1;
                }
                while b > a && at_bound(b) {
                    b -= 1;
                }
                // A control that stays at a bound over most of the arc does not follow the
                // law (another control in g⁽q⁾ does): it keeps its bang arc.
                let inside = (a..=b).filter(|&k| !at_bound(k)).count();
                if times[b + 1] - times[a] < shortest || 2 * inside < b + 1 - a {
                    continue;
                }
                let arc = Arc {
                    kind: ArcKind::Boundary,
                    bound: None,
                    start: times[a],
                    end: times[b + 1],
                    intervals: (a, b),
                    constraint: Some(name.clone()),
                };
                insert(&mut controls[j], arc, &times);
            }
        }
    }
    touches
}

/// Puts `arc` into the control's arcs: those it covers in time go, those it overlaps are cut
/// at its ends (its ends, where `g` reaches 0, are better junction estimates than a
/// neighbour's, which was read as a switch of the control); the junction times follow.
fn insert(control: &mut ControlStructure, arc: Arc, times: &[f64]) {
    // The intervals whose midpoints lie in [start, end].
    let span = |start: f64, end: f64| {
        let inside: Vec<usize> = (0..times.len() - 1)
            .filter(|&k| (start..=end).contains(&(0.5 * (times[k] + times[k + 1]))))
            .collect();
        inside.first().zip(inside.last()).map(|(a, b)| (*a, *b))
    };
    let mut out = Vec::new();
    for a in control.arcs.drain(..) {
        if a.end <= arc.start || a.start >= arc.end {
            out.push(a);
            continue;
        }
        let pieces = [(a.start, arc.start), (arc.end, a.end)];
        for (start, end) in pieces.into_iter().filter(|(s, e)| e > s) {
            if let Some(intervals) = span(start, end) {
                out.push(Arc {
                    start,
                    end,
                    intervals,
                    ..a.clone()
                });
            }
        }
    }
    out.push(arc);
    out.sort_by(|x, y| x.start.total_cmp(&y.start));
    control.switching_times = out.windows(2).map(|w| w[0].end).collect();
    control.arcs = out;
}

#[cfg(test)]
mod tests {
    use super::active_runs;

    #[test]
    fn a_run_survives_the_alternation_of_the_nodes_and_a_contact_is_short() {
        // Nodes 3..=7 alternate between 0 and just below; node 11 touches.
        let g = [
            -1.0, -0.6, -0.2, 0.0, -1e-5, 0.0, -1e-5, 0.0, -0.3, -0.8, -0.1, 0.0, -0.2, -0.9,
        ];
        assert_eq!(active_runs(&g, 1e-3), vec![(2, 7), (10, 11)]);
    }
}
