//! The direct solve: sequential convex programming on the trapezoidal transcription, with mesh
//! sequencing and a final Newton polish on the KKT system of the discrete problem.
//!
//! On each mesh of the sequence N/2^k, …, N/2, N the penalised-trust-region loop (`ptr`)
//! solves convex QPs (Clarabel) built from the linearised defects and a PSD part of the Hessian
//! of the Lagrangian (`subproblem`); each mesh starts from the interpolated solution and
//! multipliers of the previous one. On the final mesh, once the step and the defects are small,
//! Newton's method on the KKT conditions with the active bounds fixed (`polish`) converges to
//! the discrete optimum to near machine precision; the KKT residual certifies it.
//!
//! The library never prints: every iteration is reported to a [`ScpObserver`].

mod guess;
mod polish;
mod psd;
mod ptr;
mod settings;
mod subproblem;

pub use guess::{estimate_final_time, interpolate, straight_line, ControlGuess, Trajectory};
pub use settings::ScpSettings;

use crate::conic::ConicStatus;
use crate::model::Model;
use crate::problem::Problem;
use crate::transcription::{Mesh, Scaling, Transcription};
use ptr::{solve_on_mesh, MeshStop};
use std::time::Instant;

/// Which stage produced an iteration record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// An SCP iteration (one convex subproblem).
    Scp,
    /// A Newton step of the polish.
    Polish,
}

/// One iteration, as reported to the observer.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationRecord {
    /// SCP or polish.
    pub phase: Phase,
    /// Intervals of the current mesh.
    pub intervals: usize,
    /// Iteration number on this mesh and phase, from 1.
    pub iteration: usize,
    /// T at the (accepted) iterate.
    pub final_time: f64,
    /// Largest scaled defect at the iterate.
    pub max_defect: f64,
    /// ∞-norm of the scaled step.
    pub step_norm: f64,
    /// Trust-region weight after the update.
    pub trust_weight: f64,
    /// Virtual-control weight after the update.
    pub virtual_weight: f64,
    /// Linearised defect left by the step, `Σ|v|`.
    pub virtual_control: f64,
    /// Actual over predicted merit decrease.
    pub ratio: f64,
    /// Whether the step was taken.
    pub accepted: bool,
    /// Status of the subproblem (polish: `Solved` when the linear solve succeeded).
    pub conic_status: ConicStatus,
    /// Interior-point iterations of the subproblem.
    pub conic_iterations: u32,
    /// Wall time of the subproblem in seconds.
    pub conic_time: f64,
    /// Wall time of the whole iteration in seconds.
    pub wall_time: f64,
}

/// Receives the iteration records of a direct solve.
pub trait ScpObserver {
    /// Called after every iteration.
    fn iteration(&mut self, record: &IterationRecord);
}

/// An observer that ignores everything.
pub struct Silent;

impl ScpObserver for Silent {
    fn iteration(&mut self, _: &IterationRecord) {}
}

/// Options of one direct solve.
#[derive(Clone, Debug)]
pub struct DirectOptions {
    /// Intervals N of the final mesh.
    pub intervals: usize,
    /// Loop settings.
    pub settings: ScpSettings,
    /// A starting trajectory (from a previous solution); `None` for the straight line.
    pub guess: Option<Trajectory>,
    /// Final time of the straight-line guess (default: `[guess] final_time` or an estimate).
    pub final_time: Option<f64>,
    /// Controls of the straight-line guess.
    pub controls: ControlGuess,
}

/// How a direct solve ended.
#[derive(Clone, Debug, PartialEq)]
pub enum DirectStatus {
    /// The discrete optimum, certified by the KKT residual.
    Converged,
    /// The iteration limit was reached.
    IterationLimit,
    /// A subproblem could not be solved.
    SubproblemFailed(ConicStatus),
    /// The subproblem is infeasible: the boundary data cannot be met.
    Infeasible,
    /// The dynamics are not finite at some node.
    NonFiniteDynamics {
        /// Node index.
        node: usize,
        /// Its time.
        time: f64,
    },
    /// T went to its lower bound: the problem is degenerate (target = start?).
    TimeCollapsed,
    /// The conic solver rejected the data.
    SolverError(String),
}

impl DirectStatus {
    /// A sentence for the user.
    pub fn describe(&self) -> String {
        match self {
            DirectStatus::Converged => "converged to the discrete optimum".into(),
            DirectStatus::IterationLimit => "the iteration limit was reached before the tolerances were met".into(),
            DirectStatus::SubproblemFailed(s) => format!("a convex subproblem could not be solved (Clarabel: {s}) even with the largest trust-region weight"),
            DirectStatus::Infeasible => "the defects cannot be closed: the final state is unreachable from the initial state under the bounds (the iterates settled with a non-zero virtual control)".into(),
            DirectStatus::NonFiniteDynamics { node, time } => format!("the dynamics are not finite at node {node} (t = {time:.6}): division by zero or a value outside a function's domain along the trajectory"),
            DirectStatus::TimeCollapsed => "the final time collapsed to its lower bound: the target may equal the start, or the problem is degenerate".into(),
            DirectStatus::SolverError(e) => format!("the conic solver rejected the subproblem: {e}"),
        }
    }
}

/// The result of a direct solve, in the problem's units.
#[derive(Clone, Debug)]
pub struct DirectSolution {
    /// How it ended.
    pub status: DirectStatus,
    /// The final trajectory (the last iterate when not converged).
    pub trajectory: Trajectory,
    /// Intervals of the final mesh.
    pub intervals: usize,
    /// Multipliers of the defects on the final mesh for the Lagrangian `T + Σ λ_kᵀ ζ_k`, per
    /// interval and state.
    pub defect_multipliers: Vec<Vec<f64>>,
    /// Multipliers of the control bounds per node and control (positive at the upper bound,
    /// negative at the lower), for the same Lagrangian.
    pub control_bound_multipliers: Vec<Vec<f64>>,
    /// Largest unscaled defect.
    pub max_defect: f64,
    /// Discrete KKT stationarity residual (scaled, ∞-norm) built from the multipliers.
    pub kkt_residual: f64,
    /// SCP iterations over all meshes.
    pub scp_iterations: usize,
    /// SCP iterations on the final mesh.
    pub final_mesh_iterations: usize,
    /// Newton steps of the polish.
    pub polish_iterations: usize,
    /// Interior-point iterations over all subproblems.
    pub conic_iterations: u64,
    /// Meshes solved, coarse to fine.
    pub meshes: Vec<usize>,
    /// Wall time in seconds.
    pub wall_time: f64,
}

fn mesh_sequence(intervals: usize, coarsest: usize) -> Vec<usize> {
    let mut levels = vec![intervals];
    if coarsest > 0 {
        let mut n = intervals;
        while n.div_ceil(2) >= coarsest && n > 1 {
            n = n.div_ceil(2);
            levels.push(n);
        }
    }
    levels.reverse();
    levels
}

/// Solves the discrete minimum-time problem on a uniform mesh of `options.intervals`.
pub fn solve_direct(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    observer: &mut dyn ScpObserver,
) -> DirectSolution {
    let started = Instant::now();
    let settings = &options.settings;
    let final_time = options
        .final_time
        .or(problem.guess_final_time)
        .unwrap_or_else(|| estimate_final_time(problem, model));
    let mut current = match &options.guess {
        Some(g) => g.clone(),
        None => straight_line(
            problem,
            &Mesh::uniform(1).nodes,
            final_time,
            options.controls,
        ),
    };
    let scaling = Scaling::from_problem(problem, current.final_time.max(1e-6));
    let minimum_time = settings.minimum_time_fraction * current.final_time;
    let levels = mesh_sequence(options.intervals.max(1), settings.coarsest_intervals);
    let mut multipliers_per_interval: Option<(Vec<f64>, Vec<Vec<f64>>)> = None;
    let (mut scp_iterations, mut conic_iterations) = (0, 0u64);
    let mut final_mesh_iterations = 0;
    let mut polish_iterations = 0;
    let mut result = None;
    for (level, &n) in levels.iter().enumerate() {
        let last = level + 1 == levels.len();
        let mesh = Mesh::uniform(n);
        let tr = Transcription::new(problem, model, mesh.clone(), scaling.clone(), minimum_time);
        let traj = current.resample(&mesh.nodes);
        let y0 = tr.pack(&traj.states, &traj.controls, traj.final_time);
        let midpoints: Vec<f64> = (0..n)
            .map(|k| 0.5 * (mesh.nodes[k] + mesh.nodes[k + 1]))
            .collect();
        let y_mult = match &multipliers_per_interval {
            Some((at, values)) => interpolate(at, values, &midpoints).concat(),
            None => vec![0.0; tr.layout.defects()],
        };
        // On a refined mesh the interpolated solution is usually within Newton's reach: try
        // the polish first and fall back to SCP on this mesh when it fails.
        if level > 0 && settings.newton_on_refined_meshes {
            let zero_bounds = vec![0.0; tr.layout.len()];
            let polished = polish::polish(&tr, settings, &y0, &y_mult, &zero_bounds, observer);
            polish_iterations += polished.iterations;
            if polished.converged {
                current = unpack(&tr, &polished.y);
                let per_interval: Vec<Vec<f64>> = polished
                    .multipliers
                    .chunks(tr.layout.states)
                    .map(|c| c.to_vec())
                    .collect();
                multipliers_per_interval = Some((midpoints, per_interval));
                if last {
                    let outcome = ptr::MeshOutcome {
                        y: polished.y,
                        multipliers: polished.multipliers,
                        bound_multipliers: polished.bound_multipliers,
                        iterations: 0,
                        conic_iterations: 0,
                        trust_weight: settings.trust_weight,
                        stop: MeshStop::Converged,
                        max_defect: 0.0,
                    };
                    result = Some((tr, outcome));
                    break;
                }
                continue;
            }
        }
        let handoff = (settings.polish_step, settings.polish_defect);
        let outcome = solve_on_mesh(
            &tr,
            settings,
            y0,
            y_mult,
            settings.trust_weight,
            Some(handoff),
            observer,
        );
        scp_iterations += outcome.iterations;
        conic_iterations += outcome.conic_iterations;
        if last {
            final_mesh_iterations = outcome.iterations;
        }
        current = unpack(&tr, &outcome.y);
        let per_interval: Vec<Vec<f64>> = outcome
            .multipliers
            .chunks(tr.layout.states)
            .map(|c| c.to_vec())
            .collect();
        multipliers_per_interval = Some((midpoints, per_interval));
        let failed = !matches!(outcome.stop, MeshStop::Converged | MeshStop::ReadyToPolish);
        if last || failed {
            result = Some((tr, outcome));
            break;
        }
    }
    let (tr, outcome) = result.expect("at least one mesh");
    let mut status = match &outcome.stop {
        MeshStop::Converged | MeshStop::ReadyToPolish => DirectStatus::Converged,
        MeshStop::IterationLimit => DirectStatus::IterationLimit,
        MeshStop::SubproblemFailed(s) if s.is_infeasible() => DirectStatus::Infeasible,
        MeshStop::SubproblemFailed(s) => DirectStatus::SubproblemFailed(*s),
        MeshStop::SolverError(e) => DirectStatus::SolverError(e.clone()),
        MeshStop::NonFinite(e) => DirectStatus::NonFiniteDynamics {
            node: e.node,
            time: e.time,
        },
        MeshStop::Infeasible(_) => DirectStatus::Infeasible,
        MeshStop::TimeCollapsed => DirectStatus::TimeCollapsed,
    };
    let mut y = outcome.y.clone();
    let mut multipliers = outcome.multipliers.clone();
    let mut bounds = outcome.bound_multipliers.clone();
    // Newton polish; when it fails, more SCP iterations with a 10× tighter hand-over.
    let mut handoff = (settings.polish_step, settings.polish_defect);
    let mut trust_weight = outcome.trust_weight;
    let mut round = 0;
    while status == DirectStatus::Converged {
        let polished = polish::polish(&tr, settings, &y, &multipliers, &bounds, observer);
        polish_iterations += polished.iterations;
        if polished.converged {
            y = polished.y;
            multipliers = polished.multipliers;
            bounds = polished.bound_multipliers;
            break;
        }
        round += 1;
        handoff = (0.1 * handoff.0, 0.1 * handoff.1);
        if round > 3 {
            status = DirectStatus::IterationLimit;
            break;
        }
        let more = solve_on_mesh(
            &tr,
            settings,
            y.clone(),
            multipliers.clone(),
            trust_weight,
            Some(handoff),
            observer,
        );
        scp_iterations += more.iterations;
        final_mesh_iterations += more.iterations;
        conic_iterations += more.conic_iterations;
        trust_weight = more.trust_weight;
        y = more.y;
        multipliers = more.multipliers;
        bounds = more.bound_multipliers;
        match more.stop {
            MeshStop::Converged | MeshStop::ReadyToPolish => {}
            _ => {
                status = DirectStatus::IterationLimit;
                break;
            }
        }
    }
    let kkt_residual = polish::kkt_residual(&tr, &y, &multipliers, &bounds);
    if status == DirectStatus::Converged
        && y[tr.layout.time()] <= tr.lower[tr.layout.time()] * (1.0 + 1e-9)
    {
        status = DirectStatus::TimeCollapsed;
    }
    let trajectory = unpack(&tr, &y);
    let mut ws = model.workspace();
    let max_defect = match tr.node_derivatives(&y, &mut ws) {
        Ok(nodes) => tr
            .defects_from(&y, &nodes)
            .iter()
            .enumerate()
            .map(|(r, d)| (d * tr.scaling.state_scale[r % tr.layout.states]).abs())
            .fold(0.0, f64::max),
        Err(_) => f64::NAN,
    };
    let (defect_multipliers, control_bound_multipliers) =
        unscale_multipliers(&tr, &multipliers, &bounds);
    DirectSolution {
        status,
        trajectory,
        intervals: tr.mesh.intervals(),
        defect_multipliers,
        control_bound_multipliers,
        max_defect,
        kkt_residual,
        scp_iterations,
        final_mesh_iterations,
        polish_iterations,
        conic_iterations,
        meshes: levels,
        wall_time: started.elapsed().as_secs_f64(),
    }
}

/// The trajectory of a scaled vector.
fn unpack(tr: &Transcription, y: &[f64]) -> Trajectory {
    let l = tr.layout;
    Trajectory {
        s: tr.mesh.nodes.clone(),
        states: (0..l.nodes)
            .map(|k| (0..l.states).map(|i| tr.state_value(y, k, i)).collect())
            .collect(),
        controls: (0..l.nodes)
            .map(|k| (0..l.controls).map(|j| tr.control_value(y, k, j)).collect())
            .collect(),
        final_time: tr.final_time(y),
    }
}

/// Multipliers for the Lagrangian `T + Σ λᵀζ + Σ ν u` in the problem's units.
fn unscale_multipliers(
    tr: &Transcription,
    multipliers: &[f64],
    bounds: &[f64],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let l = tr.layout;
    let ts = tr.scaling.time_scale;
    let defects = (0..l.nodes - 1)
        .map(|k| {
            (0..l.states)
                .map(|i| multipliers[l.defect(k, i)] * ts / tr.scaling.state_scale[i])
                .collect()
        })
        .collect();
    let controls = (0..l.nodes)
        .map(|k| {
            (0..l.controls)
                .map(|j| bounds[l.control(k, j)] * ts / tr.scaling.control_scale[j])
                .collect()
        })
        .collect();
    (defects, controls)
}
