//! The direct-stage report: `solution.json`, `trajectory.csv` and the human summary, as pure
//! functions of a [`DirectSolution`].

use super::structure::{SeriesReport, StructureReport};
use crate::direct::{DirectSolution, DirectStatus, StartPerturbation, Trajectory};
use crate::numbers::Shown;
use crate::problem::Problem;
use indexmap::IndexMap;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// Statistics and outcome of the direct solve (the `direct` object of the JSON).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DirectSummary {
    /// Final time T of the discrete problem.
    pub final_time: f64,
    /// Intervals N of the final mesh.
    pub intervals: usize,
    /// SCP iterations over all meshes.
    pub iterations: usize,
    /// Whether the discrete optimum was reached (KKT residual within tolerance).
    pub converged: bool,
    /// How the solve ended, in words.
    pub status: String,
    /// Largest defect, unscaled.
    pub max_defect: f64,
    /// Discrete KKT residual (scaled ∞-norm).
    pub kkt_residual: f64,
    /// Weight γ of the control-variation penalty that suppresses ringing (0: off).
    #[serde(default)]
    pub control_variation_weight: f64,
    /// Its value at the solution in units of T (the objective is T plus this).
    #[serde(default)]
    pub variation_penalty: f64,
    /// Wall time in seconds.
    pub wall_time_s: f64,
    /// SCP iterations on the final mesh.
    pub final_mesh_iterations: usize,
    /// Newton steps over all meshes: interior point and crossover.
    #[serde(default)]
    pub newton_iterations: usize,
    /// Why the solve stopped, as a typed value (`kind` and its data).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop: Option<DirectStatus>,
    /// The inertia of the final KKT matrix: as many negative pivots as constraints is the
    /// second-order certificate of the discrete optimum.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub second_order: Option<crate::direct::SecondOrder>,
    /// The work on each mesh of the sequence.
    #[serde(default)]
    pub mesh_statistics: Vec<crate::direct::MeshStatistics>,
    /// Variables whose scale fell back to 1 (the problem data gave no magnitude).
    #[serde(default)]
    pub unit_scaled: Vec<String>,
    /// Interior-point iterations over all convex subproblems.
    pub conic_iterations: u64,
    /// Meshes solved, coarse to fine.
    pub meshes: Vec<usize>,
    /// ε of the perturbed start when the first solve stalled at a saddle (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perturbed_start: Option<f64>,
    /// Why the start's controls were perturbed before the solve (absent when they were not).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_perturbation: Option<StartPerturbationReport>,
    /// The search for a feasible start in T when SCP from the start could not close the
    /// defects on the first mesh (absent when it did not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restoration: Option<crate::direct::Restoration>,
    /// The guesses of T of the repeats of a failed solve from the time scale it pointed at
    /// (docs/numerics.md §2f; absent when the first solve stood).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub time_rescales: Vec<f64>,
    /// The terminal constraints of a target manifold at the discrete solution (absent
    /// without one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_manifold: Option<ManifoldSummary>,
    /// The path constraints at the discrete solution (absent without them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_constraints: Option<PathSummary>,
    /// When the state constraints are why the defects stayed open: the problem without them
    /// and the constraints its motion breaks (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub infeasible_state_constraints: Option<InfeasibilitySummary>,
}

/// The state constraints that admit no motion found by the direct stage.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct InfeasibilitySummary {
    /// T of the problem without its state constraints, on the same mesh.
    pub relaxed_time: f64,
    /// The constraints the failure is attributed to.
    pub constraints: Vec<CulpritSummary>,
}

/// One state constraint the failure is attributed to.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CulpritSummary {
    /// As written (`g <= 0`, or a bound as `x <= max`).
    pub constraint: String,
    /// Largest `g` along the motion without the state constraints (> 0: it breaks it).
    pub relaxed_violation: f64,
    /// When.
    pub relaxed_at: f64,
}

/// The path constraints `g(x) ≤ 0` at the nodes of the discrete solution.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PathSummary {
    /// The constraints as written.
    pub constraints: Vec<String>,
    /// Largest `g_c(X_k)` over the nodes and constraints, 0 when none is positive.
    pub max_violation: f64,
    /// Per constraint, its multiplier density `μ(t_k) ≥ 0` at every node (the Lagrangian
    /// `T + Σ λᵀζ + ∫ μᵀ g dt`; positive where the constraint is active).
    pub multipliers: IndexMap<String, Vec<f64>>,
}

/// The terminal constraints `g(x(T)) = 0` at the discrete solution.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ManifoldSummary {
    /// The constraints as written.
    pub constraints: Vec<String>,
    /// Largest `|gⱼ(x(T))|`.
    pub max_violation: f64,
    /// Their multipliers in the sign of the transversality condition `λ(T) = Σ μⱼ ∇gⱼ`.
    pub multipliers: Vec<f64>,
}

/// The perturbation of a degenerate start, with state names (docs/numerics.md §2d).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StartPerturbationReport {
    /// `degenerate` (the linearised dynamics at the start could not move `blind_states`) or
    /// `after_unreachable` (the solve from the start as given ended with open defects).
    pub reason: String,
    /// The states the controls could not move at the start.
    pub blind_states: Vec<String>,
    /// The relative amplitude ε of `ε (u_max - u_min) sin(2πs)`.
    pub amplitude: f64,
}

impl StartPerturbationReport {
    fn new(problem: &Problem, p: &StartPerturbation) -> StartPerturbationReport {
        match p {
            StartPerturbation::Degenerate {
                blind_states,
                amplitude,
            } => StartPerturbationReport {
                reason: "degenerate".into(),
                blind_states: crate::direct::state_names(problem, blind_states),
                amplitude: *amplitude,
            },
            StartPerturbation::AfterUnreachable { amplitude } => StartPerturbationReport {
                reason: "after_unreachable".into(),
                blind_states: Vec::new(),
                amplitude: *amplitude,
            },
        }
    }

    /// The line of the summary.
    pub fn describe(&self) -> String {
        match self.reason.as_str() {
            "degenerate" => format!(
                "the linearised dynamics at the start cannot move {} (every path from the controls to it vanishes there): every control of the start was moved by {:.0e}·(u_max - u_min)·sin(2πs) before the first subproblem",
                self.blind_states.join(", "),
                self.amplitude
            ),
            _ => format!(
                "the solve from the start as given ended with the defects open; solved again from the start with every control moved by {:.0e}·(u_max - u_min)·sin(2πs)",
                self.amplitude
            ),
        }
    }
}

/// The trajectory on the mesh (the `trajectory` object of the JSON).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrajectoryReport {
    /// Node times.
    pub t: Vec<f64>,
    /// State values per name.
    pub states: IndexMap<String, Vec<f64>>,
    /// Control values per name.
    pub controls: IndexMap<String, Vec<f64>>,
}

/// The bounds of the bounded states: name → `(min, max)`, `None` for a side not bounded.
pub type StateBounds = IndexMap<String, (Option<f64>, Option<f64>)>;

/// The whole `solution.json` / `--json` object.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SolutionReport {
    /// Problem name.
    pub problem: String,
    /// Outcome and statistics.
    pub direct: DirectSummary,
    /// Node values.
    pub trajectory: TrajectoryReport,
    /// Multipliers of the defects per state, one per interval, for the Lagrangian
    /// `T + Σ λᵀζ` (estimates of the costates at the interval midpoints, minimum form).
    pub defect_multipliers: IndexMap<String, Vec<f64>>,
    /// The structure stage's report (absent when it did not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub structure: Option<StructureReport>,
    /// Costates at the nodes, paper's convention (absent without the structure stage).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub costates: Option<SeriesReport>,
    /// Switching functions per control and H at the nodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switching_functions: Option<SeriesReport>,
    /// The indirect polish (absent when it did not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub indirect: Option<super::indirect::IndirectReport>,
    /// Its verification certificate, failed checks first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certificate: Option<Vec<crate::shooting::certificate::CertificateCheck>>,
    /// The polished extremal on its fine grid (for the figures).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub indirect_trajectory: Option<super::indirect::IndirectTrajectory>,
    /// Bounds of every control, `[min, max]` (for the figures).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control_bounds: Option<IndexMap<String, (f64, f64)>>,
    /// `[state_bounds]`, `[min, max]` with `null` for a side not bounded (for the figures;
    /// absent without state bounds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state_bounds: Option<StateBounds>,
    /// The distinct extremals of a portfolio of starts, best first (absent for one start).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extremals: Option<Vec<super::portfolio::ExtremalReport>>,
    /// The portfolio's starts and comparison (absent for one start).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub portfolio: Option<super::portfolio::PortfolioReport>,
}

/// The bounded states of `problem` with their bounds, or `None` when no state is bounded (so
/// that the JSON of a problem without `[state_bounds]` is unchanged).
fn state_bounds(problem: &Problem) -> Option<StateBounds> {
    let bounds: IndexMap<_, _> = problem
        .states
        .iter()
        .zip(&problem.state_bounds)
        .filter(|(_, b)| b.min.is_some() || b.max.is_some())
        .map(|(s, b)| (s.name.clone(), (b.min, b.max)))
        .collect();
    (!bounds.is_empty()).then_some(bounds)
}

/// Why a `solution.json` cannot start another solve.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GuessError {
    /// The trajectory's parts do not agree: too few nodes, a final time that is not positive,
    /// times that do not run from 0 to it, a series of another length than `t`.
    #[error(transparent)]
    Inconsistent(#[from] super::read::Inconsistency),
    /// A state or control of the problem has a column of another length
    /// (`trajectory.states.NAME` or `trajectory.controls.NAME`).
    #[error("`{0}` in the guess has the wrong number of values")]
    WrongLength(String),
    /// A state or control of the problem is not in the guess (its field).
    #[error("`{0}` is missing: the guess has no values for this variable of the problem")]
    Missing(String),
    /// A value of the guess is not finite (written as `null`).
    #[error("`{field}` in the guess is not finite at node {node} (null in the file)")]
    NonFinite {
        /// `trajectory.states.NAME` or `trajectory.controls.NAME`.
        field: String,
        /// The first such node.
        node: usize,
    },
}

impl SolutionReport {
    /// Collects the report of a solve.
    pub fn new(problem: &Problem, s: &DirectSolution) -> SolutionReport {
        let traj = &s.trajectory;
        let column = |rows: &[Vec<f64>], j: usize| rows.iter().map(|r| r[j]).collect::<Vec<_>>();
        SolutionReport {
            problem: problem.name.clone(),
            direct: DirectSummary {
                final_time: traj.final_time,
                intervals: s.intervals,
                iterations: s.scp_iterations,
                converged: s.status == DirectStatus::Converged,
                status: s.status.describe(),
                max_defect: s.max_defect,
                kkt_residual: s.kkt_residual,
                control_variation_weight: s.control_variation_weight,
                variation_penalty: s.variation_penalty,
                wall_time_s: s.wall_time,
                final_mesh_iterations: s.final_mesh_iterations,
                newton_iterations: s.newton_iterations,
                stop: Some(s.status.clone()),
                second_order: s.second_order,
                mesh_statistics: s.mesh_statistics.clone(),
                unit_scaled: s.unit_scaled.clone(),
                conic_iterations: s.conic_iterations,
                meshes: s.meshes.clone(),
                perturbed_start: s.perturbed_start,
                start_perturbation: s
                    .start_perturbation
                    .as_ref()
                    .map(|p| StartPerturbationReport::new(problem, p)),
                restoration: s.restoration.clone(),
                time_rescales: s.time_rescales.clone(),
                target_manifold: (!problem.terminal.is_empty()).then(|| ManifoldSummary {
                    constraints: problem.terminal.iter().map(|c| c.text.clone()).collect(),
                    max_violation: s.terminal_violation,
                    multipliers: s.terminal_multipliers.clone(),
                }),
                infeasible_state_constraints: infeasibility(s),
                path_constraints: path_summary(problem, s),
            },
            trajectory: TrajectoryReport {
                t: traj.s.iter().map(|x| x * traj.final_time).collect(),
                states: problem
                    .states
                    .iter()
                    .enumerate()
                    .map(|(i, st)| (st.name.clone(), column(&traj.states, i)))
                    .collect(),
                controls: problem
                    .controls
                    .iter()
                    .enumerate()
                    .map(|(j, c)| (c.name.clone(), column(&traj.controls, j)))
                    .collect(),
            },
            defect_multipliers: problem
                .states
                .iter()
                .enumerate()
                .map(|(i, st)| (st.name.clone(), column(&s.defect_multipliers, i)))
                .collect(),
            structure: None,
            costates: None,
            switching_functions: None,
            indirect: None,
            certificate: None,
            indirect_trajectory: None,
            control_bounds: Some(
                problem
                    .controls
                    .iter()
                    .map(|c| (c.name.clone(), (c.min, c.max)))
                    .collect(),
            ),
            state_bounds: state_bounds(problem),
            extremals: None,
            portfolio: None,
        }
    }

    /// The trajectory as a starting guess for another solve: checked first
    /// ([`check_solution`](super::read::check_solution) for a guess: at least two nodes, T
    /// positive, `t` increasing from 0 to T, every series as long as `t`), then every state and
    /// control of `problem` taken from it, present and finite.
    pub fn to_trajectory(&self, problem: &Problem) -> Result<Trajectory, GuessError> {
        super::read::check_solution(self, super::read::SolutionUse::Guess)?;
        let t = &self.trajectory.t;
        let tf = self.direct.final_time;
        let finite = |field: &str, values: &[f64]| match values.iter().position(|x| !x.is_finite())
        {
            Some(node) => Err(GuessError::NonFinite {
                field: field.to_string(),
                node,
            }),
            None => Ok(()),
        };
        let get = |table: &IndexMap<String, Vec<f64>>,
                   group: &str,
                   name: &str|
         -> Result<Vec<f64>, GuessError> {
            let field = format!("trajectory.{group}.{name}");
            match table.get(name) {
                Some(v) if v.len() == t.len() => {
                    finite(&field, v)?;
                    Ok(v.clone())
                }
                Some(_) => Err(GuessError::WrongLength(field)),
                None => Err(GuessError::Missing(field)),
            }
        };
        let mut states = vec![vec![0.0; problem.states.len()]; t.len()];
        for (i, st) in problem.states.iter().enumerate() {
            for (k, v) in get(&self.trajectory.states, "states", &st.name)?
                .into_iter()
                .enumerate()
            {
                states[k][i] = v;
            }
        }
        let mut controls = vec![vec![0.0; problem.controls.len()]; t.len()];
        for (j, c) in problem.controls.iter().enumerate() {
            for (k, v) in get(&self.trajectory.controls, "controls", &c.name)?
                .into_iter()
                .enumerate()
            {
                controls[k][j] = v.clamp(c.min, c.max);
            }
        }
        Ok(Trajectory {
            s: t.iter().map(|x| x / tf).collect(),
            states,
            controls,
            final_time: tf,
        })
    }

    /// `trajectory.csv`: columns t, states, controls.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("t");
        for name in self
            .trajectory
            .states
            .keys()
            .chain(self.trajectory.controls.keys())
        {
            out.push(',');
            out.push_str(name);
        }
        out.push('\n');
        for (k, t) in self.trajectory.t.iter().enumerate() {
            let _ = write!(out, "{t:.17e}");
            for v in self
                .trajectory
                .states
                .values()
                .chain(self.trajectory.controls.values())
            {
                let _ = write!(out, ",{:.17e}", v[k]);
            }
            out.push('\n');
        }
        out
    }

    /// The human summary printed after a solve.
    pub fn summary(&self) -> String {
        let d = &self.direct;
        let mut s = String::new();
        let _ = writeln!(s, "{}: {}", self.problem, d.status);
        let _ = writeln!(
            s,
            "  final time T      {}",
            crate::numbers::Fixed(d.final_time, 12)
        );
        let _ = writeln!(
            s,
            "  intervals N       {} (meshes {:?})",
            d.intervals, d.meshes
        );
        let _ = writeln!(
            s,
            "  iterations        {} SCP ({} on the final mesh, {} Clarabel interior-point), {} Newton",
            d.iterations, d.final_mesh_iterations, d.conic_iterations, d.newton_iterations
        );
        let _ = writeln!(s, "  max defect        {:.3e}", d.max_defect);
        if let Some(m) = &d.target_manifold {
            let _ = writeln!(
                s,
                "  target manifold   max |g(x(T))| {:.3e} over {} constraint(s)",
                m.max_violation,
                m.constraints.len()
            );
        }
        path_lines(&mut s, d);
        let _ = writeln!(s, "  KKT residual      {:.3e}", d.kkt_residual);
        if let Some(so) = &d.second_order {
            let verdict = if so.holds() {
                "reduced Hessian positive definite"
            } else {
                "NOT positive definite on the constraints"
            };
            let _ = writeln!(
                s,
                "  inertia           {} negative pivots for {} constraints: {verdict} (δ = {:.0e})",
                so.negative_pivots, so.constraints, so.regularisation
            );
        }
        if let Some(p) = &d.start_perturbation {
            let _ = writeln!(s, "  degenerate start  {}", p.describe());
        }
        if let Some(r) = &d.restoration {
            let _ = writeln!(s, "  feasible start    {}", describe_restoration(r));
        }
        if !d.time_rescales.is_empty() {
            let guesses: Vec<String> = d.time_rescales.iter().map(|t| t.shown()).collect();
            let _ = writeln!(
                s,
                "  time scale        the solve failed far from its guess of T and was repeated from T = {} (the scale its outcome pointed at)",
                guesses.join(", then ")
            );
        }
        if let Some(eps) = d.perturbed_start {
            let _ = writeln!(
                s,
                "  saddle            the solve from the start ended at a saddle (a stationary point with negative curvature); solved again from the start with every control moved by {eps:.0e}·(u_max - u_min)·sin(2πs)"
            );
        }
        if !d.unit_scaled.is_empty() {
            let _ = writeln!(
                s,
                "  unit scale        {} (no magnitude in the problem data)",
                d.unit_scaled.join(", ")
            );
        }
        let _ = writeln!(
            s,
            "  ringing penalty   weight {:.0e}, value {:.3e} (in units of T)",
            d.control_variation_weight, d.variation_penalty
        );
        let _ = writeln!(s, "  wall time         {:.3} s", d.wall_time_s);
        s
    }
}

/// The summary's line on the restoration of a feasible start in T.
fn describe_restoration(r: &crate::direct::Restoration) -> String {
    let head = format!(
        "SCP from the start (T = {}) could not close the defects; {} feasibility solve(s) at fixed T", crate::numbers::Fixed(r.start_time, 6), r.solves
    );
    match (r.feasible_time, r.infeasible_time) {
        (Some(hi), Some(lo)) => {
            format!("{head}: infeasible at T = {lo_fixed}, feasible at T = {hi_fixed}, solved from there", lo_fixed = crate::numbers::Fixed(lo, 6), hi_fixed = crate::numbers::Fixed(hi, 6))
        }
        (Some(hi), None) => format!(
            "{head}: feasible at T = {hi_fixed}, solved from there",
            hi_fixed = crate::numbers::Fixed(hi, 6)
        ),
        (None, _) => format!("{head}: none closed the defects"),
    }
}

/// The summary's lines on the path constraints.
fn path_lines(s: &mut String, d: &DirectSummary) {
    let Some(p) = &d.path_constraints else {
        return;
    };
    let _ = writeln!(
        s,
        "  path constraints  max g(x) {:.3e} over {} constraint(s)",
        p.max_violation,
        p.constraints.len()
    );
    for (text, mu) in &p.multipliers {
        let largest = mu.iter().fold(0.0f64, |m, v| m.max(*v));
        let active = mu.iter().filter(|v| **v > 1e-9 * largest).count();
        let _ = writeln!(
            s,
            "    {text} <= 0: multiplier positive at {active} of {} nodes, largest {largest:.6e}",
            mu.len()
        );
    }
}

/// The path constraints at the discrete solution, when the problem has them.
fn path_summary(problem: &Problem, s: &DirectSolution) -> Option<PathSummary> {
    let column = |c: usize| s.path_multipliers.iter().map(|r| r[c]).collect::<Vec<_>>();
    (!problem.path_constraints.is_empty()).then(|| PathSummary {
        constraints: problem
            .path_constraints
            .iter()
            .map(|c| c.text.clone())
            .collect(),
        max_violation: s.path_violation,
        multipliers: problem
            .path_constraints
            .iter()
            .enumerate()
            .map(|(c, pc)| (pc.text.clone(), column(c)))
            .collect(),
    })
}

/// The JSON of a diagnosis that blames the state constraints.
fn infeasibility(s: &DirectSolution) -> Option<InfeasibilitySummary> {
    let d = s.constraint_diagnosis.as_ref()?;
    let crate::direct::ConstraintDiagnosis::Constraints { relaxed_time, .. } = d else {
        return None;
    };
    let constraints: Vec<CulpritSummary> = d
        .culprits()
        .iter()
        .map(|v| CulpritSummary {
            constraint: v.constraint.clone(),
            relaxed_violation: v.relaxed_violation,
            relaxed_at: v.relaxed_at,
        })
        .collect();
    (!constraints.is_empty()).then_some(InfeasibilitySummary {
        relaxed_time: *relaxed_time,
        constraints,
    })
}
