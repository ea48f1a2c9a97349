//! What might change the outcome of a direct solve that did not converge, given what the solve
//! already tried (docs/numerics.md §2e): a suggestion the run has already followed — a larger
//! T after the search for a feasible start in T, the midpoint of the bounds when that is the
//! zero start, more starts after a portfolio — is not given. When the state constraints are
//! found to be why the defects stayed open (`mesh::diagnosis`), that is the one thing said.
//!
//! The suggestions are typed ([`Advice`]): they name what to change in the problem's terms (the
//! guess of T, the mesh, a setting), and the front end that has options for them (the command
//! line's `--final-time`, `--intervals`, `--settings`) puts them in its own words.

use super::{ConstraintDiagnosis, ControlGuess, DirectSolution, DirectStatus, Phase, ScpSettings};
use crate::problem::Problem;

/// What the run around the direct solve did.
#[derive(Clone, Copy, Debug)]
pub struct Tried {
    /// The controls of the straight-line start.
    pub controls: ControlGuess,
    /// Whether the start was a given trajectory (a saved solution), not the straight line.
    pub guess: bool,
    /// Whether a portfolio of starts ran.
    pub portfolio: bool,
}

/// One suggestion, with what it changes and why it may help.
#[derive(Clone, Debug, PartialEq)]
pub enum Advice {
    /// The target is most likely not reachable under the control bounds: check the bounds and
    /// the final state.
    CheckReachability,
    /// A start meeting the dynamics was found at `feasible_time`, but the minimum-time solve
    /// from it stalled: a finer mesh or a start from a solution of a nearby problem.
    FinerMeshOrNearbyStart {
        /// The final time of the start that met the dynamics.
        feasible_time: f64,
    },
    /// A larger guess of the final time starts where the target can be reached.
    LargerFinalTime,
    /// The iterations were still making progress or stalled at their limit: a higher limit
    /// (the setting of the `[direct]` table and its value now), or a finer mesh.
    MoreIterations {
        /// The setting, relative to `[direct]`.
        setting: &'static str,
        /// Its value now.
        value: usize,
    },
    /// The iterates were still moving when the time ran out: a larger `[direct] time_limit`.
    LongerTimeLimit {
        /// The limit now, in seconds.
        limit: f64,
    },
    /// A smaller guess of the final time lowers the transcription's lower bound on T.
    SmallerFinalTime,
    /// The trajectory left the dynamics' domain: state bounds that keep it inside, or a start
    /// that avoids the singular point.
    StayInTheDomain,
    /// A start off the symmetry that the straight line keeps.
    OffTheSymmetry,
    /// A start with the controls at the middle of their bounds.
    MidpointControls,
    /// Other starts: the control profiles and T guesses of a portfolio.
    Portfolio,
    /// The state constraints are why the defects stayed open: without them the target is
    /// reached in `relaxed_time` on the same mesh, and that motion crosses `culprits`
    /// (constraint, largest g, its time) — no start or mesh helps; a limit must give.
    InfeasibleStateConstraints {
        /// T of the problem without its state constraints.
        relaxed_time: f64,
        /// The constraints the failure is attributed to, with the relaxed optimum's largest
        /// value of each and when (a value ≤ 0: ridden at its limit by the failed iterate).
        culprits: Vec<(String, f64, f64)>,
    },
}

/// Suggestions, most specific first; empty when the solve converged or nothing the user can
/// set is likely to help.
pub fn advice(
    solution: &DirectSolution,
    problem: &Problem,
    settings: &ScpSettings,
    tried: Tried,
) -> Vec<Advice> {
    let mut out = Vec::new();
    if let Some(d @ ConstraintDiagnosis::Constraints { relaxed_time, .. }) =
        &solution.constraint_diagnosis
    {
        let culprits: Vec<(String, f64, f64)> = d
            .culprits()
            .iter()
            .map(|v| (v.constraint.clone(), v.relaxed_violation, v.relaxed_at))
            .collect();
        if !culprits.is_empty() {
            return vec![Advice::InfeasibleStateConstraints {
                relaxed_time: *relaxed_time,
                culprits,
            }];
        }
    }
    match &solution.status {
        DirectStatus::Converged | DirectStatus::SolverError { .. } => return out,
        DirectStatus::NotReachedInTime { .. } => out.push(Advice::CheckReachability),
        DirectStatus::Unreachable { .. } => out.push(match solution.restoration.as_ref() {
            Some(r) => Advice::FinerMeshOrNearbyStart {
                feasible_time: r.feasible_time.unwrap_or(r.start_time),
            },
            None => Advice::LargerFinalTime,
        }),
        DirectStatus::IterationLimit { phase, .. } => out.push(match phase {
            Phase::Scp => Advice::MoreIterations {
                setting: "max_iterations",
                value: settings.max_iterations,
            },
            _ => Advice::MoreIterations {
                setting: "interior.max_iterations",
                value: settings.interior.max_iterations,
            },
        }),
        DirectStatus::TimeLimit { limit, .. } => {
            out.push(Advice::LongerTimeLimit { limit: *limit })
        }
        DirectStatus::TimeCollapsed => out.push(Advice::SmallerFinalTime),
        DirectStatus::NonFiniteDynamics { .. } => out.push(Advice::StayInTheDomain),
        DirectStatus::Saddle { .. } => out.push(Advice::OffTheSymmetry),
        _ => {}
    }
    // A portfolio's starts include the midpoint.
    let midpoint_tried = tried.controls == ControlGuess::Midpoint || tried.portfolio;
    if !midpoint_tried && !tried.guess && midpoint_differs(problem) {
        out.push(Advice::MidpointControls);
    }
    if !tried.portfolio {
        out.push(Advice::Portfolio);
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
