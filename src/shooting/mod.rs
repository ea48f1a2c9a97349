//! The indirect polish: multiple shooting of the maximum principle on the detected arc
//! structure, its repair, and the verification certificate (docs/numerics.md §6-§7).
//!
//! The direct solution fixes the structure (which arcs, in which order) and gives the initial
//! guess: states and costates at the phase starts, phase durations. The shooting problem of
//! that structure ([`equations`]) is solved by Levenberg–Marquardt ([`newton`]) with exact
//! Jacobians from the variational equations, integrated by DOP853 ([`dop853`]). Only the
//! critical independent subsystem is shot (paper §4): the others' controls stay free.
//!
//! Structure repair: when the shooting problem of the direct structure has no solution (its
//! least-squares residual stays above the tolerance) and a singular arc starts at t = 0, the
//! initial state is not on the singular surface, so a short bang arc must come first; both
//! bounds are tried and, of those that converge with a first phase longer than the collapse
//! tolerance, the one with the smaller T is kept. When a phase
//! collapses to zero length, it is removed and the problem solved again. Every change is
//! reported. The certificate ([`certificate`]) then checks the extremal on a dense grid.

mod attempt;
pub mod certificate;
mod conditions;
mod continuation;
mod describe;
pub mod dop853;
mod dop853_tableau;
pub mod equations;
mod error;
pub mod flow;
pub mod functions;
mod limits;
pub mod newton;
pub mod reference;
pub mod repair;
pub mod sequence;
pub mod source;
pub mod target;

pub use attempt::{DirectGuess, ShootingSettings};
pub use continuation::{continue_extremal, Continued, ExtremalStart};
pub use error::{SetupError, ShootingError, TapeRole};
pub use newton::LmStop;

use crate::pmp::PontryaginSystem;
use crate::problem::Problem;
use crate::structure::{ArcKind, StructureAnalysis};
use attempt::{add, names, shot_boundary, Attempt, Shot, Totals};
use certificate::{certify, CertificateCheck, PhaseSamples};
use dop853::Statistics;
use equations::{Condition, ShootingProblem};
use flow::{ControlMode, Flow};
use functions::ShotVariables;
use newton::{NewtonObserver, NewtonRecord};
use sequence::PhaseSequence;
use std::time::Instant;

/// The residual of one condition at the end.
#[derive(Clone, Debug, PartialEq)]
pub struct ConditionResidual {
    /// In words.
    pub condition: String,
    /// Scaled residual.
    pub residual: f64,
}

/// The polished solution.
pub struct IndirectSolution {
    /// Whether the shooting problem was solved to the tolerance.
    pub converged: bool,
    /// Why the last Newton iteration stopped.
    pub reason: LmStop,
    /// T.
    pub final_time: f64,
    /// The phases, with their start times.
    pub sequence: PhaseSequence,
    /// The shot subsystem.
    pub shot: ShotVariables,
    /// `z = (x, λ)` at every phase start.
    pub start_values: Vec<Vec<f64>>,
    /// Largest scaled residual.
    pub residual: f64,
    /// Every condition's residual, largest first.
    pub conditions: Vec<ConditionResidual>,
    /// Unknowns and conditions of the last shooting problem.
    pub size: (usize, usize),
    /// Newton iterations of all attempts.
    pub newton_iterations: usize,
    /// The iterations of the last attempt.
    pub records: Vec<NewtonRecord>,
    /// Integrator statistics of all attempts.
    pub integrator: Statistics,
    /// The structure changes, in words.
    pub repairs: Vec<repair::Repair>,
    /// The certificate (empty when not converged), failed checks first.
    pub certificate: Vec<CertificateCheck>,
    /// The dense grid: per phase, times and `z`.
    pub samples: Vec<PhaseSamples>,
    /// The continuous solution: DOP853's dense output of `z` per phase.
    pub dense: Vec<dop853::DenseOutput>,
    /// Controls on the grid, per phase and sample.
    pub sample_controls: Vec<Vec<Vec<f64>>>,
    /// Switching functions on the grid, per phase and sample.
    pub sample_switching: Vec<Vec<Vec<f64>>>,
    /// H on the grid.
    pub sample_hamiltonian: Vec<Vec<f64>>,
    /// The published structure of `[reference.structure]`, shot as it stands (None without
    /// one; Err when it could not be set up).
    pub reference_structure: Option<Result<reference::ReferenceStructureCheck, ShootingError>>,
    /// The typical magnitude of every component of `z` (the integrator's and the conditions'
    /// scale), kept so that a neighbouring problem can be shot on the same scale.
    pub component_scale: Vec<f64>,
    /// Interior-arc starting values of the controls per phase.
    pub warm_starts: Vec<Vec<f64>>,
    /// The multipliers `μ` of the terminal constraints in `λ(T) = Σ μⱼ ∇gⱼ` (λ0 = -1; empty
    /// without a target manifold).
    pub terminal_multipliers: Vec<f64>,
    /// Wall time in seconds.
    pub wall_time: f64,
}

impl IndirectSolution {
    /// Junction times of shot control `k`.
    pub fn switching_times(&self, k: usize) -> Vec<f64> {
        let arcs = self.sequence.control_arcs(k);
        arcs.iter().skip(1).map(|a| a.1).collect()
    }

    /// The arcs of shot control `k`: kind, bound, start and end. A singular arc of a norm
    /// group whose control vanishes on every grid sample (`‖u_g‖ ≤ 1e-9 F`) is a coast.
    pub fn arcs(&self, problem: &Problem, k: usize) -> Vec<(ArcKind, Option<f64>, f64, f64)> {
        let global = self.shot.controls[k];
        let group = problem
            .norm_groups
            .iter()
            .find(|g| g.controls.contains(&global));
        (self.sequence.control_arcs(k).into_iter())
            .map(|(mode, start, end)| {
                let kind = match (mode, group) {
                    (ControlMode::Singular, Some(g)) if self.vanishes(g, start, end) => {
                        ArcKind::Coast
                    }
                    _ => mode.arc_kind(),
                };
                (kind, mode.bound(), start, end)
            })
            .collect()
    }

    /// Whether the controls of group `g` vanish on the grid samples of `[start, end]`.
    fn vanishes(&self, g: &crate::problem::NormGroup, start: f64, end: f64) -> bool {
        let local: Vec<usize> = (g.controls.iter())
            .filter_map(|c| self.shot.controls.iter().position(|s| s == c))
            .collect();
        let phases = (0..self.sequence.phases.len())
            .filter(|&j| self.sequence.starts[j] >= start && self.sequence.end(j) <= end);
        phases
            .flat_map(|j| self.sample_controls.get(j).into_iter().flatten())
            .all(|u| local.iter().map(|&k| u[k] * u[k]).sum::<f64>().sqrt() <= 1e-9 * g.max)
    }

    /// `z = (x, λ)` of the shot subsystem at time `t` (clamped to [0, T]); at a phase
    /// boundary the later phase's value.
    pub fn state_costate_at(&self, t: f64) -> Vec<f64> {
        let t = t.clamp(0.0, self.final_time);
        let j = self
            .sequence
            .starts
            .partition_point(|&s| s <= t)
            .saturating_sub(1)
            .min(self.dense.len().saturating_sub(1));
        let mut z = vec![0.0; 2 * self.shot.n()];
        if let Some(d) = self.dense.get(j) {
            d.evaluate(t, &mut z);
        }
        z
    }

    /// Whether every certificate check passed (false when there is none).
    pub fn certified(&self) -> bool {
        !self.certificate.is_empty() && self.certificate.iter().all(|c| c.passed)
    }
}

/// Polishes the structure `analysis` of `problem` from the direct `guess`; `settings` are
/// checked first ([`ShootingSettings::validate`]), so the public entry point takes no setting
/// out of its range.
pub fn polish(
    problem: &Problem,
    system: &PontryaginSystem,
    analysis: &StructureAnalysis,
    guess: &DirectGuess,
    settings: &ShootingSettings,
    observer: &mut dyn NewtonObserver,
) -> Result<IndirectSolution, ShootingError> {
    settings.validate().map_err(ShootingError::Settings)?;
    let started = Instant::now();
    // The union of the critical subsystems (ties are all shot); the whole system when the
    // analysis marked none.
    let mut critical: (Vec<usize>, Vec<usize>) = (Vec::new(), Vec::new());
    for s in analysis.subsystems.iter().filter(|s| s.critical) {
        critical.0.extend(&s.states);
        critical.1.extend(&s.controls);
    }
    if critical.0.is_empty() {
        critical = (
            (0..problem.states.len()).collect(),
            (0..problem.controls.len()).collect(),
        );
    }
    critical.0.sort_unstable();
    critical.1.sort_unstable();
    let shot = ShotVariables {
        states: critical.0,
        controls: critical.1,
    };
    let flow = shot_flow(problem, system, &shot)?;
    let constraints: Vec<String> = (flow.state_constraints().iter())
        .map(|c| c.name.clone())
        .collect();
    let structures: Vec<_> = shot
        .controls
        .iter()
        .map(|&k| &analysis.controls[k])
        .collect();
    let final_time = guess.trajectory.final_time;
    let merge = settings.collapse * final_time;
    let sequence = PhaseSequence::from_structure(&structures, &constraints, final_time, merge)?;
    check_boundary_arcs(&flow, &sequence, &structures, &constraints)?;
    let mut context = Shot::new(problem, flow, guess, settings, observer);
    let first = context.solve(&sequence)?;
    let (attempt, repairs) = repair::repair(&mut context, first)?;
    let reference_structure = if settings.check_reference {
        reference::check_reference_structure(&mut context)
    } else {
        None
    };
    let mut solution = finish(
        (problem, settings),
        &mut context.flow,
        attempt,
        repairs,
        &context.totals,
        started,
    )?;
    solution.reference_structure = reference_structure;
    solution.wall_time = started.elapsed().as_secs_f64();
    Ok(solution)
}

/// The flow of the maximum principle on the shot subsystem, with the controls' names and
/// bounds of `problem`.
fn shot_flow(
    problem: &Problem,
    system: &PontryaginSystem,
    shot: &ShotVariables,
) -> Result<Flow, SetupError> {
    let names: Vec<String> = shot
        .controls
        .iter()
        .map(|&k| problem.controls[k].name.clone())
        .collect();
    let bounds = shot
        .controls
        .iter()
        .map(|&k| (problem.controls[k].min, problem.controls[k].max))
        .collect();
    let mut flow = Flow::new(system, shot.clone(), names, bounds)?;
    // Every flow carries the state constraints: the polish and a sweep's continuation alike
    // shoot their boundary arcs and certify `g ≤ 0`.
    let constraints: Vec<String> = (system.state_constraints.iter())
        .map(|a| crate::structure::boundary::constraint_name(problem, &a.source))
        .collect();
    flow.set_state_constraints(flow::boundary_arc::constraint_tapes(
        system,
        shot,
        &constraints,
    )?);
    Ok(flow)
}

/// The polished solution of the last `attempt`: its conditions' residuals, the dense grid
/// with controls, switching functions and H on it, and (when converged) the certificate.
/// `totals` are the iterations and integrator statistics of every solve that led to it.
fn finish(
    (problem, settings): (&Problem, &ShootingSettings),
    flow: &mut Flow,
    attempt: Attempt,
    repairs: Vec<repair::Repair>,
    totals: &Totals,
    started: Instant,
) -> Result<IndirectSolution, ShootingError> {
    let mut statistics = totals.statistics;
    let shot = flow.variables.clone();
    let (x0, xf) = shot_boundary(problem, &shot);
    let free: Vec<usize> = (0..xf.len()).filter(|&i| xf[i].is_none()).collect();
    let mut integrator = settings.integrator.clone();
    integrator.scale = attempt.component_scale.clone();
    let mut shooting =
        ShootingProblem::new(flow, attempt.sequence.phases.clone(), x0, xf, integrator);
    shooting.row_scale = attempt.row_scale.clone();
    shooting.warm_starts = attempt.warm_starts.clone();
    let sweep = shooting.sweep(&attempt.unknowns, false, true)?;
    add(&mut statistics, &shooting.statistics);
    let mut conditions = condition_residuals(problem, &shooting, &attempt);
    let residual_bounds = boundary_and_continuity(&shooting, &attempt.residuals);
    let size = (shooting.unknowns(), shooting.conditions.len());
    let terminal_multipliers = shooting.multipliers(&attempt.unknowns);
    drop(shooting);
    conditions.sort_by(|a, b| b.residual.abs().total_cmp(&a.residual.abs()));
    // The dense grid: points in proportion to each phase's length, at least 8 per phase.
    let t_final = attempt.sequence.final_time;
    let samples: Vec<PhaseSamples> = sweep
        .dense
        .iter()
        .map(|dense| PhaseSamples::uniform(dense, settings.grid_points, t_final, 8))
        .collect();
    let on_grid = grid_functions(flow, &attempt, &samples)?;
    let certificate = if attempt.converged {
        certify(
            flow,
            &attempt.sequence,
            &samples,
            &attempt.warm_starts,
            &free,
            residual_bounds,
            &settings.tolerances,
        )?
    } else {
        Vec::new()
    };
    Ok(IndirectSolution {
        converged: attempt.converged,
        reason: attempt.reason,
        final_time: t_final,
        start_values: sweep.starts,
        sequence: attempt.sequence,
        shot,
        residual: attempt.residual,
        conditions,
        size,
        newton_iterations: totals.iterations,
        records: attempt.records,
        integrator: statistics,
        repairs,
        certificate,
        samples,
        dense: sweep.dense,
        sample_controls: on_grid.controls,
        sample_switching: on_grid.switching,
        sample_hamiltonian: on_grid.hamiltonian,
        reference_structure: None,
        component_scale: attempt.component_scale,
        warm_starts: attempt.warm_starts,
        terminal_multipliers,
        wall_time: started.elapsed().as_secs_f64(),
    })
}

/// Every condition of `shooting` with its residual in `attempt`, described in words.
fn condition_residuals(
    problem: &Problem,
    shooting: &ShootingProblem,
    attempt: &Attempt,
) -> Vec<ConditionResidual> {
    let (state_names, costate_names) = names(problem, &shooting.flow.variables);
    attempt
        .residuals
        .iter()
        .enumerate()
        .map(|(i, &r)| ConditionResidual {
            condition: shooting.describe(i, &state_names, &costate_names, &attempt.sequence.starts),
            residual: r,
        })
        .collect()
}

/// The largest `|residual|` of the final conditions (final state, transversality, terminal
/// constraints) and of the continuity conditions.
fn boundary_and_continuity(shooting: &ShootingProblem, residuals: &[f64]) -> (f64, f64) {
    let boundary = largest_residual(shooting, residuals, |c| {
        matches!(
            c,
            Condition::FinalState(_) | Condition::Transversality(_) | Condition::Terminal(_)
        )
    });
    let continuity = largest_residual(shooting, residuals, |c| {
        matches!(c, Condition::Continuity { .. })
    });
    (boundary, continuity)
}

/// The largest `|residual|` of the conditions of `shooting` that `which` selects.
fn largest_residual(
    shooting: &ShootingProblem,
    residuals: &[f64],
    which: impl Fn(&Condition) -> bool,
) -> f64 {
    shooting
        .conditions
        .iter()
        .zip(residuals)
        .filter(|(c, _)| which(c))
        .fold(0.0f64, |m, (_, r)| m.max(r.abs()))
}

/// Controls, switching functions and H at the grid samples, per phase and sample.
struct GridFunctions {
    controls: Vec<Vec<Vec<f64>>>,
    switching: Vec<Vec<Vec<f64>>>,
    hamiltonian: Vec<Vec<f64>>,
}

/// The controls `u(z)`, switching functions `ν = ∂H/∂u` and H at every grid sample; interior
/// controls are followed by continuation along the grid from the direct solution's value at
/// each phase start.
fn grid_functions(
    flow: &mut Flow,
    attempt: &Attempt,
    samples: &[PhaseSamples],
) -> Result<GridFunctions, ShootingError> {
    let mut out = GridFunctions {
        controls: Vec::new(),
        switching: Vec::new(),
        hamiltonian: Vec::new(),
    };
    for (j, phase) in samples.iter().enumerate() {
        let modes = &attempt.sequence.phases[j];
        if let Some(u) = attempt.warm_starts.get(j) {
            flow.set_warm_start(u);
        }
        let (mut us, mut nus, mut hs) = (Vec::new(), Vec::new(), Vec::new());
        for z in &phase.values {
            us.push(flow.controls(z, modes)?);
            nus.push(flow.function(flow::Function::Switching, z, modes)?.0);
            hs.push(flow.function(flow::Function::Hamiltonian, z, modes)?.0[0]);
        }
        out.controls.push(us);
        out.switching.push(nus);
        out.hamiltonian.push(hs);
    }
    Ok(out)
}

/// Every boundary arc of the sequence is one the polish can shoot: of a constraint with tapes,
/// on the control its law fixes.
fn check_boundary_arcs(
    flow: &Flow,
    sequence: &PhaseSequence,
    structures: &[&crate::structure::ControlStructure],
    constraints: &[String],
) -> Result<(), SetupError> {
    for modes in &sequence.phases {
        for (k, mode) in modes.iter().enumerate() {
            let flow::ControlMode::Boundary(c) = *mode else {
                continue;
            };
            if !flow.has_boundary_arc(c) || flow.boundary_control(c) != Some(k) {
                return Err(SetupError::BoundaryArc {
                    control: structures[k].name.clone(),
                    constraint: constraints[c].clone(),
                });
            }
        }
    }
    Ok(())
}
