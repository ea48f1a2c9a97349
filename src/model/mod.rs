//! The explicit dynamics `ẋ = f(x, u)` of a problem, with exact Jacobians `∂f/∂x`, `∂f/∂u`
//! and one compiled tape that evaluates all three at a point.
//!
//! In mechanics form `f` is the canonical system of paper eq. (1) (see [`mechanics`]); in
//! general form it is the file's `[dynamics]`. Parameters stay symbolic in `f` (so printed
//! equations read like the paper) and are bound to their values when the tape is compiled.
//! Tape inputs are `[x₁..xₙ, u₁..uₘ]`.

pub mod mechanics;
pub mod target;

use crate::expr::{Context, ExprId, SparseJacobian, SymbolId, Tape, TapeInput};
use crate::problem::{Form, Problem, StateKind};
use std::collections::HashMap;

/// How far, in units of each free state's scale, [`Model::target_point`] moves the end of the
/// straight line off a point where the projection onto the target manifold fails.
const OFF_CRITICAL: f64 = 1e-3;

/// Explicit dynamics of a problem; see the module documentation.
#[derive(Clone, Debug)]
pub struct Model {
    /// Owns `f` and its derivatives (extends the problem's context).
    pub context: Context,
    /// State symbols, in order.
    pub states: Vec<SymbolId>,
    /// Control symbols, in order.
    pub controls: Vec<SymbolId>,
    /// Parameter symbols with their values.
    pub parameters: Vec<(SymbolId, f64)>,
    /// `f(x, u)`, one expression per state.
    pub rhs: Vec<ExprId>,
    /// Structural non-zeros of `∂f/∂x`.
    pub jacobian_states: SparseJacobian,
    /// Structural non-zeros of `∂f/∂u`.
    pub jacobian_controls: SparseJacobian,
    /// Structural non-zeros of the second derivatives `∂²fᵢ/∂zₐ∂z_b` (a ≤ b) with
    /// `z = (x, u)`, for the Hessian of the Lagrangian of the direct stage.
    pub second_derivatives: Vec<SecondDerivative>,
    /// The target manifold of `[final] constraints` (empty when there are none).
    pub target: target::TargetManifold,
    /// The path constraints `g(x) ≤ 0` of `[path] constraints`, compiled the same way (the
    /// direct stage imposes them at every node; empty when there are none).
    pub path: target::TargetManifold,
    tape: Tape,
    rhs_tape: Tape,
    second_tape: Tape,
}

/// One structural non-zero `∂²fᵢ/∂zₐ∂z_b`, `a ≤ b`, where `z = (x₁..xₙ, u₁..uₘ)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SecondDerivative {
    /// The state whose right-hand side is differentiated.
    pub state: usize,
    /// First variable (index into z).
    pub a: usize,
    /// Second variable (index into z), `a ≤ b`.
    pub b: usize,
}

/// Scratch space for [`Model::evaluate`], allocated once per thread of work.
#[derive(Clone, Debug)]
pub struct ModelWorkspace {
    inputs: Vec<f64>,
    work: Vec<f64>,
    outputs: Vec<f64>,
    second_work: Vec<f64>,
    rhs_work: Vec<f64>,
}

/// The right-hand side `ẋ = f(x, u)`: the canonical equations of the Lagrangian for a
/// mechanical system, the given dynamics otherwise.
fn canonical_rhs(ctx: &mut Context, problem: &Problem) -> Vec<ExprId> {
    match &problem.form {
        Form::Mechanics(m) => {
            let coordinates: Vec<SymbolId> = problem
                .states
                .iter()
                .filter(|s| s.kind == StateKind::Coordinate)
                .map(|s| s.symbol)
                .collect();
            let momenta: Vec<SymbolId> = problem
                .states
                .iter()
                .filter(|s| s.kind == StateKind::Momentum)
                .map(|s| s.symbol)
                .collect();
            mechanics::canonical_equations(ctx, m, &coordinates, &momenta)
        }
        Form::General { rhs } => rhs.clone(),
    }
}

/// The nonzero second derivatives `∂²fᵢ/∂v_a∂v_b` (a ≤ b) of the right-hand side in the
/// variables `v = (x, u)`, and their expressions.
fn second_derivatives(
    ctx: &mut Context,
    rhs: &[ExprId],
    variables: &[SymbolId],
) -> (Vec<SecondDerivative>, Vec<ExprId>) {
    let mut second_derivatives = Vec::new();
    let mut second_exprs = Vec::new();
    for (i, &f) in rhs.iter().enumerate() {
        for a in 0..variables.len() {
            let da = ctx.derivative(f, variables[a]);
            if ctx.is_zero(da) {
                continue;
            }
            for b in a..variables.len() {
                let dab = ctx.derivative(da, variables[b]);
                if !ctx.is_zero(dab) {
                    second_derivatives.push(SecondDerivative { state: i, a, b });
                    second_exprs.push(dab);
                }
            }
        }
    }
    (second_derivatives, second_exprs)
}

impl Model {
    /// Expands the problem's dynamics and compiles `f`, `∂f/∂x`, `∂f/∂u`.
    pub fn new(problem: &Problem) -> Model {
        let mut ctx = problem.context.clone();
        let states: Vec<SymbolId> = problem.states.iter().map(|s| s.symbol).collect();
        let controls: Vec<SymbolId> = problem.controls.iter().map(|c| c.symbol).collect();
        let rhs = canonical_rhs(&mut ctx, problem);
        let jacobian_states = ctx.jacobian(&rhs, &states);
        let jacobian_controls = ctx.jacobian(&rhs, &controls);
        let parameters: Vec<(SymbolId, f64)> = problem
            .parameters
            .iter()
            .map(|p| (p.symbol, p.value))
            .collect();
        let mut outputs = rhs.clone();
        outputs.extend(&jacobian_states.entries);
        outputs.extend(&jacobian_controls.entries);
        let bindings = input_bindings(&states, &controls, &parameters);
        let n_inputs = states.len() + controls.len();
        let tape = ctx
            .compile(&outputs, n_inputs, &|s| bindings.get(&s).copied())
            .expect("validation admits only declared symbols");
        let rhs_tape = ctx
            .compile(&rhs, n_inputs, &|s| bindings.get(&s).copied())
            .expect("validation admits only declared symbols");
        let variables: Vec<SymbolId> = states.iter().chain(&controls).copied().collect();
        let (second_derivatives, second_exprs) = second_derivatives(&mut ctx, &rhs, &variables);
        let second_tape = ctx
            .compile(&second_exprs, n_inputs, &|s| bindings.get(&s).copied())
            .expect("validation admits only declared symbols");
        let target = target::TargetManifold::new(
            &mut ctx,
            problem.terminal.iter().map(|c| c.expr).collect(),
            &states,
            n_inputs,
            &bindings,
        );
        let path = target::TargetManifold::new(
            &mut ctx,
            problem.path_constraints.iter().map(|c| c.expr).collect(),
            &states,
            n_inputs,
            &bindings,
        );
        Model {
            context: ctx,
            states,
            controls,
            parameters,
            rhs,
            jacobian_states,
            jacobian_controls,
            second_derivatives,
            target,
            path,
            tape,
            rhs_tape,
            second_tape,
        }
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.states.len()
    }

    /// Number of controls.
    pub fn n_controls(&self) -> usize {
        self.controls.len()
    }

    /// A workspace for [`Model::evaluate`].
    pub fn workspace(&self) -> ModelWorkspace {
        ModelWorkspace {
            inputs: vec![0.0; self.n_states() + self.n_controls()],
            work: self.tape.workspace(),
            outputs: vec![0.0; self.tape.n_outputs()],
            second_work: self.second_tape.workspace(),
            rhs_work: self.rhs_tape.workspace(),
        }
    }

    /// Evaluates `f(x, u)` into `f`, and the non-zeros of `∂f/∂x` and `∂f/∂u` (in the order of
    /// [`Model::jacobian_states`] and [`Model::jacobian_controls`]) into `jx` and `ju`.
    pub fn evaluate(
        &self,
        x: &[f64],
        u: &[f64],
        ws: &mut ModelWorkspace,
        f: &mut [f64],
        jx: &mut [f64],
        ju: &mut [f64],
    ) {
        let n = self.n_states();
        ws.inputs[..n].copy_from_slice(x);
        ws.inputs[n..].copy_from_slice(u);
        self.tape
            .evaluate(&ws.inputs, &mut ws.work, &mut ws.outputs);
        let nx = self.jacobian_states.entries.len();
        f.copy_from_slice(&ws.outputs[..n]);
        jx.copy_from_slice(&ws.outputs[n..n + nx]);
        ju.copy_from_slice(&ws.outputs[n + nx..]);
    }

    /// Evaluates `f(x, u)` alone into `f` (a shorter tape than [`Model::evaluate`]'s).
    pub fn evaluate_rhs(&self, x: &[f64], u: &[f64], ws: &mut ModelWorkspace, f: &mut [f64]) {
        let n = self.n_states();
        ws.inputs[..n].copy_from_slice(x);
        ws.inputs[n..].copy_from_slice(u);
        self.rhs_tape.evaluate(&ws.inputs, &mut ws.rhs_work, f);
    }

    /// Evaluates every [`SecondDerivative`] at `(x, u)` into `out` (same order).
    pub fn evaluate_second_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        ws: &mut ModelWorkspace,
        out: &mut [f64],
    ) {
        let n = self.n_states();
        ws.inputs[..n].copy_from_slice(x);
        ws.inputs[n..].copy_from_slice(u);
        self.second_tape
            .evaluate(&ws.inputs, &mut ws.second_work, out);
    }

    /// The final state a straight-line start aims at: the fixed final values of `[final]`, the
    /// initial values elsewhere, and with `[final] constraints` the nearest point of the target
    /// manifold (in the free states, each measured by the larger of its initial magnitude and
    /// 1); where the projection fails, the projection of a point moved off a critical point of
    /// the constraints (below), and the unprojected point when that fails too (the direct
    /// stage then starts off the manifold and its constraint rows pull the end onto it).
    pub fn target_point(&self, problem: &Problem) -> Vec<f64> {
        let end: Vec<f64> = (0..self.n_states())
            .map(|i| problem.final_state[i].unwrap_or(problem.initial[i]))
            .collect();
        if self.target.is_empty() {
            return end;
        }
        let scale: Vec<f64> = problem.initial.iter().map(|x| x.abs().max(1.0)).collect();
        if let Ok(z) = self.target.project(&end, &problem.final_state, &scale) {
            return z;
        }
        // A point where the projection fails is typically a critical point of the
        // constraints, fixed by a symmetry of theirs (the centre of a circle: the normals
        // vanish, or for `sqrt(x² + y²) - r` are not finite). Every direction from it is
        // alike, and the straight line that stays there starts the solve on the symmetry.
        // Project instead from the point moved by `OFF_CRITICAL` of each free state's scale
        // along (sin 1, sin 2, ...), a direction no permutation or reflection of the states
        // maps to itself.
        let moved: Vec<f64> = end
            .iter()
            .enumerate()
            .map(|(i, &x)| match problem.final_state[i] {
                None => x + OFF_CRITICAL * scale[i] * ((i + 1) as f64).sin(),
                Some(_) => x,
            })
            .collect();
        self.target
            .project(&moved, &problem.final_state, &scale)
            .unwrap_or(end)
    }

    /// The value binding of every symbol for evaluating model expressions at `(x, u)`.
    pub fn point(&self, x: &[f64], u: &[f64]) -> HashMap<SymbolId, f64> {
        let mut values: HashMap<SymbolId, f64> = self.parameters.iter().copied().collect();
        values.extend(self.states.iter().copied().zip(x.iter().copied()));
        values.extend(self.controls.iter().copied().zip(u.iter().copied()));
        values
    }
}

/// Tape bindings: states and controls from the input vector, parameters as constants.
pub fn input_bindings(
    states: &[SymbolId],
    controls: &[SymbolId],
    parameters: &[(SymbolId, f64)],
) -> HashMap<SymbolId, TapeInput> {
    let mut bindings: HashMap<SymbolId, TapeInput> = parameters
        .iter()
        .map(|&(s, v)| (s, TapeInput::Value(v)))
        .collect();
    for (k, &s) in states.iter().chain(controls).enumerate() {
        bindings.insert(s, TapeInput::Slot(k));
    }
    bindings
}
