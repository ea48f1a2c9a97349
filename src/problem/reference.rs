//! `[reference.table]`, a published table of the trajectory, and the costate normalisation
//! `<costate>(<time>) = <value>` that says how the table's costates are scaled.
//!
//! The normalisation parser is public ([`parse_normalization`]) so that the command line can
//! read the same syntax from an option; it works on a validated [`Problem`] and knows nothing of
//! TOML.

use super::costate_name;
use super::error::shown;
use super::schema::{NamedTable, RawReferenceTable};
use super::validate::Validator;
use super::*;
use toml::Spanned;

/// Parses a costate normalisation `<costate>(<time>) = <value>`, e.g. `lambda_q1(3.115) = -10`
/// or `nu_p2(0) = 1e-3`, against the states of `problem`.
///
/// White space is allowed around every part. The costate is named as in
/// [`super::costate_name`] (`lambda_<q>` for a coordinate or general state, `nu_<p>` for
/// a momentum); the time and the value are plain decimal or scientific numbers (Rust's `f64`
/// syntax); the time must be finite and `≥ 0`, the value finite and non-zero. The error says
/// what is wrong, e.g. `unknown costate "lambda_q9" (the costates are lambda_q1, …, nu_p3)`.
pub fn parse_normalization(
    text: &str,
    problem: &Problem,
) -> Result<Normalization, NormalizationError> {
    normalization(text, &problem.states)
}

/// Why a costate normalisation cannot be read; each message shows the expected form with the
/// problem's first costate.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NormalizationError {
    /// A part of `<costate>(<time>) = <value>` is missing.
    #[error("{what}: {form}; found \"{found}\"")]
    Syntax {
        /// What is missing.
        what: &'static str,
        /// The expected form.
        form: String,
        /// The text, trimmed.
        found: String,
    },
    /// A state's name where its costate's is expected.
    #[error(
        "\"{name}\" is a state, not a costate; its costate is {costate} (the costates are {list})"
    )]
    StateNotCostate {
        /// The name written.
        name: String,
        /// Its costate.
        costate: String,
        /// Every costate.
        list: String,
    },
    /// A name that is no costate.
    #[error("unknown costate \"{name}\" (the costates are {list})")]
    UnknownCostate {
        /// The name written.
        name: String,
        /// Every costate.
        list: String,
    },
    /// A time or value that is not a number.
    #[error("the {part} \"{text}\" is not a number; {form}")]
    NotANumber {
        /// `time` or `value`.
        part: &'static str,
        /// As written.
        text: String,
        /// The expected form.
        form: String,
    },
    /// A time that is negative or not finite.
    #[error("the time must be finite and ≥ 0, found {0}")]
    Time(String),
    /// A value that is not finite.
    #[error("the value must be finite, found {0}")]
    ValueNotFinite(String),
    /// A zero value.
    #[error("the value must be non-zero: a zero costate does not fix the scale")]
    ValueZero,
}

/// [`parse_normalization`] for the states of a problem under validation.
fn normalization(text: &str, states: &[State]) -> Result<Normalization, NormalizationError> {
    let costates: Vec<String> = states
        .iter()
        .map(|s| costate_name(&s.name, s.kind))
        .collect();
    let first = costates.first().map_or("lambda_x", String::as_str);
    let form = format!("expected <costate>(<time>) = <value>, e.g. \"{first}(3.1155) = -10\"");
    let syntax = |what: &'static str| NormalizationError::Syntax {
        what,
        form: form.clone(),
        found: text.trim().to_string(),
    };

    let Some(open) = text.find('(') else {
        return Err(syntax("no \"(\" after the costate name"));
    };
    let name = text[..open].trim();
    if name.is_empty() {
        return Err(syntax("no costate name before \"(\""));
    }
    let after_open = &text[open + 1..];
    let Some(close) = after_open.find(')') else {
        return Err(syntax("no \")\" after the time"));
    };
    let time_text = after_open[..close].trim();
    let Some(value_text) = after_open[close + 1..].trim_start().strip_prefix('=') else {
        return Err(syntax("no \"=\" after \")\""));
    };
    let value_text = value_text.trim();

    let Some(costate) = costates.iter().position(|c| c == name) else {
        let (name, list) = (name.to_string(), costates.join(", "));
        return Err(match states.iter().position(|s| s.name == name) {
            Some(i) => NormalizationError::StateNotCostate {
                name,
                costate: costates[i].clone(),
                list,
            },
            None => NormalizationError::UnknownCostate { name, list },
        });
    };
    let not_a_number = |part, text: &str| NormalizationError::NotANumber {
        part,
        text: text.to_string(),
        form: form.clone(),
    };
    let time: f64 = time_text
        .parse()
        .map_err(|_| not_a_number("time", time_text))?;
    if !time.is_finite() || time < 0.0 {
        return Err(NormalizationError::Time(time_text.to_string()));
    }
    let value: f64 = value_text
        .parse()
        .map_err(|_| not_a_number("value", value_text))?;
    if !value.is_finite() {
        return Err(NormalizationError::ValueNotFinite(value_text.to_string()));
    }
    if value == 0.0 {
        return Err(NormalizationError::ValueZero);
    }
    Ok(Normalization {
        costate,
        name: name.to_string(),
        time,
        value,
    })
}

/// The byte offset of the key `key` in `key = value` (bare or quoted, possibly the last part of
/// a dotted key), found by walking back from the value; the value's own offset when the text
/// before it has another shape.
fn key_offset(text: &str, value_start: usize, key: &str) -> usize {
    let before = text[..value_start].trim_end();
    let Some(before) = before.strip_suffix('=') else {
        return value_start;
    };
    let before = before.trim_end();
    for spelling in [key.to_string(), format!("\"{key}\""), format!("'{key}'")] {
        if before.ends_with(spelling.as_str()) {
            return before.len() - spelling.len();
        }
    }
    value_start
}

/// Validates `[reference.table]` against the states of the problem (rules in
/// `docs/problem-format.md`, group 6), in this order: `normalize`, `decimals`, `columns`,
/// `rows`.
pub(super) fn table(
    v: &Validator,
    raw: &Spanned<RawReferenceTable>,
    states: &[State],
) -> Result<ReferenceTable, ProblemError> {
    let src = v.src;
    let r = raw.get_ref();
    let normalize = match &r.normalize {
        None => None,
        Some(text) => {
            let at = key_offset(&src.text, text.span().start, "normalize");
            let n = normalization(text.get_ref(), states)
                .map_err(|e| src.error(at..at + 1, format!("reference.table.normalize: {e}")))?;
            Some(n)
        }
    };
    let decimals = r.decimals.get_ref().0;
    if !(0..=15).contains(&decimals) {
        return Err(src.error(
            r.decimals.span(),
            format!("reference.table.decimals must be an integer from 0 to 15, found {decimals}"),
        ));
    }

    let names = table_columns(v, r, states)?;
    let rows = table_rows(src, r, &names)?;
    Ok(ReferenceTable {
        source: r.source.clone(),
        normalize,
        decimals: decimals as u32,
        columns: names,
        rows,
    })
}

/// The columns of `[reference.table]`: `t` first, then distinct states or costates.
fn table_columns(
    v: &Validator,
    r: &RawReferenceTable,
    states: &[State],
) -> Result<Vec<String>, ProblemError> {
    let src = v.src;
    let columns = r.columns.get_ref();
    let Some(first) = columns.first() else {
        return Err(src.error(
            r.columns.span(),
            "reference.table.columns is empty; the first column must be `t`, followed by states or costates",
        ));
    };
    if first.get_ref() != "t" {
        return Err(src.error(
            first.span(),
            format!(
                "reference.table.columns[0] is `{}`; the first column must be `t`, the time",
                first.get_ref()
            ),
        ));
    }
    let mut known: Vec<String> = states.iter().map(|s| s.name.clone()).collect();
    known.extend(states.iter().map(|s| costate_name(&s.name, s.kind)));
    let mut names: Vec<String> = vec!["t".to_string()];
    for column in &columns[1..] {
        let name = column.get_ref();
        if names.contains(name) {
            return Err(src.error(
                column.span(),
                format!("reference.table.columns lists `{name}` twice"),
            ));
        }
        if !known.contains(name) {
            let what = match v.role_of(name) {
                Some(role) => format!("`{name}` is {}, not a state or a costate", role.describe()),
                None => format!("unknown column `{name}`"),
            };
            return Err(src.error(
                column.span(),
                format!(
                    "{what} in reference.table.columns; the columns after `t` are states or costates: {}",
                    known.join(" ")
                ),
            ));
        }
        names.push(name.clone());
    }
    Ok(names)
}

/// The rows of `[reference.table]`: one finite entry per column, the times `t ≥ 0` strictly
/// increasing.
fn table_rows(
    src: &SourceFile,
    r: &RawReferenceTable,
    names: &[String],
) -> Result<Vec<Vec<f64>>, ProblemError> {
    let raw_rows = r.rows.get_ref();
    if raw_rows.is_empty() {
        return Err(src.error(
            r.rows.span(),
            "reference.table.rows is empty; give at least one row",
        ));
    }
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(raw_rows.len());
    for (k, row) in raw_rows.iter().enumerate() {
        let entries = row.get_ref();
        if entries.len() != names.len() {
            return Err(src.error(
                row.span(),
                format!(
                    "reference.table.rows[{k}] has {} {}, expected {} (one per column)",
                    entries.len(),
                    if entries.len() == 1 {
                        "entry"
                    } else {
                        "entries"
                    },
                    names.len()
                ),
            ));
        }
        for (j, entry) in entries.iter().enumerate() {
            let x = entry.get_ref().0;
            if !x.is_finite() {
                return Err(src.error(
                    entry.span(),
                    format!(
                        "reference.table.rows[{k}][{j}] (column `{}`) is not a finite number, found {x}",
                        names[j]
                    ),
                ));
            }
        }
        let t = entries[0].get_ref().0;
        if t < 0.0 {
            return Err(src.error(
                entries[0].span(),
                format!(
                    "reference.table.rows[{k}]: t = {} is negative; the times must be ≥ 0",
                    shown(t)
                ),
            ));
        }
        if let Some(above) = rows.last().map(|r| r[0]).filter(|&above| t <= above) {
            return Err(src.error(
                entries[0].span(),
                format!(
                    "reference.table.rows[{k}]: t = {} does not follow t = {} of the row above; the times must increase strictly",
                    shown(t),
                    shown(above)
                ),
            ));
        }
        rows.push(entries.iter().map(|e| e.get_ref().0).collect());
    }
    Ok(rows)
}

/// `[reference] structure = { u1 = ["bang(-1)", "bang(1)"], u2 = ["singular", ...] }`: per
/// control its arcs in time order, each `bang(<bound>)` (an expression of parameters equal to
/// the control's min or max), `singular`, `interior`, `free`, or for a component of a
/// norm-bounded group `saturated` or `coast`, or (with state constraints: `constrained`)
/// `boundary` or `boundary(CONSTRAINT)`, an arc on which a state constraint is active (the
/// one named, `g(x) <= 0` as the structure stage names it). When the control also has
/// `switching_times`, there must be exactly one more arc than switching times.
pub(super) fn structure(
    v: &mut Validator,
    raw: &NamedTable<Vec<Spanned<String>>>,
    (controls, grouped, constrained): (&[Control], &[bool], bool),
    switching_times: &IndexMap<String, Vec<f64>>,
) -> Result<IndexMap<String, Vec<ReferenceArc>>, ProblemError> {
    let mut out = IndexMap::new();
    for (name, arcs) in raw {
        let Some(index) = controls.iter().position(|c| c.name == *name.get_ref()) else {
            let list: Vec<&str> = controls.iter().map(|c| c.name.as_str()).collect();
            return Err(v.src.error(
                name.span(),
                format!(
                    "reference.structure.{}: `{}` is not a control; controls: {}",
                    name.get_ref(),
                    name.get_ref(),
                    list.join(" ")
                ),
            ));
        };
        let control = &controls[index];
        let mut list = Vec::new();
        for arc in arcs.get_ref() {
            list.push(reference_arc(
                v,
                arc,
                control,
                (grouped[index], constrained),
            )?);
        }
        if list.is_empty() {
            return Err(v.src.error(
                arcs.span(),
                format!("reference.structure.{} is empty", control.name),
            ));
        }
        if let Some(times) = switching_times.get(&control.name) {
            if times.len() + 1 != list.len() {
                return Err(v.src.error(
                    arcs.span(),
                    format!(
                        "reference.structure.{} has {} arcs but reference.switching_times.{} has {} times: a structure of n arcs has n - 1 switches",
                        control.name,
                        list.len(),
                        control.name,
                        times.len()
                    ),
                ));
            }
        }
        out.insert(control.name.clone(), list);
    }
    Ok(out)
}

/// One arc of `[reference] structure` for `control`: `singular`, `interior`, `free`,
/// `saturated` or `coast` (only in a norm group), `boundary` or `boundary(CONSTRAINT)` (only
/// with state constraints), or `bang(<bound>)` at its min or max.
fn reference_arc(
    v: &mut Validator,
    arc: &Spanned<String>,
    control: &Control,
    (grouped, constrained): (bool, bool),
) -> Result<ReferenceArc, ProblemError> {
    let text = arc.get_ref().trim();
    if let Some(constraint) = boundary_arc(text) {
        if !constrained {
            return Err(v.src.error(
                arc.span(),
                format!("reference.structure.{}: `{text}` is an arc on which a state constraint is active, and the problem has none ([path] constraints, [state_bounds])", control.name),
            ));
        }
        return Ok(ReferenceArc::Boundary(constraint));
    }
    let parsed = match text {
        "singular" => ReferenceArc::Singular,
        "interior" => ReferenceArc::Interior,
        "free" => ReferenceArc::Free,
        "saturated" | "coast" if !grouped => {
            return Err(v.src.error(
                arc.span(),
                format!("reference.structure.{}: `{text}` is an arc of a norm-bounded group, and {} is in none", control.name, control.name),
            ))
        }
        "saturated" => ReferenceArc::Saturated,
        "coast" => ReferenceArc::Coast,
        _ => {
            let inner = text
                .strip_prefix("bang(")
                .and_then(|t| t.strip_suffix(')'))
                .ok_or_else(|| {
                    v.src.error(
                        arc.span(),
                        format!("reference.structure.{}: unknown arc `{text}`; an arc is `bang(<bound>)`, `singular`, `interior`, `saturated`, `coast`, `boundary` or `free`", control.name),
                    )
                })?;
            let bound = v.constant(
                &Spanned::new(arc.span(), Scalar::Expression(inner.to_string())),
                &format!(
                    "the bound of `{text}` in reference.structure.{}",
                    control.name
                ),
            )?;
            let tolerance = 1e-12 * (1.0 + control.max.abs() + control.min.abs());
            if (bound - control.min).abs() > tolerance
                && (bound - control.max).abs() > tolerance
            {
                return Err(v.src.error(
                    arc.span(),
                    format!(
                        "reference.structure.{}: `{text}` is not at a bound of {} (min {}, max {})",
                        control.name,
                        control.name,
                        shown(control.min),
                        shown(control.max)
                    ),
                ));
            }
            ReferenceArc::Bang(bound)
        }
    };
    Ok(parsed)
}

/// `boundary` (`Some(None)`), `boundary(CONSTRAINT)` (`Some(Some(CONSTRAINT))`, trimmed), or
/// `None` for any other arc.
fn boundary_arc(text: &str) -> Option<Option<String>> {
    if text == "boundary" {
        return Some(None);
    }
    let inner = text.strip_prefix("boundary(")?.strip_suffix(')')?.trim();
    Some((!inner.is_empty()).then(|| inner.to_string()))
}
