//! From the raw TOML tables to a validated [`Problem`]: names, expressions, bounds and boundary
//! data are checked, and every error points at its place in the file.

use super::boundary::{
    check_boundary_within_bounds, check_target_differs_from_start, final_state, initial_state,
    reference, state_bounds,
};
use super::checks::{
    check_controls_used, check_finite_at_initial_state, check_positive_definite, check_symmetric,
};
use super::derivatives::check_derivatives;
use super::error::shown;
use super::inverse::symbolic_inverse;
use super::path::path_constraints;
use super::schema::{RawBound, RawMatrix, RawMechanics, RawProblem, Scalar};
use super::toml_errors::toml_error;
use super::validate_sections::{
    declare_parameters, positive_final_time_guess, solver_table, system_form,
    transcription_intervals,
};
use super::*;
use crate::expr::{parse, ExprError, Func, NonFinite};
use std::collections::{HashMap, HashSet};
use std::ops::Range;
use toml::Spanned;

/// What a name stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Role {
    Parameter,
    Coordinate,
    Momentum,
    State,
    Control,
    /// The label of a norm group (`[controls] thrust = { norm = [...] }`): a name of the
    /// file, so that it cannot also be `t`, a state or one of its own components.
    NormGroup,
}

impl Role {
    pub(super) fn describe(self) -> &'static str {
        match self {
            Role::Parameter => "a parameter",
            Role::Coordinate => "a coordinate",
            Role::Momentum => "a momentum",
            Role::State => "a state",
            Role::Control => "a control",
            Role::NormGroup => "a norm group",
        }
    }

    fn plural(self) -> &'static str {
        match self {
            Role::Parameter => "parameters",
            Role::Coordinate => "coordinates",
            Role::Momentum => "momenta",
            Role::State => "states",
            Role::Control => "controls",
            Role::NormGroup => "norm groups",
        }
    }
}

pub(super) struct Declared {
    pub(super) role: Role,
    pub(super) expr: ExprId,
    /// Byte offset of the declaration (its line is found only for a message: finding it for
    /// every name would make validation quadratic in the file's length).
    pub(super) offset: usize,
}

/// An expression of the problem with its place, for the finiteness check at the end.
pub(super) struct Located {
    pub(super) expr: ExprId,
    pub(super) span: Range<usize>,
    pub(super) label: String,
    /// How often the model differentiates it (see [`super::derivatives`]).
    pub(super) order: usize,
    /// Whether it (and its derivatives) must be finite at the initial state: false for a
    /// terminal constraint, which is evaluated only at x(T).
    pub(super) at_start: bool,
}

pub(super) struct Validator<'a> {
    pub(super) src: &'a SourceFile,
    pub(super) ctx: Context,
    pub(super) names: IndexMap<String, Declared>,
    pub(super) values: HashMap<SymbolId, f64>,
    pub(super) located: Vec<Located>,
    /// Parameters not yet declared (for the message when one is used too early).
    pub(super) pending_parameters: HashSet<String>,
    /// The parameter whose value is being read (for the message when it uses itself).
    pub(super) defining: Option<String>,
}

fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Names of the columns and series the tool writes beside the states and controls: `t` the
/// time, `T` the final time, `H` Pontryagin's function (`trajectory.csv`, `indirect.csv`,
/// `switching_functions`, the reference comparison). A state or control so named would give
/// two columns of one name.
const OUTPUT_COLUMNS: [&str; 3] = ["t", "T", "H"];

fn is_reserved(name: &str) -> bool {
    name == "pi"
        || name == "sqrt"
        || name == "atan2"
        || name == "lambda0"
        || name.starts_with("lambda_")
        || name.starts_with("nu_")
        || Func::ALL.iter().any(|(_, n)| *n == name)
}

impl<'a> Validator<'a> {
    pub(super) fn declare(
        &mut self,
        name: &Spanned<String>,
        role: Role,
    ) -> Result<SymbolId, ProblemError> {
        let text = name.get_ref();
        let span = name.span();
        if !is_identifier(text) {
            return Err(self.src.error(
                span,
                format!("`{text}` is not a valid name for {}: use letters, digits and `_`, starting with a letter or `_`", role.describe()),
            ));
        }
        if is_reserved(text) {
            return Err(self.src.error(
                span,
                format!("`{text}` is reserved (a constant, a function, or a costate name: lambda0, lambda_*, nu_*); choose another name for {}", role.describe()),
            ));
        }
        if role != Role::Parameter && OUTPUT_COLUMNS.contains(&text.as_str()) {
            return Err(self.src.error(
                span,
                format!("`{text}` is reserved for an output column (t the time, T the final time, H Pontryagin's function); choose another name for {}", role.describe()),
            ));
        }
        if let Some(previous) = self.names.get(text) {
            return Err(self.src.error(
                span,
                format!(
                    "name `{text}` is used twice: as {} (line {}) and as {}",
                    previous.role.describe(),
                    self.src.line_column(previous.offset).0,
                    role.describe()
                ),
            ));
        }
        let expr = self.ctx.symbol(text);
        let symbol = self.ctx.as_symbol(expr).expect("a symbol node");
        self.names.insert(
            text.clone(),
            Declared {
                role,
                expr,
                offset: span.start,
            },
        );
        Ok(symbol)
    }

    /// The declared names an expression with these roles may use, for error messages.
    fn known_names(names: &IndexMap<String, Declared>, allowed: &[Role]) -> String {
        let mut names: Vec<&str> = names
            .iter()
            .filter(|(_, d)| allowed.contains(&d.role))
            .map(|(n, _)| n.as_str())
            .collect();
        names.push("pi");
        names.join(" ")
    }

    /// Builds an expression whose names may only have the given roles, and records it for the
    /// finiteness check at the initial state.
    pub(super) fn expression(
        &mut self,
        value: &Spanned<Scalar>,
        what: &str,
        allowed: &[Role],
    ) -> Result<ExprId, ProblemError> {
        let expr = self.build(value, what, allowed)?;
        // An expression of the coordinates alone (inverse_mass, potential) is differentiated
        // once in eq. (1) before the model's two derivatives of f; every other one twice.
        let of_configuration = !allowed
            .iter()
            .any(|r| matches!(r, Role::Momentum | Role::State | Role::Control));
        self.located.push(Located {
            expr,
            span: value.span(),
            label: what.to_string(),
            order: if of_configuration { 3 } else { 2 },
            at_start: true,
        });
        Ok(expr)
    }

    /// Builds an expression whose names may only have the given roles.
    fn build(
        &mut self,
        value: &Spanned<Scalar>,
        what: &str,
        allowed: &[Role],
    ) -> Result<ExprId, ProblemError> {
        let span = value.span();
        let text = match value.get_ref() {
            Scalar::Number(v) => return Ok(self.ctx.number(*v)),
            Scalar::Expression(text) => text,
        };
        let at = |e: &ExprError| {
            let start = self.src.offset_in_string(&span, e.span.start);
            start..start + 1
        };
        let ast =
            parse(text).map_err(|e| self.src.error(at(&e), format!("in {what}: {}", e.message)))?;
        let pending = &self.pending_parameters;
        let plurals: Vec<&str> = allowed.iter().map(|r| r.plural()).collect();
        let allowed_text = match plurals.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
            _ => plurals.join(""),
        };
        let names = &self.names;
        let known = || Self::known_names(names, allowed);
        let defining = self.defining.as_deref();
        let mut resolve = |name: &str, s: crate::expr::Span| {
            match names.get(name) {
            None if defining == Some(name) => Err(ExprError {
                span: s,
                message: format!("`{name}` is used in its own definition; {what} may use only the parameters above it"),
            }),
            None if pending.contains(name) => Err(ExprError {
                span: s,
                message: format!("`{name}` is a parameter defined further down; {what} may use only the parameters above it"),
            }),
            None => Err(ExprError {
                span: s,
                message: format!("unknown symbol `{name}` in {what}; known: {}", known()),
            }),
            Some(d) if !allowed.contains(&d.role) => Err(ExprError {
                span: s,
                message: format!(
                    "`{name}` is {}, but {what} may use only {allowed_text}",
                    d.role.describe()
                ),
            }),
            Some(d) => Ok(d.expr),
        }
        };
        self.ctx
            .lower(&ast, &mut resolve)
            .map_err(|e| self.src.error(at(&e), e.message.clone()))
    }

    /// A constant: a number or an expression of parameters, evaluated now.
    pub(super) fn constant(
        &mut self,
        value: &Spanned<Scalar>,
        what: &str,
    ) -> Result<f64, ProblemError> {
        // A TOML `nan` or `inf` is written, not computed: no operation is to blame.
        if let Scalar::Number(x) = value.get_ref() {
            if !x.is_finite() {
                return Err(self.src.error(
                    value.span(),
                    format!("{what} is written as `{x}`, which is not a finite number"),
                ));
            }
        }
        let e = self.build(value, what, &[Role::Parameter])?;
        let values = &self.values;
        let v = self
            .ctx
            .evaluate(e, &|s| values.get(&s).copied().unwrap_or(f64::NAN));
        if !v.is_finite() {
            return Err(self.src.error(
                value.span(),
                format!(
                    "{what} is not a finite number (it evaluates to {v}: {})",
                    self.ctx
                        .non_finite_cause(e, &|s| values.get(&s).copied().unwrap_or(f64::NAN))
                        .unwrap_or(NonFinite::Domain)
                ),
            ));
        }
        Ok(v)
    }

    pub(super) fn role_of(&self, name: &str) -> Option<Role> {
        self.names.get(name).map(|d| d.role)
    }
}

/// `text` with its control characters (a newline, an escape sequence) written as Rust escapes
/// (`\n`, `\u{1b}`), so that a name printed in a heading or on a terminal is one visible line.
fn escape_control_characters(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_debug().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// `1 row`, `3 rows`.
fn count(n: usize, singular: &str, plural: &str) -> String {
    format!("{n} {}", if n == 1 { singular } else { plural })
}

pub(super) fn validate(src: &SourceFile) -> Result<Problem, ProblemError> {
    let raw: RawProblem = toml::from_str(&src.text).map_err(|e| toml_error(src, e))?;
    let mut v = Validator {
        src,
        ctx: Context::new(),
        names: IndexMap::new(),
        values: HashMap::new(),
        located: Vec::new(),
        pending_parameters: raw.parameters.keys().map(|k| k.get_ref().clone()).collect(),
        defining: None,
    };
    if raw.name.get_ref().trim().is_empty() {
        return Err(src.error(raw.name.span(), "`name` must not be empty"));
    }

    let parameters = declare_parameters(&mut v, &raw)?;

    let states = declare_states(&mut v, &raw)?;
    let (controls, norm_groups, control_names) = super::controls::declare(&mut v, &raw.controls)?;

    let form = system_form(&mut v, &raw)?;
    check_controls_used(&mut v, &control_names, &form, &controls)?;
    super::controls::check_norm_groups_affine(
        &mut v,
        &norm_groups,
        &controls,
        &control_names,
        &form,
    )?;

    let initial = initial_state(&mut v, &raw, &states)?;
    let (final_state, terminal) = final_state(&mut v, &raw, &states)?;
    let state_bounds = state_bounds(&mut v, &raw.state_bounds, &states)?;
    check_boundary_within_bounds(src, &raw, &states, &state_bounds, &initial, &final_state)?;
    let path_constraints = path_constraints(&mut v, &raw, &states, (&initial, &final_state))?;

    let guess_final_time = positive_final_time_guess(&mut v, &raw)?;
    let guess_controls = super::boundary::guess_controls(&mut v, &raw.guess.controls, &controls)?;
    let intervals = transcription_intervals(src, &raw)?;
    // A boundary arc of `[reference] structure` needs a state constraint to ride.
    let constrained =
        !path_constraints.is_empty() || state_bounds.iter().any(|b| *b != StateBound::default());
    let reference = published_reference(
        &mut v,
        &raw,
        &states,
        (&controls, &norm_groups, constrained),
    )?;
    let solver = solver_table(src, &raw);

    check_finite_at_initial_state(&v, &states, &controls, &initial)?;
    check_derivatives(&mut v, &states, &controls, &initial)?;
    check_target_differs_from_start(&v, &raw, &states, &initial, &final_state, &terminal)?;
    if let Form::Mechanics(m) = &form {
        check_positive_definite(&v, &raw, m, &states, &initial)?;
    }

    Ok(Problem {
        name: escape_control_characters(raw.name.get_ref()),
        description: raw.description.clone().unwrap_or_default(),
        path: src.path.clone(),
        context: v.ctx,
        parameters,
        states,
        controls,
        norm_groups,
        form,
        state_bounds,
        path_constraints,
        initial,
        final_state,
        terminal,
        guess_final_time,
        guess_controls,
        intervals,
        reference,
        solver,
    })
}

fn declare_states(v: &mut Validator, raw: &RawProblem) -> Result<Vec<State>, ProblemError> {
    let src = v.src;
    let mut states = Vec::new();
    match (&raw.mechanics, &raw.dynamics) {
        (Some(_), Some(d)) => {
            return Err(src.error(
                d.span(),
                "both [mechanics] and [dynamics] are given; a problem has exactly one of them",
            ));
        }
        (None, None) => {
            return Err(src.error_without_location(
                "neither [mechanics] nor [dynamics] is given; a problem needs exactly one of them",
            ));
        }
        (Some(m), None) => {
            let mech = m.get_ref();
            if mech.coordinates.is_empty() {
                return Err(src.error(m.span(), "[mechanics] needs at least one coordinate"));
            }
            if mech.momenta.len() != mech.coordinates.len() {
                return Err(src.error(
                    m.span(),
                    format!(
                        "[mechanics] has {} but {}; give one momentum per coordinate",
                        count(mech.coordinates.len(), "coordinate", "coordinates"),
                        count(mech.momenta.len(), "momentum", "momenta")
                    ),
                ));
            }
            for (names, kind, role) in [
                (&mech.coordinates, StateKind::Coordinate, Role::Coordinate),
                (&mech.momenta, StateKind::Momentum, Role::Momentum),
            ] {
                for name in names {
                    let symbol = v.declare(name, role)?;
                    states.push(State {
                        name: name.get_ref().clone(),
                        symbol,
                        kind,
                    });
                }
            }
        }
        (None, Some(d)) => {
            if d.get_ref().is_empty() {
                return Err(src.error(d.span(), "[dynamics] needs at least one state"));
            }
            for name in d.get_ref().keys() {
                let symbol = v.declare(name, Role::State)?;
                states.push(State {
                    name: name.get_ref().clone(),
                    symbol,
                    kind: StateKind::General,
                });
            }
        }
    }
    Ok(states)
}

pub(super) fn bound_pair(
    v: &mut Validator,
    bound: &Spanned<RawBound>,
    what: &str,
) -> Result<(Option<f64>, Option<f64>), ProblemError> {
    let b = bound.get_ref();
    let min = match &b.min {
        Some(m) => Some(v.constant(m, &format!("{what}.min"))?),
        None => None,
    };
    let max = match &b.max {
        Some(m) => Some(v.constant(m, &format!("{what}.max"))?),
        None => None,
    };
    if let (Some(lo), Some(hi)) = (min, max) {
        if lo > hi {
            return Err(v.src.error(
                bound.span(),
                format!(
                    "{what}: min = {} is greater than max = {}",
                    shown(lo),
                    shown(hi)
                ),
            ));
        }
    }
    Ok((min, max))
}

pub(super) fn mechanics_form(
    v: &mut Validator,
    m: &Spanned<RawMechanics>,
) -> Result<Mechanics, ProblemError> {
    let mech = m.get_ref();
    let n = mech.coordinates.len();
    let src = v.src;
    let (given, raw_matrix) = match (&mech.mass, &mech.inverse_mass) {
        (Some(mass), None) => (MassMatrix::Mass, mass),
        (None, Some(inverse)) => (MassMatrix::Inverse, inverse),
        (Some(mass), Some(_)) => {
            return Err(src.error(
                mass.span(),
                "[mechanics] gives both mass and inverse_mass: give one of them",
            ))
        }
        (None, None) => {
            return Err(src.error(
                m.span(),
                "[mechanics] needs the mass matrix: `mass = [[...]]` (M of the kinetic energy ½ q'ᵀ M q') or `inverse_mass = [[...]]` (its inverse)",
            ))
        }
    };
    let matrix = read_matrix(v, raw_matrix, given.key(), n)?;
    check_symmetric(v, raw_matrix, given.key(), &matrix)?;
    let (inverse_mass, mass) = match given {
        MassMatrix::Inverse => (matrix, None),
        MassMatrix::Mass => (
            symbolic_inverse(&mut v.ctx, &matrix)
                .map_err(|e| src.error(raw_matrix.span(), format!("mass: {e}")))?,
            Some(matrix),
        ),
    };
    let config = [Role::Coordinate, Role::Parameter];
    let potential = match &mech.potential {
        Some(p) => v.expression(p, "potential", &config)?,
        None => v.ctx.zero(),
    };
    let forces_raw = mech.forces.get_ref();
    if forces_raw.len() != n {
        return Err(src.error(
            mech.forces.span(),
            format!(
                "forces must have {n} entries (one per coordinate), found {}",
                forces_raw.len()
            ),
        ));
    }
    let all = [
        Role::Coordinate,
        Role::Momentum,
        Role::Control,
        Role::Parameter,
    ];
    let mut forces = Vec::with_capacity(n);
    for (k, f) in forces_raw.iter().enumerate() {
        forces.push(v.expression(f, &format!("forces[{k}]"), &all)?);
    }
    Ok(Mechanics {
        inverse_mass,
        given,
        mass,
        potential,
        forces,
    })
}

/// The n×n matrix `raw` (the file's `key`) as expressions of the coordinates and parameters.
fn read_matrix(
    v: &mut Validator,
    raw: &RawMatrix,
    key: &str,
    n: usize,
) -> Result<Vec<Vec<ExprId>>, ProblemError> {
    let src = v.src;
    let rows = raw.get_ref();
    if rows.len() != n {
        return Err(src.error(
            raw.span(),
            format!(
                "{key} must be {n}×{n} (one row per coordinate), found {}",
                count(rows.len(), "row", "rows")
            ),
        ));
    }
    let config = [Role::Coordinate, Role::Parameter];
    let mut matrix = Vec::with_capacity(n);
    for (i, row) in rows.iter().enumerate() {
        if row.get_ref().len() != n {
            return Err(src.error(
                row.span(),
                format!(
                    "{key}[{i}] must have {n} entries, found {}",
                    row.get_ref().len()
                ),
            ));
        }
        let mut built = Vec::with_capacity(n);
        for (j, entry) in row.get_ref().iter().enumerate() {
            built.push(v.expression(entry, &format!("{key}[{i}][{j}]"), &config)?);
        }
        matrix.push(built);
    }
    Ok(matrix)
}

/// `[reference]` when the file has one (`constrained`: whether a state constraint exists for
/// a published boundary arc to ride).
fn published_reference(
    v: &mut Validator,
    raw: &RawProblem,
    states: &[State],
    (controls, norm_groups, constrained): (&[Control], &[NormGroup], bool),
) -> Result<Option<Reference>, ProblemError> {
    let Some(r) = &raw.reference else {
        return Ok(None);
    };
    let grouped: Vec<bool> = (0..controls.len())
        .map(|k| norm_groups.iter().any(|g| g.controls.contains(&k)))
        .collect();
    reference(v, r, states, (controls, &grouped, constrained)).map(Some)
}
