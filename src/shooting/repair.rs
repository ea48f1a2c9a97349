//! Structure repair (docs/numerics.md §7): the arcs the direct solution shows are a guess, and
//! the shooting solution says where the guess is wrong.
//!
//! After each solve, in this order:
//! - a phase whose duration collapsed to zero is removed;
//! - when the equations could not be solved and a singular arc starts at t = 0, the initial
//!   state is not on the singular surface: a short bang arc goes first, inserted into the
//!   structure as given (both bounds are tried; of those that converge with a first phase longer than the collapse tolerance, the
//!   one with the smaller T is kept);
//! - only when no such bang arc converges, the solution (or, when the equations could not be
//!   solved, their least-squares point) is sampled densely: where νᵏ has the wrong sign inside
//!   a bang arc (`u = u_max` needs `νᵏ > 0`) the other bound is inserted over that interval,
//!   and where a singular control leaves its bounds the bound is inserted there.
//!
//! Every change is kept only if the new structure solves (or, unsolved, halves the residual),
//! and each is reported in words.

use super::attempt::{shot_boundary, Attempt, Shot};
use super::certificate::PhaseSamples;
use super::equations::ShootingProblem;
use super::error::ShootingError;
use super::flow::{ControlMode, Function};
use super::sequence::PhaseSequence;
use serde::{Deserialize, Serialize};

/// A place where the structure is wrong and the arc that should be there.
struct Violation {
    control: usize,
    mode: ControlMode,
    start: f64,
    end: f64,
    size: f64,
    what: ViolationKind,
}

/// What the maximum principle says is wrong where an arc is inserted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViolationKind {
    /// The switching function has the wrong sign on a bang arc.
    WrongSign,
    /// The singular control exceeds its upper bound.
    AboveUpperBound,
    /// The singular control is below its lower bound.
    BelowLowerBound,
}

impl std::fmt::Display for ViolationKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ViolationKind::WrongSign => "its switching function has the wrong sign",
            ViolationKind::AboveUpperBound => "the singular control exceeds its upper bound",
            ViolationKind::BelowLowerBound => "the singular control is below its lower bound",
        })
    }
}

/// One change of the arc structure made by the repair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Repair {
    /// A phase whose duration collapsed was removed.
    RemovedPhase {
        /// The phase, from 1.
        phase: usize,
        /// Its duration.
        duration: f64,
    },
    /// A bang arc before a singular arc from t = 0: the initial state is not on the singular
    /// surface.
    InitialBang {
        /// The control.
        control: String,
        /// The bound of the inserted arc.
        bound: f64,
        /// Its duration in the solution.
        duration: f64,
        /// The largest residual of the structure without it (`None`: that structure could not
        /// even be integrated from the direct guess).
        missed_by: Option<f64>,
    },
    /// An arc inserted where the solution violates the maximum principle.
    InsertedArc {
        /// The inserted arc in words, `bang(6)`.
        arc: String,
        /// The control.
        control: String,
        /// Start of the inserted interval.
        start: f64,
        /// Its end.
        end: f64,
        /// What was wrong there.
        violation: ViolationKind,
        /// By how much.
        size: f64,
        /// T of the new structure, when it solves.
        solved: Option<f64>,
        /// Its residual otherwise.
        residual: f64,
    },
}

impl std::fmt::Display for Repair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Repair::RemovedPhase { phase, duration } => {
                write!(
                    f,
                    "removed phase {phase} of duration {duration:.3e}, which collapsed"
                )
            }
            Repair::InitialBang {
                control,
                bound,
                duration,
                missed_by,
            } => {
                write!(
                    f,
                    "inserted bang({}) of {control} on [0, {duration:.6e}] before its singular arc: the initial state is \
                     not on the singular surface (the structure without it ",
                    crate::expr::format_number(*bound)
                )?;
                match missed_by {
                    Some(m) => write!(f, "misses its conditions by {m:.3e})"),
                    None => write!(f, "cannot be integrated from the direct guess)"),
                }
            }
            Repair::InsertedArc {
                arc,
                control,
                start,
                end,
                violation,
                size,
                solved,
                residual,
            } => {
                write!(
                    f,
                    "inserted {arc} of {control} on [{start_fixed}, {end_fixed}] where {violation} (by {size:.3e}); the new structure ", start_fixed = crate::numbers::Fixed(*start, 6), end_fixed = crate::numbers::Fixed(*end, 6))?;
                match solved {
                    Some(t) => write!(
                        f,
                        "solves, T = {t_fixed}",
                        t_fixed = crate::numbers::Fixed(*t, 12)
                    ),
                    None => write!(f, "still misses by {residual:.3e}"),
                }
            }
        }
    }
}

/// Runs the repair rounds from `attempt`, every solve counted in the context's totals.
pub(super) fn repair(
    shot: &mut Shot,
    mut attempt: Attempt,
) -> Result<(Attempt, Vec<Repair>), ShootingError> {
    let mut repairs = Vec::new();
    for _ in 0..shot.settings.repair_rounds {
        // A stopped or timed-out polish tries no further structure: its solves would stop
        // at their first iteration.
        if shot.interruption().is_some() {
            break;
        }
        let Some((next, change)) = repair_round(shot, &attempt)? else {
            break;
        };
        repairs.push(change);
        attempt = next;
    }
    Ok((attempt, repairs))
}

/// One round: a collapsed phase removed, else an initial bang arc before a singular arc from
/// t = 0, else an arc inserted at the largest violation; `None` when nothing is changed.
fn repair_round(
    shot: &mut Shot,
    attempt: &Attempt,
) -> Result<Option<(Attempt, Repair)>, ShootingError> {
    if attempt.converged {
        let durations = attempt.sequence.durations();
        if let Some(j) = durations
            .iter()
            .position(|&d| d < shot.settings.collapse * attempt.sequence.final_time)
            .filter(|_| durations.len() > 1)
        {
            return Ok(remove_phase(shot, attempt, j, durations[j]));
        }
    }
    if let Some(change) = initial_bang(shot, attempt) {
        return Ok(Some(change));
    }
    // Otherwise the largest sign or bound violation.
    inserted_arc(shot, attempt)
}

/// The converged `attempt` without its collapsed phase `j`, if that still converges.
fn remove_phase(
    shot: &mut Shot,
    attempt: &Attempt,
    j: usize,
    duration: f64,
) -> Option<(Attempt, Repair)> {
    let shorter = attempt.sequence.without_phase(j);
    let next = shot.solve(&shorter).ok().filter(|n| n.converged)?;
    let change = Repair::RemovedPhase {
        phase: j + 1,
        duration,
    };
    Some((next, change))
}

/// An unsolved structure with a singular arc from t = 0: a short bang arc first, at either
/// bound and from each first length; of the candidates that converge with a first phase longer
/// than the collapse tolerance, the one with the smallest T.
fn initial_bang(shot: &mut Shot, attempt: &Attempt) -> Option<(Attempt, Repair)> {
    let settings = shot.settings;
    let t_final = attempt.sequence.final_time;
    let singular_at_start: Vec<usize> = (0..shot.flow.variables.m())
        .filter(|_| !attempt.converged)
        .filter(|&k| attempt.sequence.phases[0][k] == ControlMode::Singular)
        .collect();
    let mut best: Option<(Attempt, usize, f64)> = None;
    for &k in &singular_at_start {
        let (lo, hi) = shot.flow.bounds[k];
        // Each bound, from each first length: the arc can be below the mesh's resolution
        // (then the shortest start is right) or a few intervals long, which a start
        // 1e-4 T long does not reach.
        let lengths = settings.inserted_arc_lengths.iter();
        for (bound, &length) in [lo, hi]
            .into_iter()
            .flat_map(|b| lengths.clone().map(move |l| (b, l)))
        {
            let tau = length * t_final;
            // From the structure as the direct solution gave it: an unsolved least-squares
            // point can have drifted far (T and the junctions), where the singular law need
            // not even integrate.
            let candidate = attempt.given.with_initial_bang(k, bound, tau);
            let Ok(next) = shot.solve(&candidate) else {
                continue;
            };
            let first = next.sequence.durations()[0];
            let keeps = first > settings.collapse * next.sequence.final_time;
            if next.converged
                && keeps
                && best
                    .as_ref()
                    .is_none_or(|b| next.sequence.final_time < b.0.sequence.final_time)
            {
                best = Some((next, k, bound));
            }
        }
    }
    let (next, k, bound) = best?;
    let change = Repair::InitialBang {
        control: shot.flow.control_names[k].clone(),
        bound,
        duration: next.sequence.durations()[0],
        missed_by: attempt.residual.is_finite().then_some(attempt.residual),
    };
    Some((next, change))
}

/// Inserts the arc of the largest violation; the change is kept when the new structure
/// solves, or, from an unsolved one, halves the residual.
fn inserted_arc(
    shot: &mut Shot,
    attempt: &Attempt,
) -> Result<Option<(Attempt, Repair)>, ShootingError> {
    // A least-squares point can be far from anything (T drifts); an unsolved structure
    // is judged on its starting point instead, the direct solution integrated phase by
    // phase, whose switching functions carry the direct costates.
    let (sequence, unknowns) = if attempt.converged {
        (&attempt.sequence, &attempt.unknowns)
    } else {
        (&attempt.given, &attempt.initial_unknowns)
    };
    let Some(v) = violation(shot, sequence, unknowns, &attempt.warm_starts)? else {
        return Ok(None);
    };
    let candidate = sequence.with_arc(v.control, v.mode, v.start, v.end);
    // A candidate whose shooting cannot even be evaluated (an integration that fails from
    // its first guess) is a rejected candidate, not the end of the polish.
    let Ok(next) = shot.solve(&candidate) else {
        return Ok(None);
    };
    let decrease = shot.settings.repair_residual_decrease;
    if !(next.converged || (!attempt.converged && next.residual < decrease * attempt.residual)) {
        return Ok(None);
    }
    let change = Repair::InsertedArc {
        arc: v.mode.describe(),
        control: shot.flow.control_names[v.control].clone(),
        start: v.start,
        end: v.end,
        violation: v.what,
        size: v.size,
        solved: next.converged.then_some(next.sequence.final_time),
        residual: next.residual,
    };
    Ok(Some((next, change)))
}

/// One grid sample of the repair: time, phase, switching functions `ν` and controls `u`.
type Sample = (f64, usize, Vec<f64>, Vec<f64>);

/// What the repair counts as a violation ([`super::ShootingSettings::repair_sign_tolerance`],
/// [`super::ShootingSettings::repair_bound_margin`]).
struct Thresholds {
    sign: f64,
    bound_margin: f64,
}

/// The largest wrong-sign run of a switching function inside a bang arc, or excursion of a
/// singular control beyond its bounds, on a dense sampling of `attempt`.
fn violation(
    shot: &mut Shot,
    sequence: &PhaseSequence,
    unknowns: &[f64],
    warm_starts: &[Vec<f64>],
) -> Result<Option<Violation>, ShootingError> {
    let Some(samples) = repair_samples(shot, sequence, unknowns, warm_starts)? else {
        return Ok(None);
    };
    let t_final = sequence.final_time.max(1e-300);
    let thresholds = Thresholds {
        sign: shot.settings.repair_sign_tolerance,
        bound_margin: shot.settings.repair_bound_margin,
    };
    let mut worst: Option<Violation> = None;
    for k in 0..shot.flow.variables.m() {
        let run = worst_run(
            &samples,
            (&sequence.phases, k, shot.flow.bounds[k]),
            t_final,
            &thresholds,
        );
        if let Some(run) = run {
            if worst.as_ref().is_none_or(|w| run.size > w.size) {
                worst = Some(run);
            }
        }
    }
    Ok(worst)
}

/// `(t, phase, ν, u)` in time order on the repair grid of `sequence` at `unknowns` (`None`
/// when its sweep cannot be integrated).
fn repair_samples(
    shot: &mut Shot,
    sequence: &PhaseSequence,
    unknowns: &[f64],
    warm_starts: &[Vec<f64>],
) -> Result<Option<Vec<Sample>>, ShootingError> {
    let settings = shot.settings;
    let flow = &mut shot.flow;
    let (x0, xf) = shot_boundary(shot.problem, &flow.variables);
    let phases = sequence.phases.clone();
    let mut shooting =
        ShootingProblem::new(flow, phases.clone(), x0, xf, settings.integrator.clone());
    shooting.warm_starts = warm_starts.to_vec();
    let Ok(sweep) = shooting.sweep(unknowns, false, true) else {
        return Ok(None);
    };
    let t_final = sequence.final_time.max(1e-300);
    let mut samples: Vec<Sample> = Vec::new();
    for (j, dense) in sweep.dense.iter().enumerate() {
        if let Some(u) = warm_starts.get(j) {
            flow.set_warm_start(u);
        }
        let grid = PhaseSamples::uniform(dense, settings.repair_grid_points, t_final, 4);
        for (&t, z) in grid.times.iter().zip(&grid.values) {
            let (nu, _) = flow.function(Function::Switching, z, &phases[j])?;
            let u = flow.controls(z, &phases[j])?;
            samples.push((t, j, nu, u));
        }
    }
    Ok(Some(samples))
}

/// The violation of the maximum principle at one sample for control `k`: its size and the
/// arc that should be there. On a bang arc `u = u_max` needs `νᵏ > 0` (relative to `scale`);
/// a singular control must stay in `[lo, hi]`.
fn judge(
    x: &Sample,
    (mode, k, (lo, hi)): (ControlMode, usize, (f64, f64)),
    scale: f64,
    thresholds: &Thresholds,
) -> Option<(f64, ControlMode, ViolationKind)> {
    match mode {
        ControlMode::Fixed(b) => {
            let upper = crate::problem::at_upper_bound(b, (lo, hi));
            let wrong = if upper { -x.2[k] } else { x.2[k] } / scale;
            (wrong > thresholds.sign).then(|| {
                let other = if upper { lo } else { hi };
                (wrong, ControlMode::Fixed(other), ViolationKind::WrongSign)
            })
        }
        ControlMode::Singular => {
            let u = x.3[k];
            if u > hi + thresholds.bound_margin * (hi - lo) {
                Some((
                    u - hi,
                    ControlMode::Fixed(hi),
                    ViolationKind::AboveUpperBound,
                ))
            } else if u < lo - thresholds.bound_margin * (hi - lo) {
                Some((
                    lo - u,
                    ControlMode::Fixed(lo),
                    ViolationKind::BelowLowerBound,
                ))
            } else {
                None
            }
        }
        // The repair of boundary arcs (inserting one where a constraint is broken) is not
        // done yet: their certificate judges them.
        ControlMode::Interior | ControlMode::Saturated | ControlMode::Boundary(_) => None,
    }
}

/// The largest run of violating samples of control `k` within one phase, reaching halfway to
/// the neighbouring good samples.
fn worst_run(
    samples: &[Sample],
    (phases, k, bounds): (&[Vec<ControlMode>], usize, (f64, f64)),
    t_final: f64,
    thresholds: &Thresholds,
) -> Option<Violation> {
    let scale = samples
        .iter()
        .fold(0.0f64, |s, x| s.max(x.2[k].abs()))
        .max(1e-300);
    let judged = |x: &Sample| judge(x, (phases[x.1][k], k, bounds), scale, thresholds);
    let mut worst: Option<Violation> = None;
    let mut i = 0;
    while i < samples.len() {
        let Some((size, mode, what)) = judged(&samples[i]) else {
            i += 1;
            continue;
        };
        let first = i;
        let mut largest = size;
        while i + 1 < samples.len() {
            match judged(&samples[i + 1]) {
                Some((s, m2, _)) if m2 == mode && samples[i + 1].1 == samples[first].1 => {
                    largest = largest.max(s);
                    i += 1;
                }
                _ => break,
            }
        }
        // Halfway to the neighbouring good samples — past a junction of the phases when the
        // run begins or ends at one (the last sample of a phase and the first of the next are
        // at the same time): an inserted arc whose junction coincided with another control's
        // would leave the shooting one unknown short to place the two apart.
        let start = match first {
            0 => 0.0,
            f if f >= 2 && samples[f - 1].0 == samples[f].0 => {
                0.5 * (samples[f - 2].0 + samples[f - 1].0)
            }
            f => 0.5 * (samples[f - 1].0 + samples[f].0),
        };
        let end = match i + 1 {
            n if n >= samples.len() => t_final,
            n if n + 1 < samples.len() && samples[n].0 == samples[i].0 => {
                0.5 * (samples[n].0 + samples[n + 1].0)
            }
            n => 0.5 * (samples[i].0 + samples[n].0),
        };
        if worst.as_ref().is_none_or(|w| largest > w.size) {
            worst = Some(Violation {
                control: k,
                mode,
                start,
                end,
                size: largest,
                what,
            });
        }
        i += 1;
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_counts_as_a_violation_is_set_by_the_thresholds() {
        let thresholds = Thresholds {
            sign: 1e-6,
            bound_margin: 1e-9,
        };
        // u = u_max = 1 needs ν > 0: ν = -1e-5 of a scale 1 is wrong by 1e-5.
        let wrong = (0.5, 0, vec![-1e-5], vec![1.0]);
        let upper = (ControlMode::Fixed(1.0), 0, (-1.0, 1.0));
        let (size, mode, kind) = judge(&wrong, upper, 1.0, &thresholds).expect("a violation");
        assert_eq!(
            (size, mode, kind),
            (1e-5, ControlMode::Fixed(-1.0), ViolationKind::WrongSign)
        );
        let lenient = Thresholds {
            sign: 1e-4,
            ..thresholds
        };
        assert!(judge(&wrong, upper, 1.0, &lenient).is_none());
        // A singular control 1e-8 of its range above u_max: beyond a margin of 1e-9, within 1e-7.
        let over = (0.5, 0, vec![0.0], vec![1.0 + 2e-8]);
        let singular = (ControlMode::Singular, 0, (-1.0, 1.0));
        let (_, mode, kind) = judge(&over, singular, 1.0, &thresholds).expect("a violation");
        assert_eq!(
            (mode, kind),
            (ControlMode::Fixed(1.0), ViolationKind::AboveUpperBound)
        );
        let wide = Thresholds {
            bound_margin: 1e-7,
            ..thresholds
        };
        assert!(judge(&over, singular, 1.0, &wide).is_none());
    }
}
