//! Finite-difference checks of every derivative the direct stage uses, on every catalogue
//! problem at seeded random points: the assembled defect Jacobian `∂ζ̂/∂ŷ` (in the fixed
//! pattern the solvers factorise) and the Hessian of the Lagrangian `φ + λᵀζ̂` (node blocks,
//! their coupling with T̂, and the objective's own Hessian), on a non-uniform mesh; with the
//! path rows of the problems that have path constraints.

// Index loops over unknowns and rows mirror the formulas they check.
#![allow(clippy::needless_range_loop)]

use rigid_tmin::direct::{straight_line, ControlGuess};
use rigid_tmin::model::Model;
use rigid_tmin::problem::Problem;
use rigid_tmin::transcription::{Mesh, Scaling, Transcription};

/// A reproducible pseudo-random sequence in [-1, 1).
fn noise(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// The catalogue and the problems with path constraints (`problems/constrained/`: their rows
/// `g(X_k)/c + s_k`, Jacobian and curvature are checked alike).
fn catalogue() -> Vec<(String, Problem)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/problems");
    let constrained = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/constrained");
    let mut out: Vec<(String, Problem)> = std::fs::read_dir(dir)
        .unwrap()
        .chain(std::fs::read_dir(constrained).unwrap())
        .filter_map(|e| {
            let path = e.unwrap().path();
            (path.extension()? == "toml").then(|| {
                let p = Problem::load(path.to_str().unwrap()).expect("catalogue problem loads");
                (path.file_name().unwrap().to_string_lossy().to_string(), p)
            })
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    assert!(out.len() >= 5);
    out
}

/// A transcription on 7 unequal intervals and a random point near the straight line (every
/// unknown moved by up to 0.3 in scaled units, T̂ kept positive), with random multipliers.
fn setup<'m>(
    problem: &Problem,
    model: &'m Model,
    seed: &mut u64,
) -> (Transcription<'m>, Vec<f64>, Vec<f64>) {
    let mesh = Mesh {
        nodes: vec![0.0, 0.08, 0.2, 0.35, 0.5, 0.7, 0.85, 1.0],
    };
    let t0 = problem.guess_final_time.unwrap_or(2.0);
    let mut tr = Transcription::new(
        problem,
        model,
        mesh.clone(),
        Scaling::from_problem(problem, model, t0),
        1e-3 * t0,
    );
    tr.variation_weight = 0.05;
    let guess = straight_line(problem, model, &mesh.nodes, t0, ControlGuess::Midpoint);
    let mut y = tr.pack(&guess.states, &guess.controls, guess.final_time);
    for v in y.iter_mut() {
        *v += 0.3 * noise(seed);
    }
    let time = tr.layout.time();
    y[time] = y[time].abs().max(0.5);
    let lambda = (0..tr.constraints()).map(|_| noise(seed)).collect();
    (tr, y, lambda)
}

/// The dense stored Jacobian of the defects at `y`.
fn jacobian(tr: &Transcription, y: &[f64]) -> Vec<Vec<f64>> {
    let mut ws = tr.model.workspace();
    let eval = tr.evaluate(y, &mut ws).expect("finite");
    let pat = &tr.jacobian;
    let mut stored = vec![0.0; pat.nnz()];
    pat.scatter(&eval.jacobian, &mut stored);
    let mut dense = vec![vec![0.0; pat.cols]; pat.rows];
    for c in 0..pat.cols {
        for k in pat.col_ptr[c]..pat.col_ptr[c + 1] {
            dense[pat.row_idx[k]][c] = stored[k];
        }
    }
    dense
}

fn defects(tr: &Transcription, y: &[f64]) -> Vec<f64> {
    let mut ws = tr.model.workspace();
    tr.evaluate(y, &mut ws).expect("finite").defects
}

/// `∇φ + Jᵀλ` at `y`.
fn lagrangian_gradient(tr: &Transcription, y: &[f64], lambda: &[f64]) -> Vec<f64> {
    let j = jacobian(tr, y);
    let mut g = vec![0.0; y.len()];
    for (r, row) in j.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            g[c] += lambda[r] * v;
        }
    }
    tr.add_objective_gradient(y, &mut g);
    g
}

/// The assembled Hessian of the Lagrangian, dense.
fn hessian(tr: &Transcription, y: &[f64], lambda: &[f64]) -> Vec<Vec<f64>> {
    let mut ws = tr.model.workspace();
    let eval = tr.evaluate(y, &mut ws).expect("finite");
    let h = tr.lagrangian_hessian(y, lambda, &eval, &mut ws);
    let n = y.len();
    let p = tr.layout.per_node();
    let time = tr.layout.time();
    let mut dense = vec![vec![0.0; n]; n];
    for j in 0..tr.layout.nodes {
        for a in 0..p {
            for b in 0..p {
                dense[j * p + a][j * p + b] += h.block(j)[a * p + b];
            }
            dense[j * p + a][time] += h.cross(j)[a];
            dense[time][j * p + a] += h.cross(j)[a];
        }
    }
    for (r, c, v) in tr.objective_hessian() {
        dense[r][c] += v;
        if r != c {
            dense[c][r] += v;
        }
    }
    dense
}

/// Central difference of `f` in unknown `v` with step `eps`.
fn central(f: &dyn Fn(&[f64]) -> Vec<f64>, y: &[f64], v: usize, eps: f64) -> Vec<f64> {
    let (mut plus, mut minus) = (y.to_vec(), y.to_vec());
    plus[v] += eps;
    minus[v] -= eps;
    f(&plus)
        .iter()
        .zip(f(&minus))
        .map(|(a, b)| (a - b) / (2.0 * eps))
        .collect()
}

#[test]
fn the_defect_jacobian_matches_central_differences_on_every_catalogue_problem() {
    let mut seed = 3;
    for (name, problem) in catalogue() {
        let model = Model::new(&problem);
        for trial in 0..3 {
            let (tr, y, _) = setup(&problem, &model, &mut seed);
            let j = jacobian(&tr, &y);
            let mut worst: f64 = 0.0;
            for v in 0..y.len() {
                let fd = central(&|x| defects(&tr, x), &y, v, 1e-6);
                for (r, d) in fd.iter().enumerate() {
                    let scale = 1.0 + j[r][v].abs();
                    worst = worst.max((d - j[r][v]).abs() / scale);
                }
            }
            assert!(
                worst < 1e-7,
                "{name} trial {trial}: Jacobian off by {worst:e}"
            );
        }
    }
}

#[test]
fn the_lagrangian_hessian_matches_central_differences_on_every_catalogue_problem() {
    let mut seed = 5;
    for (name, problem) in catalogue() {
        let model = Model::new(&problem);
        for trial in 0..3 {
            let (tr, y, lambda) = setup(&problem, &model, &mut seed);
            let h = hessian(&tr, &y, &lambda);
            let mut worst: f64 = 0.0;
            for v in 0..y.len() {
                if tr.fixed[v].is_some() {
                    continue;
                }
                let fd = central(&|x| lagrangian_gradient(&tr, x, &lambda), &y, v, 1e-5);
                for (r, d) in fd.iter().enumerate() {
                    if tr.fixed[r].is_some() {
                        continue;
                    }
                    worst = worst.max((d - h[r][v]).abs() / (1.0 + h[r][v].abs()));
                }
            }
            assert!(
                worst < 1e-6,
                "{name} trial {trial}: Hessian off by {worst:e}"
            );
        }
    }
}

/// A check that can fail: a Hessian with one node's block left out is caught.
#[test]
fn a_wrong_hessian_is_caught() {
    let problems = catalogue();
    let (_, problem) = problems
        .iter()
        .find(|(n, _)| n == "manipulator3.toml")
        .expect("the seed is in the catalogue");
    let model = Model::new(problem);
    let mut seed = 9;
    let (tr, y, lambda) = setup(problem, &model, &mut seed);
    let mut h = hessian(&tr, &y, &lambda);
    let p = tr.layout.per_node();
    for a in 0..p {
        for b in 0..p {
            h[3 * p + a][3 * p + b] = 0.0;
        }
    }
    let mut worst: f64 = 0.0;
    for v in 3 * p..4 * p {
        let fd = central(&|x| lagrangian_gradient(&tr, x, &lambda), &y, v, 1e-5);
        for (r, d) in fd.iter().enumerate() {
            worst = worst.max((d - h[r][v]).abs() / (1.0 + h[r][v].abs()));
        }
    }
    assert!(worst > 1e-3, "the missing block went unnoticed ({worst:e})");
}
