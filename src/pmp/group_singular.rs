//! Singular arcs of a norm-bounded group of controls (docs/numerics.md §17).
//!
//! With `‖u_g‖ ≤ F` and H affine in the group's components, the maximum of `ν_gᵀ u_g` over the
//! ball leaves `u_g` undetermined exactly where the whole vector `ν_g = ∂H/∂u_g` vanishes. On
//! an arc where `ν_g ≡ 0` every component's switching function vanishes at once, so the
//! group is singular as a whole: differentiating all components along the extremal flow, the
//! group's controls first appear together in `d^{2q}ν_g/dt^{2q} = A + B u_g` (the vector form
//! of paper eq. 9), with `A` the part without the group's controls and `B = ∂(d^{2q}ν_g/dt^{2q})
//! /∂u_g` an `m × m` matrix. The singular control solves `B u_g = −A`; a *coast* is the case
//! `A = 0`, `u_g = 0`. Kelley's condition (eq. 10) becomes the generalised Legendre–Clebsch
//! condition on the matrix `L = (−1)^q B`: its symmetric part is negative semidefinite on the
//! arc (maximum form), and the law must stay inside the ball, `‖u_g‖ ≤ F`. When the group's
//! controls appear already in an odd derivative (Goh's condition is violated unless that
//! derivative's coefficient matrix is symmetric), or in different derivatives of different
//! components, the analysis reports it and no law is compiled.

use super::PontryaginSystem;
use crate::expr::{ExprId, DERIVED_SIZE_LIMIT};
use std::collections::HashMap;

/// A singular arc of a norm-bounded group, of order q in every component.
#[derive(Clone, Debug)]
pub struct GroupSingularArc {
    /// The order q.
    pub order: usize,
    /// Per component, `d^j νₖ/dt^j` for `j = 0..=2q`.
    pub derivatives: Vec<Vec<ExprId>>,
    /// `A`: per component, `d^{2q}νₖ/dt^{2q}` with the group's controls at 0.
    pub remainder: Vec<ExprId>,
    /// `B`, row-major `m × m`: `∂(d^{2q}νₖ/dt^{2q})/∂u_l`.
    pub coefficients: Vec<ExprId>,
    /// Kelley's matrix `L = (−1)^q B`, row-major (its symmetric part must be ≤ 0).
    pub kelley: Vec<ExprId>,
}

/// The result of the singular analysis of one norm-bounded group.
#[derive(Clone, Debug)]
pub enum GroupSingularAnalysis {
    /// A singular arc of finite order with the law `B u_g = −A`.
    Arc(GroupSingularArc),
    /// `d^j νₖ/dt^j` of a component vanishes identically before any of the group's controls
    /// appears: on a singular arc the group's control is not determined by the flow.
    Vanishes {
        /// The component whose derivative vanished (index into the group).
        component: usize,
        /// The derivative's order j.
        derivative: usize,
    },
    /// The group's controls first appear in an odd derivative.
    OddDerivative {
        /// The derivative's order.
        derivative: usize,
    },
    /// The group's controls appear in derivative `derivative` of some components but not of
    /// the others (the components are singular of different orders).
    UnequalOrders {
        /// The derivative's order.
        derivative: usize,
    },
    /// The top derivative is not affine in the group's controls.
    NotAffine,
    /// The controls did not appear up to `d^{2·MAX_ORDER}ν/dt^{2·MAX_ORDER}`.
    NotFound,
    /// A derivative grew past `limit` nodes ([`DERIVED_SIZE_LIMIT`]): undecided.
    TooLarge {
        /// The bound the derivation ran within.
        limit: usize,
    },
}

impl GroupSingularAnalysis {
    /// The arc, when the analysis found one of finite order.
    pub fn arc(&self) -> Option<&GroupSingularArc> {
        match self {
            GroupSingularAnalysis::Arc(a) => Some(a),
            _ => None,
        }
    }

    /// One sentence on the outcome.
    pub fn describe(&self) -> String {
        match self {
            GroupSingularAnalysis::Arc(a) => format!(
                "The group's controls first appear together in d^{}nu/dt^{} (order {}): on an arc where nu = 0 identically the singular control solves B u = -A (a coast when A = 0); Kelley requires the symmetric part of L = (-1)^q B to be negative semidefinite and the law to stay inside the ball",
                2 * a.order,
                2 * a.order,
                a.order
            ),
            GroupSingularAnalysis::Vanishes { component, derivative } => format!(
                "Derivative {derivative} of nu of component {} vanishes identically before the group's controls appear: on an arc where nu = 0 the control is not determined",
                component + 1
            ),
            GroupSingularAnalysis::OddDerivative { derivative } => format!(
                "The group's controls first appear in the odd derivative d^{derivative}nu/dt^{derivative}: no classical singular arc"
            ),
            GroupSingularAnalysis::UnequalOrders { derivative } => format!(
                "The group's controls appear in d^{derivative}nu/dt^{derivative} of some components only: the components are singular of different orders, which the polish does not shoot"
            ),
            GroupSingularAnalysis::NotAffine => {
                "The first derivative in which the group's controls appear is not affine in them".to_string()
            }
            GroupSingularAnalysis::NotFound => format!(
                "The group's controls do not appear up to d^{}nu/dt^{}",
                2 * super::singular::MAX_ORDER,
                2 * super::singular::MAX_ORDER
            ),
            GroupSingularAnalysis::TooLarge { limit } => format!(
                "A derivative of nu grows past {limit} nodes: undecided"
            ),
        }
    }
}

/// Runs the analysis for the group whose components are the controls `components`.
pub(super) fn analyse(
    system: &mut PontryaginSystem,
    components: &[usize],
) -> GroupSingularAnalysis {
    let symbols: Vec<_> = components.iter().map(|&k| system.controls[k]).collect();
    let mut derivatives: Vec<Vec<ExprId>> = components
        .iter()
        .map(|&k| vec![system.switching_functions[k]])
        .collect();
    for j in 0..=2 * super::singular::MAX_ORDER {
        let tops: Vec<ExprId> = derivatives.iter().map(|d| d[j]).collect();
        let ctx = &system.context;
        let appears: Vec<bool> = tops
            .iter()
            .map(|&g| symbols.iter().any(|&u| ctx.depends_on(g, u)))
            .collect();
        if appears.iter().any(|&a| a) {
            if !appears.iter().all(|&a| a) {
                return GroupSingularAnalysis::UnequalOrders { derivative: j };
            }
            if j % 2 == 1 {
                return GroupSingularAnalysis::OddDerivative { derivative: j };
            }
            return arc_of(system, &symbols, derivatives, j / 2);
        }
        if let Some(c) = tops.iter().position(|&g| ctx.is_zero(g)) {
            return GroupSingularAnalysis::Vanishes {
                component: c,
                derivative: j,
            };
        }
        if j == 2 * super::singular::MAX_ORDER {
            break;
        }
        for d in derivatives.iter_mut() {
            match system.time_derivative_within(d[j], DERIVED_SIZE_LIMIT) {
                Ok(next) => d.push(next),
                Err(e) => return GroupSingularAnalysis::TooLarge { limit: e.limit },
            }
        }
    }
    GroupSingularAnalysis::NotFound
}

/// The arc of order `order`, the group's controls appearing in the last derivatives.
fn arc_of(
    system: &mut PontryaginSystem,
    symbols: &[crate::expr::SymbolId],
    derivatives: Vec<Vec<ExprId>>,
    order: usize,
) -> GroupSingularAnalysis {
    let sign = if order % 2 == 0 { 1.0 } else { -1.0 };
    let tops: Vec<ExprId> = derivatives.iter().map(|d| d[2 * order]).collect();
    let built = system.context.within_limit(DERIVED_SIZE_LIMIT, |ctx| {
        let zero = ctx.zero();
        let at_zero: HashMap<_, _> = symbols.iter().map(|&u| (u, zero)).collect();
        let mut coefficients = Vec::new();
        let mut affine = true;
        for &top in &tops {
            for &u in symbols {
                let b = ctx.derivative(top, u);
                affine &= symbols.iter().all(|&v| {
                    let second = ctx.derivative(b, v);
                    ctx.is_zero(second)
                });
                coefficients.push(b);
            }
        }
        let remainder: Vec<ExprId> = tops.iter().map(|&t| ctx.substitute(t, &at_zero)).collect();
        let kelley: Vec<ExprId> = coefficients.iter().map(|&b| ctx.scale(b, sign)).collect();
        (affine, remainder, coefficients, kelley)
    });
    match built {
        Err(e) => GroupSingularAnalysis::TooLarge { limit: e.limit },
        Ok((false, ..)) => GroupSingularAnalysis::NotAffine,
        Ok((true, remainder, coefficients, kelley)) => {
            GroupSingularAnalysis::Arc(GroupSingularArc {
                order,
                derivatives,
                remainder,
                coefficients,
                kelley,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use crate::problem::Problem;

    fn analysed(dynamics: &str) -> GroupSingularAnalysis {
        let text = format!(
            "name = \"g\"\n[dynamics]\n{dynamics}\n[controls]\nrate = {{ norm = [\"uy\", \"uw\"], max = 1 }}\n[initial]\nx = 0.0\ny = 0.3\nw = 0.4\nv = 0.0\n[final]\nx = 2.0\ny = 0.0\nw = 0.0\nv = 0.0\n"
        );
        let problem = Problem::parse("g.toml", &text).expect("parses");
        let model = Model::new(&problem);
        PontryaginSystem::derive(&problem, &model).group_singular[0].clone()
    }

    #[test]
    fn the_group_appears_together_in_the_second_derivative_with_a_matrix_b() {
        let a = analysed("x = \"1 - y^2 - w^2 - v^2\"\ny = \"uy + w*uw\"\nw = \"uw\"\nv = \"y\"");
        let GroupSingularAnalysis::Arc(arc) = a else {
            panic!("{a:?}");
        };
        assert_eq!(arc.order, 1);
        assert_eq!(arc.coefficients.len(), 4);
        assert_eq!(arc.kelley.len(), 4);
        assert!(arc.derivatives.iter().all(|d| d.len() == 3));
    }

    #[test]
    fn components_of_different_orders_are_reported() {
        // uy appears in d²ν_y/dt², uw only in d⁴ν_w/dt⁴ (w drives v, v drives x).
        let a = analysed("x = \"1 - y^2 - v^2\"\ny = \"uy\"\nw = \"uw\"\nv = \"w\"");
        assert!(
            matches!(a, GroupSingularAnalysis::UnequalOrders { derivative: 2 }),
            "{a:?}"
        );
        assert!(a.describe().contains("different orders"));
    }
}
