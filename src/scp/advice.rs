//! What might change the outcome of a direct solve that did not converge, given what the solve
//! already tried (docs/numerics.md §2e): a suggestion the run has already followed — a larger
//! T after the search for a feasible start in T, the midpoint of the bounds when that is the
//! zero start, more starts after a portfolio — is not given.

use super::{ControlGuess, DirectSolution, DirectStatus, Phase, ScpSettings};
use crate::problem::Problem;

/// What the run around the direct solve did.
#[derive(Clone, Copy, Debug)]
pub struct Tried {
    /// The controls of the straight-line start.
    pub controls: ControlGuess,
    /// Whether the start was a given trajectory (`--guess`), not the straight line.
    pub guess: bool,
    /// Whether a portfolio of starts ran.
    pub portfolio: bool,
}

/// Suggestions, each one sentence naming the option or setting and why it may help; empty
/// when the solve converged or nothing the user can set is likely to help.
pub fn advice(
    solution: &DirectSolution,
    problem: &Problem,
    settings: &ScpSettings,
    tried: Tried,
) -> Vec<String> {
    let mut out = Vec::new();
    let restoration = solution.restoration.as_ref();
    match &solution.status {
        DirectStatus::Converged | DirectStatus::SolverError { .. } => return out,
        DirectStatus::NotReachedInTime { .. } => out.push(
            "the final state is most likely not reachable under the control bounds: check [controls] and [final]".into(),
        ),
        DirectStatus::Unreachable { .. } => match restoration {
            Some(r) => out.push(format!(
                "a start meeting the dynamics was found at T = {}, but the minimum-time solve from it stalled: a finer mesh (--intervals) or a start from a solution of a nearby problem (--guess) may help", crate::numbers::Fixed(r.feasible_time.unwrap_or(r.start_time), 6))),
            None => out.push(
                "a larger guess of the final time (--final-time, [guess] final_time) starts where the target can be reached".into(),
            ),
        },
        DirectStatus::IterationLimit { phase, .. } => {
            let (name, value) = match phase {
                Phase::Scp => ("max_iterations", settings.max_iterations),
                _ => ("interior.max_iterations", settings.interior.max_iterations),
            };
            out.push(format!(
                "the iterations were still making progress or stalled at the limit: a higher [direct] {name} (now {value}) in --settings, or a finer mesh (--intervals)"
            ));
        }
        DirectStatus::TimeLimit { limit, .. } => out.push(format!(
            "the iterates were still moving when the time ran out: a larger [direct] time_limit (now {} s) in --settings",
            crate::numbers::Shown::shown(limit)
        )),
        DirectStatus::TimeCollapsed => out.push(
            "a smaller guess of the final time (--final-time) lowers the transcription's lower bound on T".into(),
        ),
        DirectStatus::NonFiniteDynamics { .. } => out.push(
            "the trajectory left the dynamics' domain: state bounds ([state_bounds]) that keep it inside, or a start that avoids the singular point (--guess)".into(),
        ),
        DirectStatus::Saddle { .. } => out.push(
            "a start off the symmetry the straight line keeps (--guess, or [guess] controls with non-zero values)".into(),
        ),
        _ => {}
    }
    // A portfolio's starts include the midpoint.
    let midpoint_tried = tried.controls == ControlGuess::Midpoint || tried.portfolio;
    if !midpoint_tried && !tried.guess && midpoint_differs(problem) {
        out.push(
            "a start with the controls at the middle of their bounds (--controls midpoint)".into(),
        );
    }
    if !tried.portfolio {
        out.push(
            "other starts (--starts 8): the control profiles and T guesses of a portfolio".into(),
        );
    }
    out
}

/// Whether the midpoint start differs from the zero start in some control without a
/// `[guess] controls` value (for bounds symmetric about 0 the two are the same start).
fn midpoint_differs(problem: &Problem) -> bool {
    problem.controls.iter().enumerate().any(|(j, c)| {
        let given = problem.guess_controls.get(j).copied().flatten().is_some();
        !given && 0.0f64.clamp(c.min, c.max) != 0.5 * (c.min + c.max)
    })
}
