//! Values of the discrete problem at a point: the scaled defects, their Jacobian (in the fixed
//! triplet order of [`jacobian_triplets`]) and the Hessian of the Lagrangian.
//!
//! With `A = ∂f/∂x`, `B = ∂f/∂u` at a node (numerics notes §1):
//! `∂ζ_k/∂X_k = -I - (h_k T/2) A_k`, `∂ζ_k/∂X_{k+1} = I - (h_k T/2) A_{k+1}`,
//! `∂ζ_k/∂U_{k,k+1} = -(h_k T/2) B_{k,k+1}`, `∂ζ_k/∂T = -(h_k/2)(f_k + f_{k+1})`.
//! For multipliers `y` of the scaled defects, the Lagrangian `T̂ + Σ yᵀζ̂` has at node j the
//! block `-(T/2) Σᵢ ωⱼᵢ ∇²fᵢ(z_j)` and the cross term with T `-(1/2) Σᵢ ωⱼᵢ ∇fᵢ(z_j)`, where
//! `ωⱼᵢ = (h_{j-1} y_{j-1,i} + h_j y_{j,i}) / sᵢ` (then scaled by the variable scales).

use super::{Layout, Transcription};
use crate::model::{Model, ModelWorkspace};

/// f, ∂f/∂x and ∂f/∂u (unscaled) at one node.
#[derive(Clone, Debug)]
pub struct NodeDerivatives {
    /// `f(x, u)`.
    pub f: Vec<f64>,
    /// Non-zeros of `∂f/∂x` in the model's order.
    pub jx: Vec<f64>,
    /// Non-zeros of `∂f/∂u` in the model's order.
    pub ju: Vec<f64>,
}

/// Everything the SCP step needs at one iterate.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// Per node.
    pub nodes: Vec<NodeDerivatives>,
    /// Scaled defects `ζ̂`, row `layout.defect(k, i)`.
    pub defects: Vec<f64>,
    /// Values of `∂ζ̂/∂ŷ`, one per triplet of `jacobian_triplets`.
    pub jacobian: Vec<f64>,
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

    /// f and its Jacobians at every node of `y`.
    pub fn node_derivatives(
        &self,
        y: &[f64],
        ws: &mut ModelWorkspace,
    ) -> Result<Vec<NodeDerivatives>, NonFiniteDynamics> {
        let model = self.model;
        let (n, m) = (self.layout.states, self.layout.controls);
        let (mut x, mut u) = (vec![0.0; n], vec![0.0; m]);
        let mut out = Vec::with_capacity(self.layout.nodes);
        for k in 0..self.layout.nodes {
            self.node_point(y, k, &mut x, &mut u);
            let mut d = NodeDerivatives {
                f: vec![0.0; n],
                jx: vec![0.0; model.jacobian_states.entries.len()],
                ju: vec![0.0; model.jacobian_controls.entries.len()],
            };
            model.evaluate(&x, &u, ws, &mut d.f, &mut d.jx, &mut d.ju);
            if d.f.iter().chain(&d.jx).chain(&d.ju).any(|v| !v.is_finite()) {
                return Err(NonFiniteDynamics {
                    node: k,
                    time: self.mesh.nodes[k] * self.final_time(y),
                });
            }
            out.push(d);
        }
        Ok(out)
    }

    /// Scaled defects of `y` from node values already computed.
    pub fn defects_from(&self, y: &[f64], nodes: &[NodeDerivatives]) -> Vec<f64> {
        let t = self.final_time(y);
        let mut d = vec![0.0; self.layout.defects()];
        for k in 0..self.layout.nodes - 1 {
            let half = 0.5 * self.mesh.step(k) * t;
            for i in 0..self.layout.states {
                let s = self.scaling.state_scale[i];
                let dx = self.state_value(y, k + 1, i) - self.state_value(y, k, i);
                d[self.layout.defect(k, i)] = (dx - half * (nodes[k].f[i] + nodes[k + 1].f[i])) / s;
            }
        }
        d
    }

    /// Defects and their Jacobian at `y`.
    pub fn evaluate(
        &self,
        y: &[f64],
        ws: &mut ModelWorkspace,
    ) -> Result<Evaluation, NonFiniteDynamics> {
        let nodes = self.node_derivatives(y, ws)?;
        let defects = self.defects_from(y, &nodes);
        let jacobian = self.jacobian_values(y, &nodes);
        Ok(Evaluation {
            nodes,
            defects,
            jacobian,
        })
    }

    fn jacobian_values(&self, y: &[f64], nodes: &[NodeDerivatives]) -> Vec<f64> {
        let model = self.model;
        let sc = &self.scaling;
        let t = self.final_time(y);
        let mut v = Vec::with_capacity(self.jacobian.slot.len());
        for k in 0..self.layout.nodes - 1 {
            let half = 0.5 * self.mesh.step(k) * t;
            for _ in 0..self.layout.states {
                v.push(-1.0);
                v.push(1.0);
            }
            let jx = &model.jacobian_states;
            for (e, (&i, &j)) in jx.rows.iter().zip(&jx.cols).enumerate() {
                let ratio = sc.state_scale[j] / sc.state_scale[i];
                v.push(-half * nodes[k].jx[e] * ratio);
                v.push(-half * nodes[k + 1].jx[e] * ratio);
            }
            let ju = &model.jacobian_controls;
            for (e, (&i, &j)) in ju.rows.iter().zip(&ju.cols).enumerate() {
                let ratio = sc.control_scale[j] / sc.state_scale[i];
                v.push(-half * nodes[k].ju[e] * ratio);
                v.push(-half * nodes[k + 1].ju[e] * ratio);
            }
            for i in 0..self.layout.states {
                let sum = nodes[k].f[i] + nodes[k + 1].f[i];
                v.push(-0.5 * self.mesh.step(k) * sum * sc.time_scale / sc.state_scale[i]);
            }
        }
        v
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

    /// The Hessian of the Lagrangian `T̂ + Σ yᵀζ̂` in scaled unknowns: per node the dense
    /// symmetric block (row-major, `(n+m)²`), and per node the cross terms with T̂.
    pub fn lagrangian_hessian(
        &self,
        y: &[f64],
        multipliers: &[f64],
        nodes: &[NodeDerivatives],
        ws: &mut ModelWorkspace,
    ) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let model = self.model;
        let (n, m) = (self.layout.states, self.layout.controls);
        let p = n + m;
        let t = self.final_time(y);
        let scale: Vec<f64> = self
            .scaling
            .state_scale
            .iter()
            .chain(&self.scaling.control_scale)
            .copied()
            .collect();
        let (mut x, mut u) = (vec![0.0; n], vec![0.0; m]);
        let mut w = vec![0.0; n];
        let mut second = vec![0.0; model.second_derivatives.len()];
        let mut blocks = Vec::with_capacity(self.layout.nodes);
        let mut cross = Vec::with_capacity(self.layout.nodes);
        for (j, node) in nodes.iter().enumerate() {
            self.node_weights(multipliers, j, &mut w);
            self.node_point(y, j, &mut x, &mut u);
            model.evaluate_second_derivatives(&x, &u, ws, &mut second);
            let mut block = vec![0.0; p * p];
            for (e, d) in model.second_derivatives.iter().enumerate() {
                let v = -0.5 * t * w[d.state] * second[e] * scale[d.a] * scale[d.b];
                block[d.a * p + d.b] += v;
                if d.a != d.b {
                    block[d.b * p + d.a] += v;
                }
            }
            let mut c = vec![0.0; p];
            let ts = self.scaling.time_scale;
            for (e, (&i, &jj)) in model
                .jacobian_states
                .rows
                .iter()
                .zip(&model.jacobian_states.cols)
                .enumerate()
            {
                c[jj] += -0.5 * w[i] * node.jx[e] * scale[jj] * ts;
            }
            for (e, (&i, &jj)) in model
                .jacobian_controls
                .rows
                .iter()
                .zip(&model.jacobian_controls.cols)
                .enumerate()
            {
                c[n + jj] += -0.5 * w[i] * node.ju[e] * scale[n + jj] * ts;
            }
            blocks.push(block);
            cross.push(c);
        }
        (blocks, cross)
    }
}
