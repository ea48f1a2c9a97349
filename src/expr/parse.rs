//! Expression parser: a precedence-climbing parser producing an [`Ast`] with byte spans, and
//! its lowering into a [`Context`].
//!
//! Grammar (lowest to highest precedence): `+ -` (left), `* /` (left), unary `-` / `+`,
//! `^` (right; `-x^2 = -(x^2)`, `2^-1` allowed), then atoms: numbers (`3`, `0.5`, `1e-3`),
//! names, `name(args)` calls, and parentheses. `pi` is the constant π; `sqrt(x)` is `x^(1/2)`.

use super::graph::Func;
use super::{Context, ExprId};
use std::fmt;

/// Byte range `[start, end)` inside the parsed string.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Span {
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

/// A syntax or resolution error, located in the expression string.
#[derive(Clone, Debug, PartialEq)]
pub struct ExprError {
    /// Where in the expression string.
    pub span: Span,
    /// What went wrong and what was expected.
    pub message: String,
}

impl fmt::Display for ExprError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (at byte {})", self.message, self.span.start)
    }
}

impl std::error::Error for ExprError {}

/// A parsed expression before symbols are resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Ast {
    /// What the node is.
    pub kind: AstKind,
    /// Where it is in the source string.
    pub span: Span,
}

/// The kinds of [`Ast`] node.
#[derive(Clone, Debug, PartialEq)]
pub enum AstKind {
    /// A numeric literal.
    Number(f64),
    /// A name: a symbol, or `pi`.
    Name(String),
    /// Unary minus.
    Neg(Box<Ast>),
    /// A chain `a ± b ± …`: each term with its sign (±1). Chains are flat, so a long sum
    /// does not make the tree deep.
    Sum(Vec<(f64, Ast)>),
    /// A chain `a * b / …`: each factor with its exponent (±1).
    Product(Vec<(f64, Ast)>),
    /// `base ^ exponent`.
    Power(Box<Ast>, Box<Ast>),
    /// A function call.
    Call(String, Vec<Ast>),
}

impl Ast {
    /// Every name the expression uses (functions excluded), with its span, in source order.
    pub fn names(&self) -> Vec<(&str, Span)> {
        let mut out = Vec::new();
        self.collect_names(&mut out);
        out
    }

    fn collect_names<'a>(&'a self, out: &mut Vec<(&'a str, Span)>) {
        match &self.kind {
            AstKind::Number(_) => {}
            AstKind::Name(n) => out.push((n.as_str(), self.span)),
            AstKind::Neg(a) => a.collect_names(out),
            AstKind::Sum(items) | AstKind::Product(items) => {
                items.iter().for_each(|(_, a)| a.collect_names(out))
            }
            AstKind::Power(a, b) => {
                a.collect_names(out);
                b.collect_names(out);
            }
            AstKind::Call(_, args) => args.iter().for_each(|a| a.collect_names(out)),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Number(f64),
    Name(String),
    Op(char),
    End,
}

struct Lexer<'a> {
    src: &'a str,
    pos: usize,
}

impl<'a> Lexer<'a> {
    fn next_token(&mut self) -> Result<(Token, Span), ExprError> {
        let bytes = self.src.as_bytes();
        while self.pos < bytes.len() && bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        if start >= bytes.len() {
            return Ok((Token::End, Span { start, end: start }));
        }
        let c = bytes[start];
        if c.is_ascii_digit() || c == b'.' {
            let mut end = start;
            while end < bytes.len() && (bytes[end].is_ascii_digit() || bytes[end] == b'.') {
                end += 1;
            }
            if end < bytes.len() && (bytes[end] == b'e' || bytes[end] == b'E') {
                let mut e = end + 1;
                if e < bytes.len() && (bytes[e] == b'+' || bytes[e] == b'-') {
                    e += 1;
                }
                if e < bytes.len() && bytes[e].is_ascii_digit() {
                    while e < bytes.len() && bytes[e].is_ascii_digit() {
                        e += 1;
                    }
                    end = e;
                }
            }
            self.pos = end;
            let text = &self.src[start..end];
            let span = Span { start, end };
            return match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok((Token::Number(v), span)),
                // A literal beyond the range of f64 would be an infinite constant that no
                // printed form of the expression can say: an error here.
                Ok(_) => Err(ExprError {
                    span,
                    message: format!(
                        "the number `{}` overflows: beyond the range of a double, about 1.8e308",
                        shortened(text)
                    ),
                }),
                Err(_) => Err(ExprError {
                    span,
                    message: format!("malformed number `{text}`"),
                }),
            };
        }
        if c.is_ascii_alphabetic() || c == b'_' {
            let mut end = start;
            while end < bytes.len() && (bytes[end].is_ascii_alphanumeric() || bytes[end] == b'_') {
                end += 1;
            }
            self.pos = end;
            let name = self.src[start..end].to_string();
            return Ok((Token::Name(name), Span { start, end }));
        }
        if b"+-*/^(),".contains(&c) {
            self.pos += 1;
            return Ok((
                Token::Op(c as char),
                Span {
                    start,
                    end: start + 1,
                },
            ));
        }
        let ch = self.src[start..].chars().next().unwrap_or('?');
        Err(ExprError {
            span: Span {
                start,
                end: start + ch.len_utf8(),
            },
            message: format!(
                "unexpected character `{ch}`; expected a number, a name, an operator (+ - * / ^) or parentheses"
            ),
        })
    }
}

/// Deepest nesting of parentheses, calls, powers and signs the parser accepts: deeper input
/// is an error, not a stack overflow.
pub const MAX_DEPTH: usize = 200;

struct Parser<'a> {
    lexer: Lexer<'a>,
    token: Token,
    span: Span,
    depth: usize,
}

fn describe(t: &Token) -> String {
    match t {
        Token::Number(v) => format!("number `{v}`"),
        Token::Name(n) => format!("name `{n}`"),
        Token::Op(c) => format!("`{c}`"),
        Token::End => "end of expression".to_string(),
    }
}

impl<'a> Parser<'a> {
    fn advance(&mut self) -> Result<(), ExprError> {
        let (t, s) = self.lexer.next_token()?;
        self.token = t;
        self.span = s;
        Ok(())
    }

    fn error<T>(&self, expected: &str) -> Result<T, ExprError> {
        Err(ExprError {
            span: self.span,
            message: format!("expected {expected}, found {}", describe(&self.token)),
        })
    }

    fn enter(&mut self) -> Result<(), ExprError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(ExprError {
                span: self.span,
                message: format!(
                    "expression nested too deeply (more than {MAX_DEPTH} levels of parentheses, function calls, powers or signs)"
                ),
            });
        }
        Ok(())
    }

    fn expression(&mut self) -> Result<Ast, ExprError> {
        let first = self.term()?;
        if !matches!(self.token, Token::Op('+' | '-')) {
            return Ok(first);
        }
        let start = first.span.start;
        let mut items = vec![(1.0, first)];
        while let Token::Op(op @ ('+' | '-')) = self.token {
            self.advance()?;
            let rhs = self.term()?;
            items.push((if op == '+' { 1.0 } else { -1.0 }, rhs));
        }
        let end = items.last().map_or(start, |(_, a)| a.span.end);
        Ok(Ast {
            kind: AstKind::Sum(items),
            span: Span { start, end },
        })
    }

    fn term(&mut self) -> Result<Ast, ExprError> {
        let first = self.unary()?;
        if !matches!(self.token, Token::Op('*' | '/')) {
            return Ok(first);
        }
        let start = first.span.start;
        let mut items = vec![(1.0, first)];
        while let Token::Op(op @ ('*' | '/')) = self.token {
            self.advance()?;
            let rhs = self.unary()?;
            items.push((if op == '*' { 1.0 } else { -1.0 }, rhs));
        }
        let end = items.last().map_or(start, |(_, a)| a.span.end);
        Ok(Ast {
            kind: AstKind::Product(items),
            span: Span { start, end },
        })
    }

    fn unary(&mut self) -> Result<Ast, ExprError> {
        match self.token {
            Token::Op('-') => {
                let start = self.span.start;
                self.enter()?;
                self.advance()?;
                let inner = self.unary()?;
                self.depth -= 1;
                let span = Span {
                    start,
                    end: inner.span.end,
                };
                Ok(Ast {
                    kind: AstKind::Neg(Box::new(inner)),
                    span,
                })
            }
            Token::Op('+') => {
                self.enter()?;
                self.advance()?;
                let inner = self.unary();
                self.depth -= 1;
                inner
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<Ast, ExprError> {
        let base = self.atom()?;
        if self.token == Token::Op('^') {
            self.enter()?;
            self.advance()?;
            let exponent = self.unary()?;
            self.depth -= 1;
            let span = Span {
                start: base.span.start,
                end: exponent.span.end,
            };
            return Ok(Ast {
                kind: AstKind::Power(Box::new(base), Box::new(exponent)),
                span,
            });
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Ast, ExprError> {
        let span = self.span;
        match self.token.clone() {
            Token::Number(v) => {
                self.advance()?;
                Ok(Ast {
                    kind: AstKind::Number(v),
                    span,
                })
            }
            Token::Name(name) => {
                self.advance()?;
                if self.token != Token::Op('(') {
                    return Ok(Ast {
                        kind: AstKind::Name(name),
                        span,
                    });
                }
                self.enter()?;
                self.advance()?;
                let mut args = Vec::new();
                if self.token != Token::Op(')') {
                    loop {
                        args.push(self.expression()?);
                        if self.token == Token::Op(',') {
                            self.advance()?;
                            continue;
                        }
                        break;
                    }
                }
                if self.token != Token::Op(')') {
                    return self.error("`,` or `)`");
                }
                let end = self.span.end;
                self.depth -= 1;
                self.advance()?;
                Ok(Ast {
                    kind: AstKind::Call(name, args),
                    span: Span {
                        start: span.start,
                        end,
                    },
                })
            }
            Token::Op('(') => {
                self.enter()?;
                self.advance()?;
                let inner = self.expression()?;
                if self.token != Token::Op(')') {
                    return self.error("`)`");
                }
                self.depth -= 1;
                self.advance()?;
                Ok(inner)
            }
            _ => self.error("a number, a name or `(`"),
        }
    }
}

/// The factors of a product chain with exponents ±1, nested chains flattened; a unary minus
/// inside the chain (`-a/b` parses as `(-a)/b`) becomes a factor -1 of the coefficient.
fn collect_factors<'a>(ast: &'a Ast, sign: f64, out: &mut Vec<(&'a Ast, f64)>, coef: &mut f64) {
    match &ast.kind {
        AstKind::Product(items) => {
            for (k, a) in items {
                collect_factors(a, sign * k, out, coef);
            }
        }
        AstKind::Neg(a) => {
            *coef = -*coef;
            collect_factors(a, sign, out, coef);
        }
        _ => out.push((ast, sign)),
    }
}

/// Parses an expression string.
pub fn parse(src: &str) -> Result<Ast, ExprError> {
    let mut p = Parser {
        lexer: Lexer { src, pos: 0 },
        token: Token::End,
        span: Span { start: 0, end: 0 },
        depth: 0,
    };
    p.advance()?;
    if p.token == Token::End {
        return p.error("an expression");
    }
    let ast = p.expression()?;
    if p.token != Token::End {
        return p.error("an operator or the end of the expression");
    }
    Ok(ast)
}

/// `text` cut to 24 characters (with `…`) for a message.
fn shortened(text: &str) -> String {
    match text.char_indices().nth(24) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}

/// The names of the functions the parser knows, for error messages.
pub fn function_names() -> Vec<&'static str> {
    let mut names: Vec<&str> = Func::ALL.iter().map(|(_, n)| *n).collect();
    names.extend(["sqrt", "atan2"]);
    names
}

impl Context {
    /// Builds an [`Ast`] into the context; `resolve` maps each name (other than `pi`) to an
    /// expression or explains why it is not allowed.
    pub fn lower(
        &mut self,
        ast: &Ast,
        resolve: &mut dyn FnMut(&str, Span) -> Result<ExprId, ExprError>,
    ) -> Result<ExprId, ExprError> {
        Ok(match &ast.kind {
            AstKind::Number(v) => self.number(*v),
            AstKind::Name(n) if n == "pi" => self.number(std::f64::consts::PI),
            AstKind::Name(n) => resolve(n, ast.span)?,
            AstKind::Neg(a) => {
                let a = self.lower(a, resolve)?;
                self.neg(a)
            }
            AstKind::Product(_) => {
                // A chain a*b/c*d is one product: building it pairwise would distribute a
                // leading number into a sum too early (2*(1 + x)/y ≠ (2 + 2*x)/y as nodes).
                let mut chain = Vec::new();
                let mut coef = 1.0;
                collect_factors(ast, 1.0, &mut chain, &mut coef);
                let mut factors = Vec::with_capacity(chain.len());
                for (f, k) in chain {
                    factors.push((self.lower(f, resolve)?, k));
                }
                self.power_product(coef, &factors)
            }
            AstKind::Sum(items) => {
                let mut terms = Vec::with_capacity(items.len());
                for (sign, a) in items {
                    terms.push((self.lower(a, resolve)?, *sign));
                }
                self.linear_combination(0.0, &terms)
            }
            AstKind::Power(a, b) => {
                let a = self.lower(a, resolve)?;
                let b = self.lower(b, resolve)?;
                self.pow(a, b)
            }
            AstKind::Call(name, args) => {
                let arity = if name == "atan2" { 2 } else { 1 };
                let known =
                    name == "sqrt" || name == "atan2" || Func::ALL.iter().any(|(_, n)| n == name);
                if !known {
                    return Err(ExprError {
                        span: ast.span,
                        message: format!(
                            "unknown function `{name}`; known: {}",
                            function_names().join(" ")
                        ),
                    });
                }
                if args.len() != arity {
                    return Err(ExprError {
                        span: ast.span,
                        message: format!(
                            "function `{name}` takes {arity} argument{}, found {}",
                            if arity == 1 { "" } else { "s" },
                            args.len()
                        ),
                    });
                }
                let mut lowered = Vec::with_capacity(args.len());
                for a in args {
                    lowered.push(self.lower(a, resolve)?);
                }
                match name.as_str() {
                    "sqrt" => self.sqrt(lowered[0]),
                    "atan2" => self.atan2(lowered[0], lowered[1]),
                    _ => {
                        let f = Func::ALL
                            .iter()
                            .find(|(_, n)| n == name)
                            .map(|(f, _)| *f)
                            .unwrap_or(Func::Abs);
                        self.call(f, lowered[0])
                    }
                }
            }
        })
    }

    /// Parses `src`, creating a symbol for every name it uses (for tests and quick use).
    pub fn parse_expression(&mut self, src: &str) -> Result<ExprId, ExprError> {
        let ast = parse(src)?;
        let ids: Vec<(String, ExprId)> = ast
            .names()
            .iter()
            .map(|(n, _)| (n.to_string(), self.symbol(n)))
            .collect();
        self.lower(&ast, &mut |name, span| {
            ids.iter()
                .find(|(n, _)| n == name)
                .map(|(_, e)| *e)
                .ok_or(ExprError {
                    span,
                    message: format!("unknown symbol `{name}`"),
                })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_and_associativity() {
        let mut c = Context::new();
        let e = c.parse_expression("-x^2").unwrap();
        let x = c.symbol_id("x").unwrap();
        assert_eq!(c.evaluate(e, &|_| 3.0), -9.0);
        let e = c.parse_expression("2^3^2").unwrap();
        assert_eq!(c.as_number(e), Some(512.0));
        let e = c.parse_expression("8/2/2").unwrap();
        assert_eq!(c.as_number(e), Some(2.0));
        let e = c.parse_expression("2^-1 + 1e-1*10").unwrap();
        assert_eq!(c.as_number(e), Some(1.5));
        let e = c.parse_expression("atan2(x, 1) - sqrt(x)").unwrap();
        let v = c.evaluate(e, &|s| if s == x { 4.0 } else { 0.0 });
        assert!((v - (4.0f64.atan2(1.0) - 2.0)).abs() < 1e-15);
    }

    #[test]
    fn deep_nesting_is_an_error_and_long_chains_are_flat() {
        let deep = format!("{}x{}", "(".repeat(10_000), ")".repeat(10_000));
        let err = parse(&deep).unwrap_err();
        assert!(err.message.contains("nested too deeply"), "{}", err.message);
        assert!(parse(&format!("{}x", "-".repeat(50_000))).is_err());
        let calls = format!("{}x{}", "sin(".repeat(10_000), ")".repeat(10_000));
        assert!(parse(&calls).is_err());
        let ok = format!(
            "{}x{}",
            "(".repeat(MAX_DEPTH - 1),
            ")".repeat(MAX_DEPTH - 1)
        );
        assert!(parse(&ok).is_ok());
        let mut c = Context::new();
        let long = vec!["x"; 50_000].join(" + ");
        let e = c.parse_expression(&long).unwrap();
        assert_eq!(c.display(e), "50000*x");
        let long_product = vec!["x"; 50_000].join("*");
        let e = c.parse_expression(&long_product).unwrap();
        assert_eq!(c.display(e), "x^50000");
    }

    #[test]
    fn errors_point_at_the_culprit() {
        let err = parse("q1 + * 2").unwrap_err();
        assert_eq!(err.span.start, 5);
        assert!(err.message.contains("expected a number"), "{}", err.message);
        let err = parse("(q1 + 2").unwrap_err();
        assert!(err.message.contains("`)`"));
        let err = parse("q1 $ 2").unwrap_err();
        assert_eq!(err.span.start, 3);
        let err = parse("").unwrap_err();
        assert!(err.message.contains("expected an expression"));
        let mut c = Context::new();
        let err = c.parse_expression("foo(1)").unwrap_err();
        assert!(err.message.contains("unknown function `foo`"));
        let err = c.parse_expression("atan2(1)").unwrap_err();
        assert!(err.message.contains("takes 2 arguments"));
    }
}
