//! The multiple-shooting problem of an arc structure (docs/numerics.md §7).
//!
//! The structure is a sequence of phases `j = 0 … P-1` with durations `τⱼ` (`T = Σ τⱼ`); on
//! each, every shot control has a [`ControlMode`]. Unknowns: `λ(0)` (the initial state is
//! given), the state–costate vector `zⱼ` at the start of every later phase, and the
//! durations. λ0 = -1 fixes the costates' scale (H is homogeneous in `(λ0, λ)`). Conditions:
//! - continuity `zⱼ - Φ_{j-1}(z_{j-1}, τ_{j-1}) = 0` at every phase boundary;
//! - the final state `xᵢ(T) = x_{f,i}`, or transversality `λᵢ(T) = 0` where it is free;
//!   with a target manifold `g(x(T)) = 0` (`super::target`), the constraints and
//!   `λᵢ(T) = Σⱼ μⱼ ∂gⱼ/∂xᵢ` with the multipliers `μ` among the unknowns (after the phase
//!   start values, before the durations);
//! - `H(T) = 0` (H is constant along the extremal of an autonomous problem);
//! - at a junction where control k switches between two bang values, or between a bound and
//!   an interior arc, `νᵏ = 0`; where two saturated phases of a norm group meet (every mode
//!   unchanged), `νᵏ = 0` for each component: the direction turns over at `ν_g = 0`;
//! - where a singular arc of order q begins (t = 0 included), `d^jνᵏ/dt^j = 0` for j < 2q
//!   (paper eq. (8) and the derivatives of eq. (9)); leaving a singular arc needs no condition.
//!
//! The system is square when every junction contributes as many conditions as unknowns; a
//! singular arc that starts at t = 0 contributes conditions without a time, so the structure
//! is overdetermined unless the initial state lies on the singular surface, and the least
//! squares residual then says by how much it misses. The Jacobian is exact: `∂Φ/∂z` from the
//! variational equations, `∂Φ/∂τ = F(Φ)`.

use super::dop853::{integrate, DenseOutput, Settings, Statistics};
use super::error::ShootingError;
use super::flow::{ControlMode, Flow, Function, PhaseField};
use nalgebra::DMatrix;

/// One condition of the shooting problem.
#[derive(Clone, Debug, PartialEq)]
pub enum Condition {
    /// Component `component` of `z` is continuous at the start of phase `phase` (≥ 1).
    Continuity {
        /// The phase.
        phase: usize,
        /// Index into `z = (x, λ)`.
        component: usize,
    },
    /// `xᵢ(T)` equals its target (index into the shot states).
    FinalState(usize),
    /// `λᵢ(T) = 0` for a free final state; `λᵢ(T) = Σⱼ μⱼ ∂gⱼ/∂xᵢ` on a target manifold.
    Transversality(usize),
    /// `gⱼ(x(T)) = 0`: terminal constraint j of the target manifold.
    Terminal(usize),
    /// `H(T) = 0`.
    Hamiltonian,
    /// `νᵏ = 0` at the start of phase `phase`.
    Switch {
        /// Shot control index.
        control: usize,
        /// The phase that starts at the junction.
        phase: usize,
    },
    /// `d^jνᵏ/dt^j = 0` at the start of the singular arc that begins with phase `phase`.
    SingularEntry {
        /// Shot control index.
        control: usize,
        /// The phase that starts the singular arc (0: at t = 0).
        phase: usize,
        /// `j`.
        derivative: usize,
    },
}

/// The shooting problem of one phase sequence.
pub struct ShootingProblem<'a> {
    /// The compiled functions.
    pub flow: &'a mut Flow,
    /// Modes per phase.
    pub phases: Vec<Vec<ControlMode>>,
    /// `x(0)` of the shot states.
    pub initial_state: Vec<f64>,
    /// `x(T)` of the shot states where fixed.
    pub final_state: Vec<Option<f64>>,
    /// The conditions, in the order of the residual.
    pub conditions: Vec<Condition>,
    /// Integrator settings.
    pub integrator: Settings,
    /// Residual `i` is divided by `row_scale[i]`.
    pub row_scale: Vec<f64>,
    /// Integrator statistics summed over every evaluation.
    pub statistics: Statistics,
    /// Starting values of interior-arc controls at the start of each phase (from the
    /// direct solution); empty when there are none.
    pub warm_starts: Vec<Vec<f64>>,
    /// The multipliers `μ` of the terminal constraints that [`ShootingProblem::pack`] starts
    /// from (zeros unless set).
    pub multiplier_guess: Vec<f64>,
}

/// The result of integrating every phase from the unknowns.
pub struct PhaseSweep {
    /// Start values `zⱼ`.
    pub starts: Vec<Vec<f64>>,
    /// End values.
    pub ends: Vec<Vec<f64>>,
    /// `∂(end)/∂(start)`, column-major `2n × 2n`, when requested.
    pub sensitivities: Vec<Vec<f64>>,
    /// `F` at each end.
    pub end_fields: Vec<Vec<f64>>,
    /// Phase start times.
    pub start_times: Vec<f64>,
    /// Dense output per phase, when requested.
    pub dense: Vec<DenseOutput>,
}

impl<'a> ShootingProblem<'a> {
    /// Sets up the conditions of `phases`.
    pub fn new(
        flow: &'a mut Flow,
        phases: Vec<Vec<ControlMode>>,
        initial_state: Vec<f64>,
        final_state: Vec<Option<f64>>,
        integrator: Settings,
    ) -> ShootingProblem<'a> {
        let n = initial_state.len();
        let m = flow.variables.m();
        let mut conditions = Vec::new();
        for phase in 1..phases.len() {
            for component in 0..2 * n {
                conditions.push(Condition::Continuity { phase, component });
            }
        }
        for (i, target) in final_state.iter().enumerate() {
            conditions.push(match target {
                Some(_) => Condition::FinalState(i),
                None => Condition::Transversality(i),
            });
        }
        let targets = flow.target.as_ref().map_or(0, |t| t.len());
        conditions.extend((0..targets).map(Condition::Terminal));
        conditions.push(Condition::Hamiltonian);
        for (j, modes) in phases.iter().enumerate() {
            for k in 0..m {
                let before = if j == 0 { None } else { Some(phases[j - 1][k]) };
                let after = modes[k];
                let entry = after == ControlMode::Singular && before != Some(after);
                if entry {
                    let q2 = flow.entry_conditions(k);
                    for derivative in 0..q2 {
                        conditions.push(Condition::SingularEntry {
                            control: k,
                            phase: j,
                            derivative,
                        });
                    }
                    continue;
                }
                let switch = match (before, after) {
                    (Some(ControlMode::Fixed(a)), ControlMode::Fixed(b)) => a != b,
                    (Some(ControlMode::Fixed(_)), ControlMode::Interior) => true,
                    (Some(ControlMode::Interior), ControlMode::Fixed(_)) => true,
                    // Two saturated phases with every mode unchanged meet where ν_g passes
                    // through 0 and the direction of the group turns over.
                    (Some(ControlMode::Saturated), ControlMode::Saturated) => {
                        phases[j - 1] == phases[j]
                    }
                    _ => false,
                };
                if switch {
                    conditions.push(Condition::Switch {
                        control: k,
                        phase: j,
                    });
                }
            }
        }
        let rows = conditions.len();
        ShootingProblem {
            flow,
            phases,
            initial_state,
            final_state,
            conditions,
            integrator,
            row_scale: vec![1.0; rows],
            statistics: Statistics::default(),
            warm_starts: Vec::new(),
            multiplier_guess: vec![0.0; targets],
        }
    }

    /// Number of terminal constraints (multipliers among the unknowns).
    pub fn targets(&self) -> usize {
        self.multiplier_guess.len()
    }

    /// Number of unknowns: `n + (P-1)·2n + p + P`.
    pub fn unknowns(&self) -> usize {
        let n = self.initial_state.len();
        let p = self.phases.len();
        n + (p - 1) * 2 * n + self.targets() + p
    }

    /// Index of the first multiplier `μ₁` in the unknowns.
    pub fn multiplier_offset(&self) -> usize {
        self.duration_offset() - self.targets()
    }

    /// The multipliers `μ` of the unknowns `w`.
    pub fn multipliers(&self, w: &[f64]) -> Vec<f64> {
        w[self.multiplier_offset()..self.duration_offset()].to_vec()
    }

    /// Index of the first duration in the unknowns.
    pub fn duration_offset(&self) -> usize {
        self.unknowns() - self.phases.len()
    }

    /// The unknowns from phase start values (`starts[0]` full `z(0)`) and durations.
    pub fn pack(&self, starts: &[Vec<f64>], durations: &[f64]) -> Vec<f64> {
        let n = self.initial_state.len();
        let mut w = starts[0][n..].to_vec();
        for z in &starts[1..] {
            w.extend_from_slice(z);
        }
        w.extend_from_slice(&self.multiplier_guess);
        w.extend_from_slice(durations);
        w
    }

    /// The phase start values and durations of the unknowns `w`.
    pub fn unpack(&self, w: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
        let n = self.initial_state.len();
        let p = self.phases.len();
        let mut z0 = self.initial_state.clone();
        z0.extend_from_slice(&w[..n]);
        let mut starts = vec![z0];
        for j in 1..p {
            let at = n + (j - 1) * 2 * n;
            starts.push(w[at..at + 2 * n].to_vec());
        }
        (starts, w[self.duration_offset()..].to_vec())
    }

    /// Integrates every phase from its start value.
    pub fn sweep(
        &mut self,
        w: &[f64],
        variational: bool,
        dense: bool,
    ) -> Result<PhaseSweep, ShootingError> {
        let (starts, durations) = self.unpack(w);
        let d = 2 * self.initial_state.len();
        let mut sweep = PhaseSweep {
            starts: starts.clone(),
            ends: Vec::new(),
            sensitivities: Vec::new(),
            end_fields: Vec::new(),
            start_times: Vec::new(),
            dense: Vec::new(),
        };
        let mut t = 0.0;
        for (j, z) in starts.iter().enumerate() {
            sweep.start_times.push(t);
            let modes = self.phases[j].clone();
            let mut y0 = z.clone();
            if variational {
                for c in 0..d {
                    for r in 0..d {
                        y0.push(if r == c { 1.0 } else { 0.0 });
                    }
                }
            }
            if let Some(u) = self.warm_starts.get(j) {
                self.flow.set_warm_start(u);
            }
            let tau = durations[j];
            if tau.is_nan() || tau < 0.0 || !tau.is_finite() {
                return Err(ShootingError::InvalidDuration {
                    phase: j + 1,
                    duration: tau,
                });
            }
            let mut field = PhaseField::new(self.flow, &modes, variational);
            let solution = integrate(&mut field, t, &y0, t + tau, &self.integrator, dense)
                .map_err(|error| ShootingError::Integration {
                    phase: j + 1,
                    start: t,
                    error,
                })?;
            self.statistics.steps += solution.statistics.steps;
            self.statistics.rejected += solution.statistics.rejected;
            self.statistics.evaluations += solution.statistics.evaluations;
            let end = solution.y_end[..d].to_vec();
            let mut f = vec![0.0; d];
            self.flow.field(&end, &modes, &mut f, None)?;
            if variational {
                sweep.sensitivities.push(solution.y_end[d..].to_vec());
            }
            if let Some(dense) = solution.dense {
                sweep.dense.push(dense);
            }
            sweep.ends.push(end);
            sweep.end_fields.push(f);
            t += tau;
        }
        Ok(sweep)
    }

    /// The scaled residual and, with `jacobian`, its Jacobian.
    pub fn evaluate(
        &mut self,
        w: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<DMatrix<f64>>), ShootingError> {
        let sweep = self.sweep(w, jacobian, false)?;
        let n = self.initial_state.len();
        let d = 2 * n;
        let p = self.phases.len();
        let rows = self.conditions.len();
        let cols = self.unknowns();
        let tau0 = self.duration_offset();
        let mut r = vec![0.0; rows];
        let mut jac = jacobian.then(|| DMatrix::<f64>::zeros(rows, cols));
        let column = unknown_column(n);
        let last = p - 1;
        // g and its normals at x(T), once per evaluation for every terminal and
        // transversality row.
        let manifold = self.flow.target.as_mut().map(|t| {
            let end = &sweep.ends[last];
            (t.constraints(end), t.normals(end))
        });
        for (row, condition) in self.conditions.clone().iter().enumerate() {
            match *condition {
                Condition::Continuity { phase, component } => {
                    r[row] = sweep.starts[phase][component] - sweep.ends[phase - 1][component];
                    if let Some(jm) = jac.as_mut() {
                        jm[(row, column(phase, component).expect("j ≥ 1"))] += 1.0;
                        self.end_row(jm, row, &sweep, phase - 1, component, -1.0, &column, tau0);
                    }
                }
                Condition::FinalState(i) | Condition::Transversality(i) => {
                    let (component, target) = match *condition {
                        Condition::FinalState(_) => (i, self.final_state[i].unwrap_or(0.0)),
                        _ => (n + i, 0.0),
                    };
                    r[row] = sweep.ends[last][component] - target;
                    if let Some(jm) = jac.as_mut() {
                        self.end_row(jm, row, &sweep, last, component, 1.0, &column, tau0);
                    }
                    if matches!(condition, Condition::Transversality(_)) {
                        r[row] -= self.manifold_normal(
                            w,
                            &sweep,
                            i,
                            manifold.as_ref().map(|m| &m.1),
                            jac.as_mut().map(|j| (j, row)),
                        );
                    }
                }
                Condition::Terminal(j) => {
                    let Some((g, _)) = manifold.as_ref() else {
                        continue;
                    };
                    r[row] = g.values[j];
                    if let Some(jm) = jac.as_mut() {
                        let grad = &g.gradient[j * d..(j + 1) * d];
                        self.end_function_row(jm, row, &sweep, grad, 1.0, &column, tau0);
                    }
                }
                Condition::Hamiltonian => {
                    let modes = self.phases[last].clone();
                    let (v, g) =
                        self.flow
                            .function(Function::Hamiltonian, &sweep.ends[last], &modes)?;
                    r[row] = v[0];
                    if let Some(jm) = jac.as_mut() {
                        // d H(end)/d(start) = ∇H · Φ; d/dτ = ∇H · F.
                        let phi = &sweep.sensitivities[last];
                        for c in 0..d {
                            let dv: f64 = (0..d).map(|a| g[a] * phi[c * d + a]).sum();
                            if let Some(col) = column(last, c) {
                                jm[(row, col)] += dv;
                            }
                        }
                        let f = &sweep.end_fields[last];
                        jm[(row, tau0 + last)] += (0..d).map(|a| g[a] * f[a]).sum::<f64>();
                    }
                }
                Condition::Switch { control, phase } => {
                    // Evaluated with the bang value on the bang side of the junction.
                    let mut modes = self.phases[phase].clone();
                    if modes[control] == ControlMode::Interior {
                        modes[control] = self.phases[phase - 1][control];
                    }
                    let (v, g) =
                        self.flow
                            .function(Function::Switching, &sweep.starts[phase], &modes)?;
                    r[row] = v[control];
                    if let Some(jm) = jac.as_mut() {
                        for c in 0..d {
                            if let Some(col) = column(phase, c) {
                                jm[(row, col)] += g[control * d + c];
                            }
                        }
                    }
                }
                Condition::SingularEntry {
                    control,
                    phase,
                    derivative,
                } => {
                    let modes = self.phases[phase].clone();
                    let (v, g) = self.flow.function(
                        Function::Entry(control),
                        &sweep.starts[phase],
                        &modes,
                    )?;
                    r[row] = v[derivative];
                    if let Some(jm) = jac.as_mut() {
                        for c in 0..d {
                            if let Some(col) = column(phase, c) {
                                jm[(row, col)] += g[derivative * d + c];
                            }
                        }
                    }
                }
            }
        }
        for (i, s) in self.row_scale.iter().enumerate() {
            r[i] /= s;
            if let Some(jm) = jac.as_mut() {
                jm.row_mut(i).scale_mut(1.0 / s);
            }
        }
        Ok((r, jac))
    }

    /// Adds `sign · ∂(end_j[component])/∂(unknowns)` to row `row`.
    #[allow(clippy::too_many_arguments)]
    fn end_row(
        &self,
        jm: &mut DMatrix<f64>,
        row: usize,
        sweep: &PhaseSweep,
        j: usize,
        component: usize,
        sign: f64,
        column: &dyn Fn(usize, usize) -> Option<usize>,
        tau0: usize,
    ) {
        let d = 2 * self.initial_state.len();
        let phi = &sweep.sensitivities[j];
        for c in 0..d {
            if let Some(col) = column(j, c) {
                jm[(row, col)] += sign * phi[c * d + component];
            }
        }
        jm[(row, tau0 + j)] += sign * sweep.end_fields[j][component];
    }

    /// A readable name of condition `i`; `starts` are the phase start times.
    pub fn describe(
        &self,
        i: usize,
        state_names: &[String],
        costate_names: &[String],
        starts: &[f64],
    ) -> String {
        let at = |phase: usize| {
            starts
                .get(phase)
                .map_or(String::new(), |t| format!(" t = {t:.6}"))
        };
        let n = self.initial_state.len();
        let z_name = |c: usize| {
            if c < n {
                state_names[c].clone()
            } else {
                costate_names[c - n].clone()
            }
        };
        let control = |k: usize| self.flow.control_names[k].clone();
        match self.conditions[i] {
            Condition::Continuity { phase, component } => {
                format!(
                    "continuity of {} at{} (start of phase {})",
                    z_name(component),
                    at(phase),
                    phase + 1
                )
            }
            Condition::FinalState(s) => format!("{}(T) = target", state_names[s]),
            Condition::Transversality(s) if self.targets() > 0 => format!(
                "{}(T) = Σ μ ∂g/∂{} (transversality on the target manifold)",
                costate_names[s], state_names[s]
            ),
            Condition::Transversality(s) => {
                format!("{}(T) = 0 (free {})", costate_names[s], state_names[s])
            }
            Condition::Terminal(j) => {
                let index = self.flow.target.as_ref().map_or(j, |t| t.indices[j]);
                format!("g{}(x(T)) = 0 (terminal constraint)", index + 1)
            }
            Condition::Hamiltonian => "H(T) = 0".into(),
            Condition::Switch { control: k, phase } => {
                format!(
                    "ν({}) = 0 at its switch at{} (start of phase {})",
                    control(k),
                    at(phase),
                    phase + 1
                )
            }
            Condition::SingularEntry {
                control: k,
                phase,
                derivative,
            } => {
                let what = match derivative {
                    0 => format!("ν({})", control(k)),
                    1 => format!("dν({})/dt", control(k)),
                    j => format!("d^{j}ν({})/dt^{j}", control(k)),
                };
                if phase == 0 {
                    format!("{what} = 0 at t = 0 (singular arc from the start)")
                } else {
                    format!(
                        "{what} = 0 at the entry of the singular arc at{} (start of phase {})",
                        at(phase),
                        phase + 1
                    )
                }
            }
        }
    }
}

/// The column of component c of `z_j` among the unknowns (`None`: the fixed initial state).
pub(super) fn unknown_column(n: usize) -> impl Fn(usize, usize) -> Option<usize> {
    move |j, c| {
        if j == 0 {
            (c >= n).then(|| c - n)
        } else {
            Some(n + (j - 1) * 2 * n + c)
        }
    }
}

impl super::newton::Equations for ShootingProblem<'_> {
    fn evaluate(
        &mut self,
        w: &[f64],
        jacobian: bool,
    ) -> Result<(Vec<f64>, Option<DMatrix<f64>>), ShootingError> {
        ShootingProblem::evaluate(self, w, jacobian)
    }

    fn positive(&self) -> std::ops::Range<usize> {
        self.duration_offset()..self.unknowns()
    }
}
