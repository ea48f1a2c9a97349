//! Boundary data and reference values: `[initial]`, `[final]`, `[state_bounds]`, the control
//! values of `[guess]` and `[reference]` (its table in `reference.rs`), checked against the
//! declared names and against each other.

use super::error::shown;
use super::schema::{
    FinalEntry, NamedTable, RawBound, RawProblem, RawReference, RawReferenceSubsystem, Scalar,
};
use super::validate::{bound_pair, Role, Validator};
use super::*;
use toml::Spanned;

fn state_named(
    v: &Validator,
    name: &Spanned<String>,
    table: &str,
    states: &[State],
) -> Result<usize, ProblemError> {
    if let Some(i) = states.iter().position(|s| s.name == *name.get_ref()) {
        return Ok(i);
    }
    let what = match v.role_of(name.get_ref()) {
        Some(role) => format!("`{}` is {}, not a state", name.get_ref(), role.describe()),
        None => format!("unknown state `{}`", name.get_ref()),
    };
    let list: Vec<&str> = states.iter().map(|s| s.name.as_str()).collect();
    Err(v.src.error(
        name.span(),
        format!("{what} in {table}; states: {}", list.join(" ")),
    ))
}

pub(super) fn initial_state(
    v: &mut Validator,
    raw: &RawProblem,
    states: &[State],
) -> Result<Vec<f64>, ProblemError> {
    let mut initial = vec![None; states.len()];
    for (name, value) in raw.initial.get_ref() {
        let i = state_named(v, name, "[initial]", states)?;
        initial[i] = Some(v.constant(value, &format!("initial.{}", name.get_ref()))?);
    }
    let missing: Vec<&str> = states
        .iter()
        .zip(&initial)
        .filter(|(_, x)| x.is_none())
        .map(|(s, _)| s.name.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(v.src.error(
            raw.initial.span(),
            format!(
                "initial state missing for {} (every state is fixed at t = 0)",
                missing
                    .iter()
                    .map(|m| format!("`{m}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    Ok(initial.into_iter().map(|x| x.unwrap_or(0.0)).collect())
}

/// `[final]`: the fixed final value of each named state, and the terminal constraints of the
/// key `constraints` (see [`terminal_constraints`]).
pub(super) fn final_state(
    v: &mut Validator,
    raw: &RawProblem,
    states: &[State],
) -> Result<(Vec<Option<f64>>, Vec<TerminalConstraint>), ProblemError> {
    let mut fin = vec![None; states.len()];
    let mut periodic = Vec::new();
    let mut listed = None;
    for (name, value) in raw.final_state.get_ref() {
        match value.get_ref() {
            FinalEntry::Constraints(list) if name.get_ref() == "constraints" => {
                listed = Some((value.span(), list.clone()));
            }
            FinalEntry::Constraints(_) => {
                return Err(v.src.error(
                    value.span(),
                    format!(
                        "final.{} is an array; an array in [final] belongs to the key `constraints` (the terminal constraints), a state's final value is one number or expression",
                        name.get_ref()
                    ),
                ))
            }
            FinalEntry::Value(_) if name.get_ref() == "constraints" && v.role_of("constraints").is_none() => {
                return Err(v.src.error(
                    value.span(),
                    "final.constraints must be an array of expression strings, e.g. constraints = [\"x^2 + y^2 - 1\"]",
                ))
            }
            FinalEntry::Value(scalar) => {
                let i = state_named(v, name, "[final]", states)?;
                let spanned = Spanned::new(value.span(), scalar.clone());
                fin[i] = Some(v.constant(&spanned, &format!("final.{}", name.get_ref()))?);
            }
            FinalEntry::Periodic { value: x, modulo } => {
                let i = state_named(v, name, "[final]", states)?;
                let key = name.get_ref();
                let x = v.constant(x, &format!("final.{key}.value"))?;
                let period = v.constant(modulo, &format!("final.{key}.modulo"))?;
                if period <= 0.0 {
                    return Err(v.src.error(
                        modulo.span(),
                        format!("final.{key}.modulo must be a positive period, found {}", shown(period)),
                    ));
                }
                periodic.push((value.span(), PeriodicFinal { state: i, value: x, period }));
            }
        }
    }
    let mut terminal = match listed {
        Some((span, list)) => terminal_constraints(v, span, &list, states, &fin)?,
        None => Vec::new(),
    };
    for (span, p) in periodic {
        if fin.iter().filter(|x| x.is_some()).count() + terminal.len() + 1 > states.len() {
            return Err(v.src.error(
                span,
                format!("[final] gives more conditions than the {} states: the target is overdetermined", states.len()),
            ));
        }
        terminal.push(periodic_constraint(v, span, states, p));
    }
    if fin.iter().all(|x| x.is_none()) && terminal.is_empty() {
        return Err(v.src.error(
            raw.final_state.span(),
            "[final] fixes no state and gives no constraints: the minimum time would be zero; fix at least one final state or give `constraints`",
        ));
    }
    Ok((fin, terminal))
}

/// `[final] constraints`: each an equation `g(x(T)) = 0` in the states and parameters, which
/// must constrain a state left free in `[final]` (one that, with the fixed final values put
/// in, is constant is identically satisfied or can never hold), and no more of them, with the
/// fixed final states, than there are states.
fn terminal_constraints(
    v: &mut Validator,
    span: std::ops::Range<usize>,
    list: &[Spanned<String>],
    states: &[State],
    fin: &[Option<f64>],
) -> Result<Vec<TerminalConstraint>, ProblemError> {
    if list.is_empty() {
        return Err(v.src.error(
            span,
            "final.constraints is empty: give at least one equation g(x(T)) = 0, or leave the key out",
        ));
    }
    let fixed = fin.iter().filter(|x| x.is_some()).count();
    if fixed + list.len() > states.len() {
        return Err(v.src.error(
            span,
            format!(
                "[final] fixes {fixed} state(s) and gives {} constraint(s), more conditions than the {} states: the target is overdetermined",
                list.len(),
                states.len()
            ),
        ));
    }
    let mut out = Vec::new();
    for (j, text) in list.iter().enumerate() {
        let what = format!("final.constraints[{}]", j + 1);
        let value = Spanned::new(text.span(), Scalar::Expression(text.get_ref().clone()));
        let roles = [
            Role::State,
            Role::Coordinate,
            Role::Momentum,
            Role::Parameter,
        ];
        let expr = v.expression(&value, &what, &roles)?;
        if let Some(last) = v.located.last_mut() {
            last.at_start = false;
        }
        // With the fixed final values put in, a constraint must still depend on a free state.
        let mut with_fixed = std::collections::HashMap::new();
        for (s, x) in states.iter().zip(fin) {
            if let Some(x) = x {
                with_fixed.insert(s.symbol, v.ctx.number(*x));
            }
        }
        let reduced = v.ctx.substitute(expr, &with_fixed);
        let free = v.ctx.free_symbols(reduced);
        if !states.iter().any(|s| free.contains(&s.symbol)) {
            let values = &v.values;
            let g = v
                .ctx
                .evaluate(reduced, &|s| values.get(&s).copied().unwrap_or(f64::NAN));
            let why = if v.ctx.is_zero(expr) {
                "is identically zero: it constrains nothing".to_string()
            } else if g == 0.0 {
                "holds for every final state that [final] allows (it involves no free final state): it constrains nothing; remove it".to_string()
            } else if free_state(states, &v.ctx.free_symbols(expr)) {
                format!("cannot hold: with the final values fixed in [final] it equals {} ≠ 0 (it contradicts the fixed final state)", shown(g))
            } else {
                format!(
                    "involves no state and equals {} ≠ 0: it can never hold",
                    shown(g)
                )
            };
            return Err(v
                .src
                .error(text.span(), format!("{what} = `{}` {why}", text.get_ref())));
        }
        out.push(TerminalConstraint {
            expr,
            text: text.get_ref().clone(),
            periodic: None,
        });
    }
    Ok(out)
}

/// The terminal constraint `sin(π (x - v) / P) = 0` of a final value `v` modulo `P`: its zeros
/// are exactly the values `v + kP`, and its gradient `±π/P` there never vanishes, so the
/// target manifold's rows, multiplier and transversality (`λ(T) = μ ∂g/∂x`: a free `λ(T)`, as
/// for a fixed final value) apply unchanged.
fn periodic_constraint(
    v: &mut Validator,
    span: std::ops::Range<usize>,
    states: &[State],
    p: PeriodicFinal,
) -> TerminalConstraint {
    let x = v.ctx.symbol_expr(states[p.state].symbol);
    let value = v.ctx.number(p.value);
    let offset = v.ctx.sub(x, value);
    let angle = v.ctx.scale(offset, std::f64::consts::PI / p.period);
    let expr = v.ctx.call(crate::expr::Func::Sin, angle);
    v.located.push(super::validate::Located {
        expr,
        span,
        label: format!("final.{}", states[p.state].name),
        order: 2,
        at_start: false,
    });
    TerminalConstraint {
        expr,
        text: v.ctx.display(expr),
        periodic: Some(p),
    }
}

fn free_state(states: &[State], symbols: &[crate::expr::SymbolId]) -> bool {
    states.iter().any(|s| symbols.contains(&s.symbol))
}

/// The target is not the start: some state fixed in `[final]` has a final value other than its
/// initial one. When every one of them already has its final value at t = 0 the minimum time is
/// 0, which the free-final-time methods cannot represent (they would certify some T > 0).
/// States left free at t = T do not matter: a target that differs only in them is met at t = 0.
pub(super) fn check_target_differs_from_start(
    v: &Validator,
    raw: &RawProblem,
    states: &[State],
    initial: &[f64],
    fin: &[Option<f64>],
    terminal: &[TerminalConstraint],
) -> Result<(), ProblemError> {
    let mut met = Vec::new();
    for ((s, &x0), xf) in states.iter().zip(initial).zip(fin) {
        match xf {
            Some(xf) if *xf == x0 => met.push(format!("{} = {}", s.name, shown(x0))),
            Some(_) => return Ok(()),
            None => {}
        }
    }
    let mut values = v.values.clone();
    values.extend(states.iter().map(|s| s.symbol).zip(initial.iter().copied()));
    // The derivatives are within the size limit: `check_derivatives` ran first.
    let mut ctx = v.ctx.clone();
    for (j, c) in terminal.iter().enumerate() {
        // Met up to rounding: |g| within 1e-12 of its terms' size, `|∂g/∂xᵢ · xᵢ|` at x(0).
        let mut size = 0.0f64;
        for (s, &x0) in states.iter().zip(initial) {
            let d = ctx.derivative(c.expr, s.symbol);
            let slope = ctx.evaluate(d, &|s| values.get(&s).copied().unwrap_or(f64::NAN));
            size = size.max((slope * x0).abs());
        }
        let g = ctx.evaluate(c.expr, &|s| values.get(&s).copied().unwrap_or(f64::NAN));
        let met_by_rounding = g.abs() <= 1e-12 * size;
        if g != 0.0 && !met_by_rounding {
            return Ok(());
        }
        met.push(format!("constraints[{}] = {}", j + 1, shown(g)));
    }
    Err(v.src.error(
        raw.final_state.span(),
        format!(
            "the target equals the start: every {} at t = 0 ({}), so the minimum time is 0; fix a final state to a value other than its initial one",
            match terminal.is_empty() {
                true => "state fixed in [final] already has its final value",
                false => "condition of [final] already holds",
            },
            met.join(", ")
        ),
    ))
}

/// `[guess] controls`: a constant value per named control, within its bounds.
pub(super) fn guess_controls(
    v: &mut Validator,
    table: &NamedTable<Scalar>,
    controls: &[Control],
) -> Result<Vec<Option<f64>>, ProblemError> {
    let mut out = vec![None; controls.len()];
    for (name, value) in table {
        let Some(j) = controls.iter().position(|c| c.name == *name.get_ref()) else {
            let list: Vec<&str> = controls.iter().map(|c| c.name.as_str()).collect();
            return Err(v.src.error(
                name.span(),
                format!(
                    "unknown control `{}` in [guess] controls; controls: {}",
                    name.get_ref(),
                    list.join(" ")
                ),
            ));
        };
        let what = format!("guess.controls.{}", name.get_ref());
        let u = v.constant(value, &what)?;
        let c = &controls[j];
        if u < c.min || u > c.max {
            return Err(v.src.error(
                value.span(),
                format!(
                    "{what} = {} is outside the control's bounds [{}, {}]",
                    shown(u),
                    shown(c.min),
                    shown(c.max)
                ),
            ));
        }
        out[j] = Some(u);
    }
    Ok(out)
}

pub(super) fn state_bounds(
    v: &mut Validator,
    table: &NamedTable<RawBound>,
    states: &[State],
) -> Result<Vec<StateBound>, ProblemError> {
    let mut bounds = vec![StateBound::default(); states.len()];
    for (name, bound) in table {
        let i = state_named(v, name, "[state_bounds]", states)?;
        if let Some(norm) = &bound.get_ref().norm {
            return Err(v.src.error(
                norm.span(),
                format!("state_bounds.{}: `norm` bounds a group of controls in [controls]; a state bound is {{ min, max }}", name.get_ref()),
            ));
        }
        let (min, max) = bound_pair(v, bound, &format!("state_bounds.{}", name.get_ref()))?;
        if min.is_none() && max.is_none() {
            return Err(v.src.error(
                bound.span(),
                format!(
                    "state_bounds.{} gives neither `min` nor `max`",
                    name.get_ref()
                ),
            ));
        }
        bounds[i] = StateBound { min, max };
    }
    Ok(bounds)
}

pub(super) fn check_boundary_within_bounds(
    src: &SourceFile,
    raw: &RawProblem,
    states: &[State],
    bounds: &[StateBound],
    initial: &[f64],
    fin: &[Option<f64>],
) -> Result<(), ProblemError> {
    for (i, b) in bounds.iter().enumerate() {
        let outside = |x: f64| b.min.is_some_and(|m| x < m) || b.max.is_some_and(|m| x > m);
        let range = format!(
            "[{}, {}]",
            b.min.map_or("-inf".into(), shown),
            b.max.map_or("inf".into(), shown)
        );
        let name = &states[i].name;
        if outside(initial[i]) {
            let span = raw
                .initial
                .get_ref()
                .get(name.as_str())
                .map(|x| x.span())
                .unwrap_or(raw.initial.span());
            return Err(src.error(span, format!("initial.{name} = {} lies outside state_bounds.{name} = {range}: the problem is infeasible", shown(initial[i]))));
        }
        if let Some(x) = fin[i].filter(|&x| outside(x)) {
            let span = raw
                .final_state
                .get_ref()
                .get(name.as_str())
                .map(|x| x.span())
                .unwrap_or(raw.final_state.span());
            return Err(src.error(span, format!("final.{name} = {} lies outside state_bounds.{name} = {range}: the problem is infeasible", shown(x))));
        }
    }
    Ok(())
}

/// `[reference]`, with its optional `[reference.table]` checked against `states` and its
/// `structure` against `controls` (`grouped`: which are components of a norm group) and
/// `switching_times`.
pub(super) fn reference(
    v: &mut Validator,
    r: &RawReference,
    states: &[State],
    (controls, grouped, constrained): (&[Control], &[bool], bool),
) -> Result<Reference, ProblemError> {
    let final_time = match &r.final_time {
        Some(t) => {
            let value = v.constant(t, "reference.final_time")?;
            if value <= 0.0 {
                return Err(v.src.error(
                    t.span(),
                    format!(
                        "reference.final_time must be positive, found {}",
                        shown(value)
                    ),
                ));
            }
            Some(value)
        }
        None => None,
    };
    let tolerance = match &r.tolerance {
        Some(t) if !(t.get_ref().0 >= 0.0 && t.get_ref().0.is_finite()) => {
            return Err(v.src.error(
                t.span(),
                "reference.tolerance must be a finite number at least 0",
            ))
        }
        Some(t) => Some(t.get_ref().0),
        None => None,
    };
    let switching_times = switching_times(v, r, final_time)?;
    let mut subsystems = Vec::new();
    for (k, s) in r.subsystems.iter().enumerate() {
        subsystems.push(subsystem(v, k, s.get_ref(), final_time)?);
    }
    let table = match &r.table {
        Some(t) => Some(super::reference::table(v, t, states)?),
        None => None,
    };
    let structure = super::reference::structure(
        v,
        &r.structure,
        (controls, grouped, constrained),
        &switching_times,
    )?;
    Ok(Reference {
        source: r.source.clone(),
        final_time,
        tolerance,
        switching_times,
        structure,
        subsystems,
        note: r.note.clone(),
        table,
    })
}

/// `reference.switching_times`: per control, times strictly increasing inside (0, T).
fn switching_times(
    v: &mut Validator,
    r: &RawReference,
    final_time: Option<f64>,
) -> Result<IndexMap<String, Vec<f64>>, ProblemError> {
    let mut switching_times = IndexMap::new();
    for (name, times) in &r.switching_times {
        if v.role_of(name.get_ref()) != Some(Role::Control) {
            return Err(v.src.error(
                name.span(),
                format!(
                    "reference.switching_times.{}: `{}` is not a control",
                    name.get_ref(),
                    name.get_ref()
                ),
            ));
        }
        let mut list = Vec::new();
        for (k, t) in times.get_ref().iter().enumerate() {
            list.push(v.constant(
                t,
                &format!("reference.switching_times.{}[{k}]", name.get_ref()),
            )?);
        }
        let increasing = list.windows(2).all(|w| w[0] < w[1]);
        let inside = list
            .iter()
            .all(|&t| t > 0.0 && final_time.is_none_or(|tf| t < tf));
        if !increasing || !inside {
            return Err(v.src.error(
                times.span(),
                format!(
                    "reference.switching_times.{} must increase strictly and lie inside (0, {}), found {list:?}",
                    name.get_ref(),
                    final_time.map_or("T".to_string(), |t| t.to_string())
                ),
            ));
        }
        switching_times.insert(name.get_ref().clone(), list);
    }
    Ok(switching_times)
}

/// Entry `k` of `[[reference.subsystems]]`: a non-empty list of distinct states and a positive
/// minimum time no larger than the whole system's (which must bring these states to their
/// targets too).
fn subsystem(
    v: &mut Validator,
    k: usize,
    s: &RawReferenceSubsystem,
    overall: Option<f64>,
) -> Result<ReferenceSubsystem, ProblemError> {
    if s.states.get_ref().is_empty() {
        return Err(v.src.error(
            s.states.span(),
            format!("reference.subsystems[{k}].states is empty; list the states of the subsystem"),
        ));
    }
    let mut names: Vec<String> = Vec::new();
    for name in s.states.get_ref() {
        if !matches!(
            v.role_of(name.get_ref()),
            Some(Role::Coordinate | Role::Momentum | Role::State)
        ) {
            return Err(v.src.error(
                name.span(),
                format!("reference.subsystems: `{}` is not a state", name.get_ref()),
            ));
        }
        if names.contains(name.get_ref()) {
            return Err(v.src.error(
                name.span(),
                format!(
                    "reference.subsystems[{k}].states lists `{}` twice",
                    name.get_ref()
                ),
            ));
        }
        names.push(name.get_ref().clone());
    }
    let final_time = v.constant(&s.final_time, "reference.subsystems.final_time")?;
    if final_time <= 0.0 {
        return Err(v.src.error(
            s.final_time.span(),
            format!("reference.subsystems[{k}].final_time must be positive, found {final_time}"),
        ));
    }
    if let Some(overall) = overall.filter(|&t| final_time > t) {
        return Err(v.src.error(
            s.final_time.span(),
            format!(
                "reference.subsystems[{k}].final_time = {final_time} is larger than reference.final_time = {overall}: the whole system cannot reach its target before one of its subsystems"
            ),
        ));
    }
    Ok(ReferenceSubsystem {
        states: names,
        final_time,
    })
}
