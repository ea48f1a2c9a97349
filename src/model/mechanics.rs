//! Expansion of the mechanics form into canonical equations, paper eq. (1):
//!
//! `q̇ⁱ = aⁱʲ(q) pⱼ`,
//! `ṗₖ = -½ (∂aⁱʲ/∂qᵏ) pᵢ pⱼ - ∂Π/∂qᵏ + Qₖ(q, p, u)`,
//!
//! the quadratic term written `½ (∂Mᵢⱼ/∂qᵏ) q̇ⁱ q̇ʲ` when the file gives the mass matrix M
//! (docs/numerics.md §1b).

use crate::expr::{Context, ExprId, SymbolId};
use crate::problem::Mechanics;

/// The right-hand sides `(q̇¹..q̇ⁿ, ṗ₁..ṗₙ)` of eq. (1), built in `ctx`.
pub fn canonical_equations(
    ctx: &mut Context,
    mechanics: &Mechanics,
    coordinates: &[SymbolId],
    momenta: &[SymbolId],
) -> Vec<ExprId> {
    let n = coordinates.len();
    let a = &mechanics.inverse_mass;
    let p: Vec<ExprId> = momenta.iter().map(|&s| ctx.symbol_expr(s)).collect();
    let mut rhs = Vec::with_capacity(2 * n);
    for row in a.iter().take(n) {
        let terms: Vec<ExprId> = (0..n).map(|j| ctx.mul(row[j], p[j])).collect();
        rhs.push(ctx.sum(&terms));
    }
    for (k, &qk) in coordinates.iter().enumerate() {
        let mut terms = match &mechanics.mass {
            Some(m) => velocity_terms(ctx, m, &rhs[..n], qk),
            None => momentum_terms(ctx, a, &p, qk),
        };
        let dpi = ctx.derivative(mechanics.potential, qk);
        terms.push(ctx.neg(dpi));
        terms.push(mechanics.forces[k]);
        rhs.push(ctx.sum(&terms));
    }
    rhs
}

/// The terms `-½ (∂aⁱʲ/∂qᵏ) pᵢ pⱼ` of `ṗₖ`, from the inverse mass matrix `a` itself.
fn momentum_terms(ctx: &mut Context, a: &[Vec<ExprId>], p: &[ExprId], qk: SymbolId) -> Vec<ExprId> {
    let mut terms = Vec::new();
    for (i, row) in a.iter().enumerate() {
        for (j, &aij) in row.iter().enumerate() {
            let da = ctx.derivative(aij, qk);
            if !ctx.is_zero(da) {
                terms.push(ctx.power_product(-0.5, &[(da, 1.0), (p[i], 1.0), (p[j], 1.0)]));
            }
        }
    }
    terms
}

/// The same terms from the mass matrix `m`: with `∂a/∂qᵏ = -a (∂M/∂qᵏ) a` and the
/// velocities `q̇ = a p` (`velocities`, the first n right-hand sides),
/// `-½ pᵀ (∂a/∂qᵏ) p = ½ q̇ᵀ (∂M/∂qᵏ) q̇`. The derivatives are of the entries of M (a sine
/// where M has a cosine) instead of the adjugate over the determinant, whose derivatives
/// (and theirs, in the costate equations) swell with every entry that depends on q.
fn velocity_terms(
    ctx: &mut Context,
    m: &[Vec<ExprId>],
    velocities: &[ExprId],
    qk: SymbolId,
) -> Vec<ExprId> {
    let mut terms = Vec::new();
    for (i, row) in m.iter().enumerate() {
        for (j, &mij) in row.iter().enumerate() {
            let dm = ctx.derivative(mij, qk);
            if !ctx.is_zero(dm) {
                let (wi, wj) = (velocities[i], velocities[j]);
                terms.push(ctx.power_product(0.5, &[(dm, 1.0), (wi, 1.0), (wj, 1.0)]));
            }
        }
    }
    terms
}
