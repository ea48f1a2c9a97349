//! The KKT matrix of the discrete problem on one mesh, with one fixed sparsity pattern, and
//! its regularised LDLᵀ factorisation (`sparse::ldl`).
//!
//! For the Lagrangian Hessian W, a diagonal D ≥ 0 from the bounds (the barrier's `Σ`), the
//! defect Jacobian J and regularisations δ_w (per unknown, scaled by its trapezoid weight)
//! and δ_c, the matrix is
//!
//! `K = [W + D + δ_w Ω   Jᵀ  ]`
//! `    [J               -δ_c I]`.
//!
//! Unknowns held fixed (boundary data, active bounds) keep their rows and columns as identity
//! rows, so the pattern never changes within a mesh and the symbolic analysis is done once.
//! The order is by time stage (`StageOrder`: each defect multiplier next to the state it
//! constrains at the interval's end, the two a 2 × 2 pivot), and T̂ last; the matrix is banded
//! with one dense last row (the rows of a target manifold's terminal constraints, coupled to the
//! final node alone, sit just before it), and the factorisation (`sparse::symmetric`: the envelope in this
//! order, or minimum degree) costs O(N). Solves can be refined iteratively against the
//! assembled matrix without the regularisation δ_c (the interior-point method adds δ_w to the
//! diagonal it assembles; its directions are unrefined unless `refine_directions` is set, the
//! crossover's solves are refined). The inertia of the factorisation (negative pivots = defect rows) says whether
//! the Hessian is positive definite on the null space of the constraints.

use crate::sparse::ldl::{Inertia, LdlError};
use crate::sparse::symmetric::{Factorisation, SymmetricSystem};
use crate::transcription::{LagrangianHessian, Transcription};

/// Pivots at most this in magnitude count as zero.
const PIVOT_TOLERANCE: f64 = 1e-300;

/// The stage order: node 0's unknowns, then for every interval k the multiplier of each
/// defect row i followed by state i of node k+1 — the pair is one 2 × 2 pivot,
/// `[[·, ∂ζ̂ₖᵢ/∂xₖ₊₁,ᵢ], [·, ·]]` with the near-unit coupling of the trapezoid, so that neither a
/// state without curvature nor a multiplier is ever a pivot on its own — then the controls
/// of node k+1, then each path row of the node followed by its slack (another 2 × 2 pivot,
/// coupled by 1); T̂ last.
#[derive(Clone, Copy, Debug)]
struct StageOrder {
    states: usize,
    per_node: usize,
    nodes: usize,
    /// Path constraints per node.
    path: usize,
    unknowns: usize,
    dim: usize,
    /// Defect rows; the terminal-constraint rows after them sit just before T̂.
    defects: usize,
    /// Defect and terminal rows; the path rows follow.
    terminal_end: usize,
}

impl StageOrder {
    fn stage(&self) -> usize {
        2 * self.states + (self.per_node - self.states) + 2 * self.path
    }

    /// Position of node k's first entry, and of its path rows' first.
    fn node_start(&self, k: usize) -> (usize, usize) {
        if k == 0 {
            return (0, self.per_node);
        }
        let start = self.per_node + 2 * self.path + (k - 1) * self.stage();
        (start, start + self.states + self.per_node)
    }

    fn unknown(&self, v: usize) -> usize {
        if v + 1 == self.unknowns {
            return self.dim - 1;
        }
        let node_unknowns = self.nodes * self.per_node;
        if v >= node_unknowns {
            let (k, c) = (
                (v - node_unknowns) / self.path,
                (v - node_unknowns) % self.path,
            );
            return self.node_start(k).1 + 2 * c + 1;
        }
        let (node, a) = (v / self.per_node, v % self.per_node);
        if node == 0 {
            return a;
        }
        let base = self.node_start(node).0;
        if a < self.states {
            base + 2 * a + 1
        } else {
            base + self.states + a
        }
    }

    fn row(&self, r: usize) -> usize {
        if r >= self.terminal_end {
            let (k, c) = (
                (r - self.terminal_end) / self.path,
                (r - self.terminal_end) % self.path,
            );
            return self.node_start(k).1 + 2 * c;
        }
        if r >= self.defects {
            return self.dim - 1 - (self.terminal_end - r);
        }
        let (k, i) = (r / self.states, r % self.states);
        self.node_start(k + 1).0 + 2 * i
    }
}

/// The structural entries `(row, column)` of the KKT matrix in stage order: every node's
/// Hessian block and its coupling with T̂, the objective's Hessian, the defect Jacobian.
fn pattern(
    order: &StageOrder,
    nodes: usize,
    objective: &[(usize, usize, f64)],
    jacobian: &[(usize, usize)],
) -> Vec<(usize, usize)> {
    let p = order.per_node;
    let mut entries = Vec::new();
    for j in 0..nodes {
        for a in 0..p {
            for b in 0..=a {
                entries.push((order.unknown(j * p + a), order.unknown(j * p + b)));
            }
            entries.push((order.dim - 1, order.unknown(j * p + a)));
        }
    }
    // The slacks: no curvature, only the bounds' diagonal.
    entries.extend((nodes * p..order.unknowns - 1).map(|v| (order.unknown(v), order.unknown(v))));
    entries.extend(
        objective
            .iter()
            .map(|&(r, c, _)| (order.unknown(r), order.unknown(c))),
    );
    entries.extend(
        jacobian
            .iter()
            .map(|&(r, c)| (order.row(r), order.unknown(c))),
    );
    entries
}

/// Where every contribution to the KKT matrix is stored.
struct Slots {
    blocks: Vec<u32>,
    cross: Vec<u32>,
    objective: Vec<(usize, usize, usize, f64)>,
    jacobian: Vec<(u32, u32)>,
    diagonal: Vec<usize>,
    by_position: Vec<usize>,
}

impl Slots {
    fn of(
        system: &SymmetricSystem,
        order: &StageOrder,
        nodes: usize,
        objective: &[(usize, usize, f64)],
        jacobian: &[(usize, usize)],
    ) -> Slots {
        let p = order.per_node;
        let slot = |a: usize, b: usize| system.slot(a, b).expect("inside the pattern");
        let slot32 = |a: usize, b: usize| {
            u32::try_from(slot(a, b)).expect("a KKT matrix of fewer than 2³² entries")
        };
        let var = |v: usize| order.unknown(v);
        let mut blocks = Vec::with_capacity(nodes * p * p);
        let mut cross = Vec::with_capacity(nodes * p);
        for j in 0..nodes {
            for a in 0..p {
                for b in 0..p {
                    // Only the lower triangle (b ≤ a) is assembled.
                    blocks.push(if b <= a {
                        slot32(var(j * p + a), var(j * p + b))
                    } else {
                        0
                    });
                }
                cross.push(slot32(order.dim - 1, var(j * p + a)));
            }
        }
        let rows = order.dim - order.unknowns;
        Slots {
            blocks,
            cross,
            objective: objective
                .iter()
                .map(|&(r, c, v)| (r, c, slot(var(r), var(c)), v))
                .collect(),
            jacobian: jacobian
                .iter()
                .map(|&(r, c)| (slot32(order.row(r), var(c)), c as u32))
                .collect(),
            diagonal: (0..order.unknowns)
                .map(var)
                .chain((0..rows).map(|r| order.row(r)))
                .map(|q| slot(q, q))
                .collect(),
            by_position: (0..order.dim).map(|q| slot(q, q)).collect(),
        }
    }
}

/// The KKT matrix of one transcription.
pub struct Kkt {
    order: StageOrder,
    per_node: usize,
    nodes: usize,
    unknowns: usize,
    rows: usize,
    system: SymmetricSystem,
    values: Vec<f64>,
    regularisation: Vec<f64>,
    diagonal_slots: Vec<usize>,
    // Storage indices as u32 (a KKT matrix of 4·10⁹ entries would not fit in memory anyway):
    // half the index traffic of every assembly.
    block_slots: Vec<u32>,
    cross_slots: Vec<u32>,
    objective: Vec<(usize, usize, usize, f64)>,
    jacobian: Vec<(u32, u32)>,
    diagonal: Vec<usize>,
    shifts: Vec<(usize, f64)>,
    /// Whether `values` still holds the matrix of the last factorisation.
    matrix_kept: bool,
    residual: Vec<f64>,
    /// Factorisations done so far.
    pub factorisations: usize,
    /// Solves and iterative-refinement steps done so far.
    pub solves: usize,
    /// See `solves`.
    pub refinements: usize,
}

/// How accurate a solve was.
pub struct KktSolve {
    /// ∞-norm of the residual against the unregularised matrix, relative to the right side
    /// (`None` when the matrix was not kept: an unrefined solve).
    pub relative_residual: Option<f64>,
}

impl Kkt {
    /// The pattern of `tr`'s KKT matrix.
    pub fn new(tr: &Transcription, factorisation: Factorisation) -> Kkt {
        let l = tr.layout;
        let (unknowns, rows) = (l.len(), tr.constraints());
        let dim = unknowns + rows;
        let order = StageOrder {
            states: l.states,
            per_node: l.per_node(),
            nodes: l.nodes,
            path: l.path,
            unknowns,
            dim,
            defects: l.defects(),
            terminal_end: l.defects() + l.targets,
        };
        let mut pair = vec![false; dim];
        for r in (0..l.defects()).chain(order.terminal_end..rows) {
            pair[order.row(r) + 1] = true;
        }
        let jac = &tr.jacobian;
        let jacobian: Vec<(usize, usize)> = (0..jac.cols)
            .flat_map(|c| (jac.col_ptr[c]..jac.col_ptr[c + 1]).map(move |k| (jac.row_idx[k], c)))
            .collect();
        let objective_entries = tr.objective_hessian();
        let entries = pattern(&order, l.nodes, &objective_entries, &jacobian);
        let system = SymmetricSystem::new(dim, &entries, &pair, factorisation);
        let slots = Slots::of(&system, &order, l.nodes, &objective_entries, &jacobian);
        let stored = system.stored();
        Kkt {
            order,
            per_node: l.per_node(),
            nodes: l.nodes,
            unknowns,
            rows,
            system,
            diagonal_slots: slots.by_position,
            values: vec![0.0; stored],
            regularisation: vec![0.0; dim],
            block_slots: slots.blocks,
            cross_slots: slots.cross,
            objective: slots.objective,
            jacobian: slots.jacobian,
            diagonal: slots.diagonal,
            shifts: Vec::new(),
            matrix_kept: false,
            residual: vec![0.0; dim],
            factorisations: 0,
            solves: 0,
            refinements: 0,
        }
    }

    /// Stored entries of the factors (their memory, in f64).
    pub fn stored_entries(&self) -> usize {
        self.system.factor_entries
    }

    /// The system, values and shifts `(slot, δ)` last factorised (values: if the matrix was kept).
    pub fn matrix(&self) -> (&SymmetricSystem, &[f64], &[(usize, f64)]) {
        (&self.system, &self.values, &self.shifts)
    }

    /// Whether the sparse (minimum-degree) factorisation was chosen over the envelope.
    pub fn is_sparse(&self) -> bool {
        self.system.is_sparse()
    }

    /// Position of unknown v in the stage order.
    fn pos_var(&self, v: usize) -> usize {
        self.order.unknown(v)
    }

    /// Position of defect row r.
    fn pos_row(&self, r: usize) -> usize {
        self.order.row(r)
    }

    /// Fills the matrix: Hessian `h` (+ the objective's), `diagonal` added to the unknowns
    /// (the bounds' barrier terms), the stored defect Jacobian `jacobian` (column-compressed
    /// order of `tr.jacobian`), identity rows for the unknowns with `fixed[v]`, and the
    /// regularisations `primal[v]` and `dual` (kept apart for the refinement).
    #[allow(clippy::too_many_arguments)]
    pub fn assemble(
        &mut self,
        h: &LagrangianHessian,
        jacobian: &[f64],
        diagonal: &[f64],
        fixed: &[bool],
        primal: &[f64],
        dual: f64,
    ) {
        let p = self.per_node;
        let time = self.unknowns - 1;
        self.values.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..self.nodes {
            for a in 0..p {
                if fixed[j * p + a] {
                    continue;
                }
                for b in 0..=a {
                    if !fixed[j * p + b] {
                        let q = (j * p + a) * p + b;
                        self.values[self.block_slots[q] as usize] += h.blocks[q];
                    }
                }
                if !fixed[time] {
                    self.values[self.cross_slots[j * p + a] as usize] += h.cross[j * p + a];
                }
            }
        }
        for &(r, c, slot, v) in &self.objective {
            if !fixed[r] && !fixed[c] {
                self.values[slot] += v;
            }
        }
        for (&(slot, c), &v) in self.jacobian.iter().zip(jacobian) {
            if !fixed[c as usize] {
                self.values[slot as usize] += v;
            }
        }
        for v in 0..self.unknowns {
            let s = self.diagonal[v];
            let q = self.pos_var(v);
            if fixed[v] {
                self.values[s] = 1.0;
                self.regularisation[q] = 0.0;
            } else {
                self.values[s] += diagonal[v];
                self.regularisation[q] = primal[v];
            }
        }
        for r in 0..self.rows {
            let q = self.pos_row(r);
            self.regularisation[q] = -dual;
        }
    }

    /// Factorises the assembled matrix plus its regularisation; returns the inertia. With
    /// `keep` the matrix stays for refined solves; without, its storage becomes the factors'
    /// (no copy) and solves are unrefined until the next assembly.
    pub fn factorize_keeping(&mut self, keep: bool) -> Result<Inertia, LdlError> {
        if keep {
            return self.factorize();
        }
        let shifts = self.take_shifts();
        let result = self
            .system
            .factorize_taking(&mut self.values, &shifts, PIVOT_TOLERANCE);
        self.shifts = shifts;
        self.factorisations += 1;
        self.matrix_kept = false;
        result
    }

    fn take_shifts(&mut self) -> Vec<(usize, f64)> {
        let mut shifts = std::mem::take(&mut self.shifts);
        shifts.clear();
        shifts.extend(
            self.regularisation
                .iter()
                .enumerate()
                .filter(|(_, r)| **r != 0.0)
                .map(|(q, &r)| (self.diagonal_slots[q], r)),
        );
        shifts
    }

    /// Factorises the assembled matrix plus its regularisation, keeping the matrix for
    /// refined solves; returns the inertia.
    pub fn factorize(&mut self) -> Result<Inertia, LdlError> {
        let shifts = self.take_shifts();
        let result = self
            .system
            .factorize(&self.values, &shifts, PIVOT_TOLERANCE);
        self.shifts = shifts;
        self.factorisations += 1;
        self.matrix_kept = true;
        result
    }

    /// Solves `K [dx; dy] = [rx; ry]` with the last factorisation, refining against the
    /// unregularised matrix (when it was kept) until the relative residual is at most
    /// `tolerance` or stops decreasing (at most `max_refinements` steps). `rx` and `ry` are
    /// overwritten.
    pub fn solve(
        &mut self,
        rx: &mut [f64],
        ry: &mut [f64],
        tolerance: f64,
        max_refinements: usize,
    ) -> KktSolve {
        let dim = self.unknowns + self.rows;
        let mut b = vec![0.0; dim];
        for (v, &x) in rx.iter().enumerate() {
            b[self.pos_var(v)] = x;
        }
        for (r, &y) in ry.iter().enumerate() {
            b[self.pos_row(r)] = y;
        }
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        let mut x = b.clone();
        self.system.solve_in_place(&mut x);
        let mut refinements = 0;
        if !self.matrix_kept {
            self.solves += 1;
            for (v, out) in rx.iter_mut().enumerate() {
                *out = x[self.pos_var(v)];
            }
            for (r, out) in ry.iter_mut().enumerate() {
                *out = x[self.pos_row(r)];
            }
            return KktSolve {
                relative_residual: None,
            };
        }
        let mut relative = self.relative_residual(&b, &x, scale);
        while relative > tolerance && refinements < max_refinements {
            let mut dx = self.residual.clone();
            self.system.solve_in_place(&mut dx);
            let trial: Vec<f64> = x.iter().zip(&dx).map(|(a, d)| a + d).collect();
            let r = self.relative_residual(&b, &trial, scale);
            refinements += 1;
            if r >= relative || r.is_nan() {
                break;
            }
            x = trial;
            relative = r;
        }
        self.solves += 1;
        self.refinements += refinements;
        // Leave the residual of the accepted x in `self.residual` for the next call.
        for (v, out) in rx.iter_mut().enumerate() {
            *out = x[self.pos_var(v)];
        }
        for (r, out) in ry.iter_mut().enumerate() {
            *out = x[self.pos_row(r)];
        }
        KktSolve {
            relative_residual: Some(relative),
        }
    }

    /// `‖b - K x‖∞ / scale` for the unregularised K; the residual is left in `self.residual`.
    fn relative_residual(&mut self, b: &[f64], x: &[f64], scale: f64) -> f64 {
        self.system.multiply(&self.values, x, &mut self.residual);
        let mut worst: f64 = 0.0;
        for q in 0..b.len() {
            let r = b[q] - self.residual[q];
            self.residual[q] = r;
            worst = worst.max(r.abs());
        }
        if worst.is_finite() {
            worst / scale
        } else {
            f64::INFINITY
        }
    }
}

#[cfg(test)]
#[path = "kkt_tests.rs"]
mod tests;
