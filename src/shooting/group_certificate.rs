//! The certificate's checks on a singular arc of a norm-bounded group (docs/numerics.md §17):
//! `ν_g = 0` and `ν̇_g = 0` on the arc, the singular control inside the ball `‖u_g‖ ≤ F` up to
//! its junctions, and the generalised Legendre–Clebsch condition: the largest eigenvalue of the
//! symmetric part of Kelley's matrix `L = (−1)^q B` is at most 0.

use super::{ArcSamples, Check, CheckKind, FlowError, Function, Visitor};

impl Visitor<'_> {
    /// A singular arc (or coast) of the group whose first component is `arc.control`
    /// (`None` for the other components: the group is checked once).
    pub(super) fn group_singular(
        &mut self,
        arc: &ArcSamples,
        group_scale: f64,
        tolerance: f64,
    ) -> Result<Option<Vec<Check>>, FlowError> {
        let Some(g) = (self.flow.norm_groups.iter())
            .position(|(components, _)| components.first() == Some(&arc.control))
        else {
            return Ok(None);
        };
        let (components, bound) = self.flow.norm_groups[g].clone();
        let phases = &self.sequence.phases;
        let r = components.len();
        let (mut nu_max, mut rate_max, mut kelley_max) = (0.0f64, 0.0f64, f64::MIN);
        self.visit(arc, &mut |flow, j, z| {
            let modes = &phases[j];
            let (mut nu2, mut rate2) = (0.0, 0.0);
            for &k in &components {
                let (e, _) = flow.function(Function::Entry(k), z, modes)?;
                nu2 += e[0] * e[0];
                rate2 += e.get(1).map_or(0.0, |v| v * v);
            }
            nu_max = nu_max.max(nu2.sqrt());
            rate_max = rate_max.max(rate2.sqrt());
            let (l, _) = flow.function(Function::GroupKelley(g), z, modes)?;
            let sym = nalgebra::DMatrix::from_fn(r, r, |a, b| 0.5 * (l[a * r + b] + l[b * r + a]));
            let largest = sym.symmetric_eigenvalues().max();
            kelley_max = kelley_max.max(largest);
            Ok(())
        })?;
        let mut excess = 0.0f64;
        self.visit_closed(arc, &mut |flow, j, z| {
            let u = flow.controls(z, &phases[j])?;
            let norm = components.iter().map(|&k| u[k] * u[k]).sum::<f64>().sqrt();
            excess = excess.max(norm - bound);
            Ok(())
        })?;
        let name = self.flow.norm_group_names[g].clone();
        let group = || name.clone();
        let span = &arc.span;
        Ok(Some(vec![
            Check::at_most(
                CheckKind::GroupSingularSwitching { group: group() },
                format!("‖ν{name}‖ on singular {span} (relative to max‖ν‖)"),
                nu_max / group_scale,
                tolerance,
            ),
            Check::at_most(
                CheckKind::GroupSingularSwitchingRate { group: group() },
                format!("‖dν{name}/dt‖ on singular {span} (relative to max‖ν‖)"),
                rate_max / group_scale,
                tolerance,
            ),
            Check::at_most(
                CheckKind::GroupSingularBall { group: group() },
                format!("singular {name} inside ‖u‖ ≤ {bound} on {span}: largest excess"),
                excess.max(0.0),
                1e-12 * bound,
            ),
            Check::at_most(
                CheckKind::GroupKelley { group: group() },
                format!("Kelley's L = (-1)^q B ≤ 0 for {name} on {span}: largest eigenvalue of its symmetric part"),
                kelley_max,
                0.0,
            ),
        ]))
    }
}
