//! Evaluation with a magnitude: the value of an expression and the size of the terms it was
//! computed from, to tell a value that is zero by cancellation (`sin(w)^2 + cos(w)^2 - 1`,
//! `(x + 1) - x - 1` left unsimplified) from a small one (`1e-10*u`).
//!
//! The magnitude `m(e)` follows the value through the DAG: `|c|` for a number, `|v|` for a
//! symbol, `|c₀| + Σ |cᵢ| m(tᵢ)` for a sum, `|coef| Π m(bᵢ)^kᵢ` over the positive powers of a
//! product (`|bᵢ|^kᵢ` for the negative ones), and the value's own size for a power with a
//! symbolic exponent or a function. A value with `|v| ≤ CANCELLATION · m` is zero up to the
//! rounding of its terms, whatever the units: both scale alike.

use super::graph::{real_pow, Node};
use super::{Context, ExprId, SymbolId};
use std::collections::HashMap;

/// Relative size below which a value is taken as cancelled to zero: far above the rounding of
/// a sum of a few hundred terms (~1e-14), far below any genuine relative size in a problem.
pub const CANCELLATION: f64 = 1e-12;

impl Context {
    /// The value of `e` and its magnitude (the module documentation); `value` gives each
    /// symbol's value. Iterative, so the depth of `e` does not touch the stack.
    pub fn evaluate_with_magnitude(
        &self,
        e: ExprId,
        value: &dyn Fn(SymbolId) -> f64,
    ) -> (f64, f64) {
        let mut order = Vec::new();
        let mut seen: HashMap<ExprId, ()> = HashMap::new();
        let mut stack = vec![e];
        while let Some(n) = stack.pop() {
            if seen.insert(n, ()).is_none() {
                order.push(n);
                stack.extend(self.children(n));
            }
        }
        // Children are created before their parents, so ascending ids evaluate bottom-up.
        order.sort();
        let mut out: HashMap<ExprId, (f64, f64)> = HashMap::with_capacity(order.len());
        for n in order {
            let vm = self.node_with_magnitude(n, value, &out);
            out.insert(n, vm);
        }
        out[&e]
    }

    fn node_with_magnitude(
        &self,
        e: ExprId,
        value: &dyn Fn(SymbolId) -> f64,
        done: &HashMap<ExprId, (f64, f64)>,
    ) -> (f64, f64) {
        let of = |c: &ExprId| done[c];
        match self.node(e) {
            Node::Num(c) => (c.get(), c.get().abs()),
            Node::Sym(s) => {
                let v = value(*s);
                (v, v.abs())
            }
            Node::Sum { constant, terms } => {
                let (mut v, mut m) = (constant.get(), constant.get().abs());
                for (t, c) in terms.iter() {
                    let (tv, tm) = of(t);
                    v += c.get() * tv;
                    m += c.get().abs() * tm;
                }
                (v, m)
            }
            Node::Product { coef, factors } => {
                let (mut v, mut m) = (coef.get(), coef.get().abs());
                for (b, k) in factors.iter() {
                    let (bv, bm) = of(b);
                    let k = k.get();
                    v *= real_pow(bv, k);
                    m *= if k > 0.0 {
                        real_pow(bm, k)
                    } else {
                        real_pow(bv.abs(), k)
                    };
                }
                (v, m)
            }
            Node::Pow(a, b) => {
                let v = of(a).0.powf(of(b).0);
                (v, v.abs())
            }
            Node::Call(f, a) => {
                let v = f.apply(of(a).0);
                (v, v.abs())
            }
            Node::Atan2(y, x) => {
                let v = of(y).0.atan2(of(x).0);
                (v, v.abs())
            }
        }
    }

    /// Whether `e` is zero at the point `value`, exactly or by cancellation of its terms.
    pub fn vanishes_numerically(&self, e: ExprId, value: &dyn Fn(SymbolId) -> f64) -> bool {
        let (v, m) = self.evaluate_with_magnitude(e, value);
        v == 0.0 || v.abs() <= CANCELLATION * m
    }
}

#[cfg(test)]
mod tests {
    use crate::expr::{parse, Context};

    /// `text` in the one symbol `w`.
    fn expr(ctx: &mut Context, text: &str) -> crate::expr::ExprId {
        let ast = parse(text).unwrap();
        let w = ctx.symbol("w");
        ctx.lower(&ast, &mut |_, _| Ok(w)).unwrap()
    }

    #[test]
    fn a_cancellation_vanishes_and_a_small_value_does_not() {
        let mut ctx = Context::default();
        ctx.symbol("w");
        let w = ctx.symbol_id("w").unwrap();
        let at = |s| if s == w { 0.731 } else { 0.0 };
        for (text, zero) in [
            ("sin(w)^2 + cos(w)^2 - 1", true),
            ("1e-10*w", false),
            ("1e10*w", false),
            ("(w + 1)^2 - w^2 - 2*w - 1", true),
            ("w - 0.73", false),
        ] {
            let e = expr(&mut ctx, text);
            assert_eq!(ctx.vanishes_numerically(e, &at), zero, "{text}");
        }
        let e = expr(&mut ctx, "3*w^2 - 2");
        let (v, m) = ctx.evaluate_with_magnitude(e, &at);
        assert!((v - (3.0 * 0.731f64.powi(2) - 2.0)).abs() < 1e-15);
        assert!((m - (3.0 * 0.731f64.powi(2) + 2.0)).abs() < 1e-15);
    }
}
