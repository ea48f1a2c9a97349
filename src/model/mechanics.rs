//! Expansion of the mechanics form into canonical equations, paper eq. (1):
//!
//! `q̇ⁱ = aⁱʲ(q) pⱼ`,
//! `ṗₖ = -½ (∂aⁱʲ/∂qᵏ) pᵢ pⱼ - ∂Π/∂qᵏ + Qₖ(q, p, u)`.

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
        let mut terms = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let da = ctx.derivative(a[i][j], qk);
                if ctx.is_zero(da) {
                    continue;
                }
                let t = ctx.power_product(-0.5, &[(da, 1.0), (p[i], 1.0), (p[j], 1.0)]);
                terms.push(t);
            }
        }
        let dpi = ctx.derivative(mechanics.potential, qk);
        terms.push(ctx.neg(dpi));
        terms.push(mechanics.forces[k]);
        rhs.push(ctx.sum(&terms));
    }
    rhs
}
