//! The indirect polish: multiple shooting of the maximum principle on the detected arc
//! structure, its repair, and the verification certificate (numerics notes §6-§7).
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
//! bounds are tried and the one that converges with a positive duration is kept. When a phase
//! collapses to zero length, it is removed and the problem solved again. Every change is
//! reported. The certificate ([`certificate`]) then checks the extremal on a dense grid.

pub mod certificate;
pub mod dop853;
mod dop853_tableau;
pub mod equations;
pub mod flow;
pub mod functions;
pub mod newton;
pub mod reference;
mod repair;
pub mod sequence;

use crate::pmp::PontryaginSystem;
use crate::problem::Problem;
use crate::scp::Trajectory;
use crate::structure::{CostateEstimate, StructureAnalysis};
use certificate::{certify, CertificateCheck, CertificateTolerances, PhaseSamples};
use dop853::{Settings, Statistics};
use equations::{Condition, ShootingProblem};
use flow::Flow;
use functions::ShotVariables;
use newton::{NewtonRecord, NewtonSettings};
use sequence::PhaseSequence;
use std::time::Instant;

/// Settings of the polish.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShootingSettings {
    /// Integrator tolerances.
    pub integrator: Settings,
    /// Newton (Levenberg–Marquardt) settings.
    pub newton: NewtonSettings,
    /// At most this many structure changes.
    pub repair_rounds: usize,
    /// Length of an inserted bang arc's first guess, relative to T.
    pub inserted_arc: f64,
    /// A phase shorter than this (relative to T) has collapsed.
    pub collapse: f64,
    /// Grid points of the certificate and of the fine output.
    pub grid_points: usize,
    /// The certificate's tolerances.
    pub tolerances: CertificateTolerances,
    /// Shoot the problem file's `[reference] structure` as well (off for timing the polish).
    pub check_reference: bool,
}

impl Default for ShootingSettings {
    fn default() -> ShootingSettings {
        ShootingSettings {
            integrator: Settings {
                rtol: 1e-12,
                atol: 1e-14,
                ..Settings::default()
            },
            newton: NewtonSettings::default(),
            repair_rounds: 4,
            inserted_arc: 1e-4,
            collapse: 1e-9,
            grid_points: 2000,
            tolerances: CertificateTolerances::default(),
            check_reference: true,
        }
    }
}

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
    pub reason: String,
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
    pub repairs: Vec<String>,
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
    pub reference_structure: Option<Result<reference::ReferenceStructureCheck, String>>,
    /// Wall time in seconds.
    pub wall_time: f64,
}

impl IndirectSolution {
    /// Junction times of shot control `k`.
    pub fn switching_times(&self, k: usize) -> Vec<f64> {
        let arcs = self.sequence.control_arcs(k);
        arcs.iter().skip(1).map(|a| a.1).collect()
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

/// The direct solution the polish starts from.
pub struct DirectGuess<'a> {
    /// States and controls on the mesh.
    pub trajectory: &'a Trajectory,
    /// Costates on the same mesh (any normalisation; rescaled to λ0 = -1 here).
    pub costates: &'a CostateEstimate,
}

impl DirectGuess<'_> {
    /// The mesh interval containing `t` and the position in it, in [0, 1].
    fn locate(&self, t: f64) -> (usize, f64) {
        let tr = self.trajectory;
        let s = (t / tr.final_time).clamp(0.0, 1.0);
        let k = tr.s.partition_point(|&sk| sk <= s).clamp(1, tr.s.len() - 1) - 1;
        (k, ((s - tr.s[k]) / (tr.s[k + 1] - tr.s[k])).clamp(0.0, 1.0))
    }

    fn state(&self, i: usize, t: f64) -> f64 {
        let tr = self.trajectory;
        let (k, w) = self.locate(t);
        (1.0 - w) * tr.states[k][i] + w * tr.states[k + 1][i]
    }

    fn control(&self, k: usize, t: f64) -> f64 {
        let tr = self.trajectory;
        let (j, _) = self.locate(t);
        // The interval average: node values of a control ring on singular arcs.
        0.5 * (tr.controls[j][k] + tr.controls[j + 1][k])
    }

    fn costate(&self, i: usize, t: f64) -> f64 {
        // λ0 = -1: divide by -λ0 of the estimate.
        self.costates.at(i, t) / -self.costates.lambda0
    }
}

/// Polishes the structure `analysis` of `problem` from the direct `guess`.
pub fn polish(
    problem: &Problem,
    system: &PontryaginSystem,
    analysis: &StructureAnalysis,
    guess: &DirectGuess,
    settings: &ShootingSettings,
    observer: &mut dyn FnMut(&NewtonRecord),
) -> Result<IndirectSolution, String> {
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
    let structures: Vec<_> = shot
        .controls
        .iter()
        .map(|&k| &analysis.controls[k])
        .collect();
    let final_time = guess.trajectory.final_time;
    let sequence = PhaseSequence::from_structure(&structures, final_time, 1e-9 * final_time)?;
    let first = shoot(problem, &mut flow, &sequence, guess, settings, observer)?;
    let mut totals = repair::Totals {
        iterations: first.iterations,
        statistics: first.statistics,
    };
    let (attempt, repairs) = repair::repair(
        problem,
        &mut flow,
        first,
        guess,
        settings,
        observer,
        &mut totals,
    )?;
    let (iterations, statistics) = (totals.iterations, totals.statistics);
    let _ = sequence;
    let reference_structure = if settings.check_reference {
        reference::check_reference_structure(problem, &mut flow, guess, settings)
    } else {
        None
    };
    let mut solution = finish(
        problem, &mut flow, attempt, repairs, iterations, statistics, settings, started,
    )?;
    solution.reference_structure = reference_structure;
    solution.wall_time = started.elapsed().as_secs_f64();
    Ok(solution)
}

fn add(total: &mut Statistics, more: &Statistics) {
    total.steps += more.steps;
    total.rejected += more.rejected;
    total.evaluations += more.evaluations;
}

/// One solve of one phase sequence.
struct Attempt {
    sequence: PhaseSequence,
    unknowns: Vec<f64>,
    residual: f64,
    residuals: Vec<f64>,
    converged: bool,
    reason: String,
    iterations: usize,
    records: Vec<NewtonRecord>,
    statistics: Statistics,
    row_scale: Vec<f64>,
    /// The typical magnitude of every component of z (the integrator's scale).
    component_scale: Vec<f64>,
    /// Interior-arc starting values per phase (from the direct solution).
    warm_starts: Vec<Vec<f64>>,
    /// The sequence as given and the unknowns Newton started from (the direct guess).
    given: PhaseSequence,
    initial_unknowns: Vec<f64>,
}

/// Names of the shot states and of their costates.
fn names(problem: &Problem, shot: &ShotVariables) -> (Vec<String>, Vec<String>) {
    (
        shot.states
            .iter()
            .map(|&i| problem.states[i].name.clone())
            .collect(),
        shot.states
            .iter()
            .map(|&i| crate::pmp::costate_name(&problem.states[i].name, problem.states[i].kind))
            .collect(),
    )
}

fn shot_boundary(problem: &Problem, shot: &ShotVariables) -> (Vec<f64>, Vec<Option<f64>>) {
    (
        shot.states.iter().map(|&i| problem.initial[i]).collect(),
        shot.states
            .iter()
            .map(|&i| problem.final_state[i])
            .collect(),
    )
}

/// The typical magnitude of every component of `z = (x, λ)` of the shot subsystem: its
/// largest value on the direct solution (states and costates at the mesh nodes, λ0 = -1) and
/// at the phase starts. Each changes with the units exactly as its component does, so the
/// scaled shooting problem does not depend on them; 1 for a component that is zero
/// throughout.
fn component_scales(guess: &DirectGuess, shot: &ShotVariables, starts: &[Vec<f64>]) -> Vec<f64> {
    let n = shot.n();
    let mut scale = vec![0.0f64; 2 * n];
    for z in starts {
        for (c, v) in z.iter().enumerate() {
            scale[c] = scale[c].max(v.abs());
        }
    }
    let tr = guess.trajectory;
    for (k, s) in tr.s.iter().enumerate() {
        let t = s * tr.final_time;
        for (c, &i) in shot.states.iter().enumerate() {
            scale[c] = scale[c].max(tr.states[k][i].abs());
            scale[n + c] = scale[n + c].max(guess.costate(i, t).abs());
        }
    }
    scale
        .into_iter()
        .map(|s| if s.is_finite() && s > 0.0 { s } else { 1.0 })
        .collect()
}

/// The magnitude that condition `c`'s residual is divided by: the component's scale for
/// continuity, final states and transversality; 1 for H (dimensionless with λ0 = -1); for a
/// switching function `νᵏ = ∂H/∂uₖ` the reciprocal of half the control's range (`νᵏ Δu` is a
/// term of H), and for its j-th derivative that over `T^j`.
fn condition_scale(
    problem: &Problem,
    shot: &ShotVariables,
    scale: &[f64],
    time_scale: f64,
    c: &Condition,
) -> f64 {
    let n = shot.n();
    let control_scale = |k: usize| {
        let c = &problem.controls[shot.controls[k]];
        let half = 0.5 * (c.max - c.min);
        if half.is_finite() && half > 0.0 {
            1.0 / half
        } else {
            1.0
        }
    };
    let time = if time_scale.is_finite() && time_scale > 0.0 {
        time_scale
    } else {
        1.0
    };
    match *c {
        Condition::Continuity { component, .. } => scale[component],
        Condition::FinalState(i) => scale[i],
        Condition::Transversality(i) => scale[n + i],
        Condition::Hamiltonian => 1.0,
        Condition::Switch { control, .. } => control_scale(control),
        Condition::SingularEntry {
            control,
            derivative,
            ..
        } => control_scale(control) / time.powi(derivative as i32),
    }
}

/// Options of one solve: start from these unknowns instead of the direct guess, and leave
/// out condition `skip` (both for the reference check's leave-one-out).
#[derive(Clone, Copy, Default)]
struct ShootOptions<'s> {
    start: Option<&'s [f64]>,
    skip: Option<usize>,
}

fn shoot(
    problem: &Problem,
    flow: &mut Flow,
    sequence: &PhaseSequence,
    guess: &DirectGuess,
    settings: &ShootingSettings,
    observer: &mut dyn FnMut(&NewtonRecord),
) -> Result<Attempt, String> {
    shoot_with(
        problem,
        flow,
        sequence,
        guess,
        settings,
        observer,
        ShootOptions::default(),
    )
}

fn shoot_with(
    problem: &Problem,
    flow: &mut Flow,
    sequence: &PhaseSequence,
    guess: &DirectGuess,
    settings: &ShootingSettings,
    observer: &mut dyn FnMut(&NewtonRecord),
    options: ShootOptions,
) -> Result<Attempt, String> {
    let shot = flow.variables.clone();
    let (x0, xf) = shot_boundary(problem, &shot);
    let starts: Vec<Vec<f64>> = sequence
        .starts
        .iter()
        .enumerate()
        .map(|(j, &t)| {
            let mut z: Vec<f64> = if j == 0 {
                x0.clone()
            } else {
                shot.states.iter().map(|&i| guess.state(i, t)).collect()
            };
            z.extend(shot.states.iter().map(|&i| guess.costate(i, t)));
            z
        })
        .collect();
    let warm: Vec<Vec<f64>> = sequence
        .starts
        .iter()
        .map(|&t| shot.controls.iter().map(|&k| guess.control(k, t)).collect())
        .collect();
    let scale = component_scales(guess, &shot, &starts);
    let time_scale = sequence.durations().iter().sum::<f64>();
    let mut integrator = settings.integrator.clone();
    integrator.scale = scale.clone();
    let mut shooting = ShootingProblem::new(flow, sequence.phases.clone(), x0, xf, integrator);
    shooting.warm_starts = warm.clone();
    shooting.row_scale = shooting
        .conditions
        .iter()
        .map(|c| condition_scale(problem, &shot, &scale, time_scale, c))
        .collect();
    if let Some(i) = options.skip {
        shooting.conditions.remove(i);
        shooting.row_scale.remove(i);
    }
    let w0 = match options.start {
        Some(w) => w.to_vec(),
        None => shooting.pack(&starts, &sequence.durations()),
    };
    let outcome = newton::solve(&mut shooting, &w0, &settings.newton, observer)?;
    let initial_unknowns = w0;
    let (_, durations) = shooting.unpack(&outcome.unknowns);
    let mut starts_out = vec![0.0];
    for d in &durations[..durations.len() - 1] {
        starts_out.push(starts_out.last().copied().unwrap_or(0.0) + d);
    }
    let solved = PhaseSequence {
        phases: sequence.phases.clone(),
        starts: starts_out,
        final_time: durations.iter().sum(),
    };
    Ok(Attempt {
        sequence: solved,
        residual: outcome.residual.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        residuals: outcome.residual.clone(),
        unknowns: outcome.unknowns,
        converged: outcome.converged,
        reason: outcome.reason,
        iterations: outcome.iterations,
        records: outcome.records,
        statistics: shooting.statistics,
        row_scale: shooting.row_scale.clone(),
        component_scale: scale,
        warm_starts: warm,
        given: sequence.clone(),
        initial_unknowns,
    })
}

#[allow(clippy::too_many_arguments)]
fn finish(
    problem: &Problem,
    flow: &mut Flow,
    attempt: Attempt,
    repairs: Vec<String>,
    iterations: usize,
    mut statistics: Statistics,
    settings: &ShootingSettings,
    started: Instant,
) -> Result<IndirectSolution, String> {
    let shot = flow.variables.clone();
    let (x0, xf) = shot_boundary(problem, &shot);
    let mut integrator = settings.integrator.clone();
    integrator.scale = attempt.component_scale.clone();
    let mut shooting =
        ShootingProblem::new(flow, attempt.sequence.phases.clone(), x0, xf, integrator);
    shooting.row_scale = attempt.row_scale.clone();
    shooting.warm_starts = attempt.warm_starts.clone();
    let sweep = shooting.sweep(&attempt.unknowns, false, true)?;
    add(&mut statistics, &shooting.statistics);
    let (state_names, costate_names) = names(problem, &shot);
    let mut conditions: Vec<ConditionResidual> = attempt
        .residuals
        .iter()
        .enumerate()
        .map(|(i, &r)| ConditionResidual {
            condition: shooting.describe(i, &state_names, &costate_names, &attempt.sequence.starts),
            residual: r,
        })
        .collect();
    let boundary = shooting
        .conditions
        .iter()
        .zip(&attempt.residuals)
        .filter(|(c, _)| matches!(c, Condition::FinalState(_) | Condition::Transversality(_)))
        .fold(0.0f64, |m, (_, r)| m.max(r.abs()));
    let continuity = shooting
        .conditions
        .iter()
        .zip(&attempt.residuals)
        .filter(|(c, _)| matches!(c, Condition::Continuity { .. }))
        .fold(0.0f64, |m, (_, r)| m.max(r.abs()));
    let size = (shooting.unknowns(), shooting.conditions.len());
    drop(shooting);
    conditions.sort_by(|a, b| b.residual.abs().total_cmp(&a.residual.abs()));
    // The dense grid: points in proportion to each phase's length, at least 8 per phase.
    let t_final = attempt.sequence.final_time;
    let mut samples = Vec::new();
    for (j, dense) in sweep.dense.iter().enumerate() {
        let (a, b) = dense.span();
        let count = ((settings.grid_points as f64 * (b - a) / t_final).ceil() as usize).max(8);
        let mut times = Vec::with_capacity(count + 1);
        let mut values = Vec::with_capacity(count + 1);
        for i in 0..=count {
            let t = a + (b - a) * i as f64 / count as f64;
            let mut z = vec![0.0; dense.components()];
            dense.evaluate(t, &mut z);
            times.push(t);
            values.push(z);
        }
        let _ = j;
        samples.push(PhaseSamples { times, values });
    }
    // Interior controls are followed by continuation along the grid, from the direct
    // solution's value at each phase start.
    let mut sample_controls = Vec::new();
    let mut sample_switching = Vec::new();
    let mut sample_hamiltonian = Vec::new();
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
        sample_controls.push(us);
        sample_switching.push(nus);
        sample_hamiltonian.push(hs);
    }
    let certificate = if attempt.converged {
        certify(
            flow,
            &attempt.sequence,
            &samples,
            &attempt.warm_starts,
            boundary,
            continuity,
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
        newton_iterations: iterations,
        records: attempt.records,
        integrator: statistics,
        repairs,
        certificate,
        samples,
        dense: sweep.dense,
        sample_controls,
        sample_switching,
        sample_hamiltonian,
        reference_structure: None,
        wall_time: started.elapsed().as_secs_f64(),
    })
}
