//! The target manifold of `[final] constraints`: `g(x(T)) = 0`, `g: ℝⁿ → ℝᵖ`, with its exact
//! Jacobian `G = ∂g/∂x` and second derivatives `∂²gⱼ/∂xₐ∂x_b`, compiled once.
//!
//! The direct stage appends the `p` equations to the defects (their multipliers `μ`), and the
//! maximum principle's transversality condition on the manifold reads
//! `λ(T) = Gᵀ μ` in the components left free by `[final]` (docs/numerics.md §15).
//!
//! The same compiled form serves the path constraints `g(x) ≤ 0` of `[path] constraints`
//! ([`crate::model::Model::path`]), which the direct stage imposes at every node.

use crate::expr::{Context, ExprId, SparseJacobian, SymbolId, Tape, TapeInput};
use std::collections::HashMap;

/// One structural non-zero `∂²gⱼ/∂xₐ∂x_b`, `a ≤ b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ManifoldCurvature {
    /// The constraint.
    pub constraint: usize,
    /// First state.
    pub a: usize,
    /// Second state, `a ≤ b`.
    pub b: usize,
}

/// `g`, `∂g/∂x` and `∂²g/∂x²` of the terminal constraints; empty when `[final]` has none.
#[derive(Clone, Debug)]
pub struct TargetManifold {
    /// `gⱼ`, one expression per constraint.
    pub constraints: Vec<ExprId>,
    /// Structural non-zeros of `∂g/∂x`.
    pub jacobian: SparseJacobian,
    /// Structural non-zeros of the second derivatives.
    pub curvature: Vec<ManifoldCurvature>,
    n_inputs: usize,
    n_states: usize,
    tape: Tape,
    curvature_tape: Tape,
}

/// The projection of a point onto the manifold failed: the constraints' gradients in the free
/// states are rank deficient there, or Gauss–Newton did not converge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoProjection {
    /// `‖g‖∞` where it stopped.
    pub residual: f64,
}

impl TargetManifold {
    /// Compiles the constraints (tape inputs `[x, u]`, as the model's, through `bindings`).
    pub fn new(
        ctx: &mut Context,
        constraints: Vec<ExprId>,
        states: &[SymbolId],
        n_inputs: usize,
        bindings: &HashMap<SymbolId, TapeInput>,
    ) -> TargetManifold {
        let jacobian = ctx.jacobian(&constraints, states);
        let mut curvature = Vec::new();
        let mut second = Vec::new();
        for (&j, (&a, &da)) in jacobian
            .rows
            .iter()
            .zip(jacobian.cols.iter().zip(&jacobian.entries))
        {
            for (b, &sb) in states.iter().enumerate().skip(a) {
                let dab = ctx.derivative(da, sb);
                if !ctx.is_zero(dab) {
                    curvature.push(ManifoldCurvature {
                        constraint: j,
                        a,
                        b,
                    });
                    second.push(dab);
                }
            }
        }
        let mut outputs = constraints.clone();
        outputs.extend(&jacobian.entries);
        let bind = |s| bindings.get(&s).copied();
        let tape = ctx.compile(&outputs, n_inputs, &bind).expect(
            "validation admits only states and parameters in [final] and [path] constraints",
        );
        let curvature_tape = ctx.compile(&second, n_inputs, &bind).expect(
            "validation admits only states and parameters in [final] and [path] constraints",
        );
        TargetManifold {
            constraints,
            jacobian,
            curvature,
            n_inputs,
            n_states: states.len(),
            tape,
            curvature_tape,
        }
    }

    /// Number of constraints p.
    pub fn len(&self) -> usize {
        self.constraints.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.constraints.is_empty()
    }

    fn inputs(&self, x: &[f64]) -> Vec<f64> {
        let mut inputs = vec![0.0; self.n_inputs];
        inputs[..x.len()].copy_from_slice(x);
        inputs
    }

    /// `g(x)` and the non-zeros of `∂g/∂x` (in [`TargetManifold::jacobian`]'s order).
    pub fn evaluate(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut out = self.tape.evaluate_to_vec(&self.inputs(x));
        let jac = out.split_off(self.len());
        (out, jac)
    }

    /// `G = ∂g/∂x` at `x`, dense, row j = `∇gⱼ`.
    pub fn gradients(&self, x: &[f64]) -> Vec<Vec<f64>> {
        let (_, entries) = self.evaluate(x);
        let mut g = vec![vec![0.0; self.n_states]; self.len()];
        for ((&j, &i), v) in self
            .jacobian
            .rows
            .iter()
            .zip(&self.jacobian.cols)
            .zip(entries)
        {
            g[j][i] = v;
        }
        g
    }

    /// Every [`ManifoldCurvature`] at `x` (same order).
    pub fn curvature_values(&self, x: &[f64]) -> Vec<f64> {
        self.curvature_tape.evaluate_to_vec(&self.inputs(x))
    }

    /// `Σⱼ μⱼ ∇²gⱼ(x)`, dense `n × n`, row-major.
    pub fn weighted_curvature(&self, x: &[f64], mu: &[f64]) -> Vec<f64> {
        let n = self.n_states;
        let mut h = vec![0.0; n * n];
        for (c, v) in self.curvature.iter().zip(self.curvature_values(x)) {
            let w = mu[c.constraint] * v;
            h[c.a * n + c.b] += w;
            if c.a != c.b {
                h[c.b * n + c.a] += w;
            }
        }
        h
    }

    /// Whether every constraint holds at `x` up to rounding: `|gⱼ(x)|` at most 1e-12 of its
    /// terms' size `maxᵢ |∂gⱼ/∂xᵢ · xᵢ|` (a test without units), or exactly 0.
    pub fn holds_at(&self, x: &[f64]) -> bool {
        let (g, _) = self.evaluate(x);
        let normals = self.gradients(x);
        g.iter().zip(&normals).all(|(gj, row)| {
            let size = row
                .iter()
                .zip(x)
                .fold(0.0f64, |m, (d, xi)| m.max((d * xi).abs()));
            *gj == 0.0 || gj.abs() <= 1e-12 * size
        })
    }

    /// The point of the manifold nearest `x` in the components that `fixed` leaves free (the
    /// fixed ones set to their values): Gauss–Newton with minimum-norm steps, in the metric of
    /// `scale` (one typical magnitude per state), each step halved until it lowers `‖g‖∞`.
    pub fn project(
        &self,
        x: &[f64],
        fixed: &[Option<f64>],
        scale: &[f64],
    ) -> Result<Vec<f64>, NoProjection> {
        let mut z: Vec<f64> = x
            .iter()
            .zip(fixed)
            .map(|(&xi, f)| f.unwrap_or(xi))
            .collect();
        let free: Vec<usize> = (0..z.len()).filter(|&i| fixed[i].is_none()).collect();
        let norm = |g: &[f64]| match g.iter().any(|v| !v.is_finite()) {
            true => f64::INFINITY,
            false => g.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        };
        let mut residual = f64::INFINITY;
        for _ in 0..50 {
            let (g, _) = self.evaluate(&z);
            residual = norm(&g);
            if self.holds_at(&z) {
                return Ok(z);
            }
            if !residual.is_finite() {
                break;
            }
            // Minimum-norm step: A = G_free·S, solve (A Aᵀ + δI) w = -g, dx = S Aᵀ w (δ only
            // when A Aᵀ is singular: a point where the normals are dependent).
            let grads = self.gradients(&z);
            let p = self.len();
            let a: Vec<Vec<f64>> = grads
                .iter()
                .map(|row| free.iter().map(|&i| row[i] * scale[i]).collect())
                .collect();
            let gram = nalgebra::DMatrix::from_fn(p, p, |r, c| {
                a[r].iter().zip(&a[c]).map(|(x, y)| x * y).sum::<f64>()
            });
            let rhs = nalgebra::DVector::from_iterator(p, g.iter().map(|v| -v));
            let largest = gram.diagonal().iter().fold(0.0f64, |m, v| m.max(*v));
            let damped = gram.clone() + nalgebra::DMatrix::identity(p, p) * (1e-12 * largest);
            let Some(w) = gram
                .cholesky()
                .or_else(|| damped.cholesky())
                .map(|c| c.solve(&rhs))
            else {
                break;
            };
            let step: Vec<f64> = free
                .iter()
                .enumerate()
                .map(|(q, &i)| scale[i] * (0..p).map(|r| a[r][q] * w[r]).sum::<f64>())
                .collect();
            // Halve the step until the residual is finite and smaller (a step out of the
            // constraint's domain, `sqrt` of a negative number, is cut back).
            let mut length = 1.0;
            let accepted = loop {
                let mut trial = z.clone();
                for (&i, d) in free.iter().zip(&step) {
                    trial[i] += length * d;
                }
                let rt = norm(&self.evaluate(&trial).0);
                if rt.is_finite() && rt < residual {
                    break Some(trial);
                }
                length *= 0.5;
                if length < 1e-10 {
                    break None;
                }
            };
            match accepted {
                Some(trial) => z = trial,
                None => break,
            }
        }
        Err(NoProjection { residual })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::input_bindings;

    fn circle() -> (Context, TargetManifold) {
        let mut ctx = Context::new();
        for name in ["x", "y", "v"] {
            ctx.symbol(name);
        }
        let g = ctx.parse_expression("x^2 + y^2 - 1").expect("parses");
        let states = ["x", "y", "v"].map(|s| ctx.symbol_id(s).expect("declared"));
        let bindings = input_bindings(&states, &[], &[]);
        let m = TargetManifold::new(&mut ctx, vec![g], &states, 3, &bindings);
        (ctx, m)
    }

    #[test]
    fn the_circle_has_its_gradient_and_curvature() {
        let (_, m) = circle();
        let (g, _) = m.evaluate(&[0.6, 0.8, 5.0]);
        assert!(g[0].abs() < 1e-15);
        assert_eq!(m.gradients(&[0.6, 0.8, 5.0])[0], vec![1.2, 1.6, 0.0]);
        assert_eq!(
            m.weighted_curvature(&[0.0, 0.0, 0.0], &[0.5]),
            vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
        );
    }

    #[test]
    fn a_point_is_projected_onto_the_circle_along_its_normal() {
        let (_, m) = circle();
        let z = m
            .project(&[2.0, 2.0, 7.0], &[None, None, Some(0.0)], &[1.0; 3])
            .expect("projects");
        let r = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (z[0] - r).abs() < 1e-12 && (z[1] - r).abs() < 1e-12,
            "{z:?}"
        );
        assert_eq!(z[2], 0.0);
        assert!(m
            .project(&[2.0, 2.0, 0.0], &[Some(0.0), Some(0.0), None], &[1.0; 3])
            .is_err());
    }

    #[test]
    fn a_projection_step_out_of_the_domain_is_cut_back() {
        let mut ctx = Context::new();
        ctx.symbol("x");
        let g = ctx.parse_expression("sqrt(x) - 0.5").expect("parses");
        let states = [ctx.symbol_id("x").expect("declared")];
        let bindings = input_bindings(&states, &[], &[]);
        let m = TargetManifold::new(&mut ctx, vec![g], &states, 1, &bindings);
        // The full Gauss–Newton step from x = 2 lands at x < 0, where sqrt is not finite.
        let z = m.project(&[2.0], &[None], &[2.0]).expect("projects");
        assert!((z[0] - 0.25).abs() < 1e-13, "{z:?}");
    }
}
