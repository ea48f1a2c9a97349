//! Newton polish of the discrete optimum, and the KKT residual.
//!
//! With the active bounds and the boundary data fixed, the discrete problem's first-order
//! conditions on the free unknowns F are `∇φ + Jᵀy = 0` (restricted to F) and `ζ̂ = 0`, φ the
//! objective (`T̂` plus the control-variation penalty, see `transcription::objective`).
//! Newton's method on them solves, per step, the KKT system
//!
//! `[H_FF  J_Fᵀ] [d_F]   [-(∇φ + Jᵀy)_F]`
//! `[J_F   0   ] [Δy ] = [-ζ̂            ]`
//!
//! with the exact Hessian H of the Lagrangian (node blocks, their coupling with T̂, and the
//! penalty's couplings of neighbouring controls), by a
//! sparse LU factorisation (faer). Unknowns that a full step carries across a bound are clipped
//! to it and join the active set; at convergence every bound whose multiplier has the wrong
//! sign leaves it, and Newton continues (a primal-dual active-set method). The result is the
//! discrete optimum to near machine precision.

use super::{IterationRecord, Phase, ScpObserver, ScpSettings};
use crate::conic::ConicStatus;
use crate::sparse::Pattern;
use crate::transcription::Transcription;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use std::time::Instant;

/// Largest proximal weight on the free unknowns (scaled) in the Newton system; the weight
/// used is a tenth of the current KKT residual clamped to `[1e-14, PROXIMAL]`, so it damps
/// steps far from the solution and vanishes as Newton converges (a Levenberg-Marquardt-like
/// regularisation that keeps the fast local convergence).
const PROXIMAL: f64 = 1e-2;

/// Residual below which wrong-sign bounds leave the active set.
const RELEASE_RESIDUAL: f64 = 1e-6;

/// Largest Newton step (∞-norm, scaled unknowns are O(1)); longer steps are shortened.
const MAX_STEP: f64 = 2.0;

/// The polished point.
pub(super) struct Polished {
    pub y: Vec<f64>,
    pub multipliers: Vec<f64>,
    pub bound_multipliers: Vec<f64>,
    pub iterations: usize,
    pub converged: bool,
}

/// The defect Jacobian's values in its compressed-column storage.
fn stored_jacobian(tr: &Transcription, jacobian: &[f64]) -> Vec<f64> {
    let mut stored = vec![0.0; tr.jacobian.nnz()];
    tr.jacobian.scatter(jacobian, &mut stored);
    stored
}

/// Stationarity `∇φ + Jᵀy` of the Lagrangian, per unknown, from the stored Jacobian.
fn lagrangian_gradient(
    tr: &Transcription,
    y: &[f64],
    stored: &[f64],
    multipliers: &[f64],
) -> Vec<f64> {
    let mut g = vec![0.0; tr.layout.len()];
    tr.jacobian.multiply_transpose(stored, multipliers, &mut g);
    tr.add_objective_gradient(y, &mut g);
    g
}

/// The discrete KKT residual (∞-norm, scaled): stationarity on the unknowns not fixed by the
/// boundary data, including the bound multipliers; primal infeasibility of the defects; and
/// complementarity (a bound multiplier away from its bound, or of the wrong sign).
pub(super) fn kkt_residual(
    tr: &Transcription,
    y: &[f64],
    multipliers: &[f64],
    bounds: &[f64],
) -> f64 {
    let mut ws = tr.model.workspace();
    let Ok(eval) = tr.evaluate(y, &mut ws) else {
        return f64::NAN;
    };
    let g = lagrangian_gradient(tr, y, &stored_jacobian(tr, &eval.jacobian), multipliers);
    let mut r: f64 = eval.defects.iter().fold(0.0, |m, d| m.max(d.abs()));
    for v in 0..tr.layout.len() {
        if tr.fixed[v].is_some() {
            continue;
        }
        r = r.max((g[v] + bounds[v]).abs());
        let nu = bounds[v];
        let gap = if nu > 0.0 {
            tr.upper[v] - y[v]
        } else {
            y[v] - tr.lower[v]
        };
        if nu != 0.0 && gap.is_finite() {
            r = r.max((nu * gap).abs());
        }
    }
    r
}

/// Which unknowns are held fixed during a Newton step, and at what value.
fn initial_active_set(tr: &Transcription, y: &[f64], bounds: &[f64]) -> Vec<Option<f64>> {
    (0..tr.layout.len())
        .map(|v| {
            if let Some(x) = tr.fixed[v] {
                return Some(x);
            }
            let near = 1e-6 * (1.0 + y[v].abs());
            if (tr.upper[v] - y[v]).abs() <= near || bounds[v] > 1e-9 && tr.upper[v].is_finite() {
                Some(tr.upper[v])
            } else if (y[v] - tr.lower[v]).abs() <= near
                || bounds[v] < -1e-9 && tr.lower[v].is_finite()
            {
                Some(tr.lower[v])
            } else {
                None
            }
        })
        .collect()
}

/// Sparse LU of the square matrix given by summed triplets, or `None` when faer fails.
fn factorise(
    dim: usize,
    triplets: &[(usize, usize)],
    values: &[f64],
) -> Option<faer::sparse::linalg::solvers::Lu<usize, f64>> {
    let pattern = Pattern::new(dim, dim, triplets);
    let mut stored = vec![0.0; pattern.nnz()];
    pattern.scatter(values, &mut stored);
    let mut entries = Vec::with_capacity(pattern.nnz());
    for c in 0..dim {
        for k in pattern.col_ptr[c]..pattern.col_ptr[c + 1] {
            entries.push(Triplet::new(pattern.row_idx[k], c, stored[k]));
        }
    }
    let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(dim, dim, &entries).ok()?;
    matrix.sp_lu().ok()
}

pub(super) fn polish(
    tr: &Transcription,
    settings: &ScpSettings,
    y0: &[f64],
    multipliers0: &[f64],
    bounds0: &[f64],
    observer: &mut dyn ScpObserver,
) -> Polished {
    let l = tr.layout;
    let p = l.per_node();
    let time = l.time();
    let mut y = y0.to_vec();
    let mut mult = multipliers0.to_vec();
    let mut active = initial_active_set(tr, &y, bounds0);
    for (v, a) in active.iter().enumerate() {
        if let Some(x) = a {
            y[v] = *x;
        }
    }
    let mut ws = tr.model.workspace();
    let mut out = Polished {
        y: y.clone(),
        multipliers: mult.clone(),
        bound_multipliers: bounds0.to_vec(),
        iterations: 0,
        converged: false,
    };
    let mut first_residual = None;
    for iteration in 1..=settings.polish_iterations {
        let started = Instant::now();
        let Ok(eval) = tr.evaluate(&y, &mut ws) else {
            return out;
        };
        let stored = stored_jacobian(tr, &eval.jacobian);
        let g = lagrangian_gradient(tr, &y, &stored, &mult);
        let free: Vec<usize> = (0..l.len()).filter(|&v| active[v].is_none()).collect();
        let stationarity = free.iter().fold(0.0f64, |m, &v| m.max(g[v].abs()));
        let defect = eval.defects.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        let residual = stationarity.max(defect);
        let first = *first_residual.get_or_insert(residual);
        // Bound multipliers of the active set, from ∇φ + Jᵀy + ν = 0. Once Newton is close
        // (residual ≤ RELEASE_RESIDUAL), every bound whose multiplier has the wrong sign is
        // released at once, without waiting for full convergence on the current active set.
        if residual <= settings.kkt_tolerance.max(RELEASE_RESIDUAL) {
            let mut released = 0;
            let mut nu = vec![0.0; l.len()];
            for v in 0..l.len() {
                if active[v].is_none() || tr.fixed[v].is_some() {
                    continue;
                }
                nu[v] = -g[v];
                let at_upper = active[v] == Some(tr.upper[v]);
                let wrong = if at_upper { -nu[v] } else { nu[v] };
                if wrong > settings.kkt_tolerance {
                    active[v] = None;
                    nu[v] = 0.0;
                    released += 1;
                }
            }
            if released == 0 && residual <= settings.kkt_tolerance {
                out.y = y;
                out.multipliers = mult;
                out.bound_multipliers = nu;
                out.converged = true;
                return out;
            }
            if released > 0 {
                continue;
            }
        }
        if !residual.is_finite() || residual > 1e6 * first.max(1e-12) {
            return out;
        }
        // Assemble the KKT matrix on the free unknowns and the defect rows.
        let (blocks, cross) = tr.lagrangian_hessian(&y, &mult, &eval.nodes, &mut ws);
        let mut index = vec![usize::MAX; l.len()];
        for (k, &v) in free.iter().enumerate() {
            index[v] = k;
        }
        let nf = free.len();
        let dim = nf + l.defects();
        let mut triplets: Vec<(usize, usize)> = Vec::new();
        let mut values: Vec<f64> = Vec::new();
        let mut push = |r: usize, c: usize, v: f64| {
            triplets.push((r, c));
            values.push(v);
        };
        for j in 0..l.nodes {
            for a in 0..p {
                let va = index[j * p + a];
                if va == usize::MAX {
                    continue;
                }
                for b in 0..p {
                    let vb = index[j * p + b];
                    if vb != usize::MAX {
                        push(va, vb, blocks[j][a * p + b]);
                    }
                }
                if index[time] != usize::MAX {
                    push(va, index[time], cross[j][a]);
                    push(index[time], va, cross[j][a]);
                }
            }
        }
        for (r, c, v) in tr.objective_hessian() {
            let (ir, ic) = (index[r], index[c]);
            if ir != usize::MAX && ic != usize::MAX {
                push(ir, ic, v);
                if ir != ic {
                    push(ic, ir, v);
                }
            }
        }
        for &v in &free {
            // A small proximal term makes the step least-norm in the directions the discrete
            // problem does not determine (the free controls of a non-critical subsystem, the
            // near-invisible alternating mode on singular arcs); elsewhere it is negligible.
            push(index[v], index[v], (0.1 * residual).clamp(1e-14, PROXIMAL));
        }
        let jac = &tr.jacobian;
        for c in 0..jac.cols {
            if index[c] == usize::MAX {
                continue;
            }
            for k in jac.col_ptr[c]..jac.col_ptr[c + 1] {
                let r = nf + jac.row_idx[k];
                push(r, index[c], stored[k]);
                push(index[c], r, stored[k]);
            }
        }
        // When the matrix is singular because more bounds are active than the defects need (a
        // vertex solution, degenerate multipliers), retry with a small negative diagonal on
        // the multiplier block; it vanishes with the residual like the proximal term. (Always
        // adding it changes faer's pivoting and costs several times more fill.)
        let mut lu = factorise(dim, &triplets, &values);
        if lu.is_none() {
            for r in 0..l.defects() {
                triplets.push((nf + r, nf + r));
                values.push(-(0.1 * residual).clamp(1e-12, 1e-8));
            }
            lu = factorise(dim, &triplets, &values);
        }
        let Some(lu) = lu else {
            return out;
        };
        let mut rhs = faer::Mat::<f64>::zeros(dim, 1);
        for (k, &v) in free.iter().enumerate() {
            rhs[(k, 0)] = -g[v];
        }
        for (r, &d) in eval.defects.iter().enumerate() {
            rhs[(nf + r, 0)] = -d;
        }
        lu.solve_in_place(rhs.as_mut());
        // A factorisation of a numerically singular matrix can succeed and return a non-finite
        // step: that is the same failure as no factorisation (the caller goes back to SCP),
        // not a step to take.
        if (0..dim).any(|k| !rhs[(k, 0)].is_finite()) {
            return out;
        }
        // Full Newton step; unknowns that cross a bound are clipped to it and join the active
        // set (a primal-dual active-set step: all crossings at once, not one per iteration).
        let longest = (0..free.len()).fold(0.0f64, |m, k| m.max(rhs[(k, 0)].abs()));
        let scale = if longest > MAX_STEP {
            MAX_STEP / longest
        } else {
            1.0
        };
        let mut step_norm: f64 = 0.0;
        let mut clipped = 0usize;
        for (k, &v) in free.iter().enumerate() {
            let d = scale * rhs[(k, 0)];
            step_norm = step_norm.max(d.abs());
            y[v] += d;
            if y[v] > tr.upper[v] {
                y[v] = tr.upper[v];
                active[v] = Some(tr.upper[v]);
                clipped += 1;
            } else if y[v] < tr.lower[v] {
                y[v] = tr.lower[v];
                active[v] = Some(tr.lower[v]);
                clipped += 1;
            }
        }
        for (r, m) in mult.iter_mut().enumerate() {
            *m += scale * rhs[(nf + r, 0)];
        }
        let alpha = scale * (1.0 - clipped as f64 / free.len().max(1) as f64);
        out.iterations = iteration;
        observer.iteration(&IterationRecord {
            phase: Phase::Polish,
            intervals: tr.mesh.intervals(),
            iteration,
            final_time: tr.final_time(&y),
            max_defect: defect,
            step_norm,
            trust_weight: 0.0,
            virtual_weight: 0.0,
            virtual_control: 0.0,
            ratio: alpha,
            accepted: true,
            conic_status: ConicStatus::Solved,
            conic_iterations: 0,
            conic_time: 0.0,
            wall_time: started.elapsed().as_secs_f64(),
        });
    }
    out
}
