//! Values of the discrete problem at a point: the scaled defects, their Jacobian (in the fixed
//! triplet order of [`jacobian_triplets`]) and the Hessian of the Lagrangian, written into
//! storage allocated once per mesh.
//!
//! With `A = ∂f/∂x`, `B = ∂f/∂u` at a node (docs/numerics.md §1):
//! `∂ζ_k/∂X_k = -I - (h_k T/2) A_k`, `∂ζ_k/∂X_{k+1} = I - (h_k T/2) A_{k+1}`,
//! `∂ζ_k/∂U_{k,k+1} = -(h_k T/2) B_{k,k+1}`, `∂ζ_k/∂T = -(h_k/2)(f_k + f_{k+1})`.
//! For multipliers `y` of the scaled defects, the Lagrangian `T̂ + Σ yᵀζ̂` has at node j the
//! block `-(T/2) Σᵢ ωⱼᵢ ∇²fᵢ(z_j)` and the cross term with T `-(1/2) Σᵢ ωⱼᵢ ∇fᵢ(z_j)`, where
//! `ωⱼᵢ = (h_{j-1} y_{j-1,i} + h_j y_{j,i}) / sᵢ` (then scaled by the variable scales). The
//! defects are linear in T, so `∂²L/∂T̂² = 0`. The terminal constraints `ĝ = g(X_N)/c` of a
//! target manifold follow the defects as rows `n·N + j`; their multipliers add
//! `Σⱼ (μⱼ/cⱼ) ∇²gⱼ` to the final node's block. The path rows `g_c(X_k)/c_c + ŝ_{k,c}` come
//! last: their Jacobian is `∇g_c / c_c` on node k's states and 1 on the slack, and their
//! multipliers `ν` add `Σ_c (ν_{k,c}/c_c) ∇²g_c` to node k's block.

use super::{Layout, Transcription};
use crate::model::{Model, ModelWorkspace};

/// Everything the solvers need at one iterate; node values are stored node-major.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// `f(x_k, u_k)` (unscaled), `n` values per node.
    pub f: Vec<f64>,
    /// Non-zeros of `∂f/∂x` per node, in the model's order.
    pub jx: Vec<f64>,
    /// Non-zeros of `∂f/∂u` per node, in the model's order.
    pub ju: Vec<f64>,
    /// Scaled defects `ζ̂`, row `layout.defect(k, i)`.
    pub defects: Vec<f64>,
    /// Values of `∂ζ̂/∂ŷ`, one per triplet of `jacobian_triplets`.
    pub jacobian: Vec<f64>,
    /// Non-zeros of `∂g/∂x` of the path constraints per node (unscaled, in the model's order),
    /// kept from the rows' evaluation for the Jacobian.
    pub path_gradients: Vec<f64>,
}

/// The Hessian of the Lagrangian `T̂ + Σ yᵀζ̂` of the defects in scaled unknowns (the
/// objective's own Hessian is [`Transcription::objective_hessian`]).
#[derive(Clone, Debug)]
pub struct LagrangianHessian {
    /// Unknowns per node, `p = n + m`.
    pub per_node: usize,
    /// The dense symmetric block of every node, row-major, `p²` values per node.
    pub blocks: Vec<f64>,
    /// The coupling of every node's unknowns with T̂, `p` values per node.
    pub cross: Vec<f64>,
    second: Vec<f64>,
    weights: Vec<f64>,
}

impl LagrangianHessian {
    /// The block of node j.
    pub fn block(&self, j: usize) -> &[f64] {
        let q = self.per_node * self.per_node;
        &self.blocks[j * q..(j + 1) * q]
    }

    /// The coupling of node j with T̂.
    pub fn cross(&self, j: usize) -> &[f64] {
        &self.cross[j * self.per_node..(j + 1) * self.per_node]
    }
}

/// The dynamics gave a non-finite value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NonFiniteDynamics {
    /// The node.
    pub node: usize,
    /// Its time `s_k T`.
    pub time: f64,
}

/// The (row, column) triplets of the defect Jacobian, in the order values are produced.
pub(super) fn jacobian_triplets(model: &Model, layout: &Layout) -> Vec<(usize, usize)> {
    let mut t = Vec::new();
    for k in 0..layout.nodes - 1 {
        for i in 0..layout.states {
            t.push((layout.defect(k, i), layout.state(k, i)));
            t.push((layout.defect(k, i), layout.state(k + 1, i)));
        }
        let jx = &model.jacobian_states;
        for (&i, &j) in jx.rows.iter().zip(&jx.cols) {
            t.push((layout.defect(k, i), layout.state(k, j)));
            t.push((layout.defect(k, i), layout.state(k + 1, j)));
        }
        let ju = &model.jacobian_controls;
        for (&i, &j) in ju.rows.iter().zip(&ju.cols) {
            t.push((layout.defect(k, i), layout.control(k, j)));
            t.push((layout.defect(k, i), layout.control(k + 1, j)));
        }
        for i in 0..layout.states {
            t.push((layout.defect(k, i), layout.time()));
        }
    }
    let target = &model.target.jacobian;
    for (&j, &i) in target.rows.iter().zip(&target.cols) {
        t.push((layout.defects() + j, layout.state(layout.nodes - 1, i)));
    }
    let path = &model.path.jacobian;
    for k in 0..layout.nodes {
        for (&c, &i) in path.rows.iter().zip(&path.cols) {
            t.push((layout.path_row(k, c), layout.state(k, i)));
        }
        for c in 0..layout.path {
            t.push((layout.path_row(k, c), layout.slack(k, c)));
        }
    }
    t
}

impl Transcription<'_> {
    /// Unscaled `(x, u)` of node k.
    fn node_point(&self, y: &[f64], k: usize, x: &mut [f64], u: &mut [f64]) {
        for (i, xi) in x.iter_mut().enumerate() {
            *xi = self.state_value(y, k, i);
        }
        for (j, uj) in u.iter_mut().enumerate() {
            *uj = self.control_value(y, k, j);
        }
    }

    /// Storage for [`Transcription::evaluate_into`].
    pub fn evaluation(&self) -> Evaluation {
        let nodes = self.layout.nodes;
        Evaluation {
            f: vec![0.0; nodes * self.layout.states],
            jx: vec![0.0; nodes * self.model.jacobian_states.entries.len()],
            ju: vec![0.0; nodes * self.model.jacobian_controls.entries.len()],
            defects: vec![0.0; self.constraints()],
            jacobian: vec![0.0; self.jacobian.slot.len()],
            path_gradients: vec![0.0; nodes * self.model.path.jacobian.entries.len()],
        }
    }

    /// Storage for [`Transcription::lagrangian_hessian_into`].
    pub fn hessian_storage(&self) -> LagrangianHessian {
        let p = self.layout.per_node();
        LagrangianHessian {
            per_node: p,
            blocks: vec![0.0; self.layout.nodes * p * p],
            cross: vec![0.0; self.layout.nodes * p],
            second: vec![0.0; self.model.second_derivatives.len()],
            weights: vec![0.0; self.layout.states],
        }
    }

    /// f and its Jacobians at every node, the defects and their Jacobian at `y`.
    pub fn evaluate_into(
        &self,
        y: &[f64],
        ws: &mut ModelWorkspace,
        out: &mut Evaluation,
    ) -> Result<(), NonFiniteDynamics> {
        let (n, m) = (self.layout.states, self.layout.controls);
        let (nx, nu) = (
            self.model.jacobian_states.entries.len(),
            self.model.jacobian_controls.entries.len(),
        );
        let (mut x, mut u) = (vec![0.0; n], vec![0.0; m]);
        for k in 0..self.layout.nodes {
            self.node_point(y, k, &mut x, &mut u);
            let f = &mut out.f[k * n..(k + 1) * n];
            let jx = &mut out.jx[k * nx..(k + 1) * nx];
            let ju = &mut out.ju[k * nu..(k + 1) * nu];
            self.model.evaluate(&x, &u, ws, f, jx, ju);
            if f.iter()
                .chain(jx.iter())
                .chain(ju.iter())
                .any(|v| !v.is_finite())
            {
                return Err(self.non_finite(y, k));
            }
        }
        let (f, defects) = (&out.f, &mut out.defects);
        self.defects_from_rates(y, f, defects);
        self.terminal_into(y, defects)?;
        self.path_into(y, defects, Some(&mut out.path_gradients))?;
        self.jacobian_values(y, out);
        if out.jacobian.iter().any(|v| !v.is_finite()) {
            return Err(self.non_finite(y, self.layout.nodes - 1));
        }
        Ok(())
    }

    /// The same as [`Transcription::evaluate_into`], into new storage.
    pub fn evaluate(
        &self,
        y: &[f64],
        ws: &mut ModelWorkspace,
    ) -> Result<Evaluation, NonFiniteDynamics> {
        let mut e = self.evaluation();
        self.evaluate_into(y, ws, &mut e)?;
        Ok(e)
    }

    fn non_finite(&self, y: &[f64], k: usize) -> NonFiniteDynamics {
        NonFiniteDynamics {
            node: k,
            time: self.mesh.nodes[k] * self.final_time(y),
        }
    }

    /// The scaled defects alone at `y` (f only, no derivatives); `rates` is scratch of
    /// `nodes × n` values.
    pub fn defects_into(
        &self,
        y: &[f64],
        ws: &mut ModelWorkspace,
        rates: &mut [f64],
        defects: &mut [f64],
    ) -> Result<(), NonFiniteDynamics> {
        let (n, m) = (self.layout.states, self.layout.controls);
        let (mut x, mut u) = (vec![0.0; n], vec![0.0; m]);
        for k in 0..self.layout.nodes {
            self.node_point(y, k, &mut x, &mut u);
            let f = &mut rates[k * n..(k + 1) * n];
            self.model.evaluate_rhs(&x, &u, ws, f);
            if f.iter().any(|v| !v.is_finite()) {
                return Err(self.non_finite(y, k));
            }
        }
        self.defects_from_rates(y, rates, defects);
        self.terminal_into(y, defects)?;
        self.path_into(y, defects, None)
    }

    /// Unscaled states of node k.
    fn node_states(&self, y: &[f64], k: usize) -> Vec<f64> {
        (0..self.layout.states)
            .map(|i| self.state_value(y, k, i))
            .collect()
    }

    /// The path rows `ĝ_c(X_k) + ŝ_{k,c}` with `ĝ = g / c_c`, and the non-zeros of `∂g/∂x` per
    /// node into `gradients` when given; a value that is not finite (a state outside a
    /// constraint's domain) is reported as its node's.
    fn path_into(
        &self,
        y: &[f64],
        rows: &mut [f64],
        mut gradients: Option<&mut [f64]>,
    ) -> Result<(), NonFiniteDynamics> {
        let l = self.layout;
        if l.path == 0 {
            return Ok(());
        }
        let nnz = self.model.path.jacobian.entries.len();
        for k in 0..l.nodes {
            let (g, entries) = self.model.path.evaluate(&self.node_states(y, k));
            if let Some(out) = gradients.as_deref_mut() {
                out[k * nnz..(k + 1) * nnz].copy_from_slice(&entries);
            }
            for (c, gc) in g.iter().enumerate() {
                if !gc.is_finite() {
                    return Err(self.non_finite(y, k));
                }
                rows[l.path_row(k, c)] = gc / self.path_scale[c] + y[l.slack(k, c)];
            }
        }
        Ok(())
    }

    /// Unscaled states of the final node.
    fn final_states(&self, y: &[f64]) -> Vec<f64> {
        let last = self.layout.nodes - 1;
        (0..self.layout.states)
            .map(|i| self.state_value(y, last, i))
            .collect()
    }

    /// The scaled terminal constraints `ĝⱼ = gⱼ(X_N) / cⱼ` into the rows after the defects;
    /// a value that is not finite (the final state outside a constraint's domain) is reported
    /// as the final node's.
    fn terminal_into(&self, y: &[f64], rows: &mut [f64]) -> Result<(), NonFiniteDynamics> {
        if self.model.target.is_empty() {
            return Ok(());
        }
        let (g, _) = self.model.target.evaluate(&self.final_states(y));
        let at = self.layout.defects();
        for (j, gj) in g.iter().enumerate() {
            if !gj.is_finite() {
                return Err(self.non_finite(y, self.layout.nodes - 1));
            }
            rows[at + j] = gj / self.terminal_scale[j];
        }
        Ok(())
    }

    fn defects_from_rates(&self, y: &[f64], f: &[f64], d: &mut [f64]) {
        let t = self.final_time(y);
        let n = self.layout.states;
        for k in 0..self.layout.nodes - 1 {
            let half = 0.5 * self.mesh.step(k) * t;
            for i in 0..n {
                let s = self.scaling.state_scale[i];
                // Differences of scaled states are exact in the scaled variables (no offset
                // cancellation in the problem's units).
                let dx = s * (y[self.layout.state(k + 1, i)] - y[self.layout.state(k, i)]);
                d[self.layout.defect(k, i)] = (dx - half * (f[k * n + i] + f[(k + 1) * n + i])) / s;
            }
        }
    }

    fn jacobian_values(&self, y: &[f64], e: &mut Evaluation) {
        let model = self.model;
        let sc = &self.scaling;
        let t = self.final_time(y);
        let (n, nx, nu) = (
            self.layout.states,
            model.jacobian_states.entries.len(),
            model.jacobian_controls.entries.len(),
        );
        let v = &mut e.jacobian;
        let mut at = 0;
        let mut push = |x: f64| {
            v[at] = x;
            at += 1;
        };
        for k in 0..self.layout.nodes - 1 {
            let half = 0.5 * self.mesh.step(k) * t;
            for _ in 0..n {
                push(-1.0);
                push(1.0);
            }
            let jx = &model.jacobian_states;
            for (q, (&i, &j)) in jx.rows.iter().zip(&jx.cols).enumerate() {
                let ratio = sc.state_scale[j] / sc.state_scale[i];
                push(-half * e.jx[k * nx + q] * ratio);
                push(-half * e.jx[(k + 1) * nx + q] * ratio);
            }
            let ju = &model.jacobian_controls;
            for (q, (&i, &j)) in ju.rows.iter().zip(&ju.cols).enumerate() {
                let ratio = sc.control_scale[j] / sc.state_scale[i];
                push(-half * e.ju[k * nu + q] * ratio);
                push(-half * e.ju[(k + 1) * nu + q] * ratio);
            }
            for i in 0..n {
                let sum = e.f[k * n + i] + e.f[(k + 1) * n + i];
                push(-0.5 * self.mesh.step(k) * sum * sc.time_scale / sc.state_scale[i]);
            }
        }
        let target = &model.target;
        if !target.is_empty() {
            let (_, entries) = target.evaluate(&self.final_states(y));
            let jac = &target.jacobian;
            for ((&j, &i), d) in jac.rows.iter().zip(&jac.cols).zip(entries) {
                push(d * sc.state_scale[i] / self.terminal_scale[j]);
            }
        }
        let path = &model.path;
        let nodes = if path.is_empty() {
            0
        } else {
            self.layout.nodes
        };
        let nnz = path.jacobian.entries.len();
        for k in 0..nodes {
            // The gradients of the rows' own evaluation (`path_into`).
            let entries = &e.path_gradients[k * nnz..(k + 1) * nnz];
            let jac = &path.jacobian;
            for ((&c, &i), d) in jac.rows.iter().zip(&jac.cols).zip(entries) {
                push(d * sc.state_scale[i] / self.path_scale[c]);
            }
            for _ in 0..path.len() {
                push(1.0);
            }
        }
    }

    /// The weights `ωⱼᵢ` of node j for defect multipliers `y_defect`.
    fn node_weights(&self, multipliers: &[f64], j: usize, w: &mut [f64]) {
        let l = &self.layout;
        for (i, wi) in w.iter_mut().enumerate() {
            let mut acc = 0.0;
            if j > 0 {
                acc += self.mesh.step(j - 1) * multipliers[l.defect(j - 1, i)];
            }
            if j + 1 < l.nodes {
                acc += self.mesh.step(j) * multipliers[l.defect(j, i)];
            }
            *wi = acc / self.scaling.state_scale[i];
        }
    }

    /// The scale of the unknown a of a node (state or control).
    fn node_scale(&self, a: usize) -> f64 {
        let n = self.layout.states;
        if a < n {
            self.scaling.state_scale[a]
        } else {
            self.scaling.control_scale[a - n]
        }
    }

    /// The Hessian of the Lagrangian `T̂ + Σ yᵀζ̂` in scaled unknowns at `y` with defect
    /// multipliers `multipliers`, into `h`.
    pub fn lagrangian_hessian_into(
        &self,
        y: &[f64],
        multipliers: &[f64],
        eval: &Evaluation,
        ws: &mut ModelWorkspace,
        h: &mut LagrangianHessian,
    ) {
        let model = self.model;
        let (n, m) = (self.layout.states, self.layout.controls);
        let p = n + m;
        let t = self.final_time(y);
        let ts = self.scaling.time_scale;
        let (nx, nu) = (
            model.jacobian_states.entries.len(),
            model.jacobian_controls.entries.len(),
        );
        let (mut x, mut u) = (vec![0.0; n], vec![0.0; m]);
        let LagrangianHessian {
            blocks,
            cross,
            second,
            weights: w,
            ..
        } = h;
        blocks.iter_mut().for_each(|v| *v = 0.0);
        cross.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..self.layout.nodes {
            self.node_weights(multipliers, j, w);
            let block = &mut blocks[j * p * p..(j + 1) * p * p];
            if !model.second_derivatives.is_empty() {
                self.node_point(y, j, &mut x, &mut u);
                model.evaluate_second_derivatives(&x, &u, ws, second);
                for (e, d) in model.second_derivatives.iter().enumerate() {
                    let v = -0.5
                        * t
                        * w[d.state]
                        * second[e]
                        * self.node_scale(d.a)
                        * self.node_scale(d.b);
                    block[d.a * p + d.b] += v;
                    if d.a != d.b {
                        block[d.b * p + d.a] += v;
                    }
                }
            }
            let c = &mut cross[j * p..(j + 1) * p];
            let js = &model.jacobian_states;
            for (e, (&i, &jj)) in js.rows.iter().zip(&js.cols).enumerate() {
                c[jj] += -0.5 * w[i] * eval.jx[j * nx + e] * self.node_scale(jj) * ts;
            }
            let jc = &model.jacobian_controls;
            for (e, (&i, &jj)) in jc.rows.iter().zip(&jc.cols).enumerate() {
                c[n + jj] += -0.5 * w[i] * eval.ju[j * nu + e] * self.node_scale(n + jj) * ts;
            }
        }
        self.terminal_curvature(y, multipliers, blocks);
        self.path_curvature(y, multipliers, blocks);
    }

    /// `Σ_c (ν_{k,c} / c_c) ∇²g_c(X_k)` of the path rows, in scaled states, into every node's
    /// block.
    fn path_curvature(&self, y: &[f64], multipliers: &[f64], blocks: &mut [f64]) {
        let (path, l) = (&self.model.path, self.layout);
        if path.curvature.is_empty() || multipliers.len() < l.rows() {
            return;
        }
        let p = l.per_node();
        for k in 0..l.nodes {
            let block = &mut blocks[k * p * p..(k + 1) * p * p];
            let values = path.curvature_values(&self.node_states(y, k));
            for (c, v) in path.curvature.iter().zip(values) {
                let w = multipliers[l.path_row(k, c.constraint)] / self.path_scale[c.constraint]
                    * v
                    * self.scaling.state_scale[c.a]
                    * self.scaling.state_scale[c.b];
                block[c.a * p + c.b] += w;
                if c.a != c.b {
                    block[c.b * p + c.a] += w;
                }
            }
        }
    }

    /// `Σⱼ (μⱼ / cⱼ) ∇²gⱼ` of the terminal rows, in scaled states, into the final node's block.
    fn terminal_curvature(&self, y: &[f64], multipliers: &[f64], blocks: &mut [f64]) {
        let target = &self.model.target;
        let at = self.layout.defects();
        if target.is_empty() || multipliers.len() < at + target.len() {
            return;
        }
        let p = self.layout.per_node();
        let last = self.layout.nodes - 1;
        let block = &mut blocks[last * p * p..(last + 1) * p * p];
        let values = target.curvature_values(&self.final_states(y));
        for (c, v) in target.curvature.iter().zip(values) {
            let w = multipliers[at + c.constraint] / self.terminal_scale[c.constraint]
                * v
                * self.scaling.state_scale[c.a]
                * self.scaling.state_scale[c.b];
            block[c.a * p + c.b] += w;
            if c.a != c.b {
                block[c.b * p + c.a] += w;
            }
        }
    }

    /// The same as [`Transcription::lagrangian_hessian_into`], into new storage.
    pub fn lagrangian_hessian(
        &self,
        y: &[f64],
        multipliers: &[f64],
        eval: &Evaluation,
        ws: &mut ModelWorkspace,
    ) -> LagrangianHessian {
        let mut h = self.hessian_storage();
        self.lagrangian_hessian_into(y, multipliers, eval, ws, &mut h);
        h
    }
}
