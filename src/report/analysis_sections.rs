//! The per-control sections of the analysis report: each control's singular-arc status,
//! law and note, its norm group's note, the final conditions and the norm groups' laws.

use super::analysis::{FinalConditions, KineticEnergy, NormGroupReport, Printer, SingularReport};
use super::analysis_groups::group_singular_report;
use crate::pmp::{PontryaginSystem, SingularAnalysis};
use crate::problem::{Form, Problem};

/// The note of a control whose `d^m ν/dt^m` outgrew the expression limit.
fn too_large_note(name: &str, m: usize, limit: usize) -> String {
    format!("d^{m} nu/dt^{m} of {name} (or the singular law it gives) grows past {limit} nodes: the expressions of a long product or a deep composition swell with every derivative, so the singular analysis stops there, undecided; a singular arc of {name} cannot be analysed or shot, bang arcs can")
}

/// How a singular arc of this order joins bang arcs (a jump for odd order, chattering for even).
fn junction_text(order: usize) -> String {
    if order % 2 == 1 {
        format!("order {order} is odd: the singular arc can join bang arcs with a jump of the control where L < 0 (eq. 10); Kelley requires L <= 0 on the arc")
    } else {
        format!("order {order} is even: the singular arc cannot join bang arcs with a jump; junctions need chattering controls (infinitely many switches)")
    }
}

/// The status, JSON entry and note of control `name` from its singular `analysis`: the order
/// q, the law `u = ...` and Kelley's L of a singular arc `d^j ν/dt^j = 0, j < 2q`, or why there
/// is none.
pub(super) fn singular_entry(
    system: &PontryaginSystem,
    printer: &mut Printer,
    name: &str,
    analysis: &SingularAnalysis,
) -> (&'static str, Option<SingularReport>, String) {
    match analysis {
        SingularAnalysis::NotAffine => ("not_affine", None, format!("{name} enters H non-affinely: no bang-singular structure; interior arcs are regular, where dH/d{name} = 0")),
        SingularAnalysis::Arc(arc) => {
            let (status, note) = match (arc.possible, arc.coefficient_vanishes_on_surface) {
                (Some(false), _) => ("impossible", format!("{name} has a formal singular law of order {}, but on its singular surface H = 0 forces lambda0 = 0 at generic points: a singular arc is impossible (paper §2); {name} is bang-bang", arc.order)),
                (_, Some(true)) => ("degenerate", format!("{name} first appears in d^{0} nu/dt^{0} (formal order {1}), but its coefficient L vanishes at generic points of the singular surface: the law below is 0/0 there, and a singular arc of {name} can only lie on a thinner set where a finer analysis is needed", 2 * arc.order, arc.order)),
                (None, _) => ("unknown", format!("{name} has a formal singular law of order {}; whether its singular surface admits lambda0 < 0 could not be decided (no sample point near the problem's data could be evaluated)", arc.order)),
                _ => ("singular", format!("{name} can be singular, of order {}: on the arc d^j nu/dt^j = 0 for j < {} and {name} follows the law below", arc.order, 2 * arc.order)),
            };
            let report = (status != "impossible").then(|| SingularReport {
                status: status.to_string(),
                order: arc.order,
                law: printer.show(arc.law),
                kelley: printer.show(arc.kelley),
                derivatives: arc.derivatives.iter().map(|&d| printer.show(d)).collect(),
                other_controls: arc.other_controls.iter().map(|&s| system.name(s).to_string()).collect(),
                possible: arc.possible,
                coefficient_vanishes_on_surface: arc.coefficient_vanishes_on_surface,
                junction: junction_text(arc.order),
            });
            (status, report, note)
        }
        SingularAnalysis::Vanishes { derivatives, possible } => {
            let m = derivatives.len();
            match possible {
                Some(true) => ("undetermined", None, format!("d^{m} nu/dt^{m} of {name} vanishes identically before {name} appears: on a singular arc {name} is not determined by the maximum principle (any admissible value; typical of a non-critical independent subsystem)")),
                Some(false) => ("impossible", None, format!("d^{m} nu/dt^{m} of {name} vanishes identically, and the conditions d^j nu/dt^j = 0 (j < {m}) with H = 0 force lambda0 = 0: no singular arc; {name} is bang-bang")),
                None => ("unknown", None, format!("d^{m} nu/dt^{m} of {name} vanishes identically before {name} appears; whether a singular arc is possible could not be decided")),
            }
        }
        SingularAnalysis::OddDerivative { derivatives } => ("odd_derivative", None, format!("{name} first appears in the odd derivative d^{0} nu/dt^{0}: not a classical singular arc", derivatives.len() - 1)),
        SingularAnalysis::NotFound { derivatives } => ("not_found", None, format!("{name} does not appear up to d^{0} nu/dt^{0}: singular order above {1} (not searched)", derivatives.len() - 1, crate::pmp::singular::MAX_ORDER)),
        SingularAnalysis::TooLarge { derivatives, limit } => ("too_large", None, too_large_note(name, derivatives.len(), *limit)),
    }
}

/// The `note` of control `k`, prefixed for a component of a norm group: a singular arc is
/// one of the whole group (ν_g ≡ 0).
pub(super) fn norm_group_note(problem: &Problem, k: usize, name: &str, note: String) -> String {
    // A component of a norm group is singular only with the whole group (ν_g ≡ 0).
    match problem.norm_groups.iter().find(|g| g.controls.contains(&k)) {
        Some(g) => format!("{name} is a component of the norm group {}: a singular arc is one of the whole group, where all of its switching functions vanish (see \"Singular arcs of {}\" above); the analysis of {name} alone below holds the other components fixed. {note}", g.name, g.name),
        None => note,
    }
}

/// `T = ½ pᵀ M⁻¹ p` as given and its inverse mass matrix, for a mechanical system.
pub(super) fn kinetic_energy(problem: &Problem) -> Option<KineticEnergy> {
    match &problem.form {
        Form::Mechanics(m) => Some(KineticEnergy {
            given: m.given.key().to_string(),
            inverse_mass: m
                .inverse_mass
                .iter()
                .map(|row| row.iter().map(|&e| problem.context.display(e)).collect())
                .collect(),
        }),
        Form::General { .. } => None,
    }
}

/// The fixed final states, terminal constraints, their multipliers and the transversality
/// conditions `λ(T) = Σ μⱼ ∇gⱼ`.
pub(super) fn final_conditions(
    problem: &Problem,
    system: &PontryaginSystem,
    state_names: &[String],
    costate_names: &[String],
    printer: &mut Printer,
) -> FinalConditions {
    FinalConditions {
        fixed: state_names
            .iter()
            .zip(&problem.final_state)
            .filter_map(|(n, x)| x.map(|x| (n.clone(), x)))
            .collect(),
        constraints: problem.terminal.iter().map(|c| c.text.clone()).collect(),
        multipliers: system
            .terminal_multipliers
            .iter()
            .map(|&m| system.name(m).to_string())
            .collect(),
        transversality: costate_names
            .iter()
            .zip(&system.transversality)
            .filter_map(|(l, e)| e.map(|e| (l.clone(), printer.show(e))))
            .collect(),
    }
}

/// Each norm group `‖u_g‖ ≤ max`: its components, its law `u_g = max ν/|ν|` where ν ≠ 0, and
/// its singular arc where ν ≡ 0.
pub(super) fn norm_group_reports(
    problem: &Problem,
    system: &PontryaginSystem,
    control_names: &[String],
    printer: &mut Printer,
) -> Vec<NormGroupReport> {
    (problem.norm_groups.iter().enumerate())
        .map(|(gi, g)| {
            let names: Vec<&str> = g
                .controls
                .iter()
                .map(|&k| control_names[k].as_str())
                .collect();
            let nus: Vec<String> = g
                .controls
                .iter()
                .map(|&k| printer.show(system.switching_functions[k]))
                .collect();
            NormGroupReport {
                name: g.name.clone(),
                components: names.iter().map(|n| n.to_string()).collect(),
                max: g.max,
                law: format!(
                    "({}) = {} * nu/|nu| with nu = ({}) wherever nu != 0 (saturated); singular where nu = 0 identically",
                    names.join(", "),
                    g.max,
                    nus.join(", ")
                ),
                singular: system.group_singular[gi]
                    .arc()
                    .map(|arc| group_singular_report(arc, &names, printer)),
                singular_note: system.group_singular[gi].describe(),
            }
        })
        .collect()
}
