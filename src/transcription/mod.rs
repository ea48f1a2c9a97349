//! Trapezoidal collocation with free final time (docs/numerics.md §1).
//!
//! Time is normalised, `t = T s` with `s ∈ [0, 1]` on a mesh `0 = s₀ < … < s_N = 1`
//! (`h_k = s_{k+1} - s_k`; uniform by default, any mesh allowed), so `dx/ds = T f(x, u)`. The
//! unknowns are the states `X_k` and controls `U_k` at the `N + 1` nodes and `T`; the defects
//!
//! `ζ_k = X_{k+1} - X_k - (h_k T / 2) (f(X_k, U_k) + f(X_{k+1}, U_{k+1})) = 0`,  k = 0..N-1,
//!
//! with the control (and optional state) bounds at every node, `X_0` fixed, the listed final
//! states fixed and `T ≥ T_min` make the discrete problem `min T`.
//!
//! Every unknown is scaled to O(1) from the problem data ([`scaling`]): `x = x_off + x_scale · x̂`,
//! `u = u_off + u_scale · û`, `T = T_ref · T̂`, and defect row i is divided by the scale of
//! state i. The variables are laid out node by node, `[x̂₀ û₀ x̂₁ û₁ … x̂_N û_N ŝ₀ … ŝ_N T̂]`.
//!
//! A path constraint `g_c(x) ≤ 0` of `[path] constraints` is imposed at every node as the
//! equation `g_c(X_k) / c_c + ŝ_{k,c} = 0` with a slack `ŝ_{k,c} ≥ 0` (the slacks of all nodes
//! follow the node unknowns; none without path constraints), `c_c` its row scale (below). The
//! rows are the defects, the terminal constraints, then the path rows node by node.

mod evaluate;
mod objective;
pub mod scaling;

pub use evaluate::{Evaluation, LagrangianHessian, NonFiniteDynamics};
pub use scaling::ScaleSource;

use crate::model::Model;
use crate::problem::Problem;
use crate::sparse::Pattern;

/// Normalised mesh `0 = s₀ < s₁ < … < s_N = 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// The nodes.
    pub nodes: Vec<f64>,
}

impl Mesh {
    /// `N` equal intervals.
    pub fn uniform(intervals: usize) -> Mesh {
        let n = intervals.max(1);
        Mesh {
            nodes: (0..=n).map(|k| k as f64 / n as f64).collect(),
        }
    }

    /// This mesh with every interval that lies within `reach` intervals of one of the
    /// normalised times `at` split into `factor` equal parts (local refinement around
    /// junctions, where the discrete solution resolves a switch only to O(h)).
    pub fn refined_at(&self, at: &[f64], reach: usize, factor: usize) -> Mesh {
        let n = self.intervals();
        let mut split = vec![false; n];
        for &s in at {
            let k = self.nodes.partition_point(|&x| x <= s).clamp(1, n) - 1;
            for i in k.saturating_sub(reach)..=(k + reach).min(n - 1) {
                split[i] = true;
            }
        }
        let mut nodes = vec![self.nodes[0]];
        for k in 0..n {
            let parts = if split[k] { factor.max(1) } else { 1 };
            let h = self.step(k) / parts as f64;
            for p in 1..parts {
                nodes.push(self.nodes[k] + p as f64 * h);
            }
            nodes.push(self.nodes[k + 1]);
        }
        Mesh { nodes }
    }

    /// Number of intervals N.
    pub fn intervals(&self) -> usize {
        self.nodes.len() - 1
    }

    /// `h_k = s_{k+1} - s_k`.
    pub fn step(&self, k: usize) -> f64 {
        self.nodes[k + 1] - self.nodes[k]
    }

    /// Trapezoid weight of node k: `(h_{k-1} + h_k) / 2`.
    pub fn weight(&self, k: usize) -> f64 {
        let left = if k > 0 { self.step(k - 1) } else { 0.0 };
        let right = if k < self.intervals() {
            self.step(k)
        } else {
            0.0
        };
        0.5 * (left + right)
    }
}

/// Affine scaling of every unknown to O(1); built by [`Scaling::from_problem`] (see
/// [`scaling`] for where each scale comes from).
#[derive(Clone, Debug, PartialEq)]
pub struct Scaling {
    /// `x = state_offset + state_scale · x̂`.
    pub state_scale: Vec<f64>,
    /// See `state_scale`.
    pub state_offset: Vec<f64>,
    /// `u = control_offset + control_scale · û`.
    pub control_scale: Vec<f64>,
    /// See `control_scale`.
    pub control_offset: Vec<f64>,
    /// `T = time_scale · T̂`.
    pub time_scale: f64,
    /// Where each state's scale came from.
    pub state_source: Vec<ScaleSource>,
    /// Where each control's scale came from.
    pub control_source: Vec<ScaleSource>,
    /// Where the time scale came from.
    pub time_source: ScaleSource,
}

/// Where each unknown lives in the variable vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Number of states n.
    pub states: usize,
    /// Number of controls m.
    pub controls: usize,
    /// Number of nodes N + 1.
    pub nodes: usize,
    /// Number of terminal constraints (`[final] constraints`).
    pub targets: usize,
    /// Number of path constraints P, one row and one slack each per node.
    pub path: usize,
}

impl Layout {
    /// Unknowns per node, `n + m`.
    pub fn per_node(&self) -> usize {
        self.states + self.controls
    }
    /// Index of state i at node k.
    pub fn state(&self, k: usize, i: usize) -> usize {
        k * self.per_node() + i
    }
    /// Index of control j at node k.
    pub fn control(&self, k: usize, j: usize) -> usize {
        k * self.per_node() + self.states + j
    }
    /// Index of the slack of path constraint c at node k.
    pub fn slack(&self, k: usize, c: usize) -> usize {
        self.nodes * self.per_node() + k * self.path + c
    }
    /// Index of T̂.
    pub fn time(&self) -> usize {
        self.nodes * (self.per_node() + self.path)
    }
    /// Total number of unknowns.
    pub fn len(&self) -> usize {
        self.time() + 1
    }
    /// Never empty (T̂ is always there); for clippy's `len` convention.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Number of defect rows, `n · N`.
    pub fn defects(&self) -> usize {
        self.states * (self.nodes - 1)
    }
    /// Defect row of state i on interval k.
    pub fn defect(&self, k: usize, i: usize) -> usize {
        k * self.states + i
    }
    /// Row of path constraint c at node k (after the defects and the terminal rows).
    pub fn path_row(&self, k: usize, c: usize) -> usize {
        self.defects() + self.targets + k * self.path + c
    }
    /// Number of constraint rows: defects, terminal constraints, path rows.
    pub fn rows(&self) -> usize {
        self.defects() + self.targets + self.nodes * self.path
    }
}

/// The discrete problem of one mesh: layout, scaling, bounds, fixed values and the fixed
/// sparsity of the defect Jacobian.
#[derive(Clone, Debug)]
pub struct Transcription<'m> {
    /// The dynamics.
    pub model: &'m Model,
    /// The mesh.
    pub mesh: Mesh,
    /// The layout of the unknowns.
    pub layout: Layout,
    /// The scaling.
    pub scaling: Scaling,
    /// Scaled lower bound of every unknown (`-inf` when none).
    pub lower: Vec<f64>,
    /// Scaled upper bound of every unknown (`+inf` when none).
    pub upper: Vec<f64>,
    /// Scaled value of every unknown fixed by the boundary data.
    pub fixed: Vec<Option<f64>>,
    /// Pattern of `∂ζ̂/∂ŷ` (rows: defects, columns: unknowns), in [`Evaluation`]'s triplet order.
    pub jacobian: Pattern,
    /// Weight γ of the control-variation penalty in the objective (see [`Transcription::objective`]).
    pub variation_weight: f64,
    /// Scale `cⱼ` of terminal constraint j: row `n·N + j` is `gⱼ(X_N) / cⱼ`, with `cⱼ` the
    /// largest `|∂gⱼ/∂xᵢ| · (scale of xᵢ)` at the straight line's end (1 when that is not
    /// positive), so the row changes with the units as little as the defects do.
    pub terminal_scale: Vec<f64>,
    /// Scale `c_c` of path constraint c, the same measure as `terminal_scale`'s taken at the
    /// larger of the straight line's two ends.
    pub path_scale: Vec<f64>,
    /// The norm-bounded groups of controls: component indices and the bound F
    /// (`‖u_{k,g}‖ ≤ F` at every node; the convex subproblem imposes it as a second-order cone).
    pub norm_groups: Vec<(Vec<usize>, f64)>,
}

impl<'m> Transcription<'m> {
    /// Lays out the discrete problem on `mesh`; `minimum_time` is the lower bound on T.
    pub fn new(
        problem: &Problem,
        model: &'m Model,
        mesh: Mesh,
        scaling: Scaling,
        minimum_time: f64,
    ) -> Transcription<'m> {
        let layout = Layout {
            states: model.n_states(),
            controls: model.n_controls(),
            nodes: mesh.nodes.len(),
            targets: model.target.len(),
            path: model.path.len(),
        };
        let mut lower = vec![f64::NEG_INFINITY; layout.len()];
        let mut upper = vec![f64::INFINITY; layout.len()];
        let mut fixed = vec![None; layout.len()];
        for k in 0..layout.nodes {
            for (j, c) in problem.controls.iter().enumerate() {
                let v = layout.control(k, j);
                lower[v] = (c.min - scaling.control_offset[j]) / scaling.control_scale[j];
                upper[v] = (c.max - scaling.control_offset[j]) / scaling.control_scale[j];
            }
            for (i, b) in problem.state_bounds.iter().enumerate() {
                let v = layout.state(k, i);
                let to_scaled = |x: f64| (x - scaling.state_offset[i]) / scaling.state_scale[i];
                if let Some(lo) = b.min {
                    lower[v] = to_scaled(lo);
                }
                if let Some(hi) = b.max {
                    upper[v] = to_scaled(hi);
                }
            }
        }
        let scaled_state =
            |i: usize, x: f64| (x - scaling.state_offset[i]) / scaling.state_scale[i];
        for i in 0..layout.states {
            fixed[layout.state(0, i)] = Some(scaled_state(i, problem.initial[i]));
            if let Some(xf) = problem.final_state[i] {
                fixed[layout.state(layout.nodes - 1, i)] = Some(scaled_state(i, xf));
            }
        }
        lower[layout.time()] = minimum_time / scaling.time_scale;
        let end = model.target_point(problem);
        let terminal_scale = row_scales(&model.target, &[&end], &scaling);
        let path_scale = row_scales(&model.path, &[&problem.initial, &end], &scaling);
        fix_constant_slacks(
            problem,
            model,
            &layout,
            &path_scale,
            (&mut lower, &mut fixed),
        );
        let jacobian = Pattern::new(
            layout.rows(),
            layout.len(),
            &evaluate::jacobian_triplets(model, &layout),
        );
        Transcription {
            model,
            mesh,
            layout,
            scaling,
            lower,
            upper,
            fixed,
            jacobian,
            variation_weight: 0.0,
            terminal_scale,
            path_scale,
            norm_groups: problem
                .norm_groups
                .iter()
                .map(|g| (g.controls.clone(), g.max))
                .collect(),
        }
    }

    /// Number of constraint rows: the defects, the terminal constraints, the path rows.
    pub fn constraints(&self) -> usize {
        self.layout.rows()
    }

    /// Unscaled state i at node k of the scaled vector `y`.
    pub fn state_value(&self, y: &[f64], k: usize, i: usize) -> f64 {
        self.scaling.state_offset[i] + self.scaling.state_scale[i] * y[self.layout.state(k, i)]
    }

    /// Unscaled control j at node k of the scaled vector `y`.
    pub fn control_value(&self, y: &[f64], k: usize, j: usize) -> f64 {
        self.scaling.control_offset[j]
            + self.scaling.control_scale[j] * y[self.layout.control(k, j)]
    }

    /// The final time T of the scaled vector `y`.
    pub fn final_time(&self, y: &[f64]) -> f64 {
        self.scaling.time_scale * y[self.layout.time()]
    }

    /// The scaled vector of given unscaled node values and final time.
    pub fn pack(&self, states: &[Vec<f64>], controls: &[Vec<f64>], final_time: f64) -> Vec<f64> {
        let mut y = vec![0.0; self.layout.len()];
        for k in 0..self.layout.nodes {
            for i in 0..self.layout.states {
                y[self.layout.state(k, i)] =
                    (states[k][i] - self.scaling.state_offset[i]) / self.scaling.state_scale[i];
            }
            for j in 0..self.layout.controls {
                y[self.layout.control(k, j)] = (controls[k][j] - self.scaling.control_offset[j])
                    / self.scaling.control_scale[j];
            }
        }
        y[self.layout.time()] = final_time / self.scaling.time_scale;
        self.fill_slacks(&mut y);
        y
    }

    /// Sets every free slack of `y` to `max(−ĝ, 0)` at its node's states (the slack that
    /// meets the row where the constraint holds, and the bound where it does not).
    pub fn fill_slacks(&self, y: &mut [f64]) {
        let l = self.layout;
        if l.path == 0 {
            return;
        }
        for k in 0..l.nodes {
            let x: Vec<f64> = (0..l.states).map(|i| self.state_value(y, k, i)).collect();
            let (g, _) = self.model.path.evaluate(&x);
            for (c, gc) in g.iter().enumerate() {
                let v = l.slack(k, c);
                y[v] = match self.fixed[v] {
                    Some(s) => s,
                    None if gc.is_finite() => (-gc / self.path_scale[c]).max(0.0),
                    None => 0.0,
                };
            }
        }
    }
}

/// The row scales of constraints `g`: the largest `|∂gⱼ/∂xᵢ| · (scale of xᵢ)` over the
/// points `at` (1 when that is not positive and finite).
fn row_scales(
    g: &crate::model::target::TargetManifold,
    at: &[&[f64]],
    scaling: &Scaling,
) -> Vec<f64> {
    let mut scales = vec![0.0f64; g.len()];
    for x in at {
        for (c, row) in scales.iter_mut().zip(g.gradients(x)) {
            let size = row
                .iter()
                .zip(&scaling.state_scale)
                .fold(0.0f64, |m, (d, s)| m.max((d * s).abs()));
            if size.is_finite() {
                *c = c.max(size);
            }
        }
    }
    scales
        .into_iter()
        .map(|c| if c > 0.0 { c } else { 1.0 })
        .collect()
}

/// Fixes at 0 the slack of every path row that is constant and active at its node (all its
/// states fixed there — the initial node, and the final one where `[final]` fixes them — with
/// `g = 0`): a free slack forced onto its bound by the row would stall the barrier. Where
/// the constant row is inactive its free slack is determined by it and stays inside.
fn fix_constant_slacks(
    problem: &Problem,
    model: &Model,
    layout: &Layout,
    scale: &[f64],
    (lower, fixed): (&mut [f64], &mut [Option<f64>]),
) {
    let jac = &model.path.jacobian;
    let last = layout.nodes - 1;
    for c in 0..layout.path {
        for k in 0..layout.nodes {
            lower[layout.slack(k, c)] = 0.0;
        }
        let uses = |i: usize| {
            jac.rows
                .iter()
                .zip(&jac.cols)
                .any(|(&r, &s)| r == c && s == i)
        };
        let final_fixed = (0..layout.states).all(|i| !uses(i) || problem.final_state[i].is_some());
        let ends: &[(usize, &[f64])] = &[(0, &problem.initial)];
        let end: Vec<f64> = (0..layout.states)
            .map(|i| problem.final_state[i].unwrap_or(problem.initial[i]))
            .collect();
        let with_final = [(0, problem.initial.as_slice()), (last, end.as_slice())];
        let nodes = if final_fixed { &with_final[..] } else { ends };
        for &(k, x) in nodes {
            let (g, _) = model.path.evaluate(x);
            if g[c].is_finite() && -g[c] / scale[c] <= 0.0 {
                fixed[layout.slack(k, c)] = Some(0.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Mesh;

    #[test]
    fn refinement_splits_the_intervals_around_each_time() {
        let mesh = Mesh::uniform(10).refined_at(&[0.35], 1, 4);
        // Intervals 2, 3, 4 (around [0.3, 0.4]) split into four: 10 + 3·3 intervals.
        assert_eq!(mesh.intervals(), 19);
        assert!(mesh.nodes.windows(2).all(|w| w[1] > w[0]));
        assert_eq!((mesh.nodes[0], *mesh.nodes.last().unwrap()), (0.0, 1.0));
        assert!((mesh.step(2) - 0.025).abs() < 1e-15);
        assert!((mesh.step(0) - 0.1).abs() < 1e-15);
    }
}
