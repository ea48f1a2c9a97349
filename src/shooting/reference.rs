//! The problem file's `[reference]` checked by the indirect method, not copied.
//!
//! Two things are checked. First, the published numbers (T, switching times, a table of
//! states and costates) against the polished extremal, through [`super::source::IndirectSource`]: every
//! value is compared with the file's tolerance, every table entry with its printed precision.
//! Second, the published structure (`[reference.structure]`, e.g. the paper's (18)): it is
//! shot as it stands, from the published switching times. If its conditions cannot all be
//! met (the system is overdetermined, or Newton ends at a least-squares point), each
//! condition in turn is left out and the rest solved exactly: the value the left-out
//! condition then takes says by how much the structure misses it, and the solution is what the
//! published structure really implies (its exact T and switching times).

use super::attempt::{names, shot_boundary, Attempt, ShootOptions, Shot};
use super::equations::{Condition, ShootingProblem};
use super::error::{SetupError, ShootingError};
use super::flow::Flow;
use super::sequence::PhaseSequence;
use crate::problem::{Problem, ReferenceArc};
use crate::structure::{Arc, ArcKind, ControlStructure};
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

/// One condition left out of an unmeetable reference structure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DroppedCondition {
    /// The condition, in words.
    pub condition: String,
    /// Its kind: `final_state`, `transversality`, `terminal`, `hamiltonian`, `switch` or
    /// `singular_entry`.
    pub kind: String,
    /// Whether the others could be met exactly.
    pub converged: bool,
    /// The left-out condition's value there (λ0 = -1): how much the structure misses it.
    pub missed_by: f64,
    /// T of that solution.
    pub final_time: f64,
    /// Its switching times per shot control.
    pub switching_times: IndexMap<String, Vec<f64>>,
}

/// The published structure, shot as it stands.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceStructureCheck {
    /// Per shot control, its published arcs in words.
    pub structure: IndexMap<String, Vec<String>>,
    /// Unknowns and conditions of its shooting problem.
    pub unknowns: usize,
    /// See `unknowns`.
    pub conditions: usize,
    /// Whether every condition was met (the structure is an extremal).
    pub extremal: bool,
    /// Largest residual of the least-squares solution (0 when met).
    pub least_squares_residual: f64,
    /// When not met: each non-continuity condition left out in turn.
    pub dropped: Vec<DroppedCondition>,
}

/// The published structure as a phase sequence of the shot controls, or why there is none.
fn reference_sequence(
    problem: &Problem,
    flow: &Flow,
    collapse: f64,
) -> Result<PhaseSequence, SetupError> {
    let final_time = problem
        .reference
        .as_ref()
        .and_then(|r| r.final_time)
        .ok_or(SetupError::NoReferenceTime)?;
    let r = problem
        .reference
        .as_ref()
        .ok_or(SetupError::NoReferenceTime)?;
    let mut structures = Vec::new();
    for &k in &flow.variables.controls {
        let name = &problem.controls[k].name;
        let arcs = r
            .structure
            .get(name)
            .ok_or_else(|| SetupError::MissingReferenceArcs(name.clone()))?;
        // A boundary arc is not shot yet (its control law and multiplier are not in the
        // shooting equations): refused by name, as the polish refuses one it detects.
        if let Some(ReferenceArc::Boundary(c)) =
            arcs.iter().find(|a| matches!(a, ReferenceArc::Boundary(_)))
        {
            return Err(SetupError::BoundaryArc {
                control: name.clone(),
                constraint: c.clone().unwrap_or_else(|| "a state constraint".into()),
            });
        }
        let times = r.switching_times.get(name).cloned().unwrap_or_default();
        if times.len() + 1 != arcs.len() {
            return Err(SetupError::SwitchCount {
                control: name.clone(),
                arcs: arcs.len(),
                needed: arcs.len() - 1,
            });
        }
        let mut edges = vec![0.0];
        edges.extend(&times);
        edges.push(final_time);
        let list = arcs
            .iter()
            .enumerate()
            .map(|(j, a)| {
                let (kind, bound) = match a {
                    ReferenceArc::Bang(b) => (ArcKind::Bang, Some(*b)),
                    ReferenceArc::Singular => (ArcKind::Singular, None),
                    ReferenceArc::Interior => (ArcKind::Interior, None),
                    ReferenceArc::Saturated => (ArcKind::Saturated, None),
                    ReferenceArc::Coast => (ArcKind::Coast, None),
                    ReferenceArc::Free | ReferenceArc::Boundary(_) => (ArcKind::Free, None),
                };
                Arc {
                    kind,
                    bound,
                    start: edges[j],
                    end: edges[j + 1],
                    intervals: (0, 0),
                    constraint: None,
                }
            })
            .collect();
        structures.push(ControlStructure {
            name: name.clone(),
            arcs: list,
            switching_times: times,
        });
    }
    let refs: Vec<&ControlStructure> = structures.iter().collect();
    PhaseSequence::from_structure(&refs, &[], final_time, collapse * final_time)
}

/// Shoots the published structure of the shot controls, quietly and outside the totals;
/// `None` when the file has none.
pub(super) fn check_reference_structure(
    shot: &mut Shot,
) -> Option<Result<ReferenceStructureCheck, ShootingError>> {
    let r = shot.problem.reference.as_ref()?;
    if r.structure.is_empty() {
        return None;
    }
    Some(shot.quietly(run))
}

/// The published structure shot as it stands; when it is no extremal, each condition but
/// continuity left out in turn.
fn run(shot: &mut Shot) -> Result<ReferenceStructureCheck, ShootingError> {
    let problem = shot.problem;
    let sequence = reference_sequence(problem, &shot.flow, shot.settings.collapse)?;
    let r = problem
        .reference
        .as_ref()
        .ok_or(SetupError::NoReferenceTime)?;
    let structure: IndexMap<String, Vec<String>> = (shot.flow.variables.controls.iter())
        .map(|&k| {
            let name = problem.controls[k].name.clone();
            let arcs = r.structure[&name]
                .iter()
                .map(ReferenceArc::describe)
                .collect();
            (name, arcs)
        })
        .collect();
    let attempt = shot.attempt(&sequence, ShootOptions::default())?;
    let shooting = full_problem(shot, &sequence);
    let conditions = shooting.conditions.clone();
    let unknowns = shooting.unknowns();
    drop(shooting);
    let mut check = ReferenceStructureCheck {
        structure,
        unknowns,
        conditions: conditions.len(),
        extremal: attempt.converged,
        least_squares_residual: if attempt.converged {
            0.0
        } else {
            attempt.residual
        },
        dropped: Vec::new(),
    };
    if attempt.converged {
        return Ok(check);
    }
    for (i, condition) in conditions.iter().enumerate() {
        if matches!(condition, Condition::Continuity { .. }) {
            continue;
        }
        let dropped = leave_out(shot, &sequence, &attempt, i, condition)?;
        check.dropped.push(dropped);
    }
    Ok(check)
}

/// The shooting problem of `sequence` with every condition, unscaled.
fn full_problem<'s>(shot: &'s mut Shot, sequence: &PhaseSequence) -> ShootingProblem<'s> {
    let (x0, xf) = shot_boundary(shot.problem, &shot.flow.variables);
    let integrator = shot.settings.integrator.clone();
    ShootingProblem::new(&mut shot.flow, sequence.phases.clone(), x0, xf, integrator)
}

/// Condition `i` left out: the others solved from the least-squares point of `attempt`, and
/// the value condition `i` then takes (how much the published structure misses it).
fn leave_out(
    shot: &mut Shot,
    sequence: &PhaseSequence,
    attempt: &Attempt,
    i: usize,
    condition: &Condition,
) -> Result<DroppedCondition, ShootingError> {
    let problem = shot.problem;
    let options = ShootOptions {
        start: Some(&attempt.unknowns),
        skip: Some(i),
    };
    let reduced = shot.attempt(sequence, options)?;
    let (state_names, costate_names) = names(problem, &shot.flow.variables);
    let mut full = full_problem(shot, sequence);
    let description = full.describe(i, &state_names, &costate_names, &reduced.sequence.starts);
    full.warm_starts = reduced.warm_starts.clone();
    let missed_by = full
        .evaluate(&reduced.unknowns, false)
        .map(|(res, _)| res[i])
        .unwrap_or(f64::NAN);
    drop(full);
    let switching_times = (shot.flow.variables.controls.iter())
        .enumerate()
        .map(|(local, &k)| {
            let arcs = reduced.sequence.control_arcs(local);
            (
                problem.controls[k].name.clone(),
                arcs.iter().skip(1).map(|a| a.1).collect(),
            )
        })
        .collect();
    Ok(DroppedCondition {
        condition: description,
        kind: condition_kind(condition).into(),
        converged: reduced.converged,
        missed_by,
        final_time: reduced.sequence.final_time,
        switching_times,
    })
}

/// The kind of a condition as `DroppedCondition::kind` names it.
fn condition_kind(condition: &Condition) -> &'static str {
    match condition {
        Condition::FinalState(_) => "final_state",
        Condition::Transversality(_) => "transversality",
        Condition::Terminal(_) => "terminal",
        Condition::Hamiltonian => "hamiltonian",
        Condition::Switch { .. } => "switch",
        Condition::SingularEntry { .. } => "singular_entry",
        Condition::BoundaryEntry { .. } => "boundary_entry",
        Condition::Continuity { .. } => "continuity",
    }
}
