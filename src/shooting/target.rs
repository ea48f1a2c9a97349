//! The target manifold `g(x(T)) = 0` in the shooting problem (docs/numerics.md §15).
//!
//! With terminal constraints the final state is free on the manifold, and the maximum
//! principle's transversality condition says `λᵢ(T) = Σⱼ μⱼ ∂gⱼ/∂xᵢ(x(T))` for every state
//! left free by `[final]`, for some multipliers `μ`. The multipliers join the unknowns, and
//! the conditions `g(x(T)) = 0` and the transversality rows make the system square again
//! (p new unknowns, p new rows). Their Jacobians need `∇g` and the second derivatives
//! `∂²gⱼ/∂xᵢ∂xₐ`: both are compiled here, as the gradients of `g` and of its normals.

use super::equations::{Condition, PhaseSweep, ShootingProblem, Side};
use super::error::{SetupError, TapeRole};
use super::functions::{GradientTape, ShotVariables};
use crate::expr::Context;
use crate::pmp::PontryaginSystem;
use nalgebra::DMatrix;

/// The compiled terminal constraints of the shot subsystem.
pub struct TargetTapes {
    /// Indices of its constraints among the problem's (those of the shot subsystem).
    pub indices: Vec<usize>,
    constraints: GradientTape,
    normals: GradientTape,
    count: usize,
    n: usize,
    m: usize,
}

/// Values and gradients (row-major, `rows × 2n`, in `z = (x, λ)`) of a group of functions.
pub struct EndValues {
    /// The values.
    pub values: Vec<f64>,
    /// Their gradients in `z`.
    pub gradient: Vec<f64>,
}

impl TargetTapes {
    /// The constraints of `system` that involve the shot states (all of their states are shot:
    /// the subsystem split keeps the states of one constraint together); `None` when there
    /// are none.
    pub fn new(
        context: &mut Context,
        system: &PontryaginSystem,
        variables: &ShotVariables,
    ) -> Result<Option<TargetTapes>, SetupError> {
        let shot: Vec<_> = variables.states.iter().map(|&i| system.states[i]).collect();
        let indices: Vec<usize> = (0..system.terminal.len())
            .filter(|&j| {
                let free = context.free_symbols(system.terminal[j]);
                free.iter().any(|s| shot.contains(s))
            })
            .collect();
        let constraints: Vec<_> = indices.iter().map(|&j| system.terminal[j]).collect();
        if constraints.is_empty() {
            return Ok(None);
        }
        let mut normals = Vec::new();
        for &g in &constraints {
            for &x in &shot {
                normals.push(context.derivative(g, x));
            }
        }
        let role = TapeRole::TargetManifold;
        Ok(Some(TargetTapes {
            indices,
            count: constraints.len(),
            n: variables.n(),
            m: variables.m(),
            constraints: GradientTape::new(context, system, variables, &constraints, role.clone())?,
            normals: GradientTape::new(context, system, variables, &normals, role)?,
        }))
    }

    /// Number of constraints p.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether there are none (never, once built).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    fn evaluate(tape: &mut GradientTape, z: &[f64], n: usize, m: usize) -> EndValues {
        let rows = tape.outputs();
        let width = 2 * n + m;
        let mut values = vec![0.0; rows];
        let mut full = vec![0.0; rows * width];
        tape.evaluate_with_gradient(z, &vec![0.0; m], -1.0, &mut values, &mut full);
        let gradient = (0..rows)
            .flat_map(|r| full[r * width..r * width + 2 * n].to_vec())
            .collect();
        EndValues { values, gradient }
    }

    /// `g(x)` at `z = (x, λ)`, with its gradient.
    pub fn constraints(&mut self, z: &[f64]) -> EndValues {
        Self::evaluate(&mut self.constraints, z, self.n, self.m)
    }

    /// The normals `∂gⱼ/∂xᵢ` (row-major `p × n`: output `j·n + i`), with their gradients.
    pub fn normals(&mut self, z: &[f64]) -> EndValues {
        Self::evaluate(&mut self.normals, z, self.n, self.m)
    }

    /// The multipliers that best satisfy the transversality conditions at `z`: the least
    /// squares solution of `λᵢ = Σⱼ μⱼ ∂gⱼ/∂xᵢ` over the states `free` (indices into the shot
    /// states); zeros when the normals are rank deficient there.
    pub fn fit_multipliers(&mut self, z: &[f64], free: &[usize]) -> Vec<f64> {
        let (p, n) = (self.count, self.n);
        let normals = self.normals(z).values;
        let a = nalgebra::DMatrix::from_fn(free.len(), p, |r, j| normals[j * n + free[r]]);
        let b = nalgebra::DVector::from_iterator(free.len(), free.iter().map(|&i| z[n + i]));
        let svd = a.svd(true, true);
        let largest = svd.singular_values.iter().fold(0.0f64, |m, v| m.max(*v));
        let fit = svd.solve(&b, 1e-12 * largest);
        match fit {
            Ok(mu) if mu.iter().all(|v| v.is_finite()) => mu.iter().copied().collect(),
            _ => vec![0.0; p],
        }
    }
}

/// The rows of the target manifold in the shooting problem.
impl ShootingProblem<'_> {
    /// Divides each terminal-constraint row by `maxᵢ |∂gⱼ/∂xᵢ| · scale[i]` at `z` (the
    /// constraint's change over a typical change of the states; 1 where that is not positive).
    pub fn scale_terminal_rows(&mut self, z: &[f64], scale: &[f64]) {
        let n = self.initial_state.len();
        let Some(target) = self.flow.target.as_mut() else {
            return;
        };
        let normals = target.normals(z).values;
        for (row, c) in self.conditions.iter().enumerate() {
            if let Condition::Terminal(j) = *c {
                let s = (0..n).fold(0.0f64, |m, i| m.max((normals[j * n + i] * scale[i]).abs()));
                self.row_scale[row] = if s.is_finite() && s > 0.0 { s } else { 1.0 };
            }
        }
    }

    /// Sets [`ShootingProblem::multiplier_guess`] to the least-squares fit of the
    /// transversality conditions at `z_end` (no-op without a target manifold).
    pub fn fit_multipliers(&mut self, z_end: &[f64]) {
        let free: Vec<usize> = (0..self.final_state.len())
            .filter(|&i| self.final_state[i].is_none())
            .collect();
        if let Some(target) = self.flow.target.as_mut() {
            self.multiplier_guess = target.fit_multipliers(z_end, &free);
        }
    }

    /// `Σⱼ μⱼ ∂gⱼ/∂xᵢ(x(T))` of the transversality row of shot state i (0 without a target
    /// manifold), from the `normals` at x(T); with `jacobian`, subtracts its derivatives from that row.
    pub(super) fn manifold_normal(
        &mut self,
        w: &[f64],
        sweep: &PhaseSweep,
        i: usize,
        normals: Option<&EndValues>,
        jacobian: Option<(&mut DMatrix<f64>, usize)>,
    ) -> f64 {
        let n = self.initial_state.len();
        let (mu, offset) = (self.multipliers(w), self.multiplier_offset());
        let Some(normals) = normals else {
            return 0.0;
        };
        let value = (0..mu.len())
            .map(|j| mu[j] * normals.values[j * n + i])
            .sum();
        if let Some((jm, row)) = jacobian {
            let d = 2 * n;
            let mut grad = vec![0.0; d];
            for (j, m) in mu.iter().enumerate() {
                jm[(row, offset + j)] -= normals.values[j * n + i];
                let g = &normals.gradient[(j * n + i) * d..(j * n + i + 1) * d];
                for (a, v) in grad.iter_mut().zip(g) {
                    *a += m * v;
                }
            }
            let last = (self.phases.len() - 1, Side::End);
            self.point_row(jm, row, sweep, last, &grad, -1.0);
        }
        value
    }
}
