//! Exact differentiation and substitution.
//!
//! Rules (with `a' = ∂a/∂s`):
//! `(Σ cᵢtᵢ)' = Σ cᵢtᵢ'`; `(c Π bⱼ^eⱼ)' = Σⱼ eⱼ bⱼ' · (c Π bⱼ^eⱼ) / bⱼ` (the division collects
//! into the exponent, so no new singularity appears); `(a^b)' = a^b (b' log a + b a'/a)`;
//! the elementary functions by their textbook derivatives; `atan2(y,x)' = (x y' - y x')/(x² + y²)`.

use super::graph::{Func, Node};
use super::{Context, ExprId, SymbolId};
use std::collections::HashMap;

impl Context {
    /// `∂e/∂s`, exact and simplified; memoised per (node, symbol).
    pub fn derivative(&mut self, e: ExprId, s: SymbolId) -> ExprId {
        if let Some(&d) = self.derivative_memo.get(&(e, s)) {
            return d;
        }
        let d = self.derivative_uncached(e, s);
        if !self.exceeded() {
            self.derivative_memo.insert((e, s), d);
        }
        d
    }

    fn derivative_uncached(&mut self, e: ExprId, s: SymbolId) -> ExprId {
        if !self.depends_on(e, s) {
            return self.zero();
        }
        match self.node(e).clone() {
            Node::Num(_) => self.zero(),
            Node::Sym(t) => {
                if t == s {
                    self.one()
                } else {
                    self.zero()
                }
            }
            Node::Sum { terms, .. } => {
                let mut parts = Vec::with_capacity(terms.len());
                for &(t, c) in terms.iter() {
                    let dt = self.derivative(t, s);
                    parts.push((dt, c.get()));
                }
                self.linear_combination(0.0, &parts)
            }
            Node::Product { factors, .. } => {
                let mut parts = Vec::with_capacity(factors.len());
                for &(b, k) in factors.iter() {
                    let db = self.derivative(b, s);
                    if self.is_zero(db) {
                        continue;
                    }
                    // k · b' · e / b
                    let term = self.power_product(k.get(), &[(db, 1.0), (e, 1.0), (b, -1.0)]);
                    parts.push(term);
                }
                self.sum(&parts)
            }
            Node::Pow(a, b) => {
                let da = self.derivative(a, s);
                let db = self.derivative(b, s);
                let log_a = self.call(Func::Log, a);
                let t1 = self.product(&[db, log_a]);
                let t2 = self.power_product(1.0, &[(b, 1.0), (da, 1.0), (a, -1.0)]);
                let inner = self.add(t1, t2);
                self.mul(e, inner)
            }
            Node::Call(f, a) => {
                let da = self.derivative(a, s);
                let outer = self.function_derivative(f, a);
                self.mul(outer, da)
            }
            Node::Atan2(y, x) => {
                let dy = self.derivative(y, s);
                let dx = self.derivative(x, s);
                let xdy = self.mul(x, dy);
                let ydx = self.mul(y, dx);
                let num = self.sub(xdy, ydx);
                let x2 = self.powf(x, 2.0);
                let y2 = self.powf(y, 2.0);
                let den = self.add(x2, y2);
                self.div(num, den)
            }
        }
    }

    /// `f'(a)` for an elementary function.
    fn function_derivative(&mut self, f: Func, a: ExprId) -> ExprId {
        match f {
            Func::Sin => self.call(Func::Cos, a),
            Func::Cos => {
                let s = self.call(Func::Sin, a);
                self.neg(s)
            }
            Func::Tan => {
                let t = self.call(Func::Tan, a);
                let t2 = self.powf(t, 2.0);
                let one = self.one();
                self.add(one, t2)
            }
            Func::Asin | Func::Acos => {
                let a2 = self.powf(a, 2.0);
                let one_minus = self.linear_combination(1.0, &[(a2, -1.0)]);
                let sign = if f == Func::Asin { 1.0 } else { -1.0 };
                self.power_product(sign, &[(one_minus, -0.5)])
            }
            Func::Atan => {
                let a2 = self.powf(a, 2.0);
                let one_plus = self.linear_combination(1.0, &[(a2, 1.0)]);
                self.powf(one_plus, -1.0)
            }
            Func::Sinh => self.call(Func::Cosh, a),
            Func::Cosh => self.call(Func::Sinh, a),
            Func::Tanh => {
                let t = self.call(Func::Tanh, a);
                let t2 = self.powf(t, 2.0);
                self.linear_combination(1.0, &[(t2, -1.0)])
            }
            Func::Exp => self.call(Func::Exp, a),
            Func::Log => self.powf(a, -1.0),
            Func::Abs => self.call(Func::Sign, a),
            Func::Sign => self.zero(),
        }
    }

    /// `e` with every symbol in `map` replaced by its expression, re-simplified.
    pub fn substitute(&mut self, e: ExprId, map: &HashMap<SymbolId, ExprId>) -> ExprId {
        let mut memo: HashMap<ExprId, ExprId> = HashMap::new();
        self.substitute_memo(e, map, &mut memo)
    }

    fn substitute_memo(
        &mut self,
        e: ExprId,
        map: &HashMap<SymbolId, ExprId>,
        memo: &mut HashMap<ExprId, ExprId>,
    ) -> ExprId {
        if let Some(&r) = memo.get(&e) {
            return r;
        }
        let r = match self.node(e).clone() {
            Node::Num(_) => e,
            Node::Sym(s) => map.get(&s).copied().unwrap_or(e),
            Node::Sum { constant, terms } => {
                let mut parts = Vec::with_capacity(terms.len());
                for &(t, c) in terms.iter() {
                    parts.push((self.substitute_memo(t, map, memo), c.get()));
                }
                self.linear_combination(constant.get(), &parts)
            }
            Node::Product { coef, factors } => {
                let mut parts = Vec::with_capacity(factors.len());
                for &(b, k) in factors.iter() {
                    parts.push((self.substitute_memo(b, map, memo), k.get()));
                }
                self.power_product(coef.get(), &parts)
            }
            Node::Pow(a, b) => {
                let a = self.substitute_memo(a, map, memo);
                let b = self.substitute_memo(b, map, memo);
                self.pow(a, b)
            }
            Node::Call(f, a) => {
                let a = self.substitute_memo(a, map, memo);
                self.call(f, a)
            }
            Node::Atan2(y, x) => {
                let y = self.substitute_memo(y, map, memo);
                let x = self.substitute_memo(x, map, memo);
                self.atan2(y, x)
            }
        };
        memo.insert(e, r);
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivative_of_quotient_collects_powers() {
        let mut c = Context::new();
        let q = c.symbol("q");
        let p = c.symbol("p");
        let sq = c.symbol_id("q").unwrap();
        // f = q p^2 / (1 + q^2)^2 ; ∂f/∂q = p^2 (1 - 3 q^2) / (1 + q^2)^3
        let q2 = c.powf(q, 2.0);
        let den = c.linear_combination(1.0, &[(q2, 1.0)]);
        let f = c.power_product(1.0, &[(q, 1.0), (p, 2.0), (den, -2.0)]);
        let d = c.derivative(f, sq);
        for &(qv, pv) in &[(0.3, 1.7), (-1.2, 0.4), (2.0, -3.0)] {
            let got = c.evaluate(d, &|s| if s == sq { qv } else { pv });
            let want = pv * pv * (1.0 - 3.0 * qv * qv) / (1.0 + qv * qv).powi(3);
            assert!(
                (got - want).abs() < 1e-12 * want.abs().max(1.0),
                "{got} {want}"
            );
        }
    }

    #[test]
    fn substitution_resimplifies() {
        let mut c = Context::new();
        let x = c.symbol("x");
        let u = c.symbol("u");
        let su = c.symbol_id("u").unwrap();
        let xu = c.mul(x, u);
        let e = c.add(xu, x);
        let zero = c.zero();
        let map = HashMap::from([(su, zero)]);
        assert_eq!(c.substitute(e, &map), x);
    }
}
