//! A thin adapter over Clarabel for convex quadratic programs with a fixed sparsity pattern.
//!
//! Problem form (Clarabel's): `min ½ xᵀPx + qᵀx  s.t.  A x + s = b`, with `s = 0` on the first
//! `equalities` rows and `s ≥ 0` on the remaining `inequalities` rows (so those read
//! `A x ≤ b`); `P` is given by its upper triangle. At a solution `P x + q + Aᵀ z = 0` with
//! `z ≥ 0` on the inequality rows. The first solve builds the solver; later solves with the
//! same patterns update P, q, A, b in place (presolve off, structural zeros kept), which saves
//! the symbolic set-up. Knows nothing of optimal control.

use crate::sparse::Pattern;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use std::fmt;

/// A quadratic program in Clarabel's form with stored values on fixed patterns.
#[derive(Clone, Debug)]
pub struct QuadraticProgram {
    /// Pattern of P's upper triangle (n × n).
    pub p_pattern: Pattern,
    /// Stored values of P.
    pub p_values: Vec<f64>,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Pattern of A (rows × n).
    pub a_pattern: Pattern,
    /// Stored values of A.
    pub a_values: Vec<f64>,
    /// Right-hand side.
    pub b: Vec<f64>,
    /// Number of leading equality rows.
    pub equalities: usize,
    /// Dimensions of the second-order cones `{(t, s) : ‖s‖ ≤ t}` of the last rows, in order
    /// (the rows between the equalities and them are `≥ 0`).
    pub second_order: Vec<usize>,
}

/// Which sparse LDLᵀ Clarabel factorises its KKT systems with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConicBackend {
    /// QDLDL (Clarabel's default).
    #[default]
    Qdldl,
    /// faer's supernodal LDLᵀ (needs the crate feature `clarabel-faer`).
    Faer,
}

impl ConicBackend {
    /// Clarabel's name of the method.
    fn method(self) -> &'static str {
        match self {
            ConicBackend::Qdldl => "qdldl",
            ConicBackend::Faer => "faer",
        }
    }

    /// Whether this build of the crate has it.
    pub fn available(self) -> bool {
        match self {
            ConicBackend::Qdldl => true,
            ConicBackend::Faer => cfg!(feature = "clarabel-faer"),
        }
    }
}

/// Solver settings of a [`ConicSolver`] (the tolerance can change between solves).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConicSettings {
    /// Relative and absolute gap and feasibility tolerance.
    pub tolerance: f64,
    /// Interior-point iteration limit.
    pub max_iterations: u32,
    /// Iterative refinement of the KKT solves.
    pub iterative_refinement: bool,
    /// The KKT factorisation.
    pub backend: ConicBackend,
}

impl Default for ConicSettings {
    fn default() -> ConicSettings {
        ConicSettings {
            tolerance: 1e-10,
            max_iterations: 200,
            iterative_refinement: true,
            backend: ConicBackend::Qdldl,
        }
    }
}

/// Clarabel's termination status, one variant each.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ConicStatus {
    /// Solved to the requested tolerance.
    Solved,
    /// Solved to a reduced tolerance.
    AlmostSolved,
    /// Certificate of primal infeasibility.
    PrimalInfeasible,
    /// Certificate of dual infeasibility (unbounded below).
    DualInfeasible,
    /// Primal infeasible at reduced accuracy.
    AlmostPrimalInfeasible,
    /// Dual infeasible at reduced accuracy.
    AlmostDualInfeasible,
    /// Iteration limit.
    MaxIterations,
    /// Time limit.
    MaxTime,
    /// Numerical error in the interior-point method.
    NumericalError,
    /// No progress.
    InsufficientProgress,
    /// Not solved (should not be returned after a solve).
    Unsolved,
    /// Stopped by a callback.
    CallbackTerminated,
}

impl ConicStatus {
    fn from_clarabel(s: SolverStatus) -> ConicStatus {
        match s {
            SolverStatus::Solved => ConicStatus::Solved,
            SolverStatus::AlmostSolved => ConicStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible => ConicStatus::PrimalInfeasible,
            SolverStatus::DualInfeasible => ConicStatus::DualInfeasible,
            SolverStatus::AlmostPrimalInfeasible => ConicStatus::AlmostPrimalInfeasible,
            SolverStatus::AlmostDualInfeasible => ConicStatus::AlmostDualInfeasible,
            SolverStatus::MaxIterations => ConicStatus::MaxIterations,
            SolverStatus::MaxTime => ConicStatus::MaxTime,
            SolverStatus::NumericalError => ConicStatus::NumericalError,
            SolverStatus::InsufficientProgress => ConicStatus::InsufficientProgress,
            SolverStatus::Unsolved => ConicStatus::Unsolved,
            SolverStatus::CallbackTerminated => ConicStatus::CallbackTerminated,
        }
    }

    /// True for a usable solution (full or reduced accuracy).
    pub fn is_solution(self) -> bool {
        matches!(self, ConicStatus::Solved | ConicStatus::AlmostSolved)
    }

    /// True for a certificate of (primal) infeasibility.
    pub fn is_infeasible(self) -> bool {
        matches!(
            self,
            ConicStatus::PrimalInfeasible | ConicStatus::AlmostPrimalInfeasible
        )
    }
}

impl fmt::Display for ConicStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{self:?}")
    }
}

/// A solution with the solver's statistics.
#[derive(Clone, Debug)]
pub struct ConicSolution {
    /// Primal solution.
    pub x: Vec<f64>,
    /// Dual solution: `P x + q + Aᵀ z = 0`.
    pub z: Vec<f64>,
    /// Termination status.
    pub status: ConicStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time of set-up (first solve) or data update, and solve, in seconds.
    pub solve_time: f64,
}

/// The solver rejected the problem data.
#[derive(Clone, Debug, PartialEq)]
pub struct ConicError(pub String);

impl fmt::Display for ConicError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "the conic solver rejected the subproblem: {}", self.0)
    }
}

impl std::error::Error for ConicError {}

/// A Clarabel solver kept across solves of programs with the same patterns.
pub struct ConicSolver {
    settings: ConicSettings,
    solver: Option<DefaultSolver<f64>>,
    shape: Option<(usize, usize, usize, usize, usize, Vec<usize>)>,
}

fn csc(pattern: &Pattern, values: &[f64]) -> CscMatrix<f64> {
    CscMatrix::new(
        pattern.rows,
        pattern.cols,
        pattern.col_ptr.clone(),
        pattern.row_idx.clone(),
        values.to_vec(),
    )
}

impl ConicSolver {
    /// A solver with the given settings; nothing is built until the first solve.
    pub fn new(settings: ConicSettings) -> ConicSolver {
        ConicSolver {
            settings,
            solver: None,
            shape: None,
        }
    }

    fn clarabel_settings(&self) -> Result<DefaultSettings<f64>, ConicError> {
        let t = self.settings.tolerance;
        DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(self.settings.max_iterations)
            .tol_gap_abs(t)
            .tol_gap_rel(t)
            .tol_feas(t)
            .tol_ktratio(t.max(1e-8))
            .iterative_refinement_enable(self.settings.iterative_refinement)
            .direct_solve_method(self.settings.backend.method().to_string())
            .build()
            .map_err(|e| ConicError(e.to_string()))
    }

    /// Changes the interior-point tolerance for the next solves (kept across rebuilds).
    pub fn set_tolerance(&mut self, tolerance: f64) -> Result<(), ConicError> {
        if self.settings.tolerance == tolerance {
            return Ok(());
        }
        self.settings.tolerance = tolerance;
        let settings = self.clarabel_settings()?;
        if let Some(solver) = self.solver.as_mut() {
            solver
                .update_settings(settings)
                .map_err(|e| ConicError(e.to_string()))?;
        }
        Ok(())
    }

    /// Solves `qp`, updating the existing solver in place when the patterns are unchanged.
    pub fn solve(&mut self, qp: &QuadraticProgram) -> Result<ConicSolution, ConicError> {
        let n = qp.p_pattern.cols;
        let shape = (
            n,
            qp.a_pattern.rows,
            qp.p_pattern.nnz(),
            qp.a_pattern.nnz(),
            qp.equalities,
            qp.second_order.clone(),
        );
        let start = std::time::Instant::now();
        let reuse = self.shape.as_ref() == Some(&shape) && self.solver.is_some();
        if reuse {
            let solver = self.solver.as_mut().expect("checked above");
            solver
                .update_P(&qp.p_values)
                .and_then(|_| solver.update_q(&qp.q))
                .and_then(|_| solver.update_A(&qp.a_values))
                .and_then(|_| solver.update_b(&qp.b))
                .map_err(|e| ConicError(e.to_string()))?;
        } else {
            let conic_rows: usize = qp.second_order.iter().sum();
            let mut cones = vec![
                SupportedConeT::ZeroConeT(qp.equalities),
                SupportedConeT::NonnegativeConeT(qp.a_pattern.rows - qp.equalities - conic_rows),
            ];
            cones.extend(
                qp.second_order
                    .iter()
                    .map(|&d| SupportedConeT::SecondOrderConeT(d)),
            );
            let p = csc(&qp.p_pattern, &qp.p_values);
            let a = csc(&qp.a_pattern, &qp.a_values);
            let solver =
                DefaultSolver::new(&p, &qp.q, &a, &qp.b, &cones, self.clarabel_settings()?)
                    .map_err(|e| ConicError(e.to_string()))?;
            self.solver = Some(solver);
            self.shape = Some(shape);
        }
        let solver = self.solver.as_mut().expect("built above");
        solver.solve();
        let s = &solver.solution;
        Ok(ConicSolution {
            x: s.x.clone(),
            z: s.z.clone(),
            status: ConicStatus::from_clarabel(s.status),
            iterations: s.iterations,
            solve_time: start.elapsed().as_secs_f64(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min ½(x₀² + x₁²) - x₀  s.t. x₀ + x₁ = 1, x₀ ≤ 0.8: x = (0.8, 0.2).
    fn small() -> QuadraticProgram {
        let p_pattern = Pattern::new(2, 2, &[(0, 0), (1, 1)]);
        let a_pattern = Pattern::new(2, 2, &[(0, 0), (0, 1), (1, 0)]);
        QuadraticProgram {
            p_values: vec![1.0, 1.0],
            q: vec![-1.0, 0.0],
            a_values: {
                let mut v = vec![0.0; a_pattern.nnz()];
                a_pattern.scatter(&[1.0, 1.0, 1.0], &mut v);
                v
            },
            p_pattern,
            a_pattern,
            b: vec![1.0, 0.8],
            equalities: 1,
            second_order: Vec::new(),
        }
    }

    /// min -x₀ - x₁ s.t. ‖(x₀, x₁)‖ ≤ 1: x = (1/√2, 1/√2), a second-order cone
    /// `(1, x₀, x₁) ∈ SOC(3)` written as `s = b - A x` with `b = (1, 0, 0)`, `A = [0; -I]`.
    #[test]
    fn a_second_order_cone_bounds_a_norm() {
        let p_pattern = Pattern::new(2, 2, &[]);
        let a_pattern = Pattern::new(3, 2, &[(1, 0), (2, 1)]);
        let mut a_values = vec![0.0; a_pattern.nnz()];
        a_pattern.scatter(&[-1.0, -1.0], &mut a_values);
        let qp = QuadraticProgram {
            p_values: vec![],
            q: vec![-1.0, -1.0],
            a_values,
            p_pattern,
            a_pattern,
            b: vec![1.0, 0.0, 0.0],
            equalities: 0,
            second_order: vec![3],
        };
        let s = ConicSolver::new(ConicSettings::default())
            .solve(&qp)
            .unwrap();
        assert_eq!(s.status, ConicStatus::Solved);
        let r = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (s.x[0] - r).abs() < 1e-7 && (s.x[1] - r).abs() < 1e-7,
            "{:?}",
            s.x
        );
    }

    #[test]
    fn solves_and_updates_in_place() {
        let mut solver = ConicSolver::new(ConicSettings::default());
        let mut qp = small();
        let s = solver.solve(&qp).unwrap();
        assert_eq!(s.status, ConicStatus::Solved);
        assert!((s.x[0] - 0.8).abs() < 1e-8 && (s.x[1] - 0.2).abs() < 1e-8);
        // Stationarity P x + q + Aᵀ z = 0 gives the multiplier of x₀ ≤ 0.8.
        assert!((s.z[0] + 0.2).abs() < 1e-7, "{:?}", s.z);
        assert!((s.z[1] - 0.4).abs() < 1e-7, "{:?}", s.z);
        qp.b[1] = 0.3;
        let s = solver.solve(&qp).unwrap();
        assert!((s.x[0] - 0.3).abs() < 1e-8, "{:?}", s.x);
    }

    #[test]
    fn infeasibility_is_a_status() {
        let mut solver = ConicSolver::new(ConicSettings::default());
        let mut qp = small();
        // x₀ + x₁ = 1 with x₀ ≤ 0.2 and x₁ ≤ 0.2 is infeasible.
        qp.a_pattern = Pattern::new(3, 2, &[(0, 0), (0, 1), (1, 0), (2, 1)]);
        qp.a_values = vec![0.0; qp.a_pattern.nnz()];
        qp.a_pattern
            .scatter(&[1.0, 1.0, 1.0, 1.0], &mut qp.a_values);
        qp.b = vec![1.0, 0.2, 0.2];
        let s = solver.solve(&qp).unwrap();
        assert!(s.status.is_infeasible(), "{}", s.status);
    }
}
