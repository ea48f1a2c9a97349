//! The objective of the discrete problem: `T̂ + γ Σ_k Σ_j (û_{k+1,j} - û_{k,j})²`.
//!
//! The second term is a small control-variation penalty (docs/numerics.md §4). In control-affine
//! dynamics the trapezoid rule sees only `(u_k + u_{k+1})/2`, so on a singular arc the
//! alternating mode `(-1)^k c` of the control is (nearly) invisible to the defects: the discrete
//! optimum is flat along it and the controls ring node to node. Any `γ > 0` gives that mode
//! curvature and selects the smooth member; on bang arcs the differences vanish, so the cost
//! to T is only the few jumps at switches, `O(γ)`. A quadratic rather than a total-variation
//! penalty keeps the objective smooth for the interior-point and crossover Newton steps.

use super::Transcription;

impl Transcription<'_> {
    /// The objective at `y` (scaled).
    pub fn objective(&self, y: &[f64]) -> f64 {
        let l = self.layout;
        let mut variation = 0.0;
        for k in 0..l.nodes - 1 {
            for j in 0..l.controls {
                let d = y[l.control(k + 1, j)] - y[l.control(k, j)];
                variation += d * d;
            }
        }
        y[l.time()] + self.variation_weight * variation
    }

    /// The control-variation part of the objective alone.
    pub fn variation_penalty(&self, y: &[f64]) -> f64 {
        self.objective(y) - y[self.layout.time()]
    }

    /// Adds the gradient of the objective at `y` to `g`.
    pub fn add_objective_gradient(&self, y: &[f64], g: &mut [f64]) {
        let l = self.layout;
        g[l.time()] += 1.0;
        if self.variation_weight == 0.0 {
            return;
        }
        for k in 0..l.nodes - 1 {
            for j in 0..l.controls {
                let (a, b) = (l.control(k, j), l.control(k + 1, j));
                let d = 2.0 * self.variation_weight * (y[b] - y[a]);
                g[b] += d;
                g[a] -= d;
            }
        }
    }

    /// The (constant) Hessian of the objective as upper-triangular entries `(row, col, value)`,
    /// `row ≤ col`; empty without a penalty.
    pub fn objective_hessian(&self) -> Vec<(usize, usize, f64)> {
        let l = self.layout;
        let w = 2.0 * self.variation_weight;
        let mut entries = Vec::new();
        if w == 0.0 {
            return entries;
        }
        for k in 0..l.nodes {
            for j in 0..l.controls {
                let v = l.control(k, j);
                let neighbours = usize::from(k > 0) + usize::from(k + 1 < l.nodes);
                entries.push((v, v, w * neighbours as f64));
                if k + 1 < l.nodes {
                    entries.push((v, l.control(k + 1, j), -w));
                }
            }
        }
        entries
    }
}

#[cfg(test)]
mod tests {
    use crate::model::Model;
    use crate::problem::Problem;
    use crate::transcription::{Mesh, Scaling, Transcription};

    const PROBLEM: &str = r#"
name = "di"
[dynamics]
x = "v"
v = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 0
v = 0
[final]
x = 1
v = 0
"#;

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        let problem = Problem::parse("di.toml", PROBLEM).unwrap();
        let model = Model::new(&problem);
        let mut tr = Transcription::new(
            &problem,
            &model,
            Mesh::uniform(4),
            Scaling::from_problem(&problem, &model, 2.0),
            1e-3,
        );
        tr.variation_weight = 0.3;
        let y: Vec<f64> = (0..tr.layout.len())
            .map(|i| (i as f64 * 0.7).sin())
            .collect();
        let mut g = vec![0.0; y.len()];
        tr.add_objective_gradient(&y, &mut g);
        let mut hessian = vec![vec![0.0; y.len()]; y.len()];
        for (r, c, v) in tr.objective_hessian() {
            hessian[r][c] += v;
            if r != c {
                hessian[c][r] += v;
            }
        }
        let eps = 1e-6;
        for i in 0..y.len() {
            let mut plus = y.clone();
            let mut minus = y.clone();
            plus[i] += eps;
            minus[i] -= eps;
            let fd = (tr.objective(&plus) - tr.objective(&minus)) / (2.0 * eps);
            assert!((fd - g[i]).abs() < 1e-8, "gradient {i}: {fd} vs {}", g[i]);
            let mut gp = vec![0.0; y.len()];
            let mut gm = vec![0.0; y.len()];
            tr.add_objective_gradient(&plus, &mut gp);
            tr.add_objective_gradient(&minus, &mut gm);
            for r in 0..y.len() {
                let fd = (gp[r] - gm[r]) / (2.0 * eps);
                assert!((fd - hessian[r][i]).abs() < 1e-7, "hessian ({r}, {i})");
            }
        }
        assert!(tr.variation_penalty(&y) > 0.0);
    }
}
