//! The arcs of a solution, control by control, as labels: what two solutions are compared by
//! (a sweep's neighbours, a portfolio's extremals) and what their reports print.

use crate::problem::{at_upper_bound, Problem};
use crate::shooting::IndirectSolution;
use crate::structure::{arc_label, ArcKind, StructureAnalysis};
use serde::{Deserialize, Serialize};

/// The arcs of one control, in time order, and its switching times.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControlArcs {
    /// The control.
    pub control: String,
    /// Arc labels (`bang(-1)`, `singular`, `interior`, `free`).
    pub arcs: Vec<String>,
    /// The same arcs with a bang arc named by its side (`bang(min)`, `bang(max)`): what two
    /// structures are compared by, so that a varied bound is not a structure change.
    pub pattern: Vec<String>,
    /// Junction times.
    pub switching_times: Vec<f64>,
}

/// The arc structure of a point: the arcs of every control.
pub type Structure = Vec<ControlArcs>;

/// Whether two structures have the same arcs in the same order (switching times aside).
pub fn same_arcs(a: &Structure, b: &Structure) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.control == y.control && x.pattern == y.pattern)
}

/// The structure in one line: `u1: bang(-1) bang(1); u2: singular bang(6)`.
pub fn structure_text(s: &Structure) -> String {
    s.iter()
        .map(|c| format!("{}: {}", c.control, c.arcs.join(" ")))
        .collect::<Vec<_>>()
        .join("; ")
}

/// The arcs of every control of the polished extremal; `free` for a control not shot.
pub fn indirect_structure(problem: &Problem, indirect: &IndirectSolution) -> Structure {
    (0..problem.controls.len())
        .map(
            |k| match indirect.shot.controls.iter().position(|&c| c == k) {
                Some(j) => {
                    let arcs: Vec<(ArcKind, Option<f64>)> = (indirect.arcs(problem, j).iter())
                        .map(|&(kind, bound, _, _)| (kind, bound))
                        .collect();
                    control_arcs(problem, k, &arcs, indirect.switching_times(j))
                }
                None => control_arcs(problem, k, &[(ArcKind::Free, None)], Vec::new()),
            },
        )
        .collect()
}

/// The arcs of control `k` (kind and bound of each), labelled by value and by side.
fn control_arcs(
    problem: &Problem,
    k: usize,
    arcs: &[(ArcKind, Option<f64>)],
    switching_times: Vec<f64>,
) -> ControlArcs {
    let c = &problem.controls[k];
    let side = |kind: ArcKind, bound: Option<f64>| match bound {
        Some(b) if at_upper_bound(b, (c.min, c.max)) => format!("{}(max)", kind.name()),
        Some(_) => format!("{}(min)", kind.name()),
        None => kind.name().to_string(),
    };
    ControlArcs {
        control: c.name.clone(),
        arcs: arcs
            .iter()
            .map(|&(kind, b)| arc_label(kind.name(), b))
            .collect(),
        pattern: arcs.iter().map(|&(kind, b)| side(kind, b)).collect(),
        switching_times,
    }
}

/// The arcs of every control read from the direct solution.
pub fn direct_structure(problem: &Problem, analysis: &StructureAnalysis) -> Structure {
    analysis
        .controls
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let arcs: Vec<(ArcKind, Option<f64>)> =
                c.arcs.iter().map(|a| (a.kind, a.bound)).collect();
            control_arcs(problem, k, &arcs, c.switching_times.clone())
        })
        .collect()
}
