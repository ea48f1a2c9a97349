//! Symbolic expressions: parse, simplify, differentiate, print and compile.
//!
//! Expressions live in a hash-consed DAG ([`Context`]): every structurally distinct
//! sub-expression is stored once, so common sub-expressions are shared automatically (this is
//! the common-subexpression elimination of the compiled tapes). Nodes are kept in a canonical
//! form while they are built:
//!
//! * a sum is `c0 + Σ cᵢ·tᵢ` with numeric coefficients and like terms collected;
//! * a product is `c·Π bⱼ^eⱼ` with numeric exponents and like bases collected
//!   (`x·x⁻¹ = 1`, `x^2·x = x^3`); division is multiplication by a power `-1`;
//! * constants are folded, and `0`/`1` identities (`x + 0`, `1·x`, `0·x`, `x^0`, `x^1`) vanish.
//!
//! Children always have smaller ids than their parents, so ascending id order is a
//! topological order: that is what makes [`Tape`] compilation a single linear pass.
//!
//! Differentiation ([`Context::derivative`]) is exact and memoised; [`Context::substitute`]
//! replaces symbols and re-simplifies. Printing ([`Context::display`]) writes `^` for powers and
//! is parseable again by [`parse`].

mod derive;
mod diagnose;
mod eval;
mod func;
mod graph;
mod limit;
mod magnitude;
mod parse;
mod print;
mod rational;
mod tape;

pub use diagnose::NonFinite;
pub use graph::{Context, Func, Node};
pub use limit::{SizeExceeded, DERIVED_SIZE_LIMIT};
pub use magnitude::CANCELLATION;
pub use parse::{parse, Ast, AstKind, ExprError, Span};
pub use print::format_number;
pub use tape::{SparseJacobian, Tape, TapeInput};

/// Handle of a node in a [`Context`]. Ids are dense, and a node's children have smaller ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ExprId(pub(crate) u32);

impl ExprId {
    /// Position of the node in its context's arena.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Handle of a named symbol (a state, control, costate or parameter) in a [`Context`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SymbolId(pub(crate) u32);

impl SymbolId {
    /// Position of the symbol in its context's symbol table.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}
