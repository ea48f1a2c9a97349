//! Settings of the direct solve, with defaults and validation.

use serde::{Deserialize, Serialize};

/// Settings of the SCP loop and the final Newton polish. Plain public fields with defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScpSettings {
    /// Iteration limit of the SCP loop on each mesh.
    pub max_iterations: usize,
    /// Converged when the scaled step is at most this (∞-norm)...
    pub step_tolerance: f64,
    /// ...and the scaled defects are at most this...
    pub defect_tolerance: f64,
    /// ...and the virtual control is at most this.
    pub virtual_control_tolerance: f64,
    /// Hand over to the Newton polish when the step and the defects are below these.
    pub polish_step: f64,
    /// See `polish_step`.
    pub polish_defect: f64,
    /// Newton iteration limit of the polish.
    pub polish_iterations: usize,
    /// The polish stops when the KKT residual is at most this.
    pub kkt_tolerance: f64,
    /// Initial trust-region weight `w_tr`.
    pub trust_weight: f64,
    /// Bounds of the trust-region weight.
    pub trust_weight_min: f64,
    /// See `trust_weight_min`.
    pub trust_weight_max: f64,
    /// Initial virtual-control weight `w_vc` (raised ×10 when a defect multiplier exceeds
    /// half of it, the exact-penalty condition).
    pub virtual_weight: f64,
    /// Lower bound on T as a fraction of the initial guess of T.
    pub minimum_time_fraction: f64,
    /// Mesh sequencing: solve on N/2^k, ..., N/2, N, starting at no fewer than this many
    /// intervals (0 disables sequencing).
    pub coarsest_intervals: usize,
    /// Interior-point tolerance of the subproblems.
    pub conic_tolerance: f64,
    /// On every mesh after the first, try the Newton polish from the interpolated solution
    /// before any SCP iteration.
    pub newton_on_refined_meshes: bool,
    /// Weight γ of the control-variation penalty `γ Σ (û_{k+1} - û_k)²` (scaled controls,
    /// objective T̂ = T / T_ref) that suppresses ringing on singular arcs; 0 turns it off.
    pub control_variation_weight: f64,
}

impl Default for ScpSettings {
    fn default() -> ScpSettings {
        ScpSettings {
            max_iterations: 200,
            step_tolerance: 1e-8,
            defect_tolerance: 1e-9,
            virtual_control_tolerance: 1e-10,
            polish_step: 1e-3,
            polish_defect: 1e-5,
            polish_iterations: 50,
            kkt_tolerance: 1e-11,
            trust_weight: 1e-2,
            trust_weight_min: 1e-10,
            trust_weight_max: 1e8,
            virtual_weight: 1e2,
            minimum_time_fraction: 1e-3,
            coarsest_intervals: 25,
            conic_tolerance: 1e-9,
            newton_on_refined_meshes: true,
            control_variation_weight: 1e-7,
        }
    }
}

impl ScpSettings {
    /// Checks the settings; the error says which field is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("step_tolerance", self.step_tolerance),
            ("defect_tolerance", self.defect_tolerance),
            ("virtual_control_tolerance", self.virtual_control_tolerance),
            ("polish_step", self.polish_step),
            ("polish_defect", self.polish_defect),
            ("kkt_tolerance", self.kkt_tolerance),
            ("trust_weight", self.trust_weight),
            ("trust_weight_min", self.trust_weight_min),
            ("trust_weight_max", self.trust_weight_max),
            ("virtual_weight", self.virtual_weight),
            ("minimum_time_fraction", self.minimum_time_fraction),
            ("conic_tolerance", self.conic_tolerance),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a positive number, found {v}"));
            }
        }
        let gamma = self.control_variation_weight;
        if !(gamma.is_finite() && gamma >= 0.0) {
            return Err(format!(
                "control_variation_weight must be a non-negative number, found {gamma}"
            ));
        }
        if self.trust_weight_min > self.trust_weight_max {
            return Err("trust_weight_min must not exceed trust_weight_max".into());
        }
        if self.max_iterations == 0 {
            return Err("max_iterations must be at least 1".into());
        }
        Ok(())
    }
}
