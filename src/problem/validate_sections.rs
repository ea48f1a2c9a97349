//! Sections of [`super::validate::validate`]: the parameters, the system's form, the final-time
//! guess and the number of intervals.

use super::error::shown;
use super::schema::RawProblem;
use super::validate::{mechanics_form, Role, Validator};
use super::*;

/// The `[parameters]`, each a constant of those above it, declared in file order.
pub(super) fn declare_parameters(
    v: &mut Validator,
    raw: &RawProblem,
) -> Result<Vec<Parameter>, ProblemError> {
    let mut parameters = Vec::new();
    for (name, value) in &raw.parameters {
        v.defining = Some(name.get_ref().clone());
        let val = v.constant(value, &format!("parameter `{}`", name.get_ref()))?;
        v.defining = None;
        let symbol = v.declare(name, Role::Parameter)?;
        v.pending_parameters.remove(name.get_ref());
        v.values.insert(symbol, val);
        parameters.push(Parameter {
            name: name.get_ref().clone(),
            symbol,
            value: val,
        });
    }
    Ok(parameters)
}

/// The system's form: `[mechanics]` (a Lagrangian, T = ½ q̇ᵀ M q̇) or `[dynamics]` (ẋ = f).
pub(super) fn system_form(v: &mut Validator, raw: &RawProblem) -> Result<Form, ProblemError> {
    let form = match (&raw.mechanics, &raw.dynamics) {
        (Some(m), None) => Form::Mechanics(mechanics_form(v, m)?),
        (None, Some(d)) => {
            let mut rhs = Vec::new();
            for (name, value) in d.get_ref() {
                let what = format!("dynamics[{}]", name.get_ref());
                rhs.push(v.expression(
                    value,
                    &what,
                    &[Role::State, Role::Control, Role::Parameter],
                )?);
            }
            Form::General { rhs }
        }
        _ => unreachable!("declare_states checked that exactly one form is given"),
    };
    Ok(form)
}

/// `guess.final_time`, positive if given.
pub(super) fn positive_final_time_guess(
    v: &mut Validator,
    raw: &RawProblem,
) -> Result<Option<f64>, ProblemError> {
    let t = match &raw.guess.final_time {
        None => None,
        Some(value) => {
            let t = v.constant(value, "guess.final_time")?;
            if t <= 0.0 {
                return Err(v.src.error(
                    value.span(),
                    format!("guess.final_time must be positive, found {}", shown(t)),
                ));
            }
            Some(t)
        }
    };
    Ok(t)
}

/// `transcription.intervals`, from 1 to 10⁷ if given.
pub(super) fn transcription_intervals(
    src: &SourceFile,
    raw: &RawProblem,
) -> Result<Option<usize>, ProblemError> {
    let intervals = match &raw.transcription.intervals {
        None => None,
        Some(n) => {
            let count = n.get_ref().0;
            if !(1..=10_000_000).contains(&count) {
                return Err(src.error(n.span(), format!("transcription.intervals must be an integer from 1 to 10000000, found {count}")));
            }
            Some(count as usize)
        }
    };
    Ok(intervals)
}

/// The `[solver]` table as written, with where it starts (its settings are read later).
pub(super) fn solver_table(src: &SourceFile, raw: &RawProblem) -> Option<SolverTable> {
    raw.solver.as_ref().map(|t| {
        let (line, column) = src.line_column(t.span().start);
        SolverTable {
            table: t.get_ref().clone(),
            line,
            column,
        }
    })
}
