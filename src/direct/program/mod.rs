//! The discrete problem of one mesh as a nonlinear program, for the Newton-type solvers:
//!
//! `min φ(ŷ)  s.t.  ζ̂(ŷ) = 0,  l ≤ ŷ ≤ u`,  some unknowns fixed,
//!
//! with the objective φ (`T̂` plus the control-variation penalty), the scaled defects ζ̂ and the
//! bounds of the transcription. It owns the storage of one mesh's evaluations (allocated
//! once), the KKT matrix, and the trapezoid weight `ωᵥ` of every unknown (`h`-weighted
//! quantities — stationarity, the barrier, regularisation — are measured per unit of `ω`,
//! which makes tolerances independent of N; T̂ has weight 1).

pub mod kkt;

use crate::direct::interior::program::Program;
use crate::direct::program::kkt::Kkt;
use crate::model::ModelWorkspace;
use crate::sparse::ldl::{Inertia, LdlError};
use crate::sparse::symmetric::Factorisation;
use crate::transcription::{Evaluation, LagrangianHessian, NonFiniteDynamics, Transcription};

/// One mesh's nonlinear program and its workspaces.
pub(in crate::direct) struct Nlp<'t, 'm> {
    pub tr: &'t Transcription<'m>,
    /// Unknowns fixed by the boundary data.
    pub fixed: Vec<bool>,
    /// Trapezoid weight of every unknown.
    pub weight: Vec<f64>,
    /// Trapezoid weight of every defect row (its interval's step).
    pub row_weight: Vec<f64>,
    pub ws: ModelWorkspace,
    pub eval: Evaluation,
    pub hessian: LagrangianHessian,
    pub kkt: Kkt,
    /// The stored (column-compressed) defect Jacobian of the last evaluation.
    pub jacobian: Vec<f64>,
    /// Whether an optimum found on this mesh is certified by its inertia (the final mesh;
    /// on a coarser one the point is only a start for the next).
    pub certify: bool,
    rates: Vec<f64>,
    trial_defects: Vec<f64>,
}

impl<'t, 'm> Nlp<'t, 'm> {
    /// The program of `tr`.
    pub fn new(tr: &'t Transcription<'m>, factorisation: Factorisation) -> Nlp<'t, 'm> {
        let l = tr.layout;
        let mut weight = vec![1.0; l.len()];
        for k in 0..l.nodes {
            for a in 0..l.per_node() {
                weight[k * l.per_node() + a] = tr.mesh.weight(k);
            }
            for c in 0..l.path {
                weight[l.slack(k, c)] = tr.mesh.weight(k);
            }
        }
        // A terminal constraint weighs as a defect of the mean interval, a path row as its
        // node (its multiplier is a density in time, like the costates').
        let terminal_end = l.defects() + l.targets;
        let row_weight = (0..tr.constraints())
            .map(|r| match r {
                r if r < l.defects() => tr.mesh.step(r / l.states),
                r if r < terminal_end => 1.0 / tr.mesh.intervals() as f64,
                r => tr.mesh.weight((r - terminal_end) / l.path),
            })
            .collect();
        Nlp {
            fixed: tr.fixed.iter().map(Option::is_some).collect(),
            weight,
            row_weight,
            ws: tr.model.workspace(),
            eval: tr.evaluation(),
            hessian: tr.hessian_storage(),
            kkt: Kkt::new(tr, factorisation),
            jacobian: vec![0.0; tr.jacobian.nnz()],
            certify: true,
            rates: vec![0.0; l.nodes * l.states],
            trial_defects: vec![0.0; tr.constraints()],
            tr,
        }
    }
}

impl Program for Nlp<'_, '_> {
    type Error = NonFiniteDynamics;

    fn unknowns(&self) -> usize {
        self.tr.layout.len()
    }

    /// Defects and terminal constraints.
    fn rows(&self) -> usize {
        self.tr.constraints()
    }

    fn lower(&self) -> &[f64] {
        &self.tr.lower
    }

    fn upper(&self) -> &[f64] {
        &self.tr.upper
    }

    fn fixed_values(&self) -> &[Option<f64>] {
        &self.tr.fixed
    }

    fn fixed(&self) -> &[bool] {
        &self.fixed
    }

    fn weight(&self) -> &[f64] {
        &self.weight
    }

    fn row_weight(&self) -> &[f64] {
        &self.row_weight
    }

    fn objective(&self, y: &[f64]) -> f64 {
        self.tr.objective(y)
    }

    fn add_objective_gradient(&self, y: &[f64], out: &mut [f64]) {
        self.tr.add_objective_gradient(y, out);
    }

    /// Defects and Jacobian at `y` (kept in `self.eval`, `self.jacobian`).
    fn evaluate(&mut self, y: &[f64]) -> Result<(), NonFiniteDynamics> {
        self.tr.evaluate_into(y, &mut self.ws, &mut self.eval)?;
        self.tr
            .jacobian
            .scatter(&self.eval.jacobian, &mut self.jacobian);
        Ok(())
    }

    fn constraints(&self) -> &[f64] {
        &self.eval.defects
    }

    fn trial_constraints(&mut self, y: &[f64]) -> Result<&[f64], NonFiniteDynamics> {
        self.tr
            .defects_into(y, &mut self.ws, &mut self.rates, &mut self.trial_defects)?;
        Ok(&self.trial_defects)
    }

    fn lagrangian_gradient(&self, y: &[f64], lambda: &[f64], out: &mut [f64]) {
        self.tr
            .jacobian
            .multiply_transpose(&self.jacobian, lambda, out);
        self.tr.add_objective_gradient(y, out);
    }

    fn hessian(&mut self, y: &[f64], lambda: &[f64]) {
        self.tr
            .lagrangian_hessian_into(y, lambda, &self.eval, &mut self.ws, &mut self.hessian);
    }

    fn assemble(&mut self, diagonal: &[f64], held: &[bool], primal: &[f64], dual: f64) {
        self.kkt
            .assemble(&self.hessian, &self.jacobian, diagonal, held, primal, dual);
    }

    fn factorize(&mut self, keep: bool) -> Result<Inertia, LdlError> {
        self.kkt.factorize_keeping(keep)
    }

    fn solve(
        &mut self,
        rx: &mut [f64],
        ry: &mut [f64],
        tolerance: f64,
        max_refinements: usize,
    ) -> Option<f64> {
        self.kkt
            .solve(rx, ry, tolerance, max_refinements)
            .relative_residual
    }

    fn factorisations(&self) -> usize {
        self.kkt.factorisations
    }

    fn certify(&self) -> bool {
        self.certify
    }

    /// The mesh's intervals and the final time `T` of `y`.
    fn describe(&self, y: &[f64]) -> (usize, f64) {
        (self.tr.mesh.intervals(), self.tr.final_time(y))
    }
}
