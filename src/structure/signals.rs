//! The maximum principle's functions along a direct solution: `H = λ0 + λᵀf` (paper eq. (4)),
//! the switching functions `νᵏ = ∂H/∂uₖ`, and for controls with a singular arc of finite order
//! Kelley's `L` (eq. (10)) and the singular feedback law, each compiled once from the
//! symbolic expressions of the analysis stage into one tape with inputs `[x, u, λ, λ0]`.

use crate::expr::{Tape, TapeInput};
use crate::pmp::PontryaginSystem;
use std::collections::HashMap;

/// Values of the functions at one point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SignalValues {
    /// `H`.
    pub hamiltonian: f64,
    /// `νᵏ` per control.
    pub switching: Vec<f64>,
    /// Kelley's `L` per control (NaN when the control has no singular arc of finite order).
    pub kelley: Vec<f64>,
    /// The singular law per control (NaN when none).
    pub singular_law: Vec<f64>,
}

/// The compiled functions.
pub struct Signals {
    tape: Tape,
    inputs: Vec<f64>,
    work: Vec<f64>,
    out: Vec<f64>,
    controls: usize,
    /// Per control, whether it has a singular arc of finite order (a law and an L).
    has_arc: Vec<bool>,
}

impl Signals {
    /// Compiles H, νᵏ, L and the singular laws of `system`.
    pub fn new(system: &PontryaginSystem) -> Signals {
        let n = system.states.len();
        let m = system.controls.len();
        let mut outputs = vec![system.hamiltonian];
        outputs.extend(&system.switching_functions);
        let mut has_arc = Vec::with_capacity(m);
        for analysis in &system.singular {
            match analysis.arc() {
                Some(arc) => {
                    outputs.push(arc.kelley);
                    outputs.push(arc.law);
                    has_arc.push(true);
                }
                None => has_arc.push(false),
            }
        }
        let mut bindings: HashMap<_, TapeInput> = system
            .parameters
            .iter()
            .map(|&(s, v)| (s, TapeInput::Value(v)))
            .collect();
        for (slot, &s) in system
            .states
            .iter()
            .chain(&system.controls)
            .chain(&system.costates)
            .enumerate()
        {
            bindings.insert(s, TapeInput::Slot(slot));
        }
        bindings.insert(system.lambda0, TapeInput::Slot(2 * n + m));
        let tape = system
            .context
            .compile(&outputs, 2 * n + m + 1, &|s| bindings.get(&s).copied())
            .expect("the Pontryagin system has only states, controls, costates, λ0, parameters");
        Signals {
            inputs: Vec::with_capacity(tape.n_inputs()),
            work: tape.workspace(),
            out: vec![0.0; tape.n_outputs()],
            tape,
            controls: m,
            has_arc,
        }
    }

    /// Evaluates everything at `(x, u, λ, λ0)`.
    pub fn evaluate(
        &mut self,
        x: &[f64],
        u: &[f64],
        costates: &[f64],
        lambda0: f64,
    ) -> SignalValues {
        self.inputs.clear();
        self.inputs.extend_from_slice(x);
        self.inputs.extend_from_slice(u);
        self.inputs.extend_from_slice(costates);
        self.inputs.push(lambda0);
        self.tape
            .evaluate(&self.inputs, &mut self.work, &mut self.out);
        let out = &self.out;
        let mut values = SignalValues {
            hamiltonian: out[0],
            switching: out[1..=self.controls].to_vec(),
            kelley: vec![f64::NAN; self.controls],
            singular_law: vec![f64::NAN; self.controls],
        };
        let mut next = 1 + self.controls;
        for (k, &arc) in self.has_arc.iter().enumerate() {
            if arc {
                values.kelley[k] = out[next];
                values.singular_law[k] = out[next + 1];
                next += 2;
            }
        }
        values
    }
}
