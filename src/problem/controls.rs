//! `[controls]`: each control with its box `{ min, max }`, or a group of controls bounded in
//! Euclidean norm, `name = { norm = ["ux", "uy"], max = F }`, whose components are declared
//! by the group (each with the box `[-F, F]` the norm implies).

use super::error::shown;
use super::schema::{NamedTable, RawBound};
use super::validate::{bound_pair, Role, Validator};
use super::{Control, Form, NormGroup, ProblemError};
use toml::Spanned;

/// The controls in file order, the norm groups, and the name of each control as written (its
/// key, or its string in a group's `norm` list), for messages.
pub(super) type DeclaredControls = (Vec<Control>, Vec<NormGroup>, Vec<Spanned<String>>);

/// Declares every control of `[controls]`.
pub(super) fn declare(
    v: &mut Validator,
    table: &Spanned<NamedTable<RawBound>>,
) -> Result<DeclaredControls, ProblemError> {
    if table.get_ref().is_empty() {
        return Err(v.src.error(
            table.span(),
            "[controls] needs at least one control with its bounds",
        ));
    }
    let (mut controls, mut groups, mut names) = (Vec::new(), Vec::new(), Vec::new());
    for (name, bound) in table.get_ref() {
        let what = format!("controls.{}", name.get_ref());
        if let Some(list) = &bound.get_ref().norm {
            let group = norm_group(v, name, bound, list, &what, controls.len())?;
            for (component, symbol) in list.get_ref().iter().zip(&group.1) {
                controls.push(Control {
                    name: component.get_ref().clone(),
                    symbol: *symbol,
                    min: -group.0.max,
                    max: group.0.max,
                });
                names.push(component.clone());
            }
            groups.push(group.0);
            continue;
        }
        let symbol = v.declare(name, Role::Control)?;
        let (min, max) = bound_pair(v, bound, &what)?;
        let (Some(min), Some(max)) = (min, max) else {
            return Err(v.src.error(
                bound.span(),
                format!("{what} needs both `min` and `max` (controls are box-bounded)"),
            ));
        };
        controls.push(Control {
            name: name.get_ref().clone(),
            symbol,
            min,
            max,
        });
        names.push(name.clone());
    }
    Ok((controls, groups, names))
}

/// One norm group: its bound, at least two components, each a new control name (a component
/// named twice, or also boxed in `[controls]`, is refused at the second occurrence).
fn norm_group(
    v: &mut Validator,
    name: &Spanned<String>,
    bound: &Spanned<RawBound>,
    list: &Spanned<Vec<Spanned<String>>>,
    what: &str,
    first: usize,
) -> Result<(NormGroup, Vec<crate::expr::SymbolId>), ProblemError> {
    let b = bound.get_ref();
    if let Some(min) = &b.min {
        return Err(v.src.error(
            min.span(),
            format!("{what} is a norm group: it is bounded by `max` alone (its norm may go down to 0), not by `min`"),
        ));
    }
    let Some(max_value) = &b.max else {
        return Err(v.src.error(
            bound.span(),
            format!(
                "{what} needs `max`, the bound of the norm ‖({})‖",
                names(list)
            ),
        ));
    };
    let max = v.constant(max_value, &format!("{what}.max"))?;
    if max <= 0.0 {
        return Err(v.src.error(
            max_value.span(),
            format!("{what}.max must be positive, found {}", shown(max)),
        ));
    }
    if list.get_ref().len() < 2 {
        return Err(v.src.error(
            list.span(),
            format!("{what}: a norm group needs at least two components (a single control is boxed with `min` and `max`)"),
        ));
    }
    // The label is a name of the file too: not `t`, a state, a parameter or a component.
    v.declare(name, Role::NormGroup)?;
    let mut symbols = Vec::new();
    for component in list.get_ref() {
        if let Some(role) = v.role_of(component.get_ref()) {
            let again = match role {
                Role::Control => format!(
                    "`{}` is already a control: a component of the norm group `{}` must not be named twice or boxed as well",
                    component.get_ref(),
                    name.get_ref()
                ),
                other => format!(
                    "`{}` is {}, not a new control for the norm group `{}`",
                    component.get_ref(),
                    other.describe(),
                    name.get_ref()
                ),
            };
            return Err(v.src.error(component.span(), again));
        }
        symbols.push(v.declare(component, Role::Control)?);
    }
    Ok((
        NormGroup {
            name: name.get_ref().clone(),
            controls: (first..first + symbols.len()).collect(),
            max,
        },
        symbols,
    ))
}

/// The dynamics are affine in the components of every norm group (`∂²f/∂u_a∂u_b ≡ 0`), as the
/// maximum of H over the ball, `u_g = F ν_g/‖ν_g‖`, needs; the error points at the component.
pub(super) fn check_norm_groups_affine(
    v: &mut Validator,
    groups: &[NormGroup],
    controls: &[Control],
    names: &[Spanned<String>],
    form: &Form,
) -> Result<(), ProblemError> {
    let equations = match form {
        Form::Mechanics(m) => m.forces.clone(),
        Form::General { rhs } => rhs.clone(),
    };
    for g in groups {
        for &a in &g.controls {
            for &e in &equations {
                let da = v.ctx.derivative(e, controls[a].symbol);
                for &b in &g.controls {
                    let dab = v.ctx.derivative(da, controls[b].symbol);
                    if !v.ctx.is_zero(dab) {
                        return Err(v.src.error(
                            names[a].span(),
                            format!(
                                "the dynamics are not affine in `{}`, a component of the norm group `{}`: the maximum of H over the ball (u = F ν/‖ν‖) needs each component to enter linearly",
                                controls[a].name, g.name
                            ),
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

fn names(list: &Spanned<Vec<Spanned<String>>>) -> String {
    list.get_ref()
        .iter()
        .map(|n| n.get_ref().as_str())
        .collect::<Vec<_>>()
        .join(", ")
}
