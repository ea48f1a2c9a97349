//! The hash-consed expression arena and its simplifying constructors.

pub use super::func::Func;
use super::limit::Ceiling;
use super::{ExprId, SymbolId};
use std::collections::HashMap;

/// A real number hashed by its bits (with `-0` folded into `+0`).
#[derive(Clone, Copy, Debug)]
pub struct Real(f64);

impl Real {
    pub(crate) fn new(v: f64) -> Real {
        Real(if v == 0.0 { 0.0 } else { v })
    }
    /// The value.
    pub fn get(self) -> f64 {
        self.0
    }
}

impl PartialEq for Real {
    fn eq(&self, other: &Real) -> bool {
        self.0.to_bits() == other.0.to_bits()
    }
}
impl Eq for Real {}
impl std::hash::Hash for Real {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.0.to_bits().hash(state)
    }
}

/// One node of the DAG, in canonical form (see the module documentation).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A numeric constant.
    Num(Real),
    /// A named symbol.
    Sym(SymbolId),
    /// `constant + Σ coef·term`; terms sorted by id, never numbers, sums or scaled products.
    Sum {
        constant: Real,
        terms: Box<[(ExprId, Real)]>,
    },
    /// `coef · Π base^exponent`; bases sorted by id, exponents non-zero.
    Product {
        coef: Real,
        factors: Box<[(ExprId, Real)]>,
    },
    /// `base ^ exponent` with a non-numeric exponent.
    Pow(ExprId, ExprId),
    /// An elementary function applied to an argument.
    Call(Func, ExprId),
    /// The two-argument arctangent `atan2(y, x)`.
    Atan2(ExprId, ExprId),
}

/// The arena that owns every expression and symbol; see the module documentation.
#[derive(Clone, Debug, Default)]
pub struct Context {
    nodes: Vec<Node>,
    index: HashMap<Node, ExprId>,
    symbols: Vec<String>,
    symbol_nodes: Vec<ExprId>,
    symbol_index: HashMap<String, SymbolId>,
    pub(super) derivative_memo: HashMap<(ExprId, SymbolId), ExprId>,
    /// The size bound of the innermost [`Context::within_limit`] scope, if any.
    pub(super) ceiling: Option<Ceiling>,
}

/// The size of one node: itself and one per operand (a sum of k terms costs k + 1), the
/// measure of [`Context::within_limit`] and [`Context::dag_size`].
pub(super) fn node_size(node: &Node) -> usize {
    1 + match node {
        Node::Num(_) | Node::Sym(_) => 0,
        Node::Sum { terms, .. } => terms.len(),
        Node::Product { factors, .. } => factors.len(),
        Node::Pow(..) | Node::Atan2(..) => 2,
        Node::Call(..) => 1,
    }
}

fn is_integer(v: f64) -> bool {
    v.fract() == 0.0 && v.abs() < 1e15
}

/// `v^k` as both the tree evaluator and the tape compute it: fast paths for the common
/// exponents, repeated multiplication for small integers, `powf` otherwise.
#[inline]
pub(crate) fn real_pow(v: f64, k: f64) -> f64 {
    if k == 1.0 {
        v
    } else if k == 2.0 {
        v * v
    } else if k == -1.0 {
        1.0 / v
    } else if k == 0.5 {
        v.sqrt()
    } else if is_integer(k) && k.abs() <= 64.0 {
        v.powi(k as i32)
    } else {
        v.powf(k)
    }
}

impl Context {
    /// An empty context.
    pub fn new() -> Context {
        Context::default()
    }

    /// Number of nodes in the arena.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when no node has been created yet.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The nodes from `len` on, removed again (the rollback of [`Context::within_limit`]).
    pub(super) fn truncate(&mut self, len: usize) {
        for node in self.nodes.drain(len..) {
            self.index.remove(&node);
        }
        while self.symbol_nodes.last().is_some_and(|e| e.index() >= len) {
            self.symbol_nodes.pop();
            if let Some(name) = self.symbols.pop() {
                self.symbol_index.remove(&name);
            }
        }
        self.derivative_memo
            .retain(|&(e, _), d| e.index() < len && d.index() < len);
    }

    /// The node behind an id.
    pub fn node(&self, e: ExprId) -> &Node {
        &self.nodes[e.index()]
    }

    fn intern(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        if let Some(sentinel) = self.grow(node_size(&node)) {
            return sentinel;
        }
        self.intern_new(node)
    }

    /// Appends a node known not to be in the arena yet (symbols bypass the size bound).
    fn intern_new(&mut self, node: Node) -> ExprId {
        let id = ExprId(self.nodes.len() as u32);
        self.nodes.push(node.clone());
        self.index.insert(node, id);
        id
    }

    // ----- symbols -------------------------------------------------------------------------

    /// The expression of the symbol `name`, creating the symbol when it is new.
    pub fn symbol(&mut self, name: &str) -> ExprId {
        if let Some(&s) = self.symbol_index.get(name) {
            return self.symbol_nodes[s.index()];
        }
        let s = SymbolId(self.symbols.len() as u32);
        self.symbols.push(name.to_string());
        self.symbol_index.insert(name.to_string(), s);
        let e = self.intern_new(Node::Sym(s));
        self.symbol_nodes.push(e);
        e
    }

    /// The symbol called `name`, if it exists.
    pub fn symbol_id(&self, name: &str) -> Option<SymbolId> {
        self.symbol_index.get(name).copied()
    }

    /// The name of a symbol.
    pub fn symbol_name(&self, s: SymbolId) -> &str {
        &self.symbols[s.index()]
    }

    /// The expression node of a symbol.
    pub fn symbol_expr(&self, s: SymbolId) -> ExprId {
        self.symbol_nodes[s.index()]
    }

    /// The symbol an expression is, if it is a bare symbol.
    pub fn as_symbol(&self, e: ExprId) -> Option<SymbolId> {
        match self.node(e) {
            Node::Sym(s) => Some(*s),
            _ => None,
        }
    }

    /// The value of an expression that is a numeric constant.
    pub fn as_number(&self, e: ExprId) -> Option<f64> {
        match self.node(e) {
            Node::Num(v) => Some(v.get()),
            _ => None,
        }
    }

    /// True when `e` is the constant zero.
    pub fn is_zero(&self, e: ExprId) -> bool {
        self.as_number(e) == Some(0.0)
    }

    // ----- constructors --------------------------------------------------------------------

    /// A numeric constant.
    pub fn number(&mut self, v: f64) -> ExprId {
        self.intern(Node::Num(Real::new(v)))
    }

    /// The constant 0.
    pub fn zero(&mut self) -> ExprId {
        self.number(0.0)
    }

    /// The constant 1.
    pub fn one(&mut self) -> ExprId {
        self.number(1.0)
    }

    /// `a + b`.
    pub fn add(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.linear_combination(0.0, &[(a, 1.0), (b, 1.0)])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.linear_combination(0.0, &[(a, 1.0), (b, -1.0)])
    }

    /// `-a`.
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        self.linear_combination(0.0, &[(a, -1.0)])
    }

    /// `c · a`.
    pub fn scale(&mut self, a: ExprId, c: f64) -> ExprId {
        self.linear_combination(0.0, &[(a, c)])
    }

    /// `Σ terms`.
    pub fn sum(&mut self, terms: &[ExprId]) -> ExprId {
        let weighted: Vec<(ExprId, f64)> = terms.iter().map(|&t| (t, 1.0)).collect();
        self.linear_combination(0.0, &weighted)
    }

    /// `constant + Σ coef·term`, flattened, with like terms collected.
    pub fn linear_combination(&mut self, constant: f64, terms: &[(ExprId, f64)]) -> ExprId {
        let mut acc_constant = constant;
        let mut acc: Vec<(ExprId, f64)> = Vec::with_capacity(terms.len());
        for &(t, c) in terms {
            self.push_term(&mut acc_constant, &mut acc, t, c);
        }
        acc.sort_by_key(|&(t, _)| t);
        let mut merged: Vec<(ExprId, Real)> = Vec::with_capacity(acc.len());
        for (t, c) in acc {
            match merged.last_mut() {
                Some((last, lc)) if *last == t => *lc = Real::new(lc.get() + c),
                _ => merged.push((t, Real::new(c))),
            }
        }
        merged.retain(|&(t, c)| c.get() != 0.0 || self.holds_kept_number(t));
        match merged.len() {
            0 => self.number(acc_constant),
            1 if acc_constant == 0.0 => {
                let (t, c) = merged[0];
                self.scaled_term(t, c.get())
            }
            _ => self.intern(Node::Sum {
                constant: Real::new(acc_constant),
                terms: merged.into_boxed_slice(),
            }),
        }
    }

    fn push_term(&mut self, constant: &mut f64, acc: &mut Vec<(ExprId, f64)>, e: ExprId, c: f64) {
        if c == 0.0 {
            return;
        }
        match self.node(e).clone() {
            Node::Num(v) => *constant += c * v.get(),
            Node::Sum { constant: k, terms } => {
                *constant += c * k.get();
                for &(t, tc) in terms.iter() {
                    acc.push((t, c * tc.get()));
                }
            }
            Node::Product { coef, factors } if coef.get() != 1.0 => {
                // The coefficient moves into the sum; the bare product stays as the term.
                let bare = if factors.len() == 1 && factors[0].1.get() == 1.0 {
                    factors[0].0
                } else {
                    self.intern(Node::Product {
                        coef: Real::new(1.0),
                        factors,
                    })
                };
                acc.push((bare, c * coef.get()));
            }
            _ => acc.push((e, c)),
        }
    }

    /// True when `t` is a constant that could not be folded (`1/0`, `log(0)`, a root of a
    /// negative number): a zero multiple of it is NaN, not zero, and must stay visible. (A
    /// symbolic term like `x·log(0)` cancels against itself as in any CAS.)
    fn holds_kept_number(&self, t: ExprId) -> bool {
        self.free_symbols(t).is_empty() && !self.evaluate(t, &|_| f64::NAN).is_finite()
    }

    /// `c · t` for a term `t` that is not a number, a sum or a scaled product.
    fn scaled_term(&mut self, t: ExprId, c: f64) -> ExprId {
        if c == 1.0 {
            return t;
        }
        let factors: Box<[(ExprId, Real)]> = match self.node(t) {
            Node::Product { factors, .. } => factors.clone(),
            _ => Box::new([(t, Real::new(1.0))]),
        };
        self.intern(Node::Product {
            coef: Real::new(c),
            factors,
        })
    }

    /// `a · b`.
    pub fn mul(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.power_product(1.0, &[(a, 1.0), (b, 1.0)])
    }

    /// `Π factors`.
    pub fn product(&mut self, factors: &[ExprId]) -> ExprId {
        let weighted: Vec<(ExprId, f64)> = factors.iter().map(|&f| (f, 1.0)).collect();
        self.power_product(1.0, &weighted)
    }

    /// `a / b`.
    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.power_product(1.0, &[(a, 1.0), (b, -1.0)])
    }

    /// `a ^ k` for a numeric exponent.
    pub fn powf(&mut self, a: ExprId, k: f64) -> ExprId {
        self.power_product(1.0, &[(a, k)])
    }

    /// `a ^ b`.
    pub fn pow(&mut self, a: ExprId, b: ExprId) -> ExprId {
        if let Some(k) = self.as_number(b) {
            return self.powf(a, k);
        }
        if self.as_number(a) == Some(1.0) {
            return self.one();
        }
        self.intern(Node::Pow(a, b))
    }

    /// `coef · Π base^exponent`, flattened, with like bases collected.
    pub fn power_product(&mut self, coef: f64, factors: &[(ExprId, f64)]) -> ExprId {
        let mut acc_coef = coef;
        let mut acc: Vec<(ExprId, f64)> = Vec::with_capacity(factors.len());
        for &(b, k) in factors {
            self.push_factor(&mut acc_coef, &mut acc, b, k);
        }
        // 0·x = 0, except where a kept constant (1/0, log(0)) makes the product 0·∞ = NaN.
        let kept = |ctx: &Context, b: ExprId, k: f64| {
            ctx.as_number(b)
                .is_some_and(|v| !real_pow(v, k).is_finite())
                || ctx.holds_kept_number(b)
        };
        if acc_coef == 0.0 && !acc.iter().any(|&(b, k)| kept(self, b, k)) {
            return self.zero();
        }
        acc.sort_by_key(|&(b, _)| b);
        let mut merged: Vec<(ExprId, Real)> = Vec::with_capacity(acc.len());
        for (b, k) in acc {
            match merged.last_mut() {
                Some((last, lk)) if *last == b => *lk = Real::new(lk.get() + k),
                _ => merged.push((b, Real::new(k))),
            }
        }
        merged.retain(|&(_, k)| k.get() != 0.0);
        if merged.is_empty() {
            return self.number(acc_coef);
        }
        if merged.len() == 1 && merged[0].1.get() == 1.0 {
            let base = merged[0].0;
            if acc_coef == 1.0 {
                return base;
            }
            if matches!(self.node(base), Node::Sum { .. }) {
                // A number times a sum is distributed: 2·(x + y) = 2·x + 2·y.
                return self.linear_combination(0.0, &[(base, acc_coef)]);
            }
        }
        self.intern(Node::Product {
            coef: Real::new(acc_coef),
            factors: merged.into_boxed_slice(),
        })
    }

    fn push_factor(&mut self, coef: &mut f64, acc: &mut Vec<(ExprId, f64)>, b: ExprId, k: f64) {
        if k == 0.0 {
            return;
        }
        match self.node(b).clone() {
            Node::Num(v) => {
                let p = real_pow(v.get(), k);
                if p.is_finite() && (*coef * p).is_finite() {
                    *coef *= p;
                } else {
                    // Keep 1/0 and friends visible instead of folding them into ±inf, and a
                    // number whose product with the coefficient overflows (1e300·1e300).
                    acc.push((b, k));
                }
            }
            Node::Product { coef: c, factors }
                if k == 1.0
                    || (is_integer(k)
                        && !factors.iter().any(|&(fb, _)| self.as_number(fb).is_some())) =>
            {
                let p = real_pow(c.get(), k);
                if p.is_finite() && (*coef * p).is_finite() {
                    *coef *= p;
                } else {
                    let cnode = self.number(c.get());
                    acc.push((cnode, k));
                }
                for &(fb, fk) in factors.iter() {
                    // Re-simplify: the inner factor may merge or flatten further.
                    self.push_factor(coef, acc, fb, fk.get() * k);
                }
            }
            // A product holding a kept number (1/0, sqrt(-5)) is not flattened either, so
            // that IEEE semantics survive: ((-5)^0.5)^4 is NaN, not 25.
            // A non-integer power of a product is kept whole: (x^2)^(1/2) is |x|, not x.
            _ => acc.push((b, k)),
        }
    }

    /// `f(a)`, folded when `a` is a number and the value is finite.
    pub fn call(&mut self, f: Func, a: ExprId) -> ExprId {
        if let Some(v) = self.as_number(a) {
            let r = f.apply(v);
            if r.is_finite() {
                return self.number(r);
            }
        }
        match (f, self.node(a).clone()) {
            // Identities that hold on the whole real line.
            (Func::Abs, Node::Call(Func::Abs, _)) => return a,
            (Func::Sign, Node::Call(Func::Sign, _)) => return a,
            (Func::Log, Node::Call(Func::Exp, x)) => return x,
            _ => {}
        }
        self.intern(Node::Call(f, a))
    }

    /// `atan2(y, x)`.
    pub fn atan2(&mut self, y: ExprId, x: ExprId) -> ExprId {
        if let (Some(a), Some(b)) = (self.as_number(y), self.as_number(x)) {
            return self.number(a.atan2(b));
        }
        self.intern(Node::Atan2(y, x))
    }

    /// `sqrt(a)`, stored as the power `1/2`.
    pub fn sqrt(&mut self, a: ExprId) -> ExprId {
        self.powf(a, 0.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn like_terms_and_powers_collect() {
        let mut c = Context::new();
        let x = c.symbol("x");
        let y = c.symbol("y");
        let two_x = c.scale(x, 2.0);
        let s = c.add(two_x, x);
        assert_eq!(s, c.scale(x, 3.0));
        let d = c.sub(s, s);
        assert!(c.is_zero(d));
        let xx = c.mul(x, x);
        assert_eq!(xx, c.powf(x, 2.0));
        let q = c.div(xx, x);
        assert_eq!(q, x);
        let xy = c.mul(x, y);
        let yx = c.mul(y, x);
        assert_eq!(xy, yx);
    }

    #[test]
    fn identities_vanish() {
        let mut c = Context::new();
        let x = c.symbol("x");
        let zero = c.zero();
        let one = c.one();
        assert_eq!(c.add(x, zero), x);
        assert_eq!(c.mul(x, one), x);
        assert!(c.is_zero(c.clone().mul(x, zero)));
        assert_eq!(c.powf(x, 1.0), x);
        let p0 = c.powf(x, 0.0);
        assert_eq!(c.as_number(p0), Some(1.0));
    }

    #[test]
    fn numbers_fold_and_coefficients_distribute() {
        let mut c = Context::new();
        let x = c.symbol("x");
        let y = c.symbol("y");
        let two = c.number(2.0);
        let three = c.number(3.0);
        let six = c.mul(two, three);
        assert_eq!(c.as_number(six), Some(6.0));
        let s = c.add(x, y);
        let ds = c.mul(two, s);
        let expected = c.linear_combination(0.0, &[(x, 2.0), (y, 2.0)]);
        assert_eq!(ds, expected);
    }

    #[test]
    fn square_root_of_square_is_not_simplified() {
        let mut c = Context::new();
        let x = c.symbol("x");
        let x2 = c.powf(x, 2.0);
        let r = c.sqrt(x2);
        assert_ne!(r, x);
        let v = c.evaluate(r, &|_| -3.0);
        assert_eq!(v, 3.0);
    }

    #[test]
    fn zero_times_infinity_is_not_zero() {
        let mut c = Context::new();
        for src in ["0/0", "0*(1/0)", "log(0)*0", "x + 0/0"] {
            let e = c.parse_expression(src).unwrap();
            assert!(
                c.evaluate(e, &|_| 1.0).is_nan(),
                "{src} printed {}",
                c.display(e)
            );
        }
    }

    #[test]
    fn division_by_zero_stays_visible() {
        let mut c = Context::new();
        let one = c.one();
        let zero = c.zero();
        let q = c.div(one, zero);
        assert!(c.as_number(q).is_none());
        assert!(c.evaluate(q, &|_| 0.0).is_infinite());
    }
}
