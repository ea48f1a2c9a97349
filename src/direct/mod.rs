//! The direct solve: sequential convex programming on the trapezoidal transcription, with mesh
//! sequencing, an interior-point Newton method on every mesh and an active-set crossover to
//! the discrete optimum. Four parts, each using only those before it:
//!
//! - [`interior`]: the primal-dual interior-point method for `min φ(y) s.t. c(y) = 0,
//!   l ≤ y ≤ u` (barrier, filter line search, regularised Newton direction) and the
//!   active-set crossover certified by the KKT residual and the inertia, on any program with
//!   a Newton system (`interior::program::Program`);
//! - [`program`]: one mesh's transcription as that nonlinear program, with its KKT matrix in
//!   stage order (a regularised LDLᵀ linear in N);
//! - [`scp`]: the penalised-trust-region loop, convex QPs on Clarabel built from the
//!   linearised defects and a PSD part of the Hessian of the Lagrangian, and the feasibility
//!   restoration built on it;
//! - `mesh`: the mesh sequence — SCP from the straight-line guess on the coarsest mesh until
//!   the step and the defects are small, then the interior-point method on every mesh, each
//!   finer one started from the interpolated solution and multipliers of the previous (SCP
//!   only when that fails), restarts off saddles and degenerate starts, time rescaling.
//!
//! The scaling (`transcription::scaling`) makes all of it independent of the problem's units.
//! The library never prints: every iteration is reported to a [`ScpObserver`].

mod advice;
mod guess;
pub mod interior;
pub mod memory;
mod mesh;
pub mod program;
mod residual;
pub mod scp;
mod setting_rules;
mod settings;

pub use advice::{advice, Advice, Tried};
pub use guess::{
    estimate_final_time, guessed_final_time, interpolate, straight_line, ControlGuess, Trajectory,
};
pub use interior::crossover::SecondOrder;
pub use mesh::degenerate::{blind_states, state_names, StartPerturbation};
pub use mesh::diagnosis::{has_state_constraints, ConstraintDiagnosis, ConstraintVerdict};
pub use mesh::rescale::solve_direct;
pub(crate) use mesh::rescale::solve_validated;
pub use mesh::solve_direct_on_mesh;
pub(crate) use mesh::solve_validated_on_mesh;
pub use scp::restoration::{Restoration, RestorationSettings};
pub use settings::{
    at_least_one, count_within, fraction, locate_setting, plain, positive, read_toml, setting_at,
    tolerance_at_most, InteriorSettings, InvalidSetting, ScpSettings, SettingsError,
};

use crate::conic::ConicStatus;
use serde::{Deserialize, Serialize};

/// The parts of the direct solve in order: a part uses only parts before it (and the shared
/// files directly in `direct/`: settings, guess, residual, advice, memory). `tests/layers.rs`
/// fails on a file of a part that names a later one.
pub const PARTS: [&str; 4] = ["interior", "program", "scp", "mesh"];

/// Which stage produced an iteration record.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// An SCP iteration (one convex subproblem).
    Scp,
    /// A step of the interior-point Newton method.
    Interior,
    /// The active-set crossover (one record for all its Newton steps).
    ActiveSet,
}

/// One iteration, as reported to the observer. Fields that do not apply to a phase are 0.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationRecord {
    /// SCP, interior point or crossover.
    pub phase: Phase,
    /// Intervals of the current mesh.
    pub intervals: usize,
    /// Iteration number on this mesh and phase, from 1 (crossover: its Newton steps).
    pub iteration: usize,
    /// T at the (accepted) iterate.
    pub final_time: f64,
    /// Largest scaled defect at the iterate.
    pub max_defect: f64,
    /// ∞-norm of the scaled step.
    pub step_norm: f64,
    /// SCP: trust-region weight after the update.
    pub trust_weight: f64,
    /// SCP: virtual-control weight after the update.
    pub virtual_weight: f64,
    /// SCP: linearised defect left by the step, `Σ|v|`.
    pub virtual_control: f64,
    /// SCP: actual over predicted merit decrease; interior point: the step length.
    pub ratio: f64,
    /// Whether the step was taken (crossover: whether it reached the optimum).
    pub accepted: bool,
    /// SCP: status of the subproblem.
    pub conic_status: ConicStatus,
    /// SCP: interior-point iterations of the subproblem.
    pub conic_iterations: u32,
    /// SCP: wall time of the subproblem in seconds.
    pub conic_time: f64,
    /// Interior point: the barrier parameter μ of the step.
    pub barrier: f64,
    /// Interior point: the primal regularisation δ_w of the Newton system.
    pub regularisation: f64,
    /// Interior point: optimality error of the discrete problem (per unit weight);
    /// crossover: the KKT residual reached.
    pub optimality_error: f64,
    /// Wall time of the whole iteration in seconds.
    pub wall_time: f64,
}

impl IterationRecord {
    /// A record with every field zero (phase SCP), to be filled in.
    pub fn empty() -> IterationRecord {
        IterationRecord {
            phase: Phase::Scp,
            intervals: 0,
            iteration: 0,
            final_time: 0.0,
            max_defect: 0.0,
            step_norm: 0.0,
            trust_weight: 0.0,
            virtual_weight: 0.0,
            virtual_control: 0.0,
            ratio: 0.0,
            accepted: false,
            conic_status: ConicStatus::Unsolved,
            conic_iterations: 0,
            conic_time: 0.0,
            barrier: 0.0,
            regularisation: 0.0,
            optimality_error: 0.0,
            wall_time: 0.0,
        }
    }
}

/// Why a solve was told to stop before its tolerances were met.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interruption {
    /// Its wall-clock limit was spent.
    TimeLimit,
    /// The caller asked it to stop (a cancelled run).
    Stopped,
}

/// Receives the iteration records of a direct solve, and may stop it.
pub trait ScpObserver {
    /// Called after every iteration.
    fn iteration(&mut self, record: &IterationRecord);
    /// Whether the solve is to stop now with the point it reached, and why; asked before
    /// every iteration. The solve's own `time_limit` is added around this observer.
    fn interruption(&self) -> Option<Interruption> {
        None
    }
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

impl DirectOptions {
    /// Checks the settings ([`ScpSettings::validate`]), at least one interval, and a given
    /// guess of T (positive and finite) or trajectory (its T positive and finite, its node
    /// times finite, non-decreasing and not all equal, one state and control row per node).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        self.settings.validate()?;
        at_least_one("intervals", self.intervals)?;
        if let Some(t) = self.final_time {
            positive("final_time", t)?;
        }
        if let Some(g) = &self.guess {
            let n = g.s.len();
            let rows = g.states.len() == n && g.controls.len() == n;
            let increasing = g.s.iter().all(|s| s.is_finite())
                && g.s.windows(2).all(|w| w[0] <= w[1])
                && g.s.first() < g.s.last();
            if !(g.final_time.is_finite() && g.final_time > 0.0 && n >= 2 && rows && increasing) {
                return Err(InvalidSetting {
                    name: "guess".into(),
                    value: format!("{n} nodes, T = {}", crate::numbers::Shown::shown(&g.final_time)),
                    requirement: "a trajectory of at least 2 nodes in increasing time, one row of states and controls per node, T positive and finite".into(),
                });
            }
        }
        Ok(())
    }

    /// From the straight line with zero controls and the default final-time guess, to a
    /// uniform mesh of `intervals` intervals.
    pub fn straight_line(intervals: usize, settings: ScpSettings) -> DirectOptions {
        DirectOptions {
            intervals,
            settings,
            guess: None,
            final_time: None,
            controls: ControlGuess::Zero,
        }
    }
}

/// How a direct solve ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DirectStatus {
    /// The discrete optimum, certified by the KKT residual.
    Converged,
    /// An iteration limit was reached on a mesh.
    IterationLimit {
        /// The stage that ran out of iterations.
        phase: Phase,
        /// Intervals of that mesh.
        intervals: usize,
    },
    /// A subproblem could not be solved.
    SubproblemFailed {
        /// Clarabel's status.
        status: ConicStatus,
    },
    /// The SCP iterates settled with defects the linearisation cannot close: the boundary
    /// data cannot be met (locally) under the bounds.
    Unreachable {
        /// The virtual control (linearised defect) left, scaled (none when the subproblem
        /// itself was infeasible or T ran into its lower bound).
        virtual_control: Option<f64>,
        /// Intervals of the mesh.
        intervals: usize,
    },
    /// SCP could not close the defects, and neither could the feasibility solves with T fixed
    /// at the start's T and at every larger T tried (docs/numerics.md §2e): the final state
    /// is not reached in any time tried.
    NotReachedInTime {
        /// The largest T tried.
        largest_time: f64,
        /// Intervals of the mesh.
        intervals: usize,
    },
    /// No step of the interior-point method lowered its merit function.
    LineSearchFailed {
        /// Intervals of the mesh.
        intervals: usize,
    },
    /// The Newton system could not be factorised with the right inertia at any
    /// regularisation.
    NewtonSystemFailed {
        /// Intervals of the mesh.
        intervals: usize,
    },
    /// The dynamics are not finite at some node (or the terminal constraints at the last).
    NonFiniteDynamics {
        /// Node index.
        node: usize,
        /// Its time.
        time: f64,
    },
    /// T went to its lower bound: the problem is degenerate (target = start?).
    TimeCollapsed,
    /// The interior-point method stalled at a stationary point that is not a local minimum:
    /// its Newton systems needed a primal regularisation δ to get the inertia of a minimum
    /// (negative curvature of the reduced Hessian: a saddle), also from a perturbed start.
    Saddle {
        /// Intervals of the mesh.
        intervals: usize,
        /// The regularisation δ of the last Newton system (relative).
        regularisation: f64,
    },
    /// The conic solver rejected the data.
    SolverError {
        /// Clarabel's message.
        message: String,
    },
    /// The wall-clock limit of the direct solve (`time_limit`) was spent before the
    /// tolerances were met.
    TimeLimit {
        /// The limit in seconds.
        limit: f64,
        /// Intervals of the mesh it stopped on.
        intervals: usize,
    },
    /// The observer asked the solve to stop ([`Interruption::Stopped`]) before the
    /// tolerances were met.
    Stopped {
        /// Intervals of the mesh it stopped on.
        intervals: usize,
    },
}

impl DirectStatus {
    /// A sentence for the user.
    pub fn describe(&self) -> String {
        match self {
            DirectStatus::Converged => "converged to the discrete optimum".into(),
            DirectStatus::IterationLimit { phase: Phase::Scp, intervals } => format!("the SCP iteration limit was reached on the mesh of {intervals} intervals before the tolerances were met"),
            DirectStatus::IterationLimit { intervals, .. } => format!("the Newton iteration limit was reached on the mesh of {intervals} intervals before the tolerances were met"),
            DirectStatus::SubproblemFailed { status } => format!("a convex subproblem could not be solved (Clarabel: {status}) even with the largest trust-region weight"),
            DirectStatus::Unreachable { virtual_control, intervals } => {
                let left = match virtual_control {
                    Some(v) => format!("the iterates settled with a virtual control of {v:.2e}"),
                    None => "the linearised boundary conditions could not be met".into(),
                };
                format!("the defects could not be closed on the mesh of {intervals} intervals: {left}")
            }
            DirectStatus::NotReachedInTime { largest_time, intervals } => format!("the final state was reached in no time tried: with T fixed at the guess and at larger values up to {largest_time:.6e} the defects stayed open on the mesh of {intervals} intervals"),
            DirectStatus::LineSearchFailed { intervals } => format!("the interior-point method found no step that lowers its merit function on the mesh of {intervals} intervals"),
            DirectStatus::NewtonSystemFailed { intervals } => format!("the Newton system could not be factorised with the right inertia on the mesh of {intervals} intervals, even with the largest regularisation"),
            DirectStatus::NonFiniteDynamics { node, time } => format!("the dynamics (or, at the final node, the terminal constraints) are not finite at node {node} (t = {time_fixed}): division by zero or a value outside a function's domain along the trajectory", time_fixed = crate::numbers::Fixed(*time, 6)),
            DirectStatus::TimeCollapsed => "the final time reached its lower bound with the defects closed: the target is reached in the shortest time the transcription admits (set from the guess of T), so the minimum time may be shorter still".into(),
            DirectStatus::Saddle { intervals, regularisation } => format!("the iterates settled at a stationary point that is not a minimum on the mesh of {intervals} intervals: its Newton systems need a regularisation δ = {regularisation:.1e} for the inertia of a minimum (negative curvature: a saddle, typically on a symmetry of the problem that the start respects), also from a perturbed straight line"),
            DirectStatus::SolverError { message } => format!("the conic solver rejected the subproblem: {message}"),
            DirectStatus::TimeLimit { limit, intervals } => format!("the time limit of the direct solve ({} s, [direct] time_limit) was spent on the mesh of {intervals} intervals before the tolerances were met", crate::numbers::Shown::shown(limit)),
            DirectStatus::Stopped { intervals } => format!("stopped on request on the mesh of {intervals} intervals before the tolerances were met"),
        }
    }
}

/// The work done on one mesh of the sequence.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshStatistics {
    /// Intervals of the mesh.
    pub intervals: usize,
    /// SCP iterations (convex subproblems).
    pub scp_iterations: usize,
    /// Interior-point iterations of the subproblems.
    pub conic_iterations: u64,
    /// Interior-point Newton steps.
    pub newton_iterations: usize,
    /// Newton steps of the crossover.
    pub crossover_steps: usize,
    /// Factorisations of the KKT matrix.
    pub factorisations: usize,
    /// Primal regularisation δ (relative) of the last interior-point Newton system on this
    /// mesh (0 when none was needed or the method did not run): well above 0 where the
    /// iterates stalled at a saddle.
    #[serde(default)]
    pub last_regularisation: f64,
    /// Whether the KKT matrix was factorised sparse in minimum-degree order (else the
    /// envelope in stage order).
    #[serde(default)]
    pub minimum_degree: bool,
    /// Entries stored in the KKT factors (the memory of one factorisation, in f64).
    pub factor_entries: usize,
    /// Solves with the KKT factors.
    #[serde(default)]
    pub solves: usize,
    /// Iterative-refinement steps of those solves.
    #[serde(default)]
    pub refinement_steps: usize,
    /// Wall time in seconds.
    pub wall_time: f64,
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
    /// Multipliers `μ` of the terminal constraints in the sign of the transversality condition
    /// `λ(T) = Σ μⱼ ∇gⱼ` (the discrete Lagrangian `T + Σ λ_kᵀ ζ_k − μᵀ g`; empty without a
    /// target manifold).
    pub terminal_multipliers: Vec<f64>,
    /// Largest unscaled defect.
    pub max_defect: f64,
    /// Largest `|gⱼ(x(T))|` of the terminal constraints (0 without a target manifold).
    pub terminal_violation: f64,
    /// Multipliers `μ_c(t_k) ≥ 0` of the path constraints per node and constraint, as
    /// densities in time for the Lagrangian `T + Σ λ_kᵀ ζ_k + ∫ μᵀ g dt` (the discrete
    /// multiplier of node k divided by its weight `ω_k T`; empty without path constraints).
    pub path_multipliers: Vec<Vec<f64>>,
    /// Largest `g_c(X_k)` over the nodes and path constraints, 0 when none is positive (and
    /// without path constraints).
    pub path_violation: f64,
    /// Discrete KKT stationarity residual (scaled, ∞-norm) built from the multipliers.
    pub kkt_residual: f64,
    /// The second-order check of the final KKT matrix (inertia), when the crossover ran.
    pub second_order: Option<SecondOrder>,
    /// Weight γ of the control-variation penalty (0: the plain discrete problem).
    pub control_variation_weight: f64,
    /// The penalty's value at the solution in units of T, `T_ref γ Σ(Δû)²`: the objective
    /// is `T` plus this.
    pub variation_penalty: f64,
    /// SCP iterations over all meshes.
    pub scp_iterations: usize,
    /// SCP iterations on the final mesh.
    pub final_mesh_iterations: usize,
    /// Newton steps over all meshes (interior point and crossover).
    pub newton_iterations: usize,
    /// Interior-point iterations over all subproblems.
    pub conic_iterations: u64,
    /// Meshes solved, coarse to fine.
    pub meshes: Vec<usize>,
    /// The work on each mesh.
    pub mesh_statistics: Vec<MeshStatistics>,
    /// Variables whose scale fell back to 1 because the problem data gave no magnitude.
    pub unit_scaled: Vec<String>,
    /// Wall time in seconds.
    pub wall_time: f64,
    /// The relative amplitude ε of the perturbation of the start's controls when the first
    /// solve stopped at a saddle and this one is the solve from the perturbed start
    /// (`ScpSettings::saddle_perturbation`); `None` for a solve from the start as given.
    pub perturbed_start: Option<f64>,
    /// Why the start was perturbed before this solve (a degenerate linearisation at the
    /// start, or a first solve that ended "unreachable"); `None` when it was not.
    pub start_perturbation: Option<StartPerturbation>,
    /// The search for a feasible start in T on the first mesh, when SCP from the start could
    /// not close the defects (docs/numerics.md §2e); `None` when it did not run.
    pub restoration: Option<Restoration>,
    /// The guesses of T of the repeats of a failed solve from the time scale it pointed at
    /// (docs/numerics.md §2f), in order; empty when the first solve stands.
    pub time_rescales: Vec<f64>,
    /// Whether the state constraints are why the defects stayed open (the same problem
    /// without them solved on the same mesh); `None` when the solve converged, was stopped,
    /// or the problem has no state constraints.
    pub constraint_diagnosis: Option<ConstraintDiagnosis>,
}

/// The convex subproblem of one SCP iteration at the scaled unknowns `y` of `tr` (trust-region
/// weight 1, the settings' virtual-control weight, Hessian from zero multipliers): exactly what
/// one Clarabel call solves in the loop. For benchmarks and for inspecting the QP.
pub fn subproblem_at(
    tr: &crate::transcription::Transcription,
    settings: &ScpSettings,
    y: &[f64],
) -> Result<crate::conic::QuadraticProgram, crate::transcription::NonFiniteDynamics> {
    let mut ws = tr.model.workspace();
    let eval = tr.evaluate(y, &mut ws)?;
    let multipliers = vec![0.0; tr.constraints()];
    let hessian = tr.lagrangian_hessian(y, &multipliers, &eval, &mut ws);
    let mut sub = scp::subproblem::Subproblem::new(tr);
    sub.update(tr, (y, &eval, &hessian), (1.0, settings.virtual_weight));
    Ok(sub.qp)
}
