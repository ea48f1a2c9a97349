//! Independent subsystems (paper §3 case a, §4; docs/numerics.md §8).
//!
//! When the dynamics and the boundary data split into groups that share no state and no
//! control, the minimum time of the whole problem is the largest of the groups' own minimum
//! times: that group is critical, and the controls of every other group are not unique (any
//! admissible control that meets the group's boundary data in the critical time will do).
//! Each group with a fixed final state is solved here on its own, as a problem in general
//! form whose right-hand sides are the group's rows of `f`.

use crate::model::Model;
use crate::pmp::Subsystem;
use crate::problem::{Form, Problem};
use crate::scp::{solve_direct, DirectOptions, DirectStatus, IterationRecord, ScpObserver};

/// The minimum time of one group.
#[derive(Clone, Debug, PartialEq)]
pub struct SubsystemTime {
    /// Indices of its states.
    pub states: Vec<usize>,
    /// Indices of its controls.
    pub controls: Vec<usize>,
    /// Its own minimum time (the direct T at the same N); `None` when it was not solved.
    pub final_time: Option<f64>,
    /// Whether it sets the time of the whole problem.
    pub critical: bool,
    /// How its solve went, in words.
    pub status: String,
    /// SCP iterations and Newton steps of its solve.
    pub iterations: (usize, usize),
    /// Wall time of its solve in seconds.
    pub wall_time: f64,
}

/// The problem restricted to the states and controls of `group`, in general form.
pub fn restrict(problem: &Problem, model: &Model, group: &Subsystem) -> Problem {
    let names: Vec<&str> = group
        .states
        .iter()
        .map(|&i| problem.states[i].name.as_str())
        .collect();
    Problem {
        name: format!("{} {{{}}}", problem.name, names.join(", ")),
        description: String::new(),
        path: problem.path.clone(),
        context: model.context.clone(),
        parameters: problem.parameters.clone(),
        states: group
            .states
            .iter()
            .map(|&i| problem.states[i].clone())
            .collect(),
        controls: group
            .controls
            .iter()
            .map(|&j| problem.controls[j].clone())
            .collect(),
        form: Form::General {
            rhs: group.states.iter().map(|&i| model.rhs[i]).collect(),
        },
        state_bounds: group
            .states
            .iter()
            .map(|&i| problem.state_bounds[i])
            .collect(),
        initial: group.states.iter().map(|&i| problem.initial[i]).collect(),
        final_state: group
            .states
            .iter()
            .map(|&i| problem.final_state[i])
            .collect(),
        guess_final_time: problem.guess_final_time,
        guess_controls: group
            .controls
            .iter()
            .map(|&j| problem.guess_controls.get(j).copied().flatten())
            .collect(),
        intervals: problem.intervals,
        reference: None,
        solver: problem.solver.clone(),
    }
}

/// Forwards the iterations of one subsystem's solve with its index.
struct Forward<'a> {
    index: usize,
    observer: &'a mut dyn FnMut(usize, &IterationRecord),
}

impl ScpObserver for Forward<'_> {
    fn iteration(&mut self, record: &IterationRecord) {
        (self.observer)(self.index, record);
    }
}

/// Solves every group on its own (when there is more than one) and marks the critical one:
/// the group whose own time is largest. `full_time` is the T of the whole problem, which the
/// critical group's time should equal (to the relative `consistency`); groups within `tie` of the
/// largest time are all critical. With a single group it is critical with `full_time`.
pub fn solve_subsystems(
    problem: &Problem,
    model: &Model,
    groups: &[Subsystem],
    options: &DirectOptions,
    full_time: f64,
    (tie, consistency): (f64, f64),
    observer: &mut dyn FnMut(usize, &IterationRecord),
) -> Vec<SubsystemTime> {
    if groups.len() <= 1 {
        return groups
            .iter()
            .map(|g| SubsystemTime {
                states: g.states.clone(),
                controls: g.controls.clone(),
                final_time: Some(full_time),
                critical: true,
                status: "the whole problem (no independent split)".into(),
                iterations: (0, 0),
                wall_time: 0.0,
            })
            .collect();
    }
    let mut times: Vec<SubsystemTime> = groups
        .iter()
        .enumerate()
        .map(|(index, g)| {
            let any_fixed = g.states.iter().any(|&i| problem.final_state[i].is_some());
            let mut out = SubsystemTime {
                states: g.states.clone(),
                controls: g.controls.clone(),
                final_time: None,
                critical: false,
                status: String::new(),
                iterations: (0, 0),
                wall_time: 0.0,
            };
            if !any_fixed {
                out.final_time = Some(0.0);
                out.status = "no fixed final state: reached at any time".into();
                return out;
            }
            if g.controls.is_empty() {
                out.status = "no control acts on it: its motion is not controllable".into();
                return out;
            }
            let sub = restrict(problem, model, g);
            let sub_model = Model::new(&sub);
            let sub_options = DirectOptions {
                guess: None,
                ..options.clone()
            };
            let mut tagged = Forward {
                index,
                observer: &mut *observer,
            };
            let s = solve_direct(&sub, &sub_model, &sub_options, &mut tagged);
            out.status = s.status.describe();
            out.iterations = (s.scp_iterations, s.newton_iterations);
            out.wall_time = s.wall_time;
            if s.status == DirectStatus::Converged {
                out.final_time = Some(s.trajectory.final_time);
            }
            out
        })
        .collect();
    // Critical: the groups whose own time is the largest (ties within `tie` relative are all
    // critical: their controls are all determined). When a group could not be solved, or the
    // largest own time is not the whole problem's T, nothing can be called free: every group
    // is marked critical.
    let largest = times
        .iter()
        .filter_map(|t| t.final_time)
        .fold(f64::NEG_INFINITY, f64::max);
    let unsolved = times.iter().any(|t| t.final_time.is_none());
    let consistent = (largest - full_time).abs() <= consistency * full_time.abs().max(1e-12);
    for t in &mut times {
        t.critical = unsolved
            || !consistent
            || t.final_time
                .is_some_and(|f| f >= largest - tie * largest.abs());
    }
    times
}
