//! One shooting attempt on a fixed phase sequence: the unknowns packed from the direct guess
//! (states and costates at the phase starts, phase durations), the conditions scaled to
//! the problem's magnitudes, and Levenberg–Marquardt on them. The polish, the structure
//! repair and the check of a published structure all shoot through one [`Shot`]: the
//! problem, the flow of its shot subsystem, the direct guess, the settings, the observer of
//! Newton's iterations and the running totals, shared instead of passed along.

use super::certificate::CertificateTolerances;
use super::dop853::{Settings, Statistics};
use super::equations::{Condition, ShootingProblem};
use super::error::ShootingError;
use super::flow::Flow;
use super::functions::ShotVariables;
use super::newton::{self, LmStop, NewtonObserver, NewtonRecord, NewtonSettings};
use super::sequence::PhaseSequence;
use crate::direct::{Interruption, Trajectory};
use crate::problem::Problem;
use crate::structure::CostateEstimate;
use std::time::{Duration, Instant};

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
    /// First lengths (relative to T) tried for a bang arc inserted before a singular arc from
    /// t = 0; the converged candidate with the smallest T is kept.
    pub inserted_arc_lengths: Vec<f64>,
    /// A phase shorter than this (relative to T) has collapsed.
    pub collapse: f64,
    /// Grid points of the certificate and of the fine output.
    pub grid_points: usize,
    /// Grid points over the horizon on which the repair looks for wrong-sign switching
    /// functions and singular controls outside their bounds.
    pub repair_grid_points: usize,
    /// The repair takes a bang arc's switching function of the wrong sign as a violation
    /// when its `|νᵏ| / max|νᵏ|` exceeds this (below it: rounding at a junction).
    pub repair_sign_tolerance: f64,
    /// The repair takes a singular control beyond a bound as a violation when it overshoots
    /// by more than this fraction of its range `u_max - u_min`.
    pub repair_bound_margin: f64,
    /// A repaired structure that does not converge replaces an unconverged one only when its
    /// residual is below this fraction of the one before (a clear gain, not noise).
    pub repair_residual_decrease: f64,
    /// The certificate's tolerances.
    pub tolerances: CertificateTolerances,
    /// Shoot the problem file's `[reference] structure` as well (off for timing the polish).
    pub check_reference: bool,
    /// Wall-clock limit of the whole polish in seconds (every shooting solve, repair and
    /// reference check): once spent, the Newton iteration stops with
    /// [`super::newton::LmStop::TimeLimit`] and no further repair is tried.
    pub time_limit: f64,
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
            inserted_arc_lengths: vec![1e-4, 1e-3, 1e-2],
            collapse: 1e-9,
            grid_points: 2000,
            repair_grid_points: 400,
            repair_sign_tolerance: 1e-6,
            repair_bound_margin: 1e-9,
            repair_residual_decrease: 0.5,
            tolerances: CertificateTolerances::default(),
            check_reference: true,
            time_limit: 600.0,
        }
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

    pub(super) fn state(&self, i: usize, t: f64) -> f64 {
        let tr = self.trajectory;
        let (k, w) = self.locate(t);
        (1.0 - w) * tr.states[k][i] + w * tr.states[k + 1][i]
    }

    pub(super) fn control(&self, k: usize, t: f64) -> f64 {
        let tr = self.trajectory;
        let (j, _) = self.locate(t);
        // The interval average: node values of a control ring on singular arcs.
        0.5 * (tr.controls[j][k] + tr.controls[j + 1][k])
    }

    pub(super) fn costate(&self, i: usize, t: f64) -> f64 {
        // λ0 = -1: divide by -λ0 of the estimate.
        self.costates.at(i, t) / -self.costates.lambda0
    }
}

pub(super) fn add(total: &mut Statistics, more: &Statistics) {
    total.steps += more.steps;
    total.rejected += more.rejected;
    total.evaluations += more.evaluations;
}

/// One solve of one phase sequence.
pub(super) struct Attempt {
    pub(super) sequence: PhaseSequence,
    pub(super) unknowns: Vec<f64>,
    pub(super) residual: f64,
    pub(super) residuals: Vec<f64>,
    pub(super) converged: bool,
    pub(super) reason: LmStop,
    pub(super) iterations: usize,
    pub(super) records: Vec<NewtonRecord>,
    pub(super) statistics: Statistics,
    pub(super) row_scale: Vec<f64>,
    /// The typical magnitude of every component of z (the integrator's scale).
    pub(super) component_scale: Vec<f64>,
    /// Interior-arc starting values per phase (from the direct solution).
    pub(super) warm_starts: Vec<Vec<f64>>,
    /// The sequence as given and the unknowns Newton started from (the direct guess).
    pub(super) given: PhaseSequence,
    pub(super) initial_unknowns: Vec<f64>,
}

/// Names of the shot states and of their costates.
pub(super) fn names(problem: &Problem, shot: &ShotVariables) -> (Vec<String>, Vec<String>) {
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

pub(super) fn shot_boundary(
    problem: &Problem,
    shot: &ShotVariables,
) -> (Vec<f64>, Vec<Option<f64>>) {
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
pub(super) fn component_scales(
    guess: &DirectGuess,
    shot: &ShotVariables,
    starts: &[Vec<f64>],
) -> Vec<f64> {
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
pub(super) fn condition_scale(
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
        // Set from the constraint's normal by `ShootingProblem::scale_terminal_rows`.
        Condition::Terminal(_) => 1.0,
        Condition::Hamiltonian => 1.0,
        Condition::Switch { control, .. } => control_scale(control),
        // g in its own units (as the terminal rows); ν as at a switch.
        Condition::BoundaryEntry { index: 0, .. } => 1.0,
        Condition::BoundaryEntry { control, .. } => control_scale(control),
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
pub(super) struct ShootOptions<'s> {
    pub(super) start: Option<&'s [f64]>,
    pub(super) skip: Option<usize>,
}

/// Iterations and integrator statistics over every counted solve of a polish.
#[derive(Default)]
pub(super) struct Totals {
    pub iterations: usize,
    pub statistics: Statistics,
}

/// The context of one polish: what every shooting solve of it shares.
pub(super) struct Shot<'a> {
    /// The problem shot.
    pub(super) problem: &'a Problem,
    /// The flow of the maximum principle on the shot subsystem.
    pub(super) flow: Flow,
    /// The direct solution every solve starts from.
    pub(super) guess: &'a DirectGuess<'a>,
    /// The polish's settings.
    pub(super) settings: &'a ShootingSettings,
    /// Sees every Newton iteration (while not shooting quietly) and may stop the polish.
    observer: &'a mut dyn NewtonObserver,
    /// Whether the iterations are hidden from the observer (its stop still counts).
    quiet: bool,
    /// When the polish's `time_limit` is spent.
    deadline: Instant,
    /// Iterations and integrator statistics of the counted solves so far.
    pub(super) totals: Totals,
}

impl<'a> Shot<'a> {
    /// The context of a polish of `problem` on `flow` from `guess`, reporting to `observer`;
    /// its time limit starts now.
    pub(super) fn new(
        problem: &'a Problem,
        flow: Flow,
        guess: &'a DirectGuess<'a>,
        settings: &'a ShootingSettings,
        observer: &'a mut dyn NewtonObserver,
    ) -> Self {
        let now = Instant::now();
        let limit = Duration::from_secs_f64(settings.time_limit);
        Shot {
            problem,
            flow,
            guess,
            settings,
            observer,
            quiet: false,
            deadline: now
                .checked_add(limit)
                .unwrap_or(now + Duration::from_secs(1 << 32)),
            totals: Totals::default(),
        }
    }

    /// Runs `f` with no observer of Newton's iterations (the reference check is not watched).
    pub(super) fn quietly<R>(&mut self, f: impl FnOnce(&mut Self) -> R) -> R {
        let quiet = std::mem::replace(&mut self.quiet, true);
        let out = f(self);
        self.quiet = quiet;
        out
    }

    /// Why the polish is to stop now, if it is: a stop asked for by the observer, or the
    /// time limit spent.
    pub(super) fn interruption(&self) -> Option<Interruption> {
        interruption(&*self.observer, self.deadline)
    }

    /// Solves the shooting problem of `sequence` from the direct guess and adds its
    /// iterations and integrator statistics to the totals.
    pub(super) fn solve(&mut self, sequence: &PhaseSequence) -> Result<Attempt, ShootingError> {
        let next = self.attempt(sequence, ShootOptions::default())?;
        self.totals.iterations += next.iterations;
        add(&mut self.totals.statistics, &next.statistics);
        Ok(next)
    }

    /// Solves the shooting problem of `sequence` with `options` (not counted in the totals):
    /// unknowns packed from the direct guess, conditions scaled, Levenberg–Marquardt.
    pub(super) fn attempt(
        &mut self,
        sequence: &PhaseSequence,
        options: ShootOptions,
    ) -> Result<Attempt, ShootingError> {
        let (problem, guess, settings) = (self.problem, self.guess, self.settings);
        let shot = self.flow.variables.clone();
        let (x0, xf) = shot_boundary(problem, &shot);
        let starts = guess_starts(guess, &shot, sequence, &x0);
        let warm: Vec<Vec<f64>> = sequence
            .starts
            .iter()
            .map(|&t| shot.controls.iter().map(|&k| guess.control(k, t)).collect())
            .collect();
        let scale = component_scales(guess, &shot, &starts);
        let time_scale = sequence.durations().iter().sum::<f64>();
        let mut integrator = settings.integrator.clone();
        integrator.scale = scale.clone();
        let mut watch = Watch {
            observer: &mut *self.observer,
            quiet: self.quiet,
            deadline: self.deadline,
        };
        let mut shooting =
            ShootingProblem::new(&mut self.flow, sequence.phases.clone(), x0, xf, integrator);
        shooting.warm_starts = warm.clone();
        shooting.row_scale = shooting
            .conditions
            .iter()
            .map(|c| condition_scale(problem, &shot, &scale, time_scale, c))
            .collect();
        // z(T) of the direct guess: where the terminal rows are scaled and μ is fitted.
        let mut end: Vec<f64> = shot
            .states
            .iter()
            .map(|&i| guess.state(i, time_scale))
            .collect();
        end.extend(shot.states.iter().map(|&i| guess.costate(i, time_scale)));
        shooting.scale_terminal_rows(&end, &scale);
        shooting.fit_multipliers(&end);
        if let Some(i) = options.skip {
            shooting.conditions.remove(i);
            shooting.row_scale.remove(i);
        }
        let w0 = match options.start {
            Some(w) => w.to_vec(),
            None => shooting.pack(&starts, &end, &sequence.durations()),
        };
        let newton_settings = settings.newton.for_junctions(shooting.has_group_junction());
        let outcome = match newton::solve(&mut shooting, &w0, &newton_settings, &mut watch) {
            Ok(outcome) => outcome,
            // The direct guess of this structure does not integrate: an unsolved attempt (its
            // residual infinite), which the repair may still mend, not yet the end of the polish.
            Err(ShootingError::Integration { .. } | ShootingError::Flow(_))
                if options.start.is_none() =>
            {
                unevaluable(&w0, shooting.conditions.len())
            }
            Err(e) => return Err(e),
        };
        Ok(attempt_from(outcome, &shooting, sequence, scale, warm, w0))
    }
}

/// The observer of one shooting solve: the polish's observer (its records hidden while
/// shooting quietly) with the polish's deadline.
struct Watch<'o> {
    observer: &'o mut dyn NewtonObserver,
    quiet: bool,
    deadline: Instant,
}

impl NewtonObserver for Watch<'_> {
    fn iteration(&mut self, record: &NewtonRecord) {
        if !self.quiet {
            self.observer.iteration(record);
        }
    }
    fn interruption(&self) -> Option<Interruption> {
        interruption(&*self.observer, self.deadline)
    }
}

/// A stop asked for by `observer`, else the time limit once `deadline` has passed.
fn interruption(observer: &dyn NewtonObserver, deadline: Instant) -> Option<Interruption> {
    let spent = Instant::now() >= deadline;
    observer
        .interruption()
        .or(spent.then_some(Interruption::TimeLimit))
}

/// `z = (x, λ)` of the direct guess at every phase start of `sequence` (`x(0) = x0`, λ0 = -1).
fn guess_starts(
    guess: &DirectGuess,
    shot: &ShotVariables,
    sequence: &PhaseSequence,
    x0: &[f64],
) -> Vec<Vec<f64>> {
    sequence
        .starts
        .iter()
        .enumerate()
        .map(|(j, &t)| {
            let mut z: Vec<f64> = if j == 0 {
                x0.to_vec()
            } else {
                shot.states.iter().map(|&i| guess.state(i, t)).collect()
            };
            z.extend(shot.states.iter().map(|&i| guess.costate(i, t)));
            z
        })
        .collect()
}

/// The outcome of a solve whose start `w0` cannot be evaluated: unsolved, residual infinite.
fn unevaluable(w0: &[f64], conditions: usize) -> newton::NewtonOutcome {
    newton::NewtonOutcome {
        unknowns: w0.to_vec(),
        residual: vec![f64::INFINITY; conditions],
        converged: false,
        iterations: 0,
        reason: LmStop::StartNotEvaluable,
        records: Vec::new(),
    }
}

/// The attempt of a finished Newton solve of `shooting` on the phase order of `sequence`,
/// started from `w0`.
pub(super) fn attempt_from(
    outcome: newton::NewtonOutcome,
    shooting: &ShootingProblem,
    sequence: &PhaseSequence,
    scale: Vec<f64>,
    warm: Vec<Vec<f64>>,
    w0: Vec<f64>,
) -> Attempt {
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
    Attempt {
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
        initial_unknowns: w0,
    }
}
