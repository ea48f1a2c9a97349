//! The conditions of a shooting problem: continuity, final conditions, H(T) = 0, and those at
//! the junctions of the arcs — a switch (`νᵏ = 0`), the entry of a singular arc
//! (`dʲνᵏ/dtʲ = 0`, j < 2q) and the entry of a boundary arc (`g = 0`, `νᵏ = 0`).

use super::flow::{ControlMode, Flow, Function};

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
    /// At the start of the boundary arc of state constraint `constraint` that begins with
    /// phase `phase`: `g = 0` (`index` 0) and `νᵏ = 0` (`index` 1) of the control on the arc.
    BoundaryEntry {
        /// The state constraint.
        constraint: usize,
        /// The shot control that follows its law.
        control: usize,
        /// The phase that starts the arc.
        phase: usize,
        /// 0: g, 1: νᵏ.
        index: usize,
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

impl Condition {
    /// The entry conditions of an arc: the function, the phase it starts, and the component.
    pub(super) fn entry(&self) -> Option<(Function, usize, usize)> {
        match *self {
            Condition::BoundaryEntry {
                constraint,
                phase,
                index,
                ..
            } => Some((Function::BoundaryEntry(constraint), phase, index)),
            Condition::SingularEntry {
                control,
                phase,
                derivative,
            } => Some((Function::Entry(control), phase, derivative)),
            _ => None,
        }
    }
}

/// The conditions at the junctions of `phases`: per phase and shot control, what its change
/// of mode there requires.
pub(super) fn junction_conditions(flow: &Flow, phases: &[Vec<ControlMode>]) -> Vec<Condition> {
    let m = flow.variables.m();
    let mut out = Vec::new();
    for (j, modes) in phases.iter().enumerate() {
        for k in 0..m {
            let before = if j == 0 { None } else { Some(phases[j - 1][k]) };
            let after = modes[k];
            if let ControlMode::Boundary(constraint) = after {
                if before != Some(after) {
                    out.extend((0..2).map(|index| Condition::BoundaryEntry {
                        constraint,
                        control: k,
                        phase: j,
                        index,
                    }));
                }
                continue;
            }
            let entry = after == ControlMode::Singular && before != Some(after);
            if entry {
                let q2 = flow.entry_conditions(k);
                for derivative in 0..q2 {
                    out.push(Condition::SingularEntry {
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
                out.push(Condition::Switch {
                    control: k,
                    phase: j,
                });
            }
        }
    }
    out
}
