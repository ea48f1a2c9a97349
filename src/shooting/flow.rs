//! The canonical system of the maximum principle on one phase of an arc structure.
//!
//! On a phase every control of the shot subsystem is given by its arc: a bang value, the
//! singular feedback law `uₖ = -A/B` of the analysis stage (paper eq. (9)), or, on a regular
//! interior arc of a control that enters H non-affinely, the root of `∂H/∂uₖ = 0` (found by
//! Newton's method, the maximum requiring `∂²H/∂u² < 0`). With `u = u(z)` so resolved, the
//! state–costate vector `z = (x, λ)` obeys `ż = F(z) = (f(x, u(z)), -∂H/∂x(x, λ, u(z)))`
//! (paper eqs. (1), (5)), and its Jacobian is `∂F/∂z = G_z + G_u ∂u/∂z` with
//! `∂u/∂z = ∇law` on a singular arc and `-H_uu⁻¹ H_uz` on an interior arc (implicit function
//! theorem). [`PhaseField`] integrates `z` and, optionally, the variational equations
//! `Φ̇ = (∂F/∂z) Φ`, `Φ(0) = I`, alongside.

#[path = "boundary_arc.rs"]
pub mod boundary_arc;
#[path = "phase_field.rs"]
mod phase_field;
#[path = "saturated.rs"]
mod saturated;

pub use phase_field::PhaseField;

pub use super::error::FlowError;
use super::error::{SetupError, TapeRole};
use super::functions::{GradientTape, ShotVariables};
use crate::expr::{Context, ExprId};
use crate::pmp::PontryaginSystem;

/// How one control is given on a phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlMode {
    /// A constant: the bound of a bang arc.
    Fixed(f64),
    /// The singular feedback law.
    Singular,
    /// The root of `∂H/∂uₖ = 0` inside the bounds.
    Interior,
    /// A component of a norm-bounded group at its bound: `u_g = F ν_g / ‖ν_g‖`.
    Saturated,
    /// On a boundary arc of state constraint `c` (its index in the analysis): the boundary
    /// law ([`boundary_arc`]).
    Boundary(usize),
}

impl ControlMode {
    /// The arc kind in the reports' words: `bang`, `singular` or `interior`.
    pub fn kind(self) -> &'static str {
        self.arc_kind().name()
    }

    /// The arc kind of the mode.
    pub fn arc_kind(self) -> crate::structure::ArcKind {
        match self {
            ControlMode::Fixed(_) => crate::structure::ArcKind::Bang,
            ControlMode::Singular => crate::structure::ArcKind::Singular,
            ControlMode::Interior => crate::structure::ArcKind::Interior,
            ControlMode::Saturated => crate::structure::ArcKind::Saturated,
            ControlMode::Boundary(_) => crate::structure::ArcKind::Boundary,
        }
    }

    /// The bound of a bang arc.
    pub fn bound(self) -> Option<f64> {
        match self {
            ControlMode::Fixed(b) => Some(b),
            _ => None,
        }
    }

    /// `bang(<bound>)`, `singular` or `interior`.
    pub fn describe(self) -> String {
        match self {
            ControlMode::Fixed(b) => crate::structure::arc_label("bang", Some(b)),
            other => other.kind().to_string(),
        }
    }
}

/// Which function of `(z, u)` to evaluate with its total gradient in `z`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Function {
    /// `H`.
    Hamiltonian,
    /// `νᵏ` of every shot control.
    Switching,
    /// `d^j νᵏ/dt^j` for `j < 2q` of shot control `k` (its singular-arc entry conditions).
    Entry(usize),
    /// Kelley's `L` of shot control `k`.
    Kelley(usize),
    /// Kelley's matrix `L = (−1)^q B` of norm group `g` (row-major `m_g × m_g`).
    GroupKelley(usize),
    /// `[g, νᵏ]` of state constraint `c`: the entry conditions of its boundary arc.
    BoundaryEntry(usize),
    /// `[μ, g]` of state constraint `c` on its boundary arc.
    BoundaryMultiplier(usize),
    /// `[g]` of state constraint `c`.
    Constraint(usize),
}

/// The compiled functions of the shot subsystem.
pub struct Flow {
    /// The shot subsystem.
    pub variables: ShotVariables,
    /// λ0 (the paper's convention fixes it to -1).
    pub lambda0: f64,
    /// Names of the shot controls, for messages.
    pub control_names: Vec<String>,
    /// Bounds of the shot controls.
    pub bounds: Vec<(f64, f64)>,
    /// The terminal constraints of the shot states (`None`: the target is a point).
    pub target: Option<super::target::TargetTapes>,
    /// The norm-bounded groups of shot controls: shot-control indices and the bound F.
    pub norm_groups: Vec<(Vec<usize>, f64)>,
    /// Their names, for messages.
    pub norm_group_names: Vec<String>,
    /// Per group, the largest `‖ν_g‖` met so far (the scale of its rounding test).
    nu_scale: Vec<f64>,
    /// The singular arcs of the groups.
    groups: saturated::GroupTapes,
    field: GradientTape,
    switching: GradientTape,
    hamiltonian: GradientTape,
    laws: Vec<Option<GradientTape>>,
    entry: Vec<Option<GradientTape>>,
    kelley: Vec<Option<GradientTape>>,
    entry_counts: Vec<usize>,
    /// Per shot control, the bound its singular tapes grew past (then it has no law).
    law_too_large: Vec<Option<usize>>,
    warm: Vec<f64>,
    u: Vec<f64>,
    du: Vec<f64>,
    values: Vec<f64>,
    gradient: Vec<f64>,
    // Scratch of `resolve`, which runs at every integrator stage.
    scratch_nu: Vec<f64>,
    scratch_grad: Vec<f64>,
    /// Per state constraint of the analysis, its tapes (empty until
    /// [`Flow::set_state_constraints`]).
    boundary: Vec<boundary_arc::ConstraintTapes>,
}

/// The compiled functions of the singular arcs of the shot controls, one entry per control.
#[derive(Default)]
pub(super) struct SingularTapes {
    laws: Vec<Option<GradientTape>>,
    pub(super) entry: Vec<Option<GradientTape>>,
    kelley: Vec<Option<GradientTape>>,
    pub(super) entry_counts: Vec<usize>,
    too_large: Vec<Option<usize>>,
}

impl SingularTapes {
    /// Compiles the law, entry conditions and Kelley's quantity of control `k` when it has a
    /// singular arc of finite order. When one of them grows past the derivation bound the
    /// control has no law (a structure without its singular arcs can still be shot).
    fn push(
        &mut self,
        context: &mut Context,
        system: &PontryaginSystem,
        variables: &ShotVariables,
        k: usize,
        name: &str,
    ) -> Result<(), SetupError> {
        let Some(arc) = system.singular[k].arc() else {
            self.push_none(None);
            return Ok(());
        };
        let q2 = 2 * arc.order;
        let mut tape =
            |exprs: &[ExprId], role| GradientTape::new(context, system, variables, exprs, role);
        let tapes = tape(&[arc.law], TapeRole::SingularLaw(name.to_string())).and_then(|law| {
            let entry = tape(
                &arc.derivatives[..q2],
                TapeRole::EntryConditions(name.to_string()),
            )?;
            let kelley = tape(&[arc.kelley], TapeRole::Kelley(name.to_string()))?;
            Ok((law, entry, kelley))
        });
        match tapes {
            Ok((law, entry, kelley)) => {
                self.laws.push(Some(law));
                self.entry.push(Some(entry));
                self.kelley.push(Some(kelley));
                self.entry_counts.push(q2);
                self.too_large.push(None);
            }
            Err(SetupError::TooLarge { limit, .. }) => self.push_none(Some(limit)),
            Err(e) => return Err(e),
        }
        Ok(())
    }

    fn push_none(&mut self, too_large: Option<usize>) {
        self.laws.push(None);
        self.entry.push(None);
        self.kelley.push(None);
        self.entry_counts.push(0);
        self.too_large.push(too_large);
    }
}

/// H of the shot subsystem alone, `λ0 + Σ_{i in S} λᵢ fᵢ` (the other groups' terms involve
/// symbols of other subsystems).
fn subsystem_hamiltonian(
    context: &mut Context,
    system: &PontryaginSystem,
    variables: &ShotVariables,
) -> ExprId {
    let mut terms = vec![context.symbol_expr(system.lambda0)];
    for &i in &variables.states {
        let lam = context.symbol_expr(system.costates[i]);
        terms.push(context.mul(lam, system.dynamics[i]));
    }
    context.sum(&terms)
}

/// The canonical equations of the shot subsystem: `ẋᵢ = fᵢ`, then `λ̇ᵢ = -∂H/∂xᵢ`.
fn canonical_field(system: &PontryaginSystem, variables: &ShotVariables) -> Vec<ExprId> {
    let mut field_exprs: Vec<ExprId> = (variables.states.iter())
        .map(|&i| system.dynamics[i])
        .collect();
    field_exprs.extend((variables.states.iter()).map(|&i| system.costate_equations[i]));
    field_exprs
}

impl Flow {
    /// Compiles the functions of the subsystem `variables` of `system`; `control_names` and
    /// `bounds` are those of the shot controls.
    pub fn new(
        system: &PontryaginSystem,
        variables: ShotVariables,
        control_names: Vec<String>,
        bounds: Vec<(f64, f64)>,
    ) -> Result<Flow, SetupError> {
        let mut context = system.context.clone();
        let n = variables.n();
        let h = subsystem_hamiltonian(&mut context, system, &variables);
        let field_exprs = canonical_field(system, &variables);
        let switching_exprs: Vec<ExprId> = variables
            .controls
            .iter()
            .map(|&k| system.switching_functions[k])
            .collect();
        let tape = |context: &mut Context, exprs: &[ExprId], role| {
            GradientTape::new(context, system, &variables, exprs, role)
        };
        let field = tape(&mut context, &field_exprs, TapeRole::CanonicalEquations)?;
        let switching = tape(&mut context, &switching_exprs, TapeRole::SwitchingFunctions)?;
        let hamiltonian = tape(&mut context, &[h], TapeRole::Hamiltonian)?;
        let mut singular = SingularTapes::default();
        for (&k, name) in variables.controls.iter().zip(&control_names) {
            singular.push(&mut context, system, &variables, k, name)?;
        }
        let target = super::target::TargetTapes::new(&mut context, system, &variables)?;
        let shot_groups = saturated::shot_norm_groups(system, &variables);
        let groups = saturated::GroupTapes::new(
            &mut context,
            system,
            &variables,
            &shot_groups,
            &control_names,
            &mut singular,
        )?;
        let norm_groups: Vec<(Vec<usize>, f64)> = shot_groups
            .into_iter()
            .map(|(_, shot, bound)| (shot, bound))
            .collect();
        let norm_group_names = saturated::group_names(&norm_groups, &control_names);
        let m = variables.m();
        Ok(Flow {
            warm: bounds.iter().map(|b| 0.5 * (b.0 + b.1)).collect(),
            u: vec![0.0; m],
            du: vec![0.0; m * 2 * n],
            values: vec![0.0; 2 * n],
            gradient: vec![0.0; 2 * n * (2 * n + m)],
            scratch_nu: vec![0.0; m],
            scratch_grad: vec![0.0; m * (2 * n + m)],
            boundary: Vec::new(),
            control_names,
            bounds,
            target,
            nu_scale: vec![0.0; norm_groups.len()],
            norm_groups,
            norm_group_names,
            variables,
            lambda0: -1.0,
            field,
            switching,
            hamiltonian,
            groups,
            laws: singular.laws,
            entry: singular.entry,
            kelley: singular.kelley,
            entry_counts: singular.entry_counts,
            law_too_large: singular.too_large,
        })
    }

    /// `2q`: the number of conditions at the entry of a singular arc of shot control `k`
    /// (0 without a singular arc of finite order).
    pub fn entry_conditions(&self, k: usize) -> usize {
        self.entry_counts[k]
    }

    /// `2n`, the length of `z`.
    pub fn dimension(&self) -> usize {
        2 * self.variables.n()
    }

    /// Whether shot control `k` has a singular arc of finite order (a law).
    pub fn has_singular_law(&self, k: usize) -> bool {
        match self.groups.group_of[k] {
            Some(g) => self.groups.laws[g].is_some(),
            None => self.laws[k].is_some(),
        }
    }

    /// Sets the starting values of the interior-arc Newton iteration.
    pub fn set_warm_start(&mut self, u: &[f64]) {
        self.warm.copy_from_slice(u);
    }

    /// Resolves the controls at `z` on a phase into `self.u` and `self.du` (row-major
    /// `m × 2n`).
    fn resolve(&mut self, z: &[f64], modes: &[ControlMode]) -> Result<(), FlowError> {
        self.check_norm_modes(modes)?;
        let m = self.variables.m();
        self.du.iter_mut().for_each(|v| *v = 0.0);
        for (k, mode) in modes.iter().enumerate() {
            self.u[k] = match *mode {
                ControlMode::Fixed(v) => v,
                _ => self.warm[k],
            };
        }
        let interior: Vec<usize> = (0..m)
            .filter(|&k| modes[k] == ControlMode::Interior)
            .collect();
        if !interior.is_empty() {
            self.resolve_interior(z, &interior)?;
        }
        for k in 0..m {
            if let ControlMode::Boundary(c) = modes[k] {
                self.resolve_boundary(z, k, c)?;
            }
            if modes[k] != ControlMode::Singular || self.groups.group_of[k].is_some() {
                continue;
            }
            self.resolve_singular(z, k)?;
        }
        self.resolve_saturated(z, modes)
    }

    /// The interior controls `u_I` at `z`: Newton on `ν_I(z, u) = 0` from the warm start,
    /// and their sensitivity `∂u_I/∂z = -H_{u_I u_I}⁻¹ H_{u_I z}` at the root.
    fn resolve_interior(&mut self, z: &[f64], interior: &[usize]) -> Result<(), FlowError> {
        let dz = self.dimension();
        let width = self.variables.width();
        let (nu, grad) = (&mut self.scratch_nu, &mut self.scratch_grad);
        let r = interior.len();
        let mut converged = false;
        for _ in 0..50 {
            self.switching
                .evaluate_with_gradient(z, &self.u, self.lambda0, nu, grad);
            let jac = nalgebra::DMatrix::from_fn(r, r, |a, b| {
                grad[interior[a] * width + dz + interior[b]]
            });
            let rhs = nalgebra::DVector::from_fn(r, |a, _| nu[interior[a]]);
            let step = jac.lu().solve(&rhs).ok_or(FlowError::SingularCurvature)?;
            let mut largest = 0.0f64;
            for (a, &k) in interior.iter().enumerate() {
                self.u[k] -= step[a];
                largest = largest.max(step[a].abs() / (1.0 + self.u[k].abs()));
            }
            if !largest.is_finite() {
                break;
            }
            if largest < 1e-15 {
                converged = true;
                break;
            }
        }
        if !converged {
            let names: Vec<&str> = interior
                .iter()
                .map(|&k| self.control_names[k].as_str())
                .collect();
            return Err(FlowError::NoInteriorRoot {
                controls: names.join(", "),
            });
        }
        // ∂u_I/∂z = -H_{u_I u_I}⁻¹ H_{u_I z} at the root.
        self.switching
            .evaluate_with_gradient(z, &self.u, self.lambda0, nu, grad);
        let juu =
            nalgebra::DMatrix::from_fn(r, r, |a, b| grad[interior[a] * width + dz + interior[b]]);
        let juz = nalgebra::DMatrix::from_fn(r, dz, |a, c| grad[interior[a] * width + c]);
        let sensitivity = juu.lu().solve(&juz).ok_or(FlowError::SingularCurvature)?;
        for (a, &k) in interior.iter().enumerate() {
            self.warm[k] = self.u[k];
            for c in 0..dz {
                self.du[k * dz + c] = -sensitivity[(a, c)];
            }
        }
        Ok(())
    }

    /// Singular control `k` at `z` from its feedback law, and its total derivative in `z`
    /// through the other controls.
    fn resolve_singular(&mut self, z: &[f64], k: usize) -> Result<(), FlowError> {
        let m = self.variables.m();
        let dz = self.dimension();
        let width = self.variables.width();
        let control = || self.control_names[k].clone();
        let tape = match (self.laws[k].as_mut(), self.law_too_large[k]) {
            (Some(tape), _) => tape,
            (None, Some(limit)) => {
                return Err(FlowError::SingularLawTooLarge {
                    control: control(),
                    limit,
                })
            }
            (None, None) => return Err(FlowError::NoSingularLaw { control: control() }),
        };
        let mut value = [0.0];
        let grad = &mut self.scratch_grad[..width];
        tape.evaluate_with_gradient(z, &self.u, self.lambda0, &mut value, grad);
        if !value[0].is_finite() {
            return Err(FlowError::SingularLawNotFinite {
                control: self.control_names[k].clone(),
            });
        }
        self.u[k] = value[0];
        for c in 0..dz {
            let mut d = grad[c];
            for j in 0..m {
                if j != k {
                    d += grad[dz + j] * self.du[j * dz + c];
                }
            }
            self.du[k * dz + c] = d;
        }
        Ok(())
    }

    /// The controls at `z` on a phase.
    pub fn controls(&mut self, z: &[f64], modes: &[ControlMode]) -> Result<Vec<f64>, FlowError> {
        self.resolve(z, modes)?;
        Ok(self.u.clone())
    }

    /// `∂²H/∂uₖ²` at `(z, u)` (the curvature of H in an interior control).
    pub fn switching_curvature(&mut self, z: &[f64], u: &[f64], k: usize) -> f64 {
        let (m, width) = (self.variables.m(), self.variables.width());
        let mut nu = vec![0.0; m];
        let mut grad = vec![0.0; m * width];
        self.switching
            .evaluate_with_gradient(z, u, self.lambda0, &mut nu, &mut grad);
        grad[k * width + self.dimension() + k]
    }

    /// `F(z)` into `dz` and, when `jacobian` is given, `∂F/∂z` (row-major `2n × 2n`).
    pub fn field(
        &mut self,
        z: &[f64],
        modes: &[ControlMode],
        dz_out: &mut [f64],
        jacobian: Option<&mut [f64]>,
    ) -> Result<(), FlowError> {
        self.resolve(z, modes)?;
        let boundary = modes.iter().find_map(|m| match m {
            ControlMode::Boundary(c) => Some(*c),
            _ => None,
        });
        let field = match boundary {
            Some(c) => &mut boundary_arc::arc_of(&mut self.boundary, c)?.field,
            None => &mut self.field,
        };
        match jacobian {
            None => field.evaluate(z, &self.u, self.lambda0, dz_out),
            Some(jac) => {
                field.evaluate_with_gradient(
                    z,
                    &self.u,
                    self.lambda0,
                    &mut self.values,
                    &mut self.gradient,
                );
                dz_out.copy_from_slice(&self.values);
                total_gradient(
                    &self.gradient,
                    &self.du,
                    self.dimension(),
                    self.variables.m(),
                    jac,
                );
            }
        }
        if dz_out.iter().any(|v| !v.is_finite()) {
            return Err(FlowError::NotFinite);
        }
        Ok(())
    }

    /// A function of `(z, u(z))` and its total gradient in `z` (row-major, `outputs × 2n`).
    pub fn function(
        &mut self,
        which: Function,
        z: &[f64],
        modes: &[ControlMode],
    ) -> Result<(Vec<f64>, Vec<f64>), FlowError> {
        self.resolve(z, modes)?;
        let (dz, m, width) = (self.dimension(), self.variables.m(), self.variables.width());
        let name = |k: usize| self.control_names[k].clone();
        let tape = match which {
            Function::Hamiltonian => &mut self.hamiltonian,
            Function::Switching => &mut self.switching,
            Function::Entry(k) => self.entry[k]
                .as_mut()
                .ok_or_else(|| FlowError::NoSingularArc { control: name(k) })?,
            Function::Kelley(k) => self.kelley[k]
                .as_mut()
                .ok_or_else(|| FlowError::NoSingularArc { control: name(k) })?,
            Function::GroupKelley(g) => {
                let group = self.norm_group_names[g].clone();
                let reason = self.groups.refusal(g).to_string();
                self.groups.kelley[g]
                    .as_mut()
                    .ok_or(FlowError::NormGroupSingular { group, reason })?
            }
            Function::BoundaryEntry(c) | Function::BoundaryMultiplier(c) => {
                let arc = boundary_arc::arc_of(&mut self.boundary, c)?;
                match which {
                    Function::BoundaryEntry(_) => &mut arc.entry,
                    _ => &mut arc.multiplier,
                }
            }
            Function::Constraint(c) => self
                .boundary
                .get_mut(c)
                .and_then(|t| t.value.as_mut())
                .ok_or(FlowError::NoBoundaryArc { constraint: c })?,
        };
        let r = tape.outputs();
        let mut values = vec![0.0; r];
        let mut grad = vec![0.0; r * width];
        tape.evaluate_with_gradient(z, &self.u, self.lambda0, &mut values, &mut grad);
        let mut total = vec![0.0; r * dz];
        total_gradient(&grad, &self.du, dz, m, &mut total);
        Ok((values, total))
    }
}

/// `G_z + G_u ∂u/∂z` for a row-major gradient `rows × (2n + m)`.
fn total_gradient(gradient: &[f64], du: &[f64], dz: usize, m: usize, out: &mut [f64]) {
    let width = dz + m;
    let rows = gradient.len() / width;
    for r in 0..rows {
        let row = &gradient[r * width..(r + 1) * width];
        for c in 0..dz {
            let mut v = row[c];
            for k in 0..m {
                v += row[dz + k] * du[k * dz + c];
            }
            out[r * dz + c] = v;
        }
    }
}
