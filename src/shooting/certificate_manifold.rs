//! The checks of a target manifold on a polished extremal (docs/numerics.md §15).

use super::{Check, CheckKind, PhaseSamples};
use crate::shooting::flow::Flow;

/// The checks of a target manifold at the final point `z_end` of the extremal: the largest
/// `|gⱼ(x(T))|` relative to `maxᵢ |∂gⱼ/∂xᵢ| · max_t |xᵢ|`, and the part of `λ(T)` over the
/// free final states `free` that the normals do not span (the least-squares residual of
/// `λᵢ(T) = Σⱼ μⱼ ∂gⱼ/∂xᵢ`, found afresh, not the shooting's own μ) relative to the largest
/// free costate on the grid. Empty without a target manifold.
pub(super) fn manifold_checks(
    flow: &mut Flow,
    samples: &[PhaseSamples],
    free: &[usize],
    tolerance: f64,
) -> Vec<Check> {
    let n = flow.variables.n();
    let Some(z_end) = samples.last().and_then(|s| s.values.last()).cloned() else {
        return Vec::new();
    };
    let Some(target) = flow.target.as_mut() else {
        return Vec::new();
    };
    let mut largest = vec![0.0f64; 2 * n];
    for z in samples.iter().flat_map(|s| &s.values) {
        for (m, v) in largest.iter_mut().zip(z) {
            *m = m.max(v.abs());
        }
    }
    let g = target.constraints(&z_end).values;
    let normals = target.normals(&z_end).values;
    let on_manifold = g
        .iter()
        .enumerate()
        .map(|(j, gj)| {
            let size = (0..n).fold(0.0f64, |m, i| {
                m.max((normals[j * n + i] * largest[i]).abs())
            });
            gj.abs() / size.max(1e-300)
        })
        .fold(0.0f64, f64::max);
    let mu = target.fit_multipliers(&z_end, free);
    let costate_size = free.iter().fold(0.0f64, |m, &i| m.max(largest[n + i]));
    let transversal = free
        .iter()
        .map(|&i| {
            let spanned: f64 = (0..mu.len()).map(|j| mu[j] * normals[j * n + i]).sum();
            (z_end[n + i] - spanned).abs()
        })
        .fold(0.0f64, f64::max)
        / costate_size.max(1e-300);
    vec![
        Check::at_most(
            CheckKind::TargetManifold,
            "on the target manifold: max |g(x(T))| relative to |∇g|·|x|".into(),
            on_manifold,
            tolerance,
        ),
        Check::at_most(
            CheckKind::ManifoldTransversality,
            "transversality: λ(T) in the span of ∇g over the free final states (residual relative to max |λ|)".into(),
            transversal,
            tolerance,
        ),
    ]
}
