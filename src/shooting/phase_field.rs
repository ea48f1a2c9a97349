//! The canonical system of one phase as the integrator's vector field, with the variational
//! equations `Φ̇ = (∂F/∂z) Φ` alongside when asked; a reversed phase integrates `-F` in the
//! time `s = -t` (docs/numerics.md §17).

use super::{ControlMode, Flow, FlowError};
use crate::shooting::dop853::VectorField;

/// The canonical system of one phase as a vector field for the integrator; with
/// `variational`, `y = (z, Φ)` with `Φ` column-major `2n × 2n`.
pub struct PhaseField<'a> {
    /// The compiled functions.
    pub flow: &'a mut Flow,
    /// The controls' modes on the phase.
    pub modes: &'a [ControlMode],
    /// Integrate `Φ` alongside.
    pub variational: bool,
    /// Integrate `-F` (a phase shot backwards from its end, in the time `s = -t`).
    pub reversed: bool,
    jacobian: Vec<f64>,
}

impl<'a> PhaseField<'a> {
    /// The field of `modes`.
    pub fn new(flow: &'a mut Flow, modes: &'a [ControlMode], variational: bool) -> Self {
        let d = flow.dimension();
        PhaseField {
            flow,
            modes,
            variational,
            reversed: false,
            jacobian: vec![0.0; d * d],
        }
    }
}

impl VectorField for PhaseField<'_> {
    fn dimension(&self) -> usize {
        let d = self.flow.dimension();
        if self.variational {
            d + d * d
        } else {
            d
        }
    }

    fn controlled(&self) -> usize {
        self.flow.dimension()
    }

    type Error = FlowError;

    fn evaluate(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), FlowError> {
        let d = self.flow.dimension();
        let (z, phi) = y.split_at(d);
        let (dz, dphi) = dy.split_at_mut(d);
        let sign = if self.reversed { -1.0 } else { 1.0 };
        if !self.variational {
            self.flow.field(z, self.modes, dz, None)?;
            dz.iter_mut().for_each(|v| *v *= sign);
            return Ok(());
        }
        self.flow
            .field(z, self.modes, dz, Some(&mut self.jacobian))?;
        dz.iter_mut().for_each(|v| *v *= sign);
        self.jacobian.iter_mut().for_each(|v| *v *= sign);
        for c in 0..d {
            let column = &phi[c * d..(c + 1) * d];
            for r in 0..d {
                let row = &self.jacobian[r * d..(r + 1) * d];
                dphi[c * d + r] = row.iter().zip(column).map(|(a, b)| a * b).sum();
            }
        }
        Ok(())
    }
}
