//! Readable names of the shooting conditions, for the reports.

use super::equations::{Condition, ShootingProblem};

impl ShootingProblem<'_> {
    /// A readable name of condition `i`; `starts` are the phase start times.
    pub fn describe(
        &self,
        i: usize,
        state_names: &[String],
        costate_names: &[String],
        starts: &[f64],
    ) -> String {
        let at = |phase: usize| {
            starts.get(phase).map_or(String::new(), |t| {
                format!(" t = {t_fixed}", t_fixed = crate::numbers::Fixed(*t, 6))
            })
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
            Condition::BoundaryEntry {
                constraint,
                control: k,
                phase,
                index,
            } => {
                let name = &self.flow.state_constraints()[constraint].name;
                boundary_entry(name, (&control(k), index), (&at(phase), phase))
            }
            Condition::SingularEntry {
                control: k,
                phase,
                derivative,
            } => singular_entry((&control(k), derivative), (&at(phase), phase)),
        }
    }
}

/// The words of an entry condition of a boundary arc of `constraint`.
fn boundary_entry(
    constraint: &str,
    (control, index): (&str, usize),
    (at, phase): (&str, usize),
) -> String {
    let what = match index {
        0 => format!("{constraint}: g = 0"),
        _ => format!("ν({control}) = 0"),
    };
    format!(
        "{what} at the entry of the boundary arc of {constraint} at{at} (start of phase {})",
        phase + 1
    )
}

/// The words of an entry condition `dʲνᵏ/dtʲ = 0` of a singular arc of `control`.
fn singular_entry((control, derivative): (&str, usize), (at, phase): (&str, usize)) -> String {
    let what = match derivative {
        0 => format!("ν({control})"),
        1 => format!("dν({control})/dt"),
        j => format!("d^{j}ν({control})/dt^{j}"),
    };
    match phase {
        0 => format!("{what} = 0 at t = 0 (singular arc from the start)"),
        _ => format!(
            "{what} = 0 at the entry of the singular arc at{at} (start of phase {})",
            phase + 1
        ),
    }
}
