//! Queries on expressions: children, free symbols, and evaluation by walking the DAG.

use super::graph::{real_pow, Node};
use super::{Context, ExprId, SymbolId};
use std::collections::HashMap;

impl Context {
    /// The children of a node, in a fixed order.
    pub fn children(&self, e: ExprId) -> Vec<ExprId> {
        match self.node(e) {
            Node::Num(_) | Node::Sym(_) => Vec::new(),
            Node::Sum { terms, .. } => terms.iter().map(|&(t, _)| t).collect(),
            Node::Product { factors, .. } => factors.iter().map(|&(b, _)| b).collect(),
            Node::Pow(a, b) | Node::Atan2(a, b) => vec![*a, *b],
            Node::Call(_, a) => vec![*a],
        }
    }

    /// Every symbol `e` depends on, sorted.
    pub fn free_symbols(&self, e: ExprId) -> Vec<SymbolId> {
        let mut seen = vec![false; e.index() + 1];
        let mut stack = vec![e];
        let mut out = Vec::new();
        while let Some(n) = stack.pop() {
            if seen[n.index()] {
                continue;
            }
            seen[n.index()] = true;
            if let Node::Sym(s) = self.node(n) {
                out.push(*s);
            }
            stack.extend(self.children(n));
        }
        out.sort();
        out
    }

    /// True when `e` depends on the symbol `s`.
    pub fn depends_on(&self, e: ExprId, s: SymbolId) -> bool {
        self.free_symbols(e).contains(&s)
    }

    /// Evaluates `e` by walking the DAG (memoised per node); `value` gives each symbol's value.
    /// This is the reference the compiled [`super::Tape`] is tested against.
    pub fn evaluate(&self, e: ExprId, value: &dyn Fn(SymbolId) -> f64) -> f64 {
        let mut memo: HashMap<ExprId, f64> = HashMap::new();
        self.evaluate_memo(e, value, &mut memo)
    }

    fn evaluate_memo(
        &self,
        e: ExprId,
        value: &dyn Fn(SymbolId) -> f64,
        memo: &mut HashMap<ExprId, f64>,
    ) -> f64 {
        if let Some(&v) = memo.get(&e) {
            return v;
        }
        let v = match self.node(e) {
            Node::Num(v) => v.get(),
            Node::Sym(s) => value(*s),
            Node::Sum { constant, terms } => {
                let mut acc = constant.get();
                for &(t, c) in terms.iter() {
                    acc += c.get() * self.evaluate_memo(t, value, memo);
                }
                acc
            }
            Node::Product { coef, factors } => {
                let mut acc = coef.get();
                for &(b, k) in factors.iter() {
                    acc *= real_pow(self.evaluate_memo(b, value, memo), k.get());
                }
                acc
            }
            Node::Pow(a, b) => {
                let x = self.evaluate_memo(*a, value, memo);
                let y = self.evaluate_memo(*b, value, memo);
                x.powf(y)
            }
            Node::Call(f, a) => f.apply(self.evaluate_memo(*a, value, memo)),
            Node::Atan2(y, x) => {
                let yv = self.evaluate_memo(*y, value, memo);
                yv.atan2(self.evaluate_memo(*x, value, memo))
            }
        };
        memo.insert(e, v);
        v
    }

    /// Number of nodes of `e` as a tree (shared sub-expressions counted at every use), a
    /// measure of the printed size; saturates at `usize::MAX`. Linear in the DAG.
    pub fn tree_size(&self, e: ExprId) -> usize {
        let mut memo: HashMap<ExprId, usize> = HashMap::new();
        let mut order = Vec::new();
        let mut stack = vec![e];
        while let Some(n) = stack.pop() {
            if memo.contains_key(&n) {
                continue;
            }
            memo.insert(n, 0);
            order.push(n);
            stack.extend(self.children(n));
        }
        order.sort();
        for n in order {
            let size = self
                .children(n)
                .iter()
                .fold(1usize, |acc, c| acc.saturating_add(memo[c]));
            memo.insert(n, size);
        }
        memo[&e]
    }
}
