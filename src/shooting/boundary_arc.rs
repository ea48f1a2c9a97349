//! The compiled functions of the boundary arcs of the state constraints (docs/numerics.md §18,
//! "In the polish").
//!
//! On a boundary arc of a constraint `g ≤ 0` of order 1 whose derivative `ġ = A + B uₖ` holds
//! one control `uₖ`, the polish integrates
//!
//! `ẋ = f(x, u)`, `λ̇ = -∂H/∂x + μ ∂g/∂x`, `uₖ = -A/B`,
//!
//! with the multiplier `μ = -ν̇ₖ_free / B` of the direct adjoining evaluated with the law: the
//! μ that keeps `νᵏ ≡ 0` along the arc. The arc begins where `g = 0` and `νᵏ = 0` (two
//! conditions; the costates are continuous at the junctions of an order-1 arc), and ends where
//! the neighbouring arc's conditions place it. Constraints of other orders, or whose boundary
//! law does not fix a single control in the shot subsystem, get no tapes: a structure with
//! their boundary arcs is refused ([`SetupError::BoundaryArc`]).

use super::{Flow, FlowError};
use crate::expr::ExprId;
use crate::pmp::{BoundaryLaw, ConstraintOrder, PontryaginSystem, StateConstraintAnalysis};
use crate::shooting::error::{SetupError, TapeRole};
use crate::shooting::functions::{GradientTape, ShotVariables};

/// The tapes of one boundary arc.
pub struct BoundaryTapes {
    /// The shot control that follows the law.
    pub control: usize,
    /// `[uₖ = -A/B]`.
    pub law: GradientTape,
    /// The canonical equations with `μ ∂g/∂x` in the costates'.
    pub field: GradientTape,
    /// `[g, νᵏ]` at the entry.
    pub entry: GradientTape,
    /// `[μ, g]` along the arc (for the certificate).
    pub multiplier: GradientTape,
}

/// A state constraint as the polish sees it.
pub struct ConstraintTapes {
    /// The constraint as written, for the checks.
    pub name: String,
    /// `[g]`, when its states are all shot (`None`: it constrains another subsystem).
    pub value: Option<GradientTape>,
    /// Its boundary arc, when one can be shot.
    pub arc: Option<BoundaryTapes>,
}

/// Whether every state of `g` is a shot state.
fn shot_only(system: &PontryaginSystem, variables: &ShotVariables, g: ExprId) -> bool {
    let context = &system.context;
    (0..system.states.len())
        .filter(|i| !variables.states.contains(i))
        .all(|i| !context.depends_on(g, system.states[i]))
}

/// One entry per state constraint of `system`; `names` as the user wrote them.
pub fn constraint_tapes(
    system: &PontryaginSystem,
    variables: &ShotVariables,
    names: &[String],
) -> Result<Vec<ConstraintTapes>, SetupError> {
    let mut context = system.context.clone();
    let mut out = Vec::new();
    for (analysis, name) in system.state_constraints.iter().zip(names) {
        let g = analysis.constraint;
        let role = || TapeRole::BoundaryArc(name.clone());
        let mut entry = ConstraintTapes {
            name: name.clone(),
            value: None,
            arc: None,
        };
        if !shot_only(system, variables, g) {
            out.push(entry);
            continue;
        }
        entry.value = Some(GradientTape::new(
            &mut context,
            system,
            variables,
            &[g],
            role(),
        )?);
        let Some((k, law, mu)) = order_one_law(analysis, variables) else {
            out.push(entry);
            continue;
        };
        let mut field: Vec<ExprId> = (variables.states.iter())
            .map(|&i| system.dynamics[i])
            .collect();
        for &i in &variables.states {
            let dg = context.derivative(g, system.states[i]);
            let term = context.mul(mu, dg);
            field.push(context.add(system.costate_equations[i], term));
        }
        let nu = system.switching_functions[variables.controls[k]];
        let mut tape =
            |exprs: &[ExprId]| GradientTape::new(&mut context, system, variables, exprs, role());
        entry.arc = Some(BoundaryTapes {
            control: k,
            law: tape(&[law])?,
            field: tape(&field)?,
            entry: tape(&[g, nu])?,
            multiplier: tape(&[mu, g])?,
        });
        out.push(entry);
    }
    Ok(out)
}

/// `(shot control, law, μ)` of a constraint of order 1 whose law fixes one shot control and
/// whose states are all shot.
fn order_one_law(
    analysis: &StateConstraintAnalysis,
    variables: &ShotVariables,
) -> Option<(usize, ExprId, ExprId)> {
    let ConstraintOrder::Order(arc) = &analysis.order else {
        return None;
    };
    let BoundaryLaw::Feedback {
        control,
        law,
        multiplier: Some(mu),
        ..
    } = &arc.law
    else {
        return None;
    };
    if arc.order != 1 {
        return None;
    }
    let k = variables.controls.iter().position(|c| c == control)?;
    Some((k, *law, *mu))
}

impl Flow {
    /// Attaches the tapes of every state constraint ([`constraint_tapes`]).
    pub fn set_state_constraints(&mut self, tapes: Vec<ConstraintTapes>) {
        self.boundary = tapes;
    }

    /// The state constraints' tapes.
    pub fn state_constraints(&self) -> &[ConstraintTapes] {
        &self.boundary
    }

    /// Whether a boundary arc of state constraint `c` can be shot.
    pub fn has_boundary_arc(&self, c: usize) -> bool {
        matches!(
            self.boundary.get(c),
            Some(ConstraintTapes { arc: Some(_), .. })
        )
    }

    /// The shot control that follows the boundary law of constraint `c`.
    pub fn boundary_control(&self, c: usize) -> Option<usize> {
        self.boundary.get(c)?.arc.as_ref().map(|t| t.control)
    }

    /// Control `k` at `z` from the boundary law of constraint `c`, and its total derivative
    /// in `z` through the other controls (as a singular law's).
    pub(super) fn resolve_boundary(
        &mut self,
        z: &[f64],
        k: usize,
        c: usize,
    ) -> Result<(), FlowError> {
        let (m, dz, width) = (self.variables.m(), self.dimension(), self.variables.width());
        // Runs at every integrator stage: the resolve scratch, no allocation.
        let grad = &mut self.scratch_grad[..width];
        let mut value = [0.0];
        arc_of(&mut self.boundary, c)?.law.evaluate_with_gradient(
            z,
            &self.u,
            self.lambda0,
            &mut value,
            grad,
        );
        if !value[0].is_finite() {
            return Err(FlowError::NotFinite);
        }
        self.u[k] = value[0];
        for col in 0..dz {
            let mut d = grad[col];
            for j in (0..m).filter(|&j| j != k) {
                d += grad[dz + j] * self.du[j * dz + col];
            }
            self.du[k * dz + col] = d;
        }
        Ok(())
    }
}

/// The boundary-arc tapes of constraint `c` (a function of the field, so that the flow's
/// other fields stay free to borrow beside it).
pub(super) fn arc_of(
    constraints: &mut [ConstraintTapes],
    c: usize,
) -> Result<&mut BoundaryTapes, FlowError> {
    match constraints.get_mut(c) {
        Some(ConstraintTapes { arc: Some(t), .. }) => Ok(t),
        _ => Err(FlowError::NoBoundaryArc { constraint: c }),
    }
}
