//! The stage-ordered KKT matrix against the dense KKT matrix it stands for.
use super::*;
use crate::direct::{straight_line, ControlGuess};
use crate::model::Model;
use crate::problem::Problem;
use crate::transcription::{Mesh, Scaling};

const SEED: &str = include_str!("../../../problems/manipulator3.toml");

/// The dense KKT matrix in the problem's order: unknowns, then defect rows.
fn dense_kkt(
    tr: &Transcription,
    h: &LagrangianHessian,
    stored: &[f64],
    diagonal: &[f64],
    fixed: &[bool],
) -> Vec<Vec<f64>> {
    let (nv, nc) = (tr.layout.len(), tr.constraints());
    let dim = nv + nc;
    let mut dense = vec![vec![0.0; dim]; dim];
    let p = tr.layout.per_node();
    let time = tr.layout.time();
    let held = |i: usize| i < nv && fixed[i];
    let mut add = |r: usize, c: usize, v: f64| {
        if !held(r) && !held(c) {
            dense[r][c] += v;
        }
    };
    for j in 0..tr.layout.nodes {
        for a in 0..p {
            for b in 0..p {
                add(j * p + a, j * p + b, h.block(j)[a * p + b]);
            }
            add(j * p + a, time, h.cross(j)[a]);
            add(time, j * p + a, h.cross(j)[a]);
        }
    }
    for (r, c, v) in tr.objective_hessian() {
        add(r, c, v);
        if r != c {
            add(c, r, v);
        }
    }
    for c in 0..nv {
        for k in tr.jacobian.col_ptr[c]..tr.jacobian.col_ptr[c + 1] {
            let r = nv + tr.jacobian.row_idx[k];
            add(r, c, stored[k]);
            add(c, r, stored[k]);
        }
    }
    for v in 0..nv {
        dense[v][v] = if fixed[v] {
            1.0
        } else {
            dense[v][v] + diagonal[v]
        };
    }
    dense
}

/// The assembled matrix, multiplied out, equals the dense KKT matrix built directly from
/// the Hessian, the Jacobian, the diagonal and the identity rows of the fixed unknowns;
/// and a solve inverts it.
/// `K x` through the storage of the assembled matrix, in the stage order (`x`: the
/// unknowns, then the rows).
fn multiply_staged(kkt: &Kkt, x: &[f64], nv: usize) -> Vec<f64> {
    let mut staged = vec![0.0; x.len()];
    for v in 0..nv {
        staged[kkt.pos_var(v)] = x[v];
    }
    for r in 0..x.len() - nv {
        staged[kkt.pos_row(r)] = x[nv + r];
    }
    let mut got = vec![0.0; x.len()];
    kkt.system.multiply(&kkt.values, &staged, &mut got);
    got
}

const OBSTACLE: &str = include_str!("../../../problems/constrained/point_obstacle.toml");

#[test]
fn the_stage_ordered_matrix_is_the_kkt_matrix() {
    the_stage_ordered_matrix_is_the_kkt_matrix_of(SEED);
}

/// With path rows and slacks (a nonlinear constraint: its curvature is in the blocks).
#[test]
fn the_stage_ordered_matrix_with_path_rows_is_the_kkt_matrix() {
    the_stage_ordered_matrix_is_the_kkt_matrix_of(OBSTACLE);
}

fn the_stage_ordered_matrix_is_the_kkt_matrix_of(text: &str) {
    let problem = Problem::parse("problem.toml", text).unwrap();
    let model = Model::new(&problem);
    let mesh = Mesh::uniform(6);
    let mut tr = Transcription::new(
        &problem,
        &model,
        mesh.clone(),
        Scaling::from_problem(&problem, &model, 4.0),
        4e-3,
    );
    tr.variation_weight = 0.1;
    let g = straight_line(&problem, &model, &mesh.nodes, 4.0, ControlGuess::Midpoint);
    let y: Vec<f64> = tr
        .pack(&g.states, &g.controls, g.final_time)
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.1 * (i as f64).sin())
        .collect();
    let lambda: Vec<f64> = (0..tr.constraints()).map(|r| (r as f64).cos()).collect();
    let mut ws = model.workspace();
    let eval = tr.evaluate(&y, &mut ws).unwrap();
    let h = tr.lagrangian_hessian(&y, &lambda, &eval, &mut ws);
    let mut stored = vec![0.0; tr.jacobian.nnz()];
    tr.jacobian.scatter(&eval.jacobian, &mut stored);
    let (nv, nc) = (tr.layout.len(), tr.constraints());
    let diagonal: Vec<f64> = (0..nv).map(|v| 1.0 + 0.01 * v as f64).collect();
    let fixed: Vec<bool> = (0..nv)
        .map(|v| tr.fixed[v].is_some() || v % 7 == 3)
        .collect();
    let mut kkt = Kkt::new(&tr, Factorisation::Envelope);
    // The dual regularisation of the interior-point method: in stage order the defect rows
    // of the first interval, whose states are fixed, would otherwise have zero pivots.
    kkt.assemble(&h, &stored, &diagonal, &fixed, &vec![0.0; nv], 1e-10);
    let dense = dense_kkt(&tr, &h, &stored, &diagonal, &fixed);
    let dim = nv + nc;
    let x: Vec<f64> = (0..dim).map(|i| (0.3 * i as f64).sin()).collect();
    let want: Vec<f64> = (0..dim)
        .map(|i| (0..dim).map(|j| dense[i][j] * x[j]).sum())
        .collect();
    let got = multiply_staged(&kkt, &x, nv);
    let (wx, wy) = want.split_at(nv);
    for v in 0..nv {
        assert!((got[kkt.pos_var(v)] - wx[v]).abs() < 1e-12, "unknown {v}");
    }
    for r in 0..nc {
        assert!((got[kkt.pos_row(r)] - wy[r]).abs() < 1e-12, "defect {r}");
    }
    // And the factorisation solves it.
    kkt.factorize().unwrap();
    let (mut rx, mut ry) = (wx.to_vec(), wy.to_vec());
    let solve = kkt.solve(&mut rx, &mut ry, 1e-14, 4);
    let relative = solve.relative_residual.expect("the matrix was kept");
    assert!(relative < 1e-13, "{relative}");
    for v in 0..nv {
        assert!(
            (rx[v] - x[v]).abs() < 1e-8 * (1.0 + x[v].abs()),
            "unknown {v}"
        );
    }
    for r in 0..nc {
        assert!(
            (ry[r] - x[nv + r]).abs() < 1e-8 * (1.0 + x[nv + r].abs()),
            "multiplier {r}"
        );
    }
}
