//! The controls of a norm-bounded group on a saturated arc (docs/numerics.md §16).
//!
//! With `‖u_g‖ ≤ F` and H affine in the group's components, the maximum of `ν_gᵀ u_g` over the
//! ball is `u_g = F ν_g / ‖ν_g‖` wherever `ν_g ≠ 0` (paper eq. (6) with a ball in place of the
//! box). Its Jacobian is `∂u_g/∂z = (F/‖ν_g‖) (I − n nᵀ) ∂ν_g/∂z`, `n = ν_g/‖ν_g‖`: only the
//! turning of ν_g moves the control, not its length.

use super::{ControlMode, Flow, FlowError};

impl Flow {
    /// A singular arc of a group's component is refused before any law is looked for: ν_g ≡ 0
    /// is one condition on the whole group, not one singular law per component.
    pub(super) fn check_norm_modes(&self, modes: &[ControlMode]) -> Result<(), FlowError> {
        for (g, (components, _)) in self.norm_groups.iter().enumerate() {
            if components
                .iter()
                .any(|&k| modes[k] == ControlMode::Singular)
            {
                return Err(FlowError::NormGroupSingular {
                    group: self.norm_group_names[g].clone(),
                });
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
            if components
                .iter()
                .any(|&k| modes[k] == ControlMode::Singular)
            {
                // ν_g ≡ 0 is one condition on the whole group, not one law per component.
                return Err(FlowError::NormGroupSingular {
                    group: self.norm_group_names[g].clone(),
                });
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
