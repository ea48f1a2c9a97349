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

mod driver;
mod guess;
mod polish;
mod psd;
mod ptr;
mod settings;
mod subproblem;

pub use driver::{solve_direct, solve_direct_on_mesh};
pub use guess::{estimate_final_time, interpolate, straight_line, ControlGuess, Trajectory};
pub use settings::ScpSettings;

use crate::conic::ConicStatus;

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
            DirectStatus::Infeasible => "the defects could not be closed: the iterates settled with a non-zero virtual control (the final state may be unreachable under the bounds, or the straight-line start is too far from a solution: try --final-time, --controls midpoint or --guess)".into(),
            DirectStatus::NonFiniteDynamics { node, time } => format!("the dynamics are not finite at node {node} (t = {time:.6}): division by zero or a value outside a function's domain along the trajectory"),
            DirectStatus::TimeCollapsed => "the final time collapsed to its lower bound with the defects closed: the target equals the start, or is reached in no time".into(),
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
    /// Weight γ of the control-variation penalty (0: the plain discrete problem).
    pub control_variation_weight: f64,
    /// The penalty's value at the solution in units of T, `T_ref γ Σ(Δû)²`: the objective
    /// is `T` plus this.
    pub variation_penalty: f64,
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

/// The convex subproblem of one SCP iteration at the scaled unknowns `y` of `tr` (trust-region
/// weight 1, the settings' virtual-control weight, Hessian from zero multipliers): exactly what
/// one Clarabel call solves in the loop. For benchmarks and for inspecting the QP.
pub fn subproblem_at(
    tr: &crate::transcription::Transcription,
    settings: &ScpSettings,
    y: &[f64],
) -> Result<crate::conic::QuadraticProgram, String> {
    let mut ws = tr.model.workspace();
    let eval = tr.evaluate(y, &mut ws).map_err(|e| format!("{e:?}"))?;
    let multipliers = vec![0.0; tr.layout.defects()];
    let hessian = tr.lagrangian_hessian(y, &multipliers, &eval.nodes, &mut ws);
    let mut sub = subproblem::Subproblem::new(tr);
    sub.update(tr, y, &eval, &hessian, 1.0, settings.virtual_weight);
    Ok(sub.qp)
}
