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

use super::conditions::junction_conditions;
pub use super::conditions::Condition;
use super::dop853::{integrate, DenseOutput, Settings, Statistics};
use super::error::ShootingError;
use super::flow::{ControlMode, Flow, Function, PhaseField};
use super::target::EndValues;
use nalgebra::DMatrix;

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
    /// Per phase, whether it is shot backwards from its end (see [`PhaseSweep::reversed`]).
    pub reversed: Vec<bool>,
}

/// An end of a phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Side {
    /// The start.
    Start,
    /// The end.
    End,
}

/// The result of integrating every phase from the unknowns.
pub struct PhaseSweep {
    /// Start values `zⱼ`.
    pub starts: Vec<Vec<f64>>,
    /// End values.
    pub ends: Vec<Vec<f64>>,
    /// Per phase, whether it was integrated backwards from its end (its unknowns are `z` at
    /// the end): a saturated phase that leaves a singular arc of a norm group, where the
    /// direction `ν_g/‖ν_g‖` is 0/0 at the junction and set only by the arc that follows.
    pub reversed: Vec<bool>,
    /// `∂(integrated end)/∂(unknown end)`, column-major `2n × 2n`, when requested: the end is
    /// the phase's end (forward) or its start (reversed).
    pub sensitivities: Vec<Vec<f64>>,
    /// `∂(integrated end)/∂τⱼ`: `F` at the end, or `-F` at the start of a reversed phase.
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
        conditions.extend(junction_conditions(flow, &phases));
        let rows = conditions.len();
        let reversed = (0..phases.len())
            .map(|j| j > 0 && flow.leaves_group_singular(&phases[j - 1], &phases[j]))
            .collect();
        ShootingProblem {
            reversed,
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

    /// Whether some phase is a singular arc of a norm group (its junctions are square-root
    /// points of the shooting map; see [`super::newton::NewtonSettings::junction_tolerance`]).
    pub fn has_group_junction(&self) -> bool {
        self.phases
            .iter()
            .any(|modes| self.flow.has_group_singular(modes))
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

    /// The unknowns from phase start values (`starts[0]` full `z(0)`), `z(T)` (`end`) and
    /// durations: a reversed phase's unknowns are the next phase's start (or `z(T)`).
    pub fn pack(&self, starts: &[Vec<f64>], end: &[f64], durations: &[f64]) -> Vec<f64> {
        let n = self.initial_state.len();
        let mut w = starts[0][n..].to_vec();
        for j in 1..self.phases.len() {
            // Without z(T) (an empty `end`) a reversed last phase starts from its start value.
            let anchor = match (self.reversed[j], starts.get(j + 1)) {
                (true, Some(next)) => &next[..],
                (true, None) if end.len() == 2 * n => end,
                _ => &starts[j],
            };
            w.extend_from_slice(anchor);
        }
        w.extend_from_slice(&self.multiplier_guess);
        w.extend_from_slice(durations);
        w
    }

    /// The phases' unknown ends (the start of a forward phase, the end of a reversed one) and
    /// durations of the unknowns `w`.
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
        let (anchors, durations) = self.unpack(w);
        let d = 2 * self.initial_state.len();
        let mut sweep = PhaseSweep {
            starts: Vec::new(),
            reversed: self.reversed.clone(),
            ends: Vec::new(),
            sensitivities: Vec::new(),
            end_fields: Vec::new(),
            start_times: Vec::new(),
            dense: Vec::new(),
        };
        let mut t = 0.0;
        for (j, z) in anchors.iter().enumerate() {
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
            let reversed = self.reversed[j];
            let mut field = PhaseField::new(self.flow, &modes, variational);
            field.reversed = reversed;
            // A reversed phase runs in s = -t from s = -(t + τ) to s = -t.
            let (s0, s1) = match reversed {
                false => (t, t + tau),
                true => (-(t + tau), -t),
            };
            let mut solution = integrate(&mut field, s0, &y0, s1, &self.integrator, dense)
                .map_err(|error| ShootingError::Integration {
                    phase: j + 1,
                    start: t,
                    error,
                })?;
            if reversed {
                solution.dense = solution.dense.map(|d| d.reflected());
            }
            self.statistics.steps += solution.statistics.steps;
            self.statistics.rejected += solution.statistics.rejected;
            self.statistics.evaluations += solution.statistics.evaluations;
            let end = solution.y_end[..d].to_vec();
            let mut f = vec![0.0; d];
            self.flow.field(&end, &modes, &mut f, None)?;
            if reversed {
                f.iter_mut().for_each(|v| *v = -*v);
            }
            if variational {
                sweep.sensitivities.push(solution.y_end[d..].to_vec());
            }
            if let Some(dense) = solution.dense {
                sweep.dense.push(dense);
            }
            match reversed {
                false => {
                    sweep.starts.push(z.clone());
                    sweep.ends.push(end);
                }
                true => {
                    sweep.starts.push(end);
                    sweep.ends.push(z.clone());
                }
            }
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
        let rows = self.conditions.len();
        let cols = self.unknowns();
        let mut r = vec![0.0; rows];
        let mut jac = jacobian.then(|| DMatrix::<f64>::zeros(rows, cols));
        let last = self.phases.len() - 1;
        // g and its normals at x(T), once per evaluation for every terminal and
        // transversality row.
        let manifold = self.flow.target.as_mut().map(|t| {
            let end = &sweep.ends[last];
            (t.constraints(end), t.normals(end))
        });
        for (row, condition) in self.conditions.clone().iter().enumerate() {
            let jacobian_row = jac.as_mut().map(|j| (j, row));
            if let Some(v) =
                self.condition_row(condition, w, &sweep, manifold.as_ref(), jacobian_row)?
            {
                r[row] = v;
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

    /// The unscaled residual of `condition` (`None`: a terminal row without a target
    /// manifold) and, with `jacobian = (J, row)`, its gradient in the unknowns added to that
    /// row of `J`: continuity `z_j(t_j) - z_{j-1}(t_j)`, final state, transversality
    /// `λ(T) - Σ μ ∇g`, terminal constraint `g(x(T))`, `H(T)`, a switching function `νᵏ` at
    /// a junction, or a derivative of `νᵏ` at the entry of a singular arc.
    fn condition_row(
        &mut self,
        condition: &Condition,
        w: &[f64],
        sweep: &PhaseSweep,
        manifold: Option<&(EndValues, EndValues)>,
        mut jacobian: Option<(&mut DMatrix<f64>, usize)>,
    ) -> Result<Option<f64>, ShootingError> {
        let n = self.initial_state.len();
        let d = 2 * n;
        let last = self.phases.len() - 1;
        let value = match *condition {
            Condition::Continuity { phase, component } => {
                self.continuity_row((phase, component), sweep, &mut jacobian)
            }
            Condition::FinalState(i) | Condition::Transversality(i) => {
                let (component, target) = match *condition {
                    Condition::FinalState(_) => (i, self.final_state[i].unwrap_or(0.0)),
                    _ => (n + i, 0.0),
                };
                let mut value = sweep.ends[last][component] - target;
                if let Some((jm, row)) = jacobian.as_mut() {
                    let e = unit(d, component);
                    self.point_row(jm, *row, sweep, (last, Side::End), &e, 1.0);
                }
                if matches!(condition, Condition::Transversality(_)) {
                    value -= self.manifold_normal(
                        w,
                        sweep,
                        i,
                        manifold.map(|m| &m.1),
                        jacobian.as_mut().map(|(j, row)| (&mut **j, *row)),
                    );
                }
                value
            }
            Condition::Terminal(j) => {
                let Some((g, _)) = manifold else {
                    return Ok(None);
                };
                if let Some((jm, row)) = jacobian.as_mut() {
                    let grad = &g.gradient[j * d..(j + 1) * d];
                    self.point_row(jm, *row, sweep, (last, Side::End), grad, 1.0);
                }
                g.values[j]
            }
            Condition::Hamiltonian => {
                let modes = self.phases[last].clone();
                let (v, g) =
                    (self.flow).function(Function::Hamiltonian, &sweep.ends[last], &modes)?;
                if let Some((jm, row)) = jacobian.as_mut() {
                    self.point_row(jm, *row, sweep, (last, Side::End), &g, 1.0);
                }
                v[0]
            }
            Condition::Switch { control, phase } => {
                // Evaluated with the bang value on the bang side of the junction.
                let mut modes = self.phases[phase].clone();
                if modes[control] == ControlMode::Interior {
                    modes[control] = self.phases[phase - 1][control];
                }
                let at = (phase, &modes[..]);
                self.junction_value(Function::Switching, at, control, sweep, &mut jacobian)?
            }
            Condition::BoundaryEntry { .. } | Condition::SingularEntry { .. } => {
                match condition.entry() {
                    Some(entry) => self.entry_value(entry, sweep, &mut jacobian)?,
                    None => return Ok(None),
                }
            }
        };
        Ok(Some(value))
    }

    /// Component `index` of an arc's entry conditions `function` at the start of phase `j`,
    /// with the phase's own modes.
    fn entry_value(
        &mut self,
        (function, j, index): (Function, usize, usize),
        sweep: &PhaseSweep,
        jacobian: &mut Option<(&mut DMatrix<f64>, usize)>,
    ) -> Result<f64, ShootingError> {
        let modes = self.phases[j].clone();
        self.junction_value(function, (j, &modes[..]), index, sweep, jacobian)
    }

    /// The jump `z_j(t_j) - z_{j-1}(t_j)` of `component` at the start of phase `j`; with
    /// `jacobian`, its gradient added to that row.
    fn continuity_row(
        &self,
        (j, component): (usize, usize),
        sweep: &PhaseSweep,
        jacobian: &mut Option<(&mut DMatrix<f64>, usize)>,
    ) -> f64 {
        let value = sweep.starts[j][component] - sweep.ends[j - 1][component];
        if let Some((jm, row)) = jacobian.as_mut() {
            let e = unit(2 * self.initial_state.len(), component);
            self.point_row(jm, *row, sweep, (j, Side::Start), &e, 1.0);
            self.point_row(jm, *row, sweep, (j - 1, Side::End), &e, -1.0);
        }
        value
    }

    /// Component `index` of `function` (a switching function νᵏ, or `dʲνᵏ/dtʲ` at a singular
    /// arc's entry) at the start of phase `j` with `modes`; with `jacobian`, its gradient added
    /// to that row.
    fn junction_value(
        &mut self,
        function: Function,
        (j, modes): (usize, &[ControlMode]),
        index: usize,
        sweep: &PhaseSweep,
        jacobian: &mut Option<(&mut DMatrix<f64>, usize)>,
    ) -> Result<f64, ShootingError> {
        let d = 2 * self.initial_state.len();
        let (v, g) = self.flow.function(function, &sweep.starts[j], modes)?;
        if let Some((jm, row)) = jacobian.as_mut() {
            let grad = &g[index * d..(index + 1) * d];
            self.point_row(jm, *row, sweep, (j, Side::Start), grad, 1.0);
        }
        Ok(v[index])
    }

    /// Adds `sign · ∇φ · ∂z/∂(unknowns)` to row `row`, for a function φ with gradient `grad`
    /// of `z` at `side` of phase `j`: the identity on that phase's unknowns where `z` is one of
    /// them, else `Φⱼ` and the duration's rate.
    pub(super) fn point_row(
        &self,
        jm: &mut DMatrix<f64>,
        row: usize,
        sweep: &PhaseSweep,
        (j, side): (usize, Side),
        grad: &[f64],
        sign: f64,
    ) {
        let tau0 = self.duration_offset();
        let n = self.initial_state.len();
        let d = 2 * n;
        let column = unknown_column(n);
        if (side == Side::Start) != sweep.reversed[j] {
            for (c, g) in grad.iter().enumerate() {
                if let Some(col) = column(j, c) {
                    jm[(row, col)] += sign * g;
                }
            }
            return;
        }
        let phi = &sweep.sensitivities[j];
        for c in 0..d {
            if let Some(col) = column(j, c) {
                let dv: f64 = (0..d).map(|a| grad[a] * phi[c * d + a]).sum();
                jm[(row, col)] += sign * dv;
            }
        }
        let f = &sweep.end_fields[j];
        jm[(row, tau0 + j)] += sign * (0..d).map(|a| grad[a] * f[a]).sum::<f64>();
    }
}

/// The unit vector `e_c` of length `d`.
fn unit(d: usize, c: usize) -> Vec<f64> {
    let mut e = vec![0.0; d];
    e[c] = 1.0;
    e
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
