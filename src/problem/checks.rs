//! Consistency checks of the dynamics: symmetry and positive definiteness of `a^{ij}`, every
//! control entering the dynamics, and finiteness of every expression at the initial state.

use super::schema::{RawMatrix, RawProblem};
use super::validate::Validator;
use super::*;
use crate::expr::NonFinite;
use std::collections::HashSet;
use toml::Spanned;

/// Every control must appear in some equation of the dynamics (`forces` in mechanics form, the
/// `[dynamics]` right-hand sides in general form): one that appears in none has no effect, and
/// its Pontryagin switching function would vanish identically. So must one whose symbol
/// appears only in terms that cancel (`sin(w)^2 + cos(w)^2 - 1`): every `∂fᵢ/∂u` vanishes at
/// every sample point, exactly or by cancellation of its terms
/// ([`crate::expr::Context::vanishes_numerically`]).
pub(super) fn check_controls_used(
    v: &mut Validator,
    names: &[Spanned<String>],
    form: &Form,
    controls: &[Control],
) -> Result<(), ProblemError> {
    let equations = match form {
        Form::Mechanics(m) => &m.forces,
        Form::General { rhs } => rhs,
    };
    let used: HashSet<SymbolId> = equations
        .iter()
        .flat_map(|&e| v.ctx.free_symbols(e))
        .collect();
    for (control, name) in controls.iter().zip(names) {
        if !used.contains(&control.symbol) {
            return Err(v.src.error(
                name.span(),
                format!(
                    "control `{}` appears in no equation of the dynamics; remove it or use it",
                    control.name
                ),
            ));
        }
        let partials: Vec<ExprId> = equations
            .iter()
            .map(|&e| v.ctx.derivative(e, control.symbol))
            .collect();
        if cancels_everywhere(v, &partials) {
            return Err(v.src.error(
                name.span(),
                format!(
                    "control `{}` appears in the dynamics only in terms that cancel: every ∂f/∂{} vanishes at the sample points (an identity such as sin(w)^2 + cos(w)^2 = 1?), so it has no effect; remove it or use it",
                    control.name, control.name
                ),
            ));
        }
    }
    Ok(())
}

/// The value of symbol `s` at sample point `k`: a parameter's own value, else a number that
/// differs between symbols and points.
fn sample_value(v: &Validator, s: SymbolId, k: usize) -> f64 {
    v.values
        .get(&s)
        .copied()
        .unwrap_or(0.37 + 0.61 * (k as f64) + 0.13 * s.index() as f64)
}

/// Whether every expression of `partials` vanishes (exactly or by cancellation) at each of a
/// few sample points where they can be evaluated, with at least two such points.
fn cancels_everywhere(v: &Validator, partials: &[ExprId]) -> bool {
    let mut usable = 0;
    for k in 0..6 {
        let sample = |s: SymbolId| sample_value(v, s, k);
        let values: Vec<(f64, bool)> = partials
            .iter()
            .map(|&d| {
                (
                    v.ctx.evaluate(d, &sample),
                    v.ctx.vanishes_numerically(d, &sample),
                )
            })
            .collect();
        if values.iter().any(|(x, _)| !x.is_finite()) {
            continue;
        }
        if values.iter().any(|&(_, zero)| !zero) {
            return false;
        }
        usable += 1;
    }
    usable >= 2
}

/// `a^{ij} = a^{ji}` of the matrix `key` (`mass` or `inverse_mass`): identical canonical forms,
/// or equal values at a few sample points.
pub(super) fn check_symmetric(
    v: &Validator,
    raw: &RawMatrix,
    key: &str,
    a: &[Vec<ExprId>],
) -> Result<(), ProblemError> {
    let rows = raw.get_ref();
    for i in 0..a.len() {
        for j in (i + 1)..a.len() {
            let (x, y) = (a[i][j], a[j][i]);
            if x == y {
                continue;
            }
            let mut differs = None;
            for k in 0..4 {
                let sample = |s: SymbolId| sample_value(v, s, k);
                let (vx, vy) = (v.ctx.evaluate(x, &sample), v.ctx.evaluate(y, &sample));
                if vx.is_finite()
                    && vy.is_finite()
                    && (vx - vy).abs() > 1e-12 * (1.0 + vx.abs().max(vy.abs()))
                {
                    differs = Some((vx, vy));
                    break;
                }
            }
            if let Some((vx, vy)) = differs {
                return Err(v.src.error(
                    rows[j].get_ref()[i].span(),
                    format!(
                        "{key} is not symmetric: [{i}][{j}] = `{}` but [{j}][{i}] = `{}` (values {vx} and {vy} at a sample point)",
                        v.ctx.display(x),
                        v.ctx.display(y)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Every expression of the dynamics must be finite at the initial state with the controls at
/// the middle of their bounds: this catches `1/0`, `log(0)` and the like with their place.
pub(super) fn check_finite_at_initial_state(
    v: &Validator,
    states: &[State],
    controls: &[Control],
    initial: &[f64],
) -> Result<(), ProblemError> {
    let mut values = v.values.clone();
    for (s, x) in states.iter().zip(initial) {
        values.insert(s.symbol, *x);
    }
    for c in controls {
        values.insert(c.symbol, 0.5 * (c.min + c.max));
    }
    for item in v.located.iter().filter(|item| item.at_start) {
        let value = v
            .ctx
            .evaluate(item.expr, &|s| values.get(&s).copied().unwrap_or(f64::NAN));
        if !value.is_finite() {
            let point: Vec<String> = states
                .iter()
                .zip(initial)
                .map(|(s, x)| format!("{} = {}", s.name, super::error::shown(*x)))
                .collect();
            return Err(v.src.error(item.span.clone(), format!(
                "{} is not finite ({value}) at the initial state ({}) with the controls at the middle of their bounds: {}",
                item.label,
                point.join(", "),
                v.ctx
                    .non_finite_cause(item.expr, &|s| values.get(&s).copied().unwrap_or(f64::NAN))
                    .unwrap_or(NonFinite::Domain)
            )));
        }
    }
    Ok(())
}

/// `a^{ij}(q⁰)` must be positive definite (it is the inverse of a mass matrix).
pub(super) fn check_positive_definite(
    v: &Validator,
    raw: &RawProblem,
    m: &Mechanics,
    states: &[State],
    initial: &[f64],
) -> Result<(), ProblemError> {
    let mut values = v.values.clone();
    for (s, x) in states.iter().zip(initial) {
        values.insert(s.symbol, *x);
    }
    let n = m.inverse_mass.len();
    let mut a: Vec<Vec<f64>> = m
        .inverse_mass
        .iter()
        .map(|row| {
            row.iter()
                .map(|&e| {
                    v.ctx
                        .evaluate(e, &|s| values.get(&s).copied().unwrap_or(0.0))
                })
                .collect()
        })
        .collect();
    // Cholesky factorisation in place; a non-positive pivot means not positive definite.
    for j in 0..n {
        let d = a[j][j] - a[j][..j].iter().map(|x| x * x).sum::<f64>();
        if d <= 0.0 || !d.is_finite() {
            let mech = raw.mechanics.as_ref().map(|x| x.get_ref());
            let span = mech
                .and_then(|x| x.mass.as_ref().or(x.inverse_mass.as_ref()))
                .map_or(0..0, |x| x.span());
            let what = match m.given {
                MassMatrix::Mass => "mass is not positive definite at the initial state (Cholesky pivot {j} of its inverse is",
                MassMatrix::Inverse => "inverse_mass is not positive definite at the initial state (Cholesky pivot {j} is",
            }
            .replace("{j}", &j.to_string());
            return Err(v.src.error(span, format!("{what} {d:.3e}); it must be positive definite: the kinetic energy ½ q'ᵀ M q' is positive")));
        }
        let d = d.sqrt();
        a[j][j] = d;
        for i in (j + 1)..n {
            let s = a[i][j] - (0..j).map(|k| a[i][k] * a[j][k]).sum::<f64>();
            a[i][j] = s / d;
        }
    }
    Ok(())
}
