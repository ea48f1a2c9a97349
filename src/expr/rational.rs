//! Readable forms for printing: sums brought over a common denominator.
//!
//! For a sum `Σ cᵢ Nᵢ/Dᵢ` (with the `Dᵢ` products of powers of opaque bases) the common
//! denominator is `D = Π b^{max eᵢ(b)}`; the numerator `Σ cᵢ Nᵢ D/Dᵢ` is multiplied out (bounded:
//! powers of sums up to 4, at most [`EXPANSION_LIMIT`] terms) so like terms cancel, and its
//! common monomial and integer content is pulled out: `p²/(1+q²)² - 4q²p²/(1+q²)³` becomes
//! `p²(1 - 3q²)/(1+q²)³`. [`Context::readable`] applies this bottom-up and keeps, at every
//! sum and product, whichever form prints shorter; the result is the same function.

use super::graph::Node;
use super::{Context, ExprId};
use std::collections::HashMap;

/// Largest tree size [`Context::readable`] works on.
pub const READABLE_LIMIT: usize = 3000;

/// Largest number of terms a multiplied-out numerator may have.
pub const EXPANSION_LIMIT: usize = 48;

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

impl Context {
    /// An equivalent expression that prints at most as long as `e`; see the module docs.
    /// Expressions larger than `READABLE_LIMIT` tree nodes are returned as they are (the
    /// search compares printed forms, whose cost grows with the printed size).
    pub fn readable(&mut self, e: ExprId) -> ExprId {
        if self.tree_size(e) > READABLE_LIMIT {
            return e;
        }
        let mut memo = HashMap::new();
        let (plain, combined) = self.readable_pair(e, &mut memo);
        self.shorter(plain, combined)
    }

    fn shorter(&self, a: ExprId, b: ExprId) -> ExprId {
        if self.display(b).len() < self.display(a).len() {
            b
        } else {
            a
        }
    }

    /// (children made readable, that plus a common denominator at this node).
    fn readable_pair(
        &mut self,
        e: ExprId,
        memo: &mut HashMap<ExprId, (ExprId, ExprId)>,
    ) -> (ExprId, ExprId) {
        if let Some(&r) = memo.get(&e) {
            return r;
        }
        let r = match self.node(e).clone() {
            Node::Num(_) | Node::Sym(_) => (e, e),
            Node::Sum { constant, terms } => {
                let mut parts = Vec::with_capacity(terms.len());
                for &(t, c) in terms.iter() {
                    let (p, q) = self.readable_pair(t, memo);
                    parts.push((self.shorter(p, q), c.get()));
                }
                let plain = self.linear_combination(constant.get(), &parts);
                let combined = self.common_denominator(plain).unwrap_or(plain);
                (plain, combined)
            }
            Node::Product { coef, factors } => {
                let mut plain_parts = Vec::with_capacity(factors.len());
                let mut combined_parts = Vec::with_capacity(factors.len());
                for &(b, k) in factors.iter() {
                    let (p, q) = self.readable_pair(b, memo);
                    plain_parts.push((self.shorter(p, q), k.get()));
                    combined_parts.push((q, k.get()));
                }
                let plain = self.power_product(coef.get(), &plain_parts);
                let combined = self.power_product(coef.get(), &combined_parts);
                (plain, self.shorter(plain, combined))
            }
            Node::Pow(a, b) => {
                let a = self.readable(a);
                let b = self.readable(b);
                let p = self.pow(a, b);
                (p, p)
            }
            Node::Call(f, a) => {
                let a = self.readable(a);
                let c = self.call(f, a);
                (c, c)
            }
            Node::Atan2(y, x) => {
                let y = self.readable(y);
                let x = self.readable(x);
                let a = self.atan2(y, x);
                (a, a)
            }
        };
        memo.insert(e, r);
        r
    }

    /// `Σ cᵢ Nᵢ/Dᵢ` as `content · numerator / D`, or `None` when no term has a denominator.
    fn common_denominator(&mut self, sum: ExprId) -> Option<ExprId> {
        let Node::Sum { constant, terms } = self.node(sum).clone() else {
            return None;
        };
        let mut denominator: Vec<(ExprId, f64)> = Vec::new();
        for &(t, _) in terms.iter() {
            if let Node::Product { factors, .. } = self.node(t) {
                for &(b, k) in factors.iter() {
                    let k = -k.get();
                    if k <= 0.0 || self.as_number(b).is_some() {
                        continue;
                    }
                    match denominator.iter_mut().find(|(db, _)| *db == b) {
                        Some((_, dk)) => *dk = dk.max(k),
                        None => denominator.push((b, k)),
                    }
                }
            }
        }
        if denominator.is_empty() {
            return None;
        }
        let d = self.power_product(1.0, &denominator);
        let mut scaled = Vec::with_capacity(terms.len() + 1);
        let constant_term = self.number(constant.get());
        scaled.push((self.mul(constant_term, d), 1.0));
        for &(t, c) in terms.iter() {
            scaled.push((self.mul(t, d), c.get()));
        }
        let numerator = self.linear_combination(0.0, &scaled);
        let numerator = self.expand(numerator).unwrap_or(numerator);
        let (content, reduced) = self.content(numerator);
        Some(self.power_product(1.0, &[(content, 1.0), (reduced, 1.0), (d, -1.0)]))
    }

    /// The terms `(coefficient, monomial)` of `e` multiplied out, or `None` past the limit.
    fn expanded_terms(&mut self, e: ExprId) -> Option<Vec<(f64, ExprId)>> {
        match self.node(e).clone() {
            Node::Sum { constant, terms } => {
                let mut out = Vec::new();
                if constant.get() != 0.0 {
                    out.push((constant.get(), self.one()));
                }
                for &(t, c) in terms.iter() {
                    for (k, m) in self.expanded_terms(t)? {
                        out.push((k * c.get(), m));
                    }
                }
                (out.len() <= EXPANSION_LIMIT).then_some(out)
            }
            Node::Product { coef, factors } => {
                let one = self.one();
                let mut acc: Vec<(f64, ExprId)> = vec![(coef.get(), one)];
                for &(b, k) in factors.iter() {
                    let k = k.get();
                    let is_sum = matches!(self.node(b), Node::Sum { .. });
                    let times = if is_sum && k.fract() == 0.0 && (1.0..=4.0).contains(&k) {
                        k as usize
                    } else {
                        let f = self.powf(b, k);
                        acc = acc.into_iter().map(|(c, m)| (c, self.mul(m, f))).collect();
                        continue;
                    };
                    let inner = self.expanded_terms(b)?;
                    for _ in 0..times {
                        if acc.len() * inner.len() > EXPANSION_LIMIT {
                            return None;
                        }
                        let mut next = Vec::with_capacity(acc.len() * inner.len());
                        for &(c1, m1) in &acc {
                            for &(c2, m2) in &inner {
                                next.push((c1 * c2, self.mul(m1, m2)));
                            }
                        }
                        acc = next;
                    }
                }
                Some(acc)
            }
            Node::Num(v) => Some(vec![(v.get(), self.one())]),
            _ => Some(vec![(1.0, e)]),
        }
    }

    /// `e` with products of sums multiplied out, or `None` past the expansion limit.
    pub fn expand(&mut self, e: ExprId) -> Option<ExprId> {
        let terms = self.expanded_terms(e)?;
        let weighted: Vec<(ExprId, f64)> = terms.into_iter().map(|(c, m)| (m, c)).collect();
        Some(self.linear_combination(0.0, &weighted))
    }

    /// `(content, rest)` with `e = content · rest`: the common monomial factor and integer
    /// gcd of a sum's terms, with the sign of the first term made positive.
    fn content(&mut self, e: ExprId) -> (ExprId, ExprId) {
        let Node::Sum { constant, terms } = self.node(e).clone() else {
            return (self.one(), e);
        };
        let mut coefs: Vec<f64> = terms.iter().map(|&(_, c)| c.get()).collect();
        if constant.get() != 0.0 {
            coefs.push(constant.get());
        }
        let mut factor = 1.0;
        if coefs.iter().all(|c| c.fract() == 0.0 && c.abs() < 1e12) {
            let g = coefs
                .iter()
                .fold(0u64, |g, &c| gcd(g, c.abs() as u64))
                .max(1);
            factor = g as f64;
        }
        if coefs.iter().all(|&c| c < 0.0) {
            factor = -factor;
        }
        let mut common: Vec<(ExprId, f64)> = Vec::new();
        if constant.get() == 0.0 {
            let powers = |ctx: &Context, t: ExprId| -> Vec<(ExprId, f64)> {
                match ctx.node(t) {
                    Node::Product { factors, .. } => {
                        factors.iter().map(|&(b, k)| (b, k.get())).collect()
                    }
                    _ => vec![(t, 1.0)],
                }
            };
            let first = powers(self, terms[0].0);
            for (b, k) in first {
                if k <= 0.0 {
                    continue;
                }
                let mut min = k;
                for &(t, _) in terms.iter().skip(1) {
                    let here = powers(self, t)
                        .iter()
                        .find(|(tb, _)| *tb == b)
                        .map_or(0.0, |&(_, tk)| tk);
                    min = min.min(here);
                }
                if min > 0.0 {
                    common.push((b, min));
                }
            }
        }
        let content = self.power_product(factor, &common);
        // Divide term by term so the quotient stays a sum of monomials.
        let inverse: Vec<(ExprId, f64)> = common.iter().map(|&(b, k)| (b, -k)).collect();
        let mut parts = Vec::with_capacity(terms.len());
        for &(t, c) in terms.iter() {
            let mut factors = inverse.clone();
            factors.push((t, 1.0));
            parts.push((self.power_product(1.0 / factor, &factors), c.get()));
        }
        let rest = self.linear_combination(constant.get() / factor, &parts);
        (content, rest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn common_denominator_matches_the_paper_form() {
        let mut c = Context::new();
        let e = c
            .parse_expression("p2^2/(1 + q1^2)^2 - 4*q1^2*p2^2/(1 + q1^2)^3")
            .unwrap();
        let r = c.readable(e);
        assert_eq!(c.display(r), "p2^2*(1 - 3*q1^2)/(1 + q1^2)^3");
        for &(q, p) in &[(0.3, 1.1), (-2.0, 0.7)] {
            let at = |s: crate::expr::SymbolId| if c.symbol_name(s) == "q1" { q } else { p };
            let (a, b) = (c.evaluate(e, &at), c.evaluate(r, &at));
            assert!((a - b).abs() < 1e-13 * (1.0 + a.abs()));
        }
    }

    #[test]
    fn readable_never_prints_longer() {
        let mut c = Context::new();
        for src in ["x + y", "x/y + z/y", "(x + 1)^2*y - x", "sin(1/x + 1/y)"] {
            let e = c.parse_expression(src).unwrap();
            let r = c.readable(e);
            assert!(c.display(r).len() <= c.display(e).len(), "{src}");
        }
    }
}
