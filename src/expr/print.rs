//! Printing expressions as plain ASCII math that [`super::parse`] reads back.
//!
//! Sums print their constant first, then terms in id order with their signs; products print a
//! numerator and a denominator (`-2*q1*p2/(1 + q1^2)^2`); the power `1/2` prints as `sqrt`.

use super::graph::{Node, Real};
use super::{Context, ExprId};

/// Binding strength of a printed fragment: a child weaker than its context is parenthesised.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Level {
    Sum,
    Product,
    Power,
    Atom,
}

/// Formats a non-negative or negative number so that it parses back to the same `f64`.
pub fn format_number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else if v.is_finite() && (1e-5..1e15).contains(&v.abs()) {
        format!("{v}")
    } else if v.is_finite() {
        format!("{v:e}")
    } else if v.is_nan() {
        "(0/0)".to_string()
    } else if v > 0.0 {
        "(1/0)".to_string()
    } else {
        "(-1/0)".to_string()
    }
}

impl Context {
    /// The expression as a string, e.g. `q1*p2^2/(1 + q1^2)^2`.
    pub fn display(&self, e: ExprId) -> String {
        self.fragment(e).0
    }

    fn wrap(&self, e: ExprId, min: Level) -> String {
        let (s, level) = self.fragment(e);
        if level < min {
            format!("({s})")
        } else {
            s
        }
    }

    fn fragment(&self, e: ExprId) -> (String, Level) {
        match self.node(e) {
            Node::Num(v) => {
                let v = v.get();
                let level = if v < 0.0 { Level::Sum } else { Level::Atom };
                (format_number(v), level)
            }
            Node::Sym(s) => (self.symbol_name(*s).to_string(), Level::Atom),
            Node::Sum { constant, terms } => {
                // Positive terms first, then negative ones: `u3 - B3`, `1 + q1^2`, `x - 1`.
                let k = constant.get();
                let mut out = String::new();
                if k > 0.0 {
                    out.push_str(&format_number(k));
                }
                // A zero multiple of a kept constant (`0·(1/0)`, NaN) is a term too.
                let positive = terms.iter().filter(|(_, c)| c.get() >= 0.0);
                let negative = terms.iter().filter(|(_, c)| c.get() < 0.0);
                for &(t, c) in positive.chain(negative) {
                    let c = c.get();
                    let body = self.scaled_string(t, c.abs());
                    if out.is_empty() {
                        if c < 0.0 {
                            out.push('-');
                        }
                    } else {
                        out.push_str(if c < 0.0 { " - " } else { " + " });
                    }
                    out.push_str(&body);
                }
                if k < 0.0 {
                    out.push_str(" - ");
                    out.push_str(&format_number(-k));
                }
                (out, Level::Sum)
            }
            Node::Product { coef, factors } => {
                let c = coef.get();
                let body = self.product_string(c.abs(), factors);
                if c < 0.0 {
                    (format!("-{body}"), Level::Sum)
                } else {
                    (body, Level::Product)
                }
            }
            Node::Pow(a, b) => {
                let base = self.wrap(*a, Level::Atom);
                let exponent = self.wrap(*b, Level::Atom);
                (format!("{base}^{exponent}"), Level::Power)
            }
            Node::Call(f, a) => (format!("{}({})", f.name(), self.display(*a)), Level::Atom),
            Node::Atan2(y, x) => (
                format!("atan2({}, {})", self.display(*y), self.display(*x)),
                Level::Atom,
            ),
        }
    }

    /// `c·t` for a positive `c`, printed at product level.
    fn scaled_string(&self, t: ExprId, c: f64) -> String {
        match self.node(t) {
            Node::Product { coef, factors } if coef.get() == 1.0 => self.product_string(c, factors),
            _ => {
                let one = [(t, Real::new(1.0))];
                self.product_string(c, &one)
            }
        }
    }

    fn power_string(&self, base: ExprId, k: f64) -> String {
        if k == 1.0 {
            self.wrap(base, Level::Power)
        } else if k == 0.5 {
            format!("sqrt({})", self.display(base))
        } else {
            format!("{}^{}", self.wrap(base, Level::Atom), format_number(k))
        }
    }

    fn exponent_string(&self, k: f64) -> String {
        if k < 0.0 {
            format!("({})", format_number(k))
        } else {
            format_number(k)
        }
    }

    /// `c · Π b^k` for `c > 0`: numerator factors, then `/` and the denominator.
    fn product_string(&self, c: f64, factors: &[(ExprId, Real)]) -> String {
        let mut numerator: Vec<String> = Vec::new();
        let mut denominator: Vec<String> = Vec::new();
        if c != 1.0 {
            numerator.push(format_number(c));
        }
        for &(b, k) in factors {
            let k = k.get();
            if self.as_number(b).is_some() {
                // A kept number (0^-2, (-5)^0.5) prints with its signed exponent, so that it
                // parses back to the same kept factor instead of folding.
                numerator.push(format!(
                    "{}^{}",
                    self.wrap(b, Level::Atom),
                    self.exponent_string(k)
                ));
            } else if k > 0.0 {
                numerator.push(self.power_string(b, k));
            } else {
                denominator.push(self.power_string(b, -k));
            }
        }
        let top = if numerator.is_empty() {
            "1".to_string()
        } else {
            numerator.join("*")
        };
        match denominator.len() {
            0 => top,
            1 => format!("{top}/{}", denominator[0]),
            _ => format!("{top}/({})", denominator.join("*")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(src: &str) -> String {
        let mut c = Context::new();
        let e = c.parse_expression(src).unwrap();
        let printed = c.display(e);
        let again = c.parse_expression(&printed).unwrap();
        assert_eq!(e, again, "{src} printed as {printed}");
        printed
    }

    #[test]
    fn prints_readably() {
        assert_eq!(roundtrip("q1*p2^2/(1+q1^2)^2"), "q1*p2^2/(1 + q1^2)^2");
        assert_eq!(roundtrip("u3 - B3"), "u3 - B3");
        assert_eq!(roundtrip("-2*x*y/(z*w)"), "-2*x*y/(z*w)");
        assert_eq!(roundtrip("sqrt(x+1)"), "sqrt(1 + x)");
        assert_eq!(roundtrip("1/x"), "1/x");
        assert_eq!(roundtrip("(x^y)^z"), "(x^y)^z");
        assert_eq!(roundtrip("x^(y+1)"), "x^(1 + y)");
        assert_eq!(roundtrip("-(x^2)^0.5"), "-sqrt(x^2)");
        assert_eq!(roundtrip("1e-20*x"), "1e-20*x");
        assert_eq!(roundtrip("0.1*x - 3"), "0.1*x - 3");
        assert_eq!(roundtrip("-B3 + u3"), "u3 - B3");
        assert_eq!(roundtrip("-x - 1"), "-x - 1");
        assert_eq!(roundtrip("sin(-x)"), "sin(-x)");
        assert_eq!(roundtrip("(-x)^3"), "-x^3");
        assert_eq!(roundtrip("2^x"), "2^x");
        assert_eq!(roundtrip("(-2)^x"), "(-2)^x");
    }
}
