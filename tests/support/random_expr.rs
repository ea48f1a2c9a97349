//! Random expressions for the property tests of the symbolic core: a small AST over
//! `x, y, z`, proptest strategies for it, two printings (fully parenthesised and minimal), and an
//! independent `f64` interpreter that tracks its own rounding error and the branch taken at every
//! non-smooth operation.

#![allow(dead_code)]

use proptest::prelude::*;
use std::fmt;

pub const NAMES: [&str; 3] = ["x", "y", "z"];
/// Unit roundoff of `f64`.
pub const U: f64 = f64::EPSILON / 2.0;
/// Values (final or intermediate) beyond this are "huge": such points are skipped.
pub const HUGE: f64 = 1e6;
/// Points per generated expression.
pub const POINTS: usize = 4;

// ----- the generated AST ----------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fun {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Log,
    Sqrt,
    Abs,
}

pub const FUNS: [Fun; 13] = [
    Fun::Sin,
    Fun::Cos,
    Fun::Tan,
    Fun::Asin,
    Fun::Acos,
    Fun::Atan,
    Fun::Sinh,
    Fun::Cosh,
    Fun::Tanh,
    Fun::Exp,
    Fun::Log,
    Fun::Sqrt,
    Fun::Abs,
];

impl Fun {
    fn name(self) -> &'static str {
        match self {
            Fun::Sin => "sin",
            Fun::Cos => "cos",
            Fun::Tan => "tan",
            Fun::Asin => "asin",
            Fun::Acos => "acos",
            Fun::Atan => "atan",
            Fun::Sinh => "sinh",
            Fun::Cosh => "cosh",
            Fun::Tanh => "tanh",
            Fun::Exp => "exp",
            Fun::Log => "log",
            Fun::Sqrt => "sqrt",
            Fun::Abs => "abs",
        }
    }

    fn apply(self, a: f64) -> f64 {
        match self {
            Fun::Sin => a.sin(),
            Fun::Cos => a.cos(),
            Fun::Tan => a.tan(),
            Fun::Asin => a.asin(),
            Fun::Acos => a.acos(),
            Fun::Atan => a.atan(),
            Fun::Sinh => a.sinh(),
            Fun::Cosh => a.cosh(),
            Fun::Tanh => a.tanh(),
            Fun::Exp => a.exp(),
            Fun::Log => a.ln(),
            Fun::Sqrt => a.sqrt(),
            Fun::Abs => a.abs(),
        }
    }

    /// `|f'(a)|`, used only to propagate rounding-error bounds (never to check derivatives).
    fn slope(self, a: f64) -> f64 {
        match self {
            Fun::Sin => a.cos().abs(),
            Fun::Cos => a.sin().abs(),
            Fun::Tan => 1.0 + a.tan() * a.tan(),
            Fun::Asin | Fun::Acos => 1.0 / (1.0 - a * a).sqrt(),
            Fun::Atan => 1.0 / (1.0 + a * a),
            Fun::Sinh => a.cosh(),
            Fun::Cosh => a.sinh().abs(),
            Fun::Tanh => 1.0 - a.tanh() * a.tanh(),
            Fun::Exp => a.exp(),
            Fun::Log => 1.0 / a.abs(),
            Fun::Sqrt => 0.5 / a.sqrt(),
            Fun::Abs => 1.0,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl Op {
    fn symbol(self) -> &'static str {
        match self {
            Op::Add => "+",
            Op::Sub => "-",
            Op::Mul => "*",
            Op::Div => "/",
            Op::Pow => "^",
        }
    }
}

/// An expression as the string means it. Literals are non-negative; `-3` is `Neg(Num(3))`.
#[derive(Clone, PartialEq)]
pub enum Ast {
    Num(f64),
    Var(usize),
    Neg(Box<Ast>),
    Bin(Op, Box<Ast>, Box<Ast>),
    Call(Fun, Box<Ast>),
    Atan2(Box<Ast>, Box<Ast>),
}

// Binding strengths of the documented grammar (lowest to highest).
pub const L_SUM: u8 = 1;
pub const L_PRODUCT: u8 = 2;
pub const L_UNARY: u8 = 3;
pub const L_POWER: u8 = 4;
pub const L_ATOM: u8 = 5;

pub fn num(v: f64) -> Ast {
    Ast::Num(v)
}

pub fn bin(op: Op, a: Ast, b: Ast) -> Ast {
    Ast::Bin(op, Box::new(a), Box::new(b))
}

pub fn call(f: Fun, a: Ast) -> Ast {
    Ast::Call(f, Box::new(a))
}

/// A numeric literal, or the negation of one.
pub fn signed(k: f64) -> Ast {
    if k < 0.0 {
        Ast::Neg(Box::new(num(-k)))
    } else {
        num(k)
    }
}

impl Ast {
    /// Every operation parenthesised: the meaning cannot depend on precedence rules.
    pub fn full(&self) -> String {
        match self {
            Ast::Num(v) => format!("{v}"),
            Ast::Var(i) => NAMES[*i].to_string(),
            Ast::Neg(a) => format!("(-{})", a.full()),
            Ast::Bin(op, a, b) => format!("({} {} {})", a.full(), op.symbol(), b.full()),
            Ast::Call(f, a) => format!("{}({})", f.name(), a.full()),
            Ast::Atan2(a, b) => format!("atan2({}, {})", a.full(), b.full()),
        }
    }

    /// The fewest parentheses the grammar of `rigid_tmin::expr::parse` allows: `+ -` and `* /`
    /// left-associative, unary minus below `^` (`-x^2 = -(x^2)`), `^` right-associative with
    /// an atom as base and a unary expression as exponent (`x^-1`).
    pub fn minimal(&self) -> String {
        self.fragment().0
    }

    fn wrap(&self, min: u8) -> String {
        let (s, level) = self.fragment();
        if level < min {
            format!("({s})")
        } else {
            s
        }
    }

    fn fragment(&self) -> (String, u8) {
        match self {
            Ast::Num(_) | Ast::Var(_) | Ast::Call(..) | Ast::Atan2(..) => match self {
                Ast::Call(f, a) => (format!("{}({})", f.name(), a.minimal()), L_ATOM),
                Ast::Atan2(a, b) => (format!("atan2({}, {})", a.minimal(), b.minimal()), L_ATOM),
                _ => (self.full(), L_ATOM),
            },
            Ast::Neg(a) => (format!("-{}", a.wrap(L_UNARY)), L_UNARY),
            Ast::Bin(op @ (Op::Add | Op::Sub), a, b) => (
                format!("{} {} {}", a.wrap(L_SUM), op.symbol(), b.wrap(L_PRODUCT)),
                L_SUM,
            ),
            Ast::Bin(op @ (Op::Mul | Op::Div), a, b) => (
                format!("{}{}{}", a.wrap(L_PRODUCT), op.symbol(), b.wrap(L_UNARY)),
                L_PRODUCT,
            ),
            Ast::Bin(Op::Pow, a, b) => (format!("{}^{}", a.wrap(L_ATOM), b.wrap(L_UNARY)), L_POWER),
        }
    }
}

impl fmt::Debug for Ast {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.minimal())
    }
}

// ----- strategies -----------------------------------------------------------------------------

pub fn literal() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => (0u32..=5).prop_map(f64::from),
        2 => (1u32..=40).prop_map(|n| f64::from(n) / 8.0),
        1 => (1u32..=999).prop_map(|n| f64::from(n) / 100.0),
    ]
}

/// Small integer and half-integer exponents.
pub fn exponent() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => (-3i32..=4).prop_map(f64::from),
        2 => prop::sample::select(vec![-1.5, -0.5, 0.5, 1.5, 2.5]),
    ]
}

/// A domain-safe unary wrapper around `a`.
pub fn safe_call(kind: usize, a: Ast) -> Ast {
    let square = |a: Ast| bin(Op::Pow, a, num(2.0));
    let half_tanh = |a: Ast| bin(Op::Mul, num(0.5), call(Fun::Tanh, a));
    match kind {
        0 => call(Fun::Log, bin(Op::Add, num(1.0), square(a))),
        1 => call(Fun::Sqrt, bin(Op::Add, num(2.0), call(Fun::Sin, a))),
        2 => call(Fun::Asin, half_tanh(a)),
        3 => call(Fun::Acos, half_tanh(a)),
        4 => call(Fun::Sqrt, bin(Op::Add, num(1.0), square(a))),
        _ => call(Fun::Tan, half_tanh(a)),
    }
}

/// Random expressions over `x, y, z`, at most 4 generated levels deep (the domain-safe
/// wrappers add a few fixed levels).
pub fn ast() -> impl Strategy<Value = Ast> {
    let leaf = prop_oneof![
        3 => (0usize..3).prop_map(Ast::Var),
        2 => literal().prop_map(num),
    ];
    leaf.prop_recursive(4, 40, 3, |inner| {
        let pair = || (inner.clone(), inner.clone());
        prop_oneof![
            4 => pair().prop_map(|(a, b)| bin(Op::Add, a, b)),
            3 => pair().prop_map(|(a, b)| bin(Op::Sub, a, b)),
            4 => pair().prop_map(|(a, b)| bin(Op::Mul, a, b)),
            1 => pair().prop_map(|(a, b)| bin(Op::Div, a, b)),
            1 => pair().prop_map(|(a, b)| {
                bin(Op::Div, a, bin(Op::Add, num(1.0), bin(Op::Pow, b, num(2.0))))
            }),
            2 => inner.clone().prop_map(|a| Ast::Neg(Box::new(a))),
            3 => (inner.clone(), exponent()).prop_map(|(a, k)| bin(Op::Pow, a, signed(k))),
            // Symbolic exponents, on positive bases.
            1 => pair().prop_map(|(a, b)| bin(Op::Pow, call(Fun::Exp, a), b)),
            1 => pair().prop_map(|(a, b)| {
                bin(Op::Pow, bin(Op::Add, num(1.0), bin(Op::Pow, a, num(2.0))), b)
            }),
            5 => (prop::sample::select(FUNS.to_vec()), inner.clone())
                .prop_map(|(f, a)| call(f, a)),
            3 => (0usize..6, inner.clone()).prop_map(|(k, a)| safe_call(k, a)),
            1 => pair().prop_map(|(a, b)| Ast::Atan2(Box::new(a), Box::new(b))),
        ]
    })
}

/// A coordinate: mostly uniform in [-2, 2], sometimes a special value (domain edges, zeros).
pub fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        9 => -2.0f64..2.0,
        1 => prop::sample::select(vec![0.0, 1.0, -1.0, 0.5, 2.0]),
    ]
}

pub fn point() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(coordinate())
}

pub fn points() -> impl Strategy<Value = Vec<[f64; 3]>> {
    prop::collection::vec(point(), POINTS)
}

// ----- the independent interpreter ------------------------------------------------------------

/// A value of the independent interpreter.
pub struct Direct {
    /// The value.
    pub v: f64,
    /// First-order bound on the interpreter's own accumulated rounding error in `v`.
    pub err: f64,
    /// The branch taken at every non-smooth operation (abs, domain edges, atan2's cut, poles),
    /// in evaluation order: equal signatures mean no kink or jump lies between two points, and
    /// a zero entry means the point lies exactly on a kink or the edge of a domain.
    pub sig: Vec<i8>,
}

pub fn sign(v: f64) -> i8 {
    if v > 0.0 {
        1
    } else if v < 0.0 {
        -1
    } else {
        0
    }
}

/// Evaluates `ast` at `p` in plain `f64` arithmetic, in the order the string prescribes.
/// `None` when any value is not finite or is huge, or the error bound is lost.
pub fn direct(ast: &Ast, p: [f64; 3]) -> Option<Direct> {
    let mut sig = Vec::new();
    let (v, err) = interpret(ast, p, &mut sig)?;
    Some(Direct { v, err, sig })
}

pub fn interpret(ast: &Ast, p: [f64; 3], sig: &mut Vec<i8>) -> Option<(f64, f64)> {
    let (v, err) = match ast {
        Ast::Num(v) => (*v, 0.0),
        Ast::Var(i) => (p[*i], 0.0),
        Ast::Neg(a) => {
            let (a, ea) = interpret(a, p, sig)?;
            (-a, ea)
        }
        Ast::Bin(op, a, b) => {
            let (a, ea) = interpret(a, p, sig)?;
            let (b, eb) = interpret(b, p, sig)?;
            match op {
                // `U·(|a| + |b|)` rather than `U·|a ± b|`: the canonical form may re-associate
                // sums (collect like terms, distribute coefficients), which moves the rounding.
                Op::Add => (a + b, ea + eb + U * (a.abs() + b.abs())),
                Op::Sub => (a - b, ea + eb + U * (a.abs() + b.abs())),
                Op::Mul => {
                    let v = a * b;
                    (v, b.abs() * ea + a.abs() * eb + ea * eb + U * v.abs())
                }
                Op::Div => {
                    sig.push(sign(b));
                    let v = a / b;
                    if eb >= 0.5 * b.abs() {
                        return None;
                    }
                    (v, (ea + v.abs() * eb) / (b.abs() - eb) + U * v.abs())
                }
                Op::Pow => {
                    let v = a.powf(b);
                    let integer_power = b.fract() == 0.0 && b >= 0.0;
                    if b.fract() != 0.0 {
                        sig.push(sign(a)); // the edge of the domain, e.g. (z^2)^0.5 = |z|
                    }
                    if ea > 0.0 && ea >= 0.5 * a.abs() && !integer_power {
                        return None;
                    }
                    let da = if ea > 0.0 {
                        (b * a.powf(b - 1.0)).abs() * ea
                    } else {
                        0.0
                    };
                    let db = if eb > 0.0 {
                        (v * a.abs().ln()).abs() * eb
                    } else {
                        0.0
                    };
                    (v, da + db + 2.0 * U * v.abs())
                }
            }
        }
        Ast::Call(f, a) => {
            let (a, ea) = interpret(a, p, sig)?;
            match f {
                // Kinks, and the edges of domains (where e.g. sqrt(z^2) or asin(cos(x)) has a
                // kink although the interpreter sees no abs).
                Fun::Abs | Fun::Sqrt | Fun::Log => sig.push(sign(a)),
                Fun::Asin | Fun::Acos => sig.push(sign(1.0 - a.abs())),
                Fun::Tan => sig.push(sign(a.cos())),
                _ => {}
            }
            let v = f.apply(a);
            let propagated = if ea > 0.0 { f.slope(a) * ea } else { 0.0 };
            (v, propagated + 2.0 * U * v.abs())
        }
        Ast::Atan2(y, x) => {
            let (y, ey) = interpret(y, p, sig)?;
            let (x, ex) = interpret(x, p, sig)?;
            // The branch cut: atan2 jumps by 2π where y changes sign with x < 0.
            sig.push(if x < 0.0 { 2 * sign(y) } else { 3 });
            let r2 = x * x + y * y;
            if r2 == 0.0 || (y == 0.0 && x < 0.0) {
                // atan2(0, 0) is undefined, and on the cut the IEEE value (±π) depends on the
                // sign of a zero, which the simplifier need not keep (y·0 is +0).
                return None;
            }
            let v = y.atan2(x);
            (v, (x.abs() * ey + y.abs() * ex) / r2 + 2.0 * U * v.abs())
        }
    };
    (v.is_finite() && v.abs() <= HUGE && err.is_finite()).then_some((v, err))
}
