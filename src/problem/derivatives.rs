//! The derivatives the later stages take of the dynamics, taken once at validation: bounded in
//! size, and finite at the initial state.
//!
//! The model compiles `f`, `∂f/∂x`, `∂f/∂u` and the second derivatives `∂²f/∂z∂z` (z = (x, u));
//! in mechanics form `f` itself holds `∂a^{ij}/∂q` and `∂Π/∂q` (eq. 1), so `inverse_mass` and
//! `potential` are differentiated three times, `forces` and `[dynamics]` twice. Each level of
//! derivatives of each expression is built within [`DERIVED_SIZE_LIMIT`]: a short expression
//! whose derivatives swell (a long product, a deep nesting of functions) is an input error
//! here, named, instead of minutes and gigabytes later. The derivatives stay memoised in the
//! problem's context, so the model does not build them again.
//!
//! The direct solve linearises `f` at the straight-line guess, which starts at the initial
//! state: the first derivatives there (and the second derivatives of `inverse_mass` and
//! `potential`, which are the first derivatives of `f`) must be finite, as `f` itself must.

use super::error::shown;
use super::validate::Validator;
use super::*;
use crate::expr::{NonFinite, SizeExceeded, DERIVED_SIZE_LIMIT};
use std::collections::HashMap;

/// `1st`, `2nd`, `3rd`.
fn ordinal(k: usize) -> &'static str {
    match k {
        1 => "first",
        2 => "second",
        _ => "third",
    }
}

/// Builds every derivative the model needs of every function expression of the dynamics,
/// within [`DERIVED_SIZE_LIMIT`] per level, and checks the ones `∂f/∂(x, u)` is made of at the
/// initial state with the controls at the middle of their bounds.
pub(super) fn check_derivatives(
    v: &mut Validator,
    states: &[State],
    controls: &[Control],
    initial: &[f64],
) -> Result<(), ProblemError> {
    let variables: Vec<(SymbolId, &str)> = states
        .iter()
        .map(|s| (s.symbol, s.name.as_str()))
        .chain(controls.iter().map(|c| (c.symbol, c.name.as_str())))
        .collect();
    let mut values = v.values.clone();
    values.extend(states.iter().map(|s| s.symbol).zip(initial.iter().copied()));
    values.extend(controls.iter().map(|c| (c.symbol, 0.5 * (c.min + c.max))));
    let point: Vec<String> = states
        .iter()
        .zip(initial)
        .map(|(s, x)| format!("{} = {}", s.name, shown(*x)))
        .collect();
    for item in 0..v.located.len() {
        let (expr, order) = (v.located[item].expr, v.located[item].order);
        // (expression, the variables it was differentiated by)
        let mut level: Vec<(ExprId, Vec<usize>)> = vec![(expr, Vec::new())];
        for k in 1..=order {
            let previous = std::mem::take(&mut level);
            let built = v.ctx.within_limit(DERIVED_SIZE_LIMIT, |ctx| {
                let mut next = Vec::new();
                for (e, by) in &previous {
                    let free = ctx.free_symbols(*e);
                    // Mixed derivatives once: by non-decreasing variable index.
                    let from = by.last().copied().unwrap_or(0);
                    for (j, &(s, _)) in variables.iter().enumerate().skip(from) {
                        if !free.contains(&s) {
                            continue;
                        }
                        let d = ctx.derivative(*e, s);
                        if !ctx.is_zero(d) {
                            let mut path = by.clone();
                            path.push(j);
                            next.push((d, path));
                        }
                    }
                }
                next
            });
            level = built.map_err(|SizeExceeded { limit }| {
                let item = &v.located[item];
                v.src.error(item.span.clone(), format!(
                    "{} is too large to differentiate: its {} derivatives grow past {limit} nodes, the limit on the size of a derived expression; write it shorter (fewer factors, less nesting) or introduce a state for a part of it",
                    item.label, ordinal(k)
                ))
            })?;
            // ∂f/∂(x, u): first derivatives, and second ones of what eq. (1) differentiates.
            if k < order && v.located[item].at_start {
                check_finite(v, item, &level, &variables, &values, &point)?;
            }
        }
    }
    Ok(())
}

/// Every derivative in `level` finite at the point, or the error naming the first that is not.
fn check_finite(
    v: &Validator,
    item: usize,
    level: &[(ExprId, Vec<usize>)],
    variables: &[(SymbolId, &str)],
    values: &HashMap<SymbolId, f64>,
    point: &[String],
) -> Result<(), ProblemError> {
    for (d, by) in level {
        let value = v
            .ctx
            .evaluate(*d, &|s| values.get(&s).copied().unwrap_or(f64::NAN));
        if value.is_finite() {
            continue;
        }
        let item = &v.located[item];
        let by: Vec<&str> = by.iter().map(|&j| variables[j].1).collect();
        return Err(v.src.error(item.span.clone(), format!(
            "the derivative of {} with respect to {} is not finite ({value}) at the initial state ({}) with the controls at the middle of their bounds: the direct solve needs ∂f/∂x and ∂f/∂u there ({})",
            item.label,
            by.join(" and then "),
            point.join(", "),
            v.ctx
                .non_finite_cause(*d, &|s| values.get(&s).copied().unwrap_or(f64::NAN))
                .unwrap_or(NonFinite::Domain)
        )));
    }
    Ok(())
}
