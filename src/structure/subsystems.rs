//! Independent subsystems (paper §3 case a, §4; docs/numerics.md §8).
//!
//! When the dynamics and the boundary data split into groups that share no state and no
//! control, the minimum time of the whole problem is the largest of the groups' own minimum
//! times: that group is critical, and the controls of every other group are not unique (any
//! admissible control that meets the group's boundary data in the critical time will do).
//! Each group with a fixed final state is solved here on its own, as a problem in general
//! form whose right-hand sides are the group's rows of `f`.

use crate::direct::{
    solve_validated, solve_validated_on_mesh, DirectOptions, DirectStatus, InvalidSetting,
    IterationRecord, ScpObserver, Trajectory,
};
use crate::model::Model;
use crate::pmp::Subsystem;
use crate::problem::{Form, Problem};
use crate::transcription::Mesh;

use super::StructureSettings;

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
    // Whether a constraint involves the group's states.
    let in_group = |g: crate::expr::ExprId| {
        let free = model.context.free_symbols(g);
        (group.states.iter()).any(|&i| free.contains(&problem.states[i].symbol))
    };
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
        // Every component of a norm group is in one subsystem (`pmp::subsystems::split`).
        norm_groups: problem
            .norm_groups
            .iter()
            .filter(|g| group.controls.contains(&g.controls[0]))
            .map(|g| crate::problem::NormGroup {
                name: g.name.clone(),
                controls: g
                    .controls
                    .iter()
                    .filter_map(|k| group.controls.iter().position(|c| c == k))
                    .collect(),
                max: g.max,
            })
            .collect(),
        form: Form::General {
            rhs: group.states.iter().map(|&i| model.rhs[i]).collect(),
        },
        state_bounds: group
            .states
            .iter()
            .map(|&i| problem.state_bounds[i])
            .collect(),
        // Each constraint's states lie in one group (`pmp::subsystems::split`).
        path_constraints: problem
            .path_constraints
            .iter()
            .filter(|c| in_group(c.expr))
            .cloned()
            .collect(),
        initial: group.states.iter().map(|&i| problem.initial[i]).collect(),
        final_state: group
            .states
            .iter()
            .map(|&i| problem.final_state[i])
            .collect(),
        terminal: problem
            .terminal
            .iter()
            .filter(|c| in_group(c.expr))
            .cloned()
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

/// The whole problem's trajectory restricted to the states and controls of `group`: a
/// feasible point of the group's own discrete problem on the same mesh (the groups share no
/// state and no control), with the whole problem's T, an upper bound of the group's own time.
pub fn restrict_trajectory(whole: &Trajectory, group: &Subsystem) -> Trajectory {
    Trajectory {
        s: whole.s.clone(),
        states: whole
            .states
            .iter()
            .map(|x| group.states.iter().map(|&i| x[i]).collect())
            .collect(),
        controls: whole
            .controls
            .iter()
            .map(|u| group.controls.iter().map(|&j| u[j]).collect())
            .collect(),
        final_time: whole.final_time,
    }
}

/// Solves every group on its own (when there is more than one) and marks the critical ones
/// with [`mark_critical`]. `whole` is the whole problem's converged direct trajectory: each
/// group is solved first on its mesh from its restriction ([`restrict_trajectory`], a feasible
/// start), and only when that fails from the straight line of `options` (the straight line
/// alone can stall at an infeasible stationary point of the SCP merit where the whole problem
/// does not: the seed at q2(τ) = 0.05). With a single group it is critical with the whole T.
/// The options and settings are checked first ([`DirectOptions::validate`],
/// [`StructureSettings::validate`]).
pub fn solve_subsystems(
    problem: &Problem,
    model: &Model,
    groups: &[Subsystem],
    (options, settings): (&DirectOptions, &StructureSettings),
    whole: &Trajectory,
    observer: &mut dyn FnMut(usize, &IterationRecord),
) -> Result<Vec<SubsystemTime>, InvalidSetting> {
    options.validate()?;
    settings.validate()?;
    Ok(subsystem_times(
        problem,
        model,
        groups,
        (options, settings),
        whole,
        observer,
    ))
}

/// [`solve_subsystems`] with options and settings already validated (the pipeline's).
pub(crate) fn subsystem_times(
    problem: &Problem,
    model: &Model,
    groups: &[Subsystem],
    (options, settings): (&DirectOptions, &StructureSettings),
    whole: &Trajectory,
    observer: &mut dyn FnMut(usize, &IterationRecord),
) -> Vec<SubsystemTime> {
    let full_time = whole.final_time;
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
            let mut tagged = Forward {
                index,
                observer: &mut *observer,
            };
            solve_group(problem, model, g, options, whole, &mut tagged)
        })
        .collect();
    mark_critical(
        &mut times,
        full_time,
        settings.critical_tie,
        settings.critical_consistency,
    );
    times
}

/// The own minimum time of one group: from the restriction of the whole solution on its
/// mesh, then (when that fails) from the straight line.
fn solve_group(
    problem: &Problem,
    model: &Model,
    g: &Subsystem,
    options: &DirectOptions,
    whole: &Trajectory,
    observer: &mut Forward<'_>,
) -> SubsystemTime {
    let any_fixed = g.states.iter().any(|&i| problem.final_state[i].is_some())
        || !restrict(problem, model, g).terminal.is_empty();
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
    let warm_options = DirectOptions {
        guess: Some(restrict_trajectory(whole, g)),
        ..options.clone()
    };
    let mesh = Mesh {
        nodes: whole.s.clone(),
    };
    let warm = solve_validated_on_mesh(&sub, &sub_model, &warm_options, mesh, observer);
    let (s, from) = if warm.status == DirectStatus::Converged {
        (warm, "from the whole solution restricted to it")
    } else {
        let cold_options = DirectOptions {
            guess: None,
            ..options.clone()
        };
        let mut cold = solve_validated(&sub, &sub_model, &cold_options, observer);
        cold.wall_time += warm.wall_time;
        cold.scp_iterations += warm.scp_iterations;
        cold.newton_iterations += warm.newton_iterations;
        (
            cold,
            "from the straight line, after the start from the whole solution failed",
        )
    };
    out.status = format!("{} ({from})", s.status.describe());
    out.iterations = (s.scp_iterations, s.newton_iterations);
    out.wall_time = s.wall_time;
    if s.status == DirectStatus::Converged {
        out.final_time = Some(s.trajectory.final_time);
    }
    out
}

/// Marks the critical groups, with `T` the whole problem's time, `c` = `consistency` and
/// `τ` = `tie` (relative).
///
/// A converged own time `t_g` is a feasible discrete trajectory of the group, so the group's
/// true own minimum is at most `t_g`; the whole solution restricted to the group is feasible
/// too, so `t_g ≤ T` up to the solver's accuracy. Hence:
///
/// - a solved group with `t_g < (1 - c) T` is clearly below `T` and is **not critical**, however
///   the other groups' solves went: it reaches its target with time to spare, so its controls
///   are not unique;
/// - a group whose solve failed may be critical (nothing bounds its time from below): it is
///   marked critical;
/// - of the solved groups that are not clearly below, those within `τ` of the largest own time
///   are critical (ties: their controls are all determined);
/// - when the times contradict the argument above — a solved `t_g > (1 + c) T`, or every group
///   solved and the largest time clearly below `T` — nothing can be called free and every group
///   is critical.
pub fn mark_critical(times: &mut [SubsystemTime], full_time: f64, tie: f64, consistency: f64) {
    let scale = full_time.abs().max(1e-12);
    let solved: Vec<f64> = times.iter().filter_map(|t| t.final_time).collect();
    let largest = solved.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let all_solved = solved.len() == times.len();
    let above = solved.iter().any(|&t| t > full_time + consistency * scale);
    let none_reaches = all_solved && largest < full_time - consistency * scale;
    if above || none_reaches {
        times.iter_mut().for_each(|t| t.critical = true);
        return;
    }
    for t in times.iter_mut() {
        t.critical = match t.final_time {
            None => true,
            Some(f) if f < full_time - consistency * scale => false,
            Some(f) => f >= largest - tie * largest.abs(),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn group(final_time: Option<f64>) -> SubsystemTime {
        SubsystemTime {
            states: vec![0],
            controls: vec![0],
            final_time,
            critical: false,
            status: String::new(),
            iterations: (0, 0),
            wall_time: 0.0,
        }
    }

    fn critical(times: &[Option<f64>], full: f64) -> Vec<bool> {
        let mut t: Vec<SubsystemTime> = times.iter().map(|&f| group(f)).collect();
        mark_critical(&mut t, full, 1e-6, 1e-3);
        t.iter().map(|g| g.critical).collect()
    }

    #[test]
    fn the_largest_time_equal_to_t_is_critical_and_the_rest_free() {
        assert_eq!(critical(&[Some(3.95), Some(1.633)], 3.95), [true, false]);
        // A tie: both determined.
        assert_eq!(critical(&[Some(2.0), Some(2.0)], 2.0), [true, true]);
        // Within the consistency margin but not a tie: not critical.
        assert_eq!(
            critical(&[Some(2.0), Some(2.0 * (1.0 - 5e-4))], 2.0),
            [true, false]
        );
    }

    #[test]
    fn an_unsolved_group_does_not_make_a_clearly_faster_group_critical() {
        // The seed at q2(τ) = 0.05 before the warm start: {q1, q2, p1, p2} unsolved.
        assert_eq!(critical(&[None, Some(1.633)], 3.95), [true, false]);
        assert_eq!(critical(&[None, Some(3.95)], 3.95), [true, true]);
        assert_eq!(critical(&[None, None], 3.95), [true, true]);
    }

    #[test]
    fn times_that_contradict_the_split_make_every_group_critical() {
        // Every group solved, none reaching T.
        assert_eq!(critical(&[Some(3.0), Some(1.633)], 3.95), [true, true]);
        // A group slower than the whole problem.
        assert_eq!(critical(&[Some(4.2), Some(1.633)], 3.95), [true, true]);
        assert_eq!(critical(&[None, Some(4.2)], 3.95), [true, true]);
    }

    #[test]
    fn the_restriction_keeps_the_group_columns() {
        let whole = Trajectory {
            s: vec![0.0, 1.0],
            states: vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]],
            controls: vec![vec![7.0, 8.0], vec![9.0, 10.0]],
            final_time: 2.5,
        };
        let g = Subsystem {
            states: vec![0, 2],
            controls: vec![1],
        };
        let r = restrict_trajectory(&whole, &g);
        assert_eq!(r.states, vec![vec![1.0, 3.0], vec![4.0, 6.0]]);
        assert_eq!(r.controls, vec![vec![8.0], vec![10.0]]);
        assert_eq!((r.s.len(), r.final_time), (2, 2.5));
    }
}
