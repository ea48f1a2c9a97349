//! A bound on how much a derivation may add to a context.
//!
//! Differentiation keeps products flat (`c·Π bⱼ^eⱼ`), so the derivative of a product of n
//! factors is a sum of n products of n factors, and each further derivative multiplies the size
//! by about n again: a 4 KB file (a product of 300 linear factors, or 200 nested `sin`) asks for
//! gigabytes several derivatives later. [`Context::within_limit`] runs a derivation with a
//! bound on the size it adds to the arena, checked at every new node: past the bound, new
//! nodes are no longer stored (constructors return a placeholder, so the rest of the
//! derivation runs in time linear in what it visits), and the scope ends in
//! [`SizeExceeded`] with the context rolled back to where it started.

use super::graph::node_size;
use super::{Context, ExprId};

/// The bound of [`Context::within_limit`] that every stage applies to each derived expression:
/// 2,000,000 nodes and operands (about 100 MB of arena). The catalogue's largest derivation
/// (the 6th time derivative of a switching function of `manipulator3`) adds far less; what
/// exceeds it would take minutes and gigabytes to differentiate, compile and evaluate.
pub const DERIVED_SIZE_LIMIT: usize = 2_000_000;

/// A derivation that grew past its bound: it added more than `limit` nodes and operands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("it grows past {limit} nodes")]
pub struct SizeExceeded {
    /// The bound that was exceeded.
    pub limit: usize,
}

/// The open bound of a [`Context::within_limit`] scope.
#[derive(Clone, Copy, Debug)]
pub(super) struct Ceiling {
    /// Size the scope may still add.
    remaining: usize,
    /// What new nodes become once the bound is passed: the constant 0, interned before the
    /// scope opened (ids must stay below their parents', and the rollback keeps it).
    placeholder: ExprId,
    /// Whether the bound has been passed.
    passed: bool,
}

impl Context {
    /// Runs `derive` on this context, allowing it to add at most `limit` nodes and operands
    /// (each new node counts itself and its operands). When it adds more, the context is
    /// restored to its state before the call (nodes, symbols, memoised derivatives), the
    /// result is discarded and the error carries the bound that was passed. Scopes nest: an
    /// inner scope is bounded by what the outer one has left, too.
    pub fn within_limit<T>(
        &mut self,
        limit: usize,
        derive: impl FnOnce(&mut Context) -> T,
    ) -> Result<T, SizeExceeded> {
        let outer = self.ceiling.take();
        if outer.is_some_and(|c| c.passed) {
            self.ceiling = outer;
            return Err(SizeExceeded { limit });
        }
        let placeholder = self.zero();
        let checkpoint = self.len();
        let bound = outer.map_or(limit, |c| c.remaining.min(limit));
        self.ceiling = Some(Ceiling {
            remaining: bound,
            placeholder,
            passed: false,
        });
        let value = derive(self);
        let inner = self.ceiling.take();
        let passed = inner.is_some_and(|c| c.passed);
        let used = if passed {
            self.truncate(checkpoint);
            0
        } else {
            bound - inner.map_or(0, |c| c.remaining)
        };
        self.ceiling = outer.map(|c| Ceiling {
            remaining: c.remaining - used,
            ..c
        });
        if passed {
            return Err(SizeExceeded { limit: bound });
        }
        Ok(value)
    }

    /// True inside a [`Context::within_limit`] scope whose bound has been passed: results built
    /// now are placeholders and must not be memoised.
    pub(super) fn exceeded(&self) -> bool {
        self.ceiling.is_some_and(|c| c.passed)
    }

    /// Accounts for a new node of `size`; returns the placeholder to use instead when the
    /// scope's bound is passed.
    pub(super) fn grow(&mut self, size: usize) -> Option<ExprId> {
        let c = self.ceiling.as_mut()?;
        if c.passed || size > c.remaining {
            c.passed = true;
            return Some(c.placeholder);
        }
        c.remaining -= size;
        None
    }

    /// Size of the DAG of `e`: each distinct node reached counts itself and its operands (a
    /// tape of `e` has about this many operations and operands). Linear in the DAG.
    pub fn dag_size(&self, e: ExprId) -> usize {
        self.dag_size_of(&[e])
    }

    /// Size of the DAG reached from all of `roots` together (shared nodes counted once).
    pub fn dag_size_of(&self, roots: &[ExprId]) -> usize {
        let mut seen = std::collections::HashSet::new();
        let mut stack = roots.to_vec();
        let mut size = 0usize;
        while let Some(n) = stack.pop() {
            if !seen.insert(n) {
                continue;
            }
            size += node_size(self.node(n));
            stack.extend(self.children(n));
        }
        size
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::SymbolId;

    fn long_product(c: &mut Context, n: usize) -> (ExprId, SymbolId) {
        let src: Vec<String> = (1..=n).map(|k| format!("(1 + {k}*x)")).collect();
        let e = c.parse_expression(&src.join("*")).unwrap();
        (e, c.symbol_id("x").unwrap())
    }

    #[test]
    fn a_derivation_past_the_bound_is_refused_and_rolled_back() {
        let mut c = Context::new();
        let (e, x) = long_product(&mut c, 60);
        c.zero();
        let before = c.len();
        let err = c
            .within_limit(10_000, |c| {
                let d = c.derivative(e, x);
                c.derivative(d, x)
            })
            .unwrap_err();
        assert_eq!(err, SizeExceeded { limit: 10_000 });
        assert_eq!(c.len(), before, "the arena is rolled back");
        // Nothing wrong was memoised: the same derivative without a bound is exact.
        let d = c.derivative(e, x);
        let got = c.evaluate(d, &|_| 0.0);
        assert_eq!(got, (1..=60).sum::<usize>() as f64);
    }

    #[test]
    fn a_derivation_within_the_bound_is_unchanged() {
        let mut c = Context::new();
        let (e, x) = long_product(&mut c, 20);
        let bounded = c.within_limit(1_000_000, |c| c.derivative(e, x)).unwrap();
        let mut free = Context::new();
        let (e2, x2) = long_product(&mut free, 20);
        let unbounded = free.derivative(e2, x2);
        assert_eq!(c.display(bounded), free.display(unbounded));
        assert!(c.dag_size(bounded) > 20 * 20);
    }

    #[test]
    fn nested_scopes_share_the_outer_bound() {
        let mut c = Context::new();
        let (e, x) = long_product(&mut c, 60);
        let outer = c.within_limit(5_000, |c| c.within_limit(1_000_000, |c| c.derivative(e, x)));
        assert!(outer.is_err() || outer.unwrap().is_err());
    }
}
