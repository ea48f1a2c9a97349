//! The time scale re-chosen from a failed solve (docs/numerics.md §2f).
//!
//! Every scale of the discrete problem is built from the guess of T
//! ([`Scaling`](crate::transcription::Scaling)): the time scale is the guess itself, the
//! scales of the states that the controls drive are rates times it, and T's lower bound is
//! `minimum_time_fraction` times it. A guess far from the minimum time therefore leaves the
//! scaled problem badly scaled in a way no iteration on it repairs: the double integrator from
//! x₀ = 10¹² (T* ≈ 2·10⁶) with the guess T = 3 runs the restoration's growth
//! (`growth^(attempts-1)` = 128 times the guess) out before the target is reachable, and
//! with |u| ≤ 10¹⁰ (T* ≈ 2·10⁻⁵) the final time runs into its lower bound 10⁻³·3 or stalls
//! with the velocity scaled by 1/3 instead of 10⁵.
//!
//! A solve that ends without converging is therefore repeated from the straight line (or the
//! given guess) in a new guess of T, the scale its own outcome points at:
//!
//! * no T tried closed the defects ([`DirectStatus::NotReachedInTime`]): `growth` times the
//!   largest T tried, so the restoration continues upward where it stopped;
//! * any other failure whose final T differs from the guess by a factor of at least
//!   `rescale_ratio` (T at its lower bound, a stall far from the guess): that final T.
//!
//! The repeat is a fresh solve, scaled from the new guess; at most `rescale_rounds` repeats
//! are made, each recorded in [`DirectSolution::time_rescales`]. A solve that converges, or
//! fails at a T of the order of its guess, is returned as it is.

use crate::direct::mesh::saddle::absorb;
use crate::direct::{DirectOptions, DirectSolution, DirectStatus, InvalidSetting, ScpObserver};
use crate::model::Model;
use crate::problem::Problem;

/// Solves the discrete minimum-time problem on a uniform mesh of `options.intervals`. When
/// the solve stalls at a saddle (its last Newton systems needed a regularisation of at least
/// `saddle_regularisation`), it is repeated once from the start with every control perturbed
/// by `saddle_perturbation` (docs/numerics.md §2c); a solve that stalls there again ends with
/// [`DirectStatus::Saddle`]. A solve that fails at a time scale far from its guess of T is
/// repeated from that scale (§2f). The options are checked first
/// ([`DirectOptions::validate`]): the public entry point takes nothing out of its range.
pub fn solve_direct(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    observer: &mut dyn ScpObserver,
) -> Result<DirectSolution, InvalidSetting> {
    options.validate()?;
    Ok(solve_validated(problem, model, options, observer))
}

/// [`solve_direct`] with options already validated (the pipeline's, checked once when it is
/// built).
pub(crate) fn solve_validated(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    observer: &mut dyn ScpObserver,
) -> DirectSolution {
    let guess = crate::direct::mesh::first_trajectory(problem, model, options).final_time;
    let mut out = with_time_rescales(options, guess, |o| {
        crate::direct::mesh::solve_from_start(problem, model, o, observer)
    });
    use crate::direct::mesh::diagnosis::{diagnose, has_state_constraints, open_defects};
    if open_defects(&out.status) && has_state_constraints(problem) {
        out.constraint_diagnosis = Some(diagnose(problem, model, options, &out));
    }
    out
}

/// The guess of T for the repeat of a solve from `guess` that ended in `solution`, or
/// `None` when the solve converged or its outcome points at no other time scale.
fn next_guess(solution: &DirectSolution, guess: f64, (growth, ratio): (f64, f64)) -> Option<f64> {
    let next = match &solution.status {
        DirectStatus::Converged | DirectStatus::TimeLimit { .. } | DirectStatus::Stopped { .. } => {
            return None
        }
        DirectStatus::NotReachedInTime { largest_time, .. } => growth * largest_time,
        _ => solution.trajectory.final_time,
    };
    let far = next >= ratio * guess || next * ratio <= guess;
    (next.is_finite() && next > 0.0 && far).then_some(next)
}

/// `solve(options)`, repeated from a re-chosen guess of T while it fails at another time
/// scale (module documentation). `guess` is the T the first solve starts from.
pub(in crate::direct) fn with_time_rescales(
    options: &DirectOptions,
    guess: f64,
    mut solve: impl FnMut(&DirectOptions) -> DirectSolution,
) -> DirectSolution {
    let r = &options.settings.restoration;
    let mut out = solve(options);
    let mut guess = guess;
    let mut rescales = Vec::new();
    for _ in 0..r.rescale_rounds {
        let Some(next) = next_guess(&out, guess, (r.growth, r.rescale_ratio)) else {
            break;
        };
        rescales.push(next);
        let retry = DirectOptions {
            final_time: Some(next),
            guess: options.guess.clone().map(|mut g| {
                g.final_time = next;
                g
            }),
            ..options.clone()
        };
        let mut again = solve(&retry);
        absorb(&mut again, out);
        out = again;
        guess = next;
    }
    out.time_rescales = rescales;
    out
}
