//! The controls of a norm-bounded group on its arcs (docs/numerics.md §16, §17).
//!
//! With `‖u_g‖ ≤ F` and H affine in the group's components, the maximum of `ν_gᵀ u_g` over the
//! ball is `u_g = F ν_g / ‖ν_g‖` wherever `ν_g ≠ 0` (paper eq. (6) with a ball in place of the
//! box). Its Jacobian is `∂u_g/∂z = (F/‖ν_g‖) (I − n nᵀ) ∂ν_g/∂z`, `n = ν_g/‖ν_g‖`: only the
//! turning of ν_g moves the control, not its length. On a singular arc of the group
//! (`ν_g ≡ 0`, a coast when the law is 0) the control solves `d^{2q}ν_g/dt^{2q} = A + B u_g = 0`;
//! as that derivative is affine in `u_g`, one Newton step from any point is the root, and
//! `∂u_g/∂z = −B⁻¹ ∂(d^{2q}ν_g/dt^{2q})/∂z` at the root.

use super::{
    ControlMode, Flow, FlowError, GradientTape, SetupError, ShotVariables, SingularTapes, TapeRole,
};
use crate::expr::Context;
use crate::pmp::PontryaginSystem;

/// The compiled singular arcs of the shot norm groups.
pub(super) struct GroupTapes {
    /// Per shot control, the group it belongs to.
    pub(super) group_of: Vec<Option<usize>>,
    /// Per group, `d^{2q}ν_g/dt^{2q}` (one output per component), when it has a law.
    pub(super) laws: Vec<Option<GradientTape>>,
    /// Per group, Kelley's matrix `(−1)^q B`, row-major.
    pub(super) kelley: Vec<Option<GradientTape>>,
    /// Per group without a law, why (the analysis outcome in words).
    refusals: Vec<String>,
}

impl GroupTapes {
    /// The outcome of group `g`'s singular analysis, in words.
    pub(super) fn refusal(&self, g: usize) -> &str {
        &self.refusals[g]
    }

    /// Compiles the singular arc of each group in `groups` (its index in the system, its
    /// shot-control indices, F) and puts each component's entry conditions
    /// `d^j νₖ/dt^j = 0`, `j < 2q`, into `singular`.
    pub(super) fn new(
        context: &mut Context,
        system: &PontryaginSystem,
        variables: &ShotVariables,
        groups: &[(usize, Vec<usize>, f64)],
        control_names: &[String],
        singular: &mut SingularTapes,
    ) -> Result<GroupTapes, SetupError> {
        let mut out = GroupTapes {
            group_of: vec![None; variables.m()],
            laws: Vec::new(),
            kelley: Vec::new(),
            refusals: Vec::new(),
        };
        for (g, (index, components, _)) in groups.iter().enumerate() {
            let names: Vec<&str> = components
                .iter()
                .map(|&k| control_names[k].as_str())
                .collect();
            let name = format!("({})", names.join(", "));
            components.iter().for_each(|&k| out.group_of[k] = Some(g));
            let analysis = &system.group_singular[*index];
            out.refusals.push(analysis.describe());
            let Some(arc) = analysis.arc() else {
                out.laws.push(None);
                out.kelley.push(None);
                continue;
            };
            let q2 = 2 * arc.order;
            let tops: Vec<_> = arc.derivatives.iter().map(|d| d[q2]).collect();
            let mut tape =
                |exprs: &[_], role| GradientTape::new(context, system, variables, exprs, role);
            let compiled = tape(&tops, TapeRole::GroupSingularLaw(name.clone())).and_then(|law| {
                let kelley = tape(&arc.kelley, TapeRole::GroupKelley(name.clone()))?;
                let entries = components
                    .iter()
                    .zip(&arc.derivatives)
                    .map(|(&k, d)| {
                        tape(
                            &d[..q2],
                            TapeRole::EntryConditions(control_names[k].clone()),
                        )
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Ok((law, kelley, entries))
            });
            match compiled {
                Ok((law, kelley, entries)) => {
                    for (&k, entry) in components.iter().zip(entries) {
                        singular.entry[k] = Some(entry);
                        singular.entry_counts[k] = q2;
                    }
                    out.laws.push(Some(law));
                    out.kelley.push(Some(kelley));
                }
                Err(SetupError::TooLarge { limit, .. }) => {
                    *out.refusals.last_mut().expect("pushed") =
                        format!("its singular law grows past {limit} nodes");
                    out.laws.push(None);
                    out.kelley.push(None);
                }
                Err(e) => return Err(e),
            }
        }
        Ok(out)
    }
}

impl Flow {
    /// The components of a group share their kind of arc on a phase: saturated, singular, or
    /// (a group whose controls are given by another mode) neither.
    pub(super) fn check_norm_modes(&self, modes: &[ControlMode]) -> Result<(), FlowError> {
        for (g, (components, _)) in self.norm_groups.iter().enumerate() {
            let first = modes[components[0]];
            let differs = components.iter().any(|&k| {
                let (a, b) = (modes[k], first);
                (a == ControlMode::Singular) != (b == ControlMode::Singular)
                    || (a == ControlMode::Saturated) != (b == ControlMode::Saturated)
            });
            if differs {
                return Err(FlowError::GroupModesDiffer {
                    group: self.norm_group_names[g].clone(),
                });
            }
        }
        Ok(())
    }

    /// Whether some group is singular on a phase of `modes`.
    pub fn has_group_singular(&self, modes: &[ControlMode]) -> bool {
        (self.norm_groups.iter())
            .any(|(components, _)| modes[components[0]] == ControlMode::Singular)
    }

    /// Whether some group is singular on the phase `before` and saturated on the next one,
    /// `after`: at that junction `ν_g` and its first `2q - 1` derivatives vanish, so the
    /// saturated direction is 0/0 there and the phase is shot backwards from its end.
    pub fn leaves_group_singular(&self, before: &[ControlMode], after: &[ControlMode]) -> bool {
        self.norm_groups.iter().any(|(components, _)| {
            before[components[0]] == ControlMode::Singular
                && after[components[0]] == ControlMode::Saturated
        })
    }

    /// The singular control of group `g`: `u_g` with `d^{2q}ν_g/dt^{2q} = 0` and its `du`.
    fn resolve_group_singular(&mut self, z: &[f64], g: usize) -> Result<(), FlowError> {
        let (dz, m, width) = (self.dimension(), self.variables.m(), self.variables.width());
        let group = || self.norm_group_names[g].clone();
        let components = self.norm_groups[g].0.clone();
        let r = components.len();
        let Some(tape) = self.groups.laws[g].as_mut() else {
            return Err(FlowError::NormGroupSingular {
                group: group(),
                reason: self.groups.refusals[g].clone(),
            });
        };
        let (top, grad) = (
            &mut self.scratch_nu[..r],
            &mut self.scratch_grad[..r * width],
        );
        for &k in &components {
            self.u[k] = 0.0;
        }
        // At u_g = 0 the top derivative is A and its u_g-gradient B; the root is -B⁻¹A.
        tape.evaluate_with_gradient(z, &self.u, self.lambda0, top, grad);
        let b = nalgebra::DMatrix::from_fn(r, r, |a, c| grad[a * width + dz + components[c]]);
        let lu = b.lu();
        let a = nalgebra::DVector::from_column_slice(top);
        let root = lu
            .solve(&a)
            .ok_or_else(|| FlowError::GroupCoefficientSingular { group: group() })?;
        if root.iter().any(|v| !v.is_finite()) {
            return Err(FlowError::GroupCoefficientSingular { group: group() });
        }
        for (i, &k) in components.iter().enumerate() {
            self.u[k] = -root[i];
            self.warm[k] = self.u[k];
        }
        // ∂u_g/∂z = -B⁻¹ (∂/∂z of the top derivative at the root, through the other controls).
        tape.evaluate_with_gradient(z, &self.u, self.lambda0, top, grad);
        let total = nalgebra::DMatrix::from_fn(r, dz, |a, c| {
            let mut d = grad[a * width + c];
            for j in (0..m).filter(|j| !components.contains(j)) {
                d += grad[a * width + dz + j] * self.du[j * dz + c];
            }
            d
        });
        let sensitivity = lu
            .solve(&total)
            .ok_or_else(|| FlowError::GroupCoefficientSingular { group: group() })?;
        for (i, &k) in components.iter().enumerate() {
            for c in 0..dz {
                self.du[k * dz + c] = -sensitivity[(i, c)];
            }
        }
        Ok(())
    }

    /// Sets `u` and `du` of every group whose components are saturated on this phase; the
    /// other controls are resolved already (their `du` enters through `∂ν/∂u`).
    pub(super) fn resolve_saturated(
        &mut self,
        z: &[f64],
        modes: &[ControlMode],
    ) -> Result<(), FlowError> {
        let (dz, m, width) = (self.dimension(), self.variables.m(), self.variables.width());
        for g in 0..self.norm_groups.len() {
            let (components, bound) = self.norm_groups[g].clone();
            if modes[components[0]] == ControlMode::Singular {
                // ν_g ≡ 0 is one condition on the whole group, not one law per component.
                self.resolve_group_singular(z, g)?;
                continue;
            }
            if !components
                .iter()
                .any(|&k| modes[k] == ControlMode::Saturated)
            {
                continue;
            }
            let (nu, grad) = (&mut self.scratch_nu, &mut self.scratch_grad);
            self.switching
                .evaluate_with_gradient(z, &self.u, self.lambda0, nu, grad);
            let length = components
                .iter()
                .map(|&k| nu[k] * nu[k])
                .sum::<f64>()
                .sqrt();
            if !length.is_finite() {
                return Err(FlowError::SaturatedDirectionUndefined {
                    group: self.norm_group_names[g].clone(),
                });
            }
            // Below 1e-10 of the largest ‖ν_g‖ met so far ν_g is zero up to rounding (a test
            // without units; ν_g vanishes only at isolated instants on a saturated arc).
            self.nu_scale[g] = self.nu_scale[g].max(length);
            if length <= 1e-10 * self.nu_scale[g] {
                // An isolated zero (ν_g(T) = 0 where the final velocity is free): the control
                // keeps its last direction, which the zero does not turn.
                for &k in &components {
                    self.u[k] = self.warm[k];
                    (0..dz).for_each(|c| self.du[k * dz + c] = 0.0);
                }
                continue;
            }
            // Total ∂νₖ/∂z of each component, through the other controls' du.
            let total: Vec<Vec<f64>> = components
                .iter()
                .map(|&k| {
                    (0..dz)
                        .map(|c| {
                            let mut d = grad[k * width + c];
                            for j in (0..m).filter(|j| !components.contains(j)) {
                                d += grad[k * width + dz + j] * self.du[j * dz + c];
                            }
                            d
                        })
                        .collect()
                })
                .collect();
            let direction: Vec<f64> = components.iter().map(|&k| nu[k] / length).collect();
            for (a, &k) in components.iter().enumerate() {
                self.u[k] = bound * direction[a];
                self.warm[k] = self.u[k];
                for c in 0..dz {
                    let along: f64 = (0..components.len())
                        .map(|b| direction[b] * total[b][c])
                        .sum();
                    self.du[k * dz + c] = bound / length * (total[a][c] - direction[a] * along);
                }
            }
        }
        Ok(())
    }
}

/// The norm groups whose components are shot: the group's index in the system, its
/// components in shot-control indices, and its bound.
pub(super) fn shot_norm_groups(
    system: &PontryaginSystem,
    variables: &ShotVariables,
) -> Vec<(usize, Vec<usize>, f64)> {
    (system.norm_groups.iter().enumerate())
        .filter_map(|(g, (components, bound))| {
            let shot: Vec<usize> = components
                .iter()
                .filter_map(|k| variables.controls.iter().position(|c| c == k))
                .collect();
            (!shot.is_empty()).then_some((g, shot, *bound))
        })
        .collect()
}

/// Each shot group's name, its components' names: `(ux, uy)`.
pub(super) fn group_names(
    norm_groups: &[(Vec<usize>, f64)],
    control_names: &[String],
) -> Vec<String> {
    norm_groups
        .iter()
        .map(|(components, _)| {
            let names: Vec<&str> = components
                .iter()
                .map(|&k| control_names[k].as_str())
                .collect();
            format!("({})", names.join(", "))
        })
        .collect()
}
