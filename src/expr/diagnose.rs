//! Why an expression is not finite at a point: the innermost operation whose operands are
//! finite but whose value is not decides between an overflow, a division by zero and a value
//! outside a function's domain.

use super::graph::{real_pow, Func, Node};
use super::{Context, ExprId, SymbolId};
use std::collections::HashMap;

/// The cause of a non-finite value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NonFinite {
    /// A number or a result beyond the range of `f64` (`1e400`, `2^2^2^2^2^2^2`, `exp(1000)`).
    Overflow,
    /// A zero raised to a negative power (`1/0`, `x^-2` at 0).
    DivisionByZero,
    /// An argument outside a function's domain (`sqrt(-1)`, `log(0)`, `asin(2)`).
    Domain,
    /// An operand is NaN or infinite where it is given (a symbol's value), not computed.
    Input,
}

impl std::fmt::Display for NonFinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NonFinite::Overflow => "overflow: a value beyond the range of a double, about 1.8e308",
            NonFinite::DivisionByZero => "division by zero",
            NonFinite::Domain => "a value outside a function's domain",
            NonFinite::Input => "a value that is not finite where it is given",
        })
    }
}

impl Context {
    /// The cause of `e` not being finite where `value` gives the symbols' values; `None` when
    /// it is finite.
    pub fn non_finite_cause(
        &self,
        e: ExprId,
        value: &dyn Fn(SymbolId) -> f64,
    ) -> Option<NonFinite> {
        let mut memo: HashMap<ExprId, Result<f64, NonFinite>> = HashMap::new();
        // Children have smaller ids: ascending order visits them first.
        let mut order = Vec::new();
        let mut stack = vec![e];
        let mut seen = std::collections::HashSet::new();
        while let Some(n) = stack.pop() {
            if seen.insert(n) {
                order.push(n);
                stack.extend(self.children(n));
            }
        }
        order.sort();
        for n in order {
            let children: Result<Vec<f64>, NonFinite> =
                self.children(n).iter().map(|c| memo[c]).collect();
            let r = children.and_then(|v| self.node_value(n, &v, value));
            memo.insert(n, r);
        }
        memo[&e].err()
    }

    /// The value of node `n` from its children's finite values `v`, or why it is not finite.
    fn node_value(
        &self,
        n: ExprId,
        v: &[f64],
        value: &dyn Fn(SymbolId) -> f64,
    ) -> Result<f64, NonFinite> {
        let (x, cause) = match self.node(n) {
            Node::Num(c) => (c.get(), NonFinite::Overflow),
            Node::Sym(s) => (value(*s), NonFinite::Input),
            Node::Sum { constant, terms } => {
                let x = terms
                    .iter()
                    .zip(v)
                    .fold(constant.get(), |acc, ((_, c), t)| acc + c.get() * t);
                (x, NonFinite::Overflow)
            }
            Node::Product { coef, factors } => {
                let mut acc = coef.get();
                for ((_, k), &b) in factors.iter().zip(v) {
                    let p = real_pow(b, k.get());
                    if !p.is_finite() {
                        return Err(power_cause(b, k.get()));
                    }
                    acc *= p;
                }
                (acc, NonFinite::Overflow)
            }
            Node::Pow(..) => {
                let p = v[0].powf(v[1]);
                if !p.is_finite() {
                    return Err(power_cause(v[0], v[1]));
                }
                (p, NonFinite::Overflow)
            }
            Node::Call(f, _) => {
                let cause = match f {
                    Func::Exp | Func::Sinh | Func::Cosh | Func::Tan => NonFinite::Overflow,
                    Func::Log if v[0] == 0.0 => NonFinite::DivisionByZero,
                    _ => NonFinite::Domain,
                };
                (f.apply(v[0]), cause)
            }
            Node::Atan2(..) => (v[0].atan2(v[1]), NonFinite::Domain),
        };
        if x.is_finite() {
            Ok(x)
        } else {
            Err(cause)
        }
    }
}

/// Why `b^k` with finite `b` and `k` is not finite.
fn power_cause(b: f64, k: f64) -> NonFinite {
    if b == 0.0 && k < 0.0 {
        NonFinite::DivisionByZero
    } else if b < 0.0 && k.fract() != 0.0 {
        NonFinite::Domain
    } else {
        NonFinite::Overflow
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_cause_is_told_apart() {
        let mut c = Context::new();
        let cases = [
            ("2^2^2^2^2^2^2", Some(NonFinite::Overflow)),
            ("exp(x*1000)", Some(NonFinite::Overflow)),
            ("1e300*x*1e300", Some(NonFinite::Overflow)),
            ("1/(x - 1)", Some(NonFinite::DivisionByZero)),
            ("log(x - 1)", Some(NonFinite::DivisionByZero)),
            ("sqrt(-x)", Some(NonFinite::Domain)),
            ("asin(2*x)", Some(NonFinite::Domain)),
            ("log(-x)", Some(NonFinite::Domain)),
            ("x + 1", None),
        ];
        for (src, want) in cases {
            let e = c.parse_expression(src).unwrap();
            assert_eq!(c.non_finite_cause(e, &|_| 1.0), want, "{src}");
        }
        // A literal beyond the range of f64 is refused by the parser itself.
        let e = c.parse_expression("1e400*x").unwrap_err();
        assert!(e.message.contains("overflows"), "{e}");
    }
}
