//! The checks of the state constraints on a polished extremal (docs/numerics.md §18, "In the
//! polish"): `g ≤ 0` along the whole extremal, and on every boundary arc `g = 0`, `νᵏ = 0`,
//! the multiplier `μ ≥ 0` and the boundary law within the control's bounds.

use super::{visit, ArcSamples, Check, CheckKind, PhaseSamples, Visitor};
use crate::shooting::flow::{Flow, FlowError, Function};
use crate::shooting::sequence::PhaseSequence;

/// `g ≤ tolerance·scale` on every sample of the extremal, per state constraint that the shot
/// subsystem holds; the scale is the largest `|g|` along it (a test without units).
pub(super) fn state_constraint_checks(
    flow: &mut Flow,
    sequence: &PhaseSequence,
    samples: &[PhaseSamples],
    warm_starts: &[Vec<f64>],
    tolerance: f64,
) -> Result<Vec<Check>, FlowError> {
    let mut out = Vec::new();
    let all: Vec<(usize, Vec<f64>)> = (samples.iter().enumerate())
        .flat_map(|(j, p)| p.values.iter().map(move |z| (j, z.clone())))
        .collect();
    for c in 0..flow.state_constraints().len() {
        if flow.state_constraints()[c].value.is_none() {
            continue;
        }
        let (mut largest, mut size) = (f64::NEG_INFINITY, 0.0f64);
        visit(flow, &all, warm_starts, &mut |flow, j, z| {
            let (g, _) = flow.function(Function::Constraint(c), z, &sequence.phases[j])?;
            largest = largest.max(g[0]);
            size = size.max(g[0].abs());
            Ok(())
        })?;
        let name = flow.state_constraints()[c].name.clone();
        out.push(Check::at_most(
            CheckKind::StateConstraint {
                constraint: name.clone(),
            },
            format!("{name} along the extremal: max g relative to max |g|"),
            largest.max(0.0) / size.max(1e-300),
            tolerance,
        ));
    }
    Ok(out)
}

impl Visitor<'_> {
    /// A boundary arc of constraint `c` on the control that follows its law: `|g|` and
    /// `|νᵏ|` along it (relative to max |g| and the switching scale), `μ ≥ 0` (the smallest μ
    /// relative to the largest), and the law within the control's bounds.
    pub(super) fn boundary(
        &mut self,
        arc: &ArcSamples,
        c: usize,
        tolerance: f64,
    ) -> Result<Vec<Check>, FlowError> {
        let (k, phases, (lo, hi)) = (arc.control, &self.sequence.phases, arc.bounds);
        let (mut g_max, mut nu_max) = (0.0f64, 0.0f64);
        let (mut mu_min, mut mu_max) = (f64::INFINITY, 0.0f64);
        let mut outside = 0.0f64;
        self.visit_closed(arc, &mut |flow, j, z| {
            let modes = &phases[j];
            let (e, _) = flow.function(Function::BoundaryEntry(c), z, modes)?;
            g_max = g_max.max(e[0].abs());
            nu_max = nu_max.max(e[1].abs());
            let (m, _) = flow.function(Function::BoundaryMultiplier(c), z, modes)?;
            mu_min = mu_min.min(m[0]);
            mu_max = mu_max.max(m[0].abs());
            let u = flow.controls(z, modes)?;
            outside = outside.max(lo - u[k]).max(u[k] - hi);
            Ok(())
        })?;
        let name = self.flow.state_constraints()[c].name.clone();
        let span = &arc.span;
        let constraint = || name.clone();
        Ok(vec![
            Check::at_most(
                CheckKind::BoundaryArc {
                    constraint: constraint(),
                },
                format!(
                    "{name} on boundary {span}: max of |g| and |ν({})|/scale",
                    arc.name
                ),
                g_max.max(nu_max / arc.scale),
                tolerance,
            ),
            Check::at_most(
                CheckKind::BoundaryMultiplier {
                    constraint: constraint(),
                },
                format!("multiplier μ ≥ 0 of {name} on boundary {span}: -min μ / max |μ|"),
                (-mu_min).max(0.0) / mu_max.max(1e-300),
                tolerance,
            ),
            Check::at_most(
                CheckKind::BoundaryBounds {
                    control: arc.name.clone(),
                },
                format!(
                    "boundary law of {} within [{}, {}] on {span}: largest excess",
                    arc.name,
                    crate::expr::format_number(lo),
                    crate::expr::format_number(hi)
                ),
                outside.max(0.0),
                tolerance * (hi - lo),
            ),
        ])
    }
}
