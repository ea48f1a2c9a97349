//! Indirect continuation: the shooting problem of a neighbouring problem (another value of a
//! parameter, boundary value or bound) solved on the phase order of a polished extremal,
//! started from its unknowns.
//!
//! For a fixed structure the shooting function `S(w; p) = 0` (docs/numerics.md §6) depends
//! smoothly on the problem data `p`; where its Jacobian in `w` is regular, the solution
//! `w(p)` is a smooth curve and the extremal at `p` is a good Newton start at a nearby `p'`.
//! The start keeps the phases, the phase start values `z = (x, λ)`, the durations and the
//! scales of the extremal; only the boundary data come from the new problem. Nothing is
//! repaired here: a phase whose duration goes to zero (an arc dies) stops the iteration or
//! leaves a collapsed phase, and a switching function of the wrong sign (an arc is born) fails
//! the certificate, so either way the caller learns that the structure has changed.

use super::attempt::{attempt_from, condition_scale, shot_boundary};
use super::equations::ShootingProblem;
use super::functions::ShotVariables;
use super::newton::{self, NewtonRecord};
use super::sequence::PhaseSequence;
use super::{finish, shot_flow, IndirectSolution, ShootingError, ShootingSettings};
use crate::pmp::PontryaginSystem;
use crate::problem::Problem;
use std::time::Instant;

/// What a polished extremal hands to its neighbour: the shot subsystem, the phases with their
/// start times, `z` at every phase start, and the scales.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtremalStart {
    /// The shot subsystem.
    pub shot: ShotVariables,
    /// The phases with their start times and T.
    pub sequence: PhaseSequence,
    /// `z = (x, λ)` at every phase start (λ0 = -1).
    pub start_values: Vec<Vec<f64>>,
    /// The typical magnitude of every component of `z`.
    pub component_scale: Vec<f64>,
    /// Interior-arc starting values of the controls per phase.
    pub warm_starts: Vec<Vec<f64>>,
}

impl IndirectSolution {
    /// The start of a neighbouring problem's continuation from this extremal.
    pub fn continuation_start(&self) -> ExtremalStart {
        ExtremalStart {
            shot: self.shot.clone(),
            sequence: self.sequence.clone(),
            start_values: self.start_values.clone(),
            component_scale: self.component_scale.clone(),
            warm_starts: self.warm_starts.clone(),
        }
    }
}

/// Shoots `problem` on the structure of `start` from its unknowns and certifies the result
/// (no repairs, no check of a published structure). An error when the start cannot be
/// integrated or the shooting problem cannot be set up.
pub fn continue_extremal(
    problem: &Problem,
    system: &PontryaginSystem,
    start: &ExtremalStart,
    settings: &ShootingSettings,
    observer: &mut dyn FnMut(&NewtonRecord),
) -> Result<IndirectSolution, ShootingError> {
    let started = Instant::now();
    let mut flow = shot_flow(problem, system, &start.shot)?;
    let (x0, xf) = shot_boundary(problem, &start.shot);
    let sequence = &start.sequence;
    let mut integrator = settings.integrator.clone();
    integrator.scale = start.component_scale.clone();
    let mut shooting = ShootingProblem::new(&mut flow, sequence.phases.clone(), x0, xf, integrator);
    shooting.warm_starts = start.warm_starts.clone();
    shooting.row_scale = shooting
        .conditions
        .iter()
        .map(|c| {
            condition_scale(
                problem,
                &start.shot,
                &start.component_scale,
                sequence.final_time,
                c,
            )
        })
        .collect();
    let w0 = shooting.pack(&start.start_values, &sequence.durations());
    let outcome = newton::solve(&mut shooting, &w0, &settings.newton, observer)?;
    let attempt = attempt_from(
        outcome,
        &shooting,
        sequence,
        start.component_scale.clone(),
        start.warm_starts.clone(),
        w0,
    );
    drop(shooting);
    let (iterations, statistics) = (attempt.iterations, attempt.statistics);
    finish(
        problem,
        &mut flow,
        attempt,
        Vec::new(),
        iterations,
        statistics,
        settings,
        started,
    )
}
