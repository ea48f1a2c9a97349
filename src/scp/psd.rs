//! Projection of a symmetric matrix onto the positive semidefinite cone: `V max(Λ, 0) Vᵀ` for
//! `M = V Λ Vᵀ`, the nearest PSD matrix in the Frobenius norm. Used per node block of the
//! Hessian of the Lagrangian, so that Clarabel's P stays convex (numerics notes §2b).

use nalgebra::{DMatrix, SymmetricEigen};

/// Projects the symmetric `p × p` row-major matrix `m` in place. Returns false (and leaves a
/// zero matrix) when the eigen-decomposition fails or meets a non-finite value.
pub fn project_psd(m: &mut [f64], p: usize) -> bool {
    if m.iter().all(|&v| v == 0.0) {
        return true;
    }
    if m.iter().any(|v| !v.is_finite()) {
        m.iter_mut().for_each(|v| *v = 0.0);
        return false;
    }
    let mat = DMatrix::from_row_slice(p, p, m);
    let Some(eig) = SymmetricEigen::try_new(mat, 1e-14, 200) else {
        m.iter_mut().for_each(|v| *v = 0.0);
        return false;
    };
    if eig.eigenvalues.iter().all(|&l| l >= 0.0) {
        return true;
    }
    let v = &eig.eigenvectors;
    for r in 0..p {
        for c in r..p {
            let mut acc = 0.0;
            for (k, &l) in eig.eigenvalues.iter().enumerate() {
                if l > 0.0 {
                    acc += v[(r, k)] * l * v[(c, k)];
                }
            }
            m[r * p + c] = acc;
            m[c * p + r] = acc;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_directions_are_removed() {
        // [[1, 2], [2, 1]] has eigenvalues 3 and -1: projection is 1.5·[[1, 1], [1, 1]].
        let mut m = vec![1.0, 2.0, 2.0, 1.0];
        assert!(project_psd(&mut m, 2));
        for v in m {
            assert!((v - 1.5).abs() < 1e-12);
        }
        let mut pd = vec![2.0, 0.5, 0.5, 1.0];
        let copy = pd.clone();
        project_psd(&mut pd, 2);
        assert_eq!(pd, copy);
    }
}
