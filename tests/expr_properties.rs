//! Property tests for the symbolic core (`rigid_tmin::expr`).
//!
//! Random expressions over `x, y, z` are generated as a small AST ([`Ast`]) that is printed in
//! two ways (fully parenthesised, and with the fewest parentheses the documented grammar
//! allows) and evaluated by an independent `f64` interpreter ([`direct`]) that also carries a
//! running bound on its own rounding error. The properties are:
//!
//! * canonical forms never change values: `Context::evaluate` of the parsed string agrees with
//!   the independent interpreter, both printings parse to the same node, and the algebraic
//!   identities `a - a = 0`, `a·b - b·a = 0`, `(a+b)² = a² + 2ab + b²` hold;
//! * `Context::derivative` agrees with central finite differences;
//! * a compiled `Tape` (the expression and its three partials) equals `Context::evaluate`;
//! * `display` round-trips through `parse_expression` to the same `ExprId`;
//! * `substitute` with the empty map is the identity (canonical forms are fix points) and a
//!   permutation of the symbols evaluates like the permuted point.
//!
//! The runs are deterministic (fixed seed, no failure-persistence files). For exploration set
//! `EXPR_PROPTEST_SEED` and/or `EXPR_PROPTEST_CASES`.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use rigid_tmin::expr::{Context, ExprId, SymbolId, TapeInput};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};

#[path = "support/random_expr.rs"]
mod random_expr;
use random_expr::*;

// ----- helpers --------------------------------------------------------------------------------

/// A context with `x, y, z` created first, and their symbol ids.
fn context() -> (Context, [SymbolId; 3]) {
    let mut c = Context::new();
    for n in NAMES {
        c.symbol(n);
    }
    let syms = NAMES.map(|n| c.symbol_id(n).expect("symbol just created"));
    (c, syms)
}

fn lower(c: &mut Context, ast: &Ast) -> Result<ExprId, TestCaseError> {
    let src = ast.full();
    c.parse_expression(&src)
        .map_err(|e| TestCaseError::fail(format!("`{src}` does not parse: {e}")))
}

fn value_at(c: &Context, e: ExprId, syms: &[SymbolId; 3], p: [f64; 3]) -> f64 {
    c.evaluate(e, &|s| {
        p[syms
            .iter()
            .position(|&t| t == s)
            .expect("only x, y, z occur")]
    })
}

/// Equal as IEEE values up to `rel` relative error; NaN equals NaN, infinities need equal signs.
fn same(a: f64, b: f64, rel: f64) -> bool {
    if a.is_nan() || b.is_nan() {
        return a.is_nan() && b.is_nan();
    }
    if a.is_infinite() || b.is_infinite() {
        return a == b;
    }
    (a - b).abs() <= rel * a.abs().max(b.abs())
}

fn config() -> Config {
    let env = |name: &str| std::env::var(name).ok().and_then(|s| s.parse::<u64>().ok());
    Config {
        cases: env("EXPR_PROPTEST_CASES").map_or(256, |n| n as u32),
        rng_seed: RngSeed::Fixed(env("EXPR_PROPTEST_SEED").unwrap_or(0x5eed_7a1e)),
        failure_persistence: None,
        max_global_rejects: 100_000,
        ..Config::default()
    }
}

fn run<S: Strategy>(strategy: S, test: impl Fn(S::Value) -> Result<(), TestCaseError>)
where
    S::Value: std::fmt::Debug,
{
    let mut runner = TestRunner::new(config());
    if let Err(e) = runner.run(&strategy, test) {
        panic!("{e}");
    }
}

struct Counter(AtomicUsize);

impl Counter {
    const fn new() -> Counter {
        Counter(AtomicUsize::new(0))
    }
    fn bump(&self) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }
    fn get(&self) -> usize {
        self.0.load(Ordering::Relaxed)
    }
}

/// Makes sure a property did not skip its way to success.
fn require_coverage(name: &str, checked: usize, possible: usize, min_fraction: f64) {
    eprintln!("{name}: {checked} of {possible} checks performed");
    assert!(
        checked as f64 >= min_fraction * possible as f64,
        "{name}: only {checked} of {possible} checks were performed (points skipped too often)"
    );
}

// ----- properties -----------------------------------------------------------------------------

/// Canonical forms never change values: the parsed (simplified) expression evaluates like the
/// independent interpreter of the string, and both printings of the AST parse to one node.
#[test]
fn simplification_preserves_values() {
    static CHECKED: Counter = Counter::new();
    run((ast(), points()), |(ast, pts)| {
        let (mut c, syms) = context();
        let e = lower(&mut c, &ast)?;
        let minimal = ast.minimal();
        let e_min = c
            .parse_expression(&minimal)
            .map_err(|err| TestCaseError::fail(format!("`{minimal}` does not parse: {err}")))?;
        prop_assert_eq!(
            e,
            e_min,
            "`{}` and `{}` parse to different nodes: `{}` vs `{}`",
            ast.full(),
            minimal,
            c.display(e),
            c.display(e_min)
        );
        for p in pts {
            let Some(d) = direct(&ast, p) else { continue };
            let got = value_at(&c, e, &syms, p);
            let tol = 64.0 * d.err + 4.0 * U * d.v.abs();
            prop_assert!(
                (got - d.v).abs() <= tol,
                "`{}` at {:?}: simplified `{}` gives {} but the string means {} (tol {:e})",
                minimal,
                p,
                c.display(e),
                got,
                d.v,
                tol
            );
            CHECKED.bump();
        }
        Ok(())
    });
    require_coverage(
        "simplification_preserves_values",
        CHECKED.get(),
        config().cases as usize * POINTS,
        0.4,
    );
}

/// `a - a` and `a·b - b·a` are the constant zero; `(a+b)² - (a² + 2ab + b²)` evaluates to ~0.
#[test]
fn algebraic_identities() {
    static CHECKED: Counter = Counter::new();
    run((ast(), ast(), points()), |(a_ast, b_ast, pts)| {
        let (mut c, syms) = context();
        let a = lower(&mut c, &a_ast)?;
        let b = lower(&mut c, &b_ast)?;
        // An expression holding a constant that is not finite (asin(2), 1/0) is NaN or ±inf
        // everywhere, and a constant NaN minus itself stays NaN by design: the identities
        // below are for expressions with a finite value at a generic point.
        let generic = |c: &Context, e: ExprId| c.evaluate(e, &|_| 0.37).is_finite();
        prop_assume!(generic(&c, a) && generic(&c, b));
        let a_minus_a = c.sub(a, a);
        prop_assert!(c.is_zero(a_minus_a), "a - a = `{}`", c.display(a_minus_a));
        let ab = c.mul(a, b);
        let ba = c.mul(b, a);
        let commutator = c.sub(ab, ba);
        prop_assert!(
            c.is_zero(commutator),
            "ab - ba = `{}`",
            c.display(commutator)
        );
        let a_plus_b = c.add(a, b);
        let b_plus_a = c.add(b, a);
        prop_assert_eq!(a_plus_b, b_plus_a, "a + b differs from b + a");
        let square = c.powf(a_plus_b, 2.0);
        let a2 = c.powf(a, 2.0);
        let b2 = c.powf(b, 2.0);
        let two_ab = c.scale(ab, 2.0);
        let expanded = c.sum(&[a2, two_ab, b2]);
        let residual = c.sub(square, expanded);
        for p in pts {
            let (Some(da), Some(db)) = (direct(&a_ast, p), direct(&b_ast, p)) else {
                continue;
            };
            let va = value_at(&c, a, &syms, p);
            let vb = value_at(&c, b, &syms, p);
            let r = value_at(&c, residual, &syms, p);
            let m = va.abs() + vb.abs();
            let tol = 128.0 * m * (da.err + db.err) + 16.0 * U * m * m + 1e-300;
            prop_assert!(
                r.abs() <= tol,
                "a = `{:?}`, b = `{:?}` at {:?}: (a+b)^2 - (a^2 + 2ab + b^2) = `{}` evaluates \
                 to {:e} (a = {}, b = {}, tol {:e})",
                a_ast,
                b_ast,
                p,
                c.display(residual),
                r,
                va,
                vb,
                tol
            );
            CHECKED.bump();
        }
        Ok(())
    });
    require_coverage(
        "algebraic_identities",
        CHECKED.get(),
        config().cases as usize * POINTS,
        0.25,
    );
}

/// A central difference of the independent interpreter along coordinate `i`:
/// `(derivative estimate, bound on its rounding noise)`, or `None` when a point is unusable or
/// a kink / branch cut lies within the stencil.
fn central_difference(ast: &Ast, p: [f64; 3], i: usize, h: f64, sig: &[i8]) -> Option<(f64, f64)> {
    let mut plus = p;
    plus[i] += h;
    let mut minus = p;
    minus[i] -= h;
    if sig.contains(&0) {
        return None; // exactly on a kink or a domain edge: e.g. sqrt(y - y/x) at y = 0
    }
    let fp = direct(ast, plus)?;
    let fm = direct(ast, minus)?;
    if fp.sig != sig || fm.sig != sig {
        return None;
    }
    let step = plus[i] - minus[i];
    Some(((fp.v - fm.v) / step, (fp.err + fm.err) / step))
}

/// `Context::derivative` agrees with central finite differences.
#[test]
fn derivative_matches_finite_differences() {
    static CHECKED: Counter = Counter::new();
    static NONTRIVIAL: Counter = Counter::new();
    run((ast(), points()), |(ast, pts)| {
        let (mut c, syms) = context();
        let f = lower(&mut c, &ast)?;
        let d = syms.map(|s| c.derivative(f, s));
        for p in pts {
            let Some(f0) = direct(&ast, p) else { continue };
            for i in 0..3 {
                let h = 1e-5 * p[i].abs().max(1.0);
                let Some((d1, _)) = central_difference(&ast, p, i, h, &f0.sig) else {
                    continue;
                };
                let Some((d2, noise)) = central_difference(&ast, p, i, 0.5 * h, &f0.sig) else {
                    continue;
                };
                let scale = d2.abs().max(1.0);
                // h and h/2 disagreeing signals a kink, a cusp or too much curvature; a noise
                // bound that large means the difference quotient is meaningless.
                if (d1 - d2).abs() > 1e-4 * scale || noise > 1e-4 * scale {
                    continue;
                }
                let exact = value_at(&c, d[i], &syms, p);
                // Truncation error of the h/2 quotient is ≈ |d1 - d2| / 3.
                let tol = 1e-5 * scale + 2.0 * (d1 - d2).abs() + 4.0 * noise;
                prop_assert!(
                    (exact - d2).abs() <= tol,
                    "`{:?}` at {:?}: d/d{} = `{}` evaluates to {} but the central difference \
                     gives {} (h: {}, h/2: {}, tol {:e})",
                    ast,
                    p,
                    NAMES[i],
                    c.display(d[i]),
                    exact,
                    d2,
                    d1,
                    d2,
                    tol
                );
                CHECKED.bump();
                if exact != 0.0 {
                    NONTRIVIAL.bump();
                }
            }
        }
        Ok(())
    });
    let possible = config().cases as usize * POINTS * 3;
    require_coverage(
        "derivative_matches_finite_differences",
        CHECKED.get(),
        possible,
        0.3,
    );
    require_coverage(
        "derivative_matches_finite_differences (non-zero derivative)",
        NONTRIVIAL.get(),
        possible,
        0.15,
    );
}

/// A tape of `[f, ∂f/∂x, ∂f/∂y, ∂f/∂z]` evaluates like `Context::evaluate` of each output, at
/// every point (no point is skipped: NaN must match NaN); `jacobian` lists the non-zero partials.
#[test]
fn tape_matches_tree_evaluation() {
    run((ast(), points()), |(ast, pts)| {
        let (mut c, syms) = context();
        let f = lower(&mut c, &ast)?;
        let d = syms.map(|s| c.derivative(f, s));
        let outputs = [f, d[0], d[1], d[2]];
        let slot = |s: SymbolId| syms.iter().position(|&t| t == s).map(TapeInput::Slot);
        let tape = c
            .compile(&outputs, 3, &slot)
            .map_err(|s| TestCaseError::fail(format!("unbound symbol {s:?}")))?;
        prop_assert_eq!(tape.n_outputs(), 4);
        for p in pts {
            let got = tape.evaluate_to_vec(&p);
            for (k, &e) in outputs.iter().enumerate() {
                let want = value_at(&c, e, &syms, p);
                prop_assert!(
                    same(got[k], want, 1e-12),
                    "`{:?}` at {:?}: output {} `{}`: tape {} vs evaluate {}",
                    ast,
                    p,
                    k,
                    c.display(e),
                    got[k],
                    want
                );
            }
        }
        let jac = c.jacobian(&[f], &syms);
        prop_assert!(jac.rows.iter().all(|&r| r == 0));
        for (j, &dj) in d.iter().enumerate() {
            match jac.cols.iter().position(|&col| col == j) {
                Some(k) => {
                    prop_assert_eq!(jac.entries[k], dj, "jacobian entry for {}", NAMES[j]);
                    prop_assert!(!c.is_zero(dj));
                }
                None => prop_assert!(c.is_zero(dj), "jacobian omits non-zero d/d{}", NAMES[j]),
            }
        }
        Ok(())
    });
}

/// `display` prints strings that parse back to the very same node (for the expression and its
/// partial derivatives, which exercise more canonical shapes). Values are compared first, so a
/// printing that changes the meaning is reported as such rather than as a mere node mismatch.
#[test]
fn display_round_trips() {
    run((ast(), points()), |(ast, pts)| {
        let (mut c, syms) = context();
        let f = lower(&mut c, &ast)?;
        let d = syms.map(|s| c.derivative(f, s));
        for e in [f, d[0], d[1], d[2]] {
            let printed = c.display(e);
            let again = c.parse_expression(&printed).map_err(|err| {
                TestCaseError::fail(format!("display `{printed}` does not parse: {err}"))
            })?;
            for &p in &pts {
                let (v, w) = (value_at(&c, e, &syms, p), value_at(&c, again, &syms, p));
                // Loose on purpose: a different node may round differently; the node check
                // below is the strict one.
                let close = if v.is_finite() && w.is_finite() {
                    (v - w).abs() <= 1e-9 * (1.0 + v.abs().max(w.abs()))
                } else {
                    same(v, w, 0.0)
                };
                prop_assert!(
                    close,
                    "`{}` (from `{:?}`) reparsed as `{}` evaluates to {} instead of {} at {:?}",
                    printed,
                    ast,
                    c.display(again),
                    w,
                    v,
                    p
                );
            }
            prop_assert_eq!(
                again,
                e,
                "`{}` (from `{:?}`) parses back as a different node, printed `{}`",
                printed,
                ast,
                c.display(again)
            );
        }
        Ok(())
    });
}

/// Substituting nothing rebuilds the same node (canonical forms are fix points of the
/// simplifying constructors); substituting a permutation of the symbols evaluates like the
/// expression at the permuted point.
#[test]
fn substitution_is_consistent() {
    static CHECKED: Counter = Counter::new();
    run((ast(), points()), |(ast, pts)| {
        let (mut c, syms) = context();
        let f = lower(&mut c, &ast)?;
        let same_f = c.substitute(f, &HashMap::new());
        prop_assert_eq!(
            same_f,
            f,
            "`{}` is rebuilt as `{}`",
            c.display(f),
            c.display(same_f)
        );
        let ex = syms.map(|s| c.symbol_expr(s));
        // x -> y, y -> z, z -> x
        let map = HashMap::from([(syms[0], ex[1]), (syms[1], ex[2]), (syms[2], ex[0])]);
        let g = c.substitute(f, &map);
        for p in pts {
            let q = [p[1], p[2], p[0]];
            let Some(d) = direct(&ast, q) else { continue };
            let got = value_at(&c, g, &syms, p);
            let tol = 64.0 * d.err + 4.0 * U * d.v.abs();
            prop_assert!(
                (got - d.v).abs() <= tol,
                "`{:?}` with x->y, y->z, z->x is `{}`, which gives {} at {:?}, not {}",
                ast,
                c.display(g),
                got,
                p,
                d.v
            );
            CHECKED.bump();
        }
        Ok(())
    });
    require_coverage(
        "substitution_is_consistent",
        CHECKED.get(),
        config().cases as usize * POINTS,
        0.4,
    );
}
