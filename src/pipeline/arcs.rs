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
    /// The same arcs with an arc at a bound named by its side (`bang(min)`, `bang(max)`): what
    /// two structures are compared by, so that a varied bound is not a structure change.
    pub pattern: Vec<ArcShape>,
    /// Junction times.
    pub switching_times: Vec<f64>,
}

/// The bound an arc lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// The lower bound.
    Min,
    /// The upper bound.
    Max,
}

/// An arc as two structures are compared: its kind and, at a bound, the side; written
/// `bang(max)`, `singular` (so in every file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub struct ArcShape {
    /// What the control does on the arc.
    pub kind: ArcKind,
    /// The bound it lies on, for an arc at a bound.
    pub side: Option<Side>,
}

impl std::fmt::Display for ArcShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.side {
            Some(Side::Min) => write!(f, "{}(min)", self.kind.name()),
            Some(Side::Max) => write!(f, "{}(max)", self.kind.name()),
            None => f.write_str(self.kind.name()),
        }
    }
}

impl From<ArcShape> for String {
    fn from(shape: ArcShape) -> String {
        shape.to_string()
    }
}

/// A text that is no arc shape (`bang(max)`, `singular`, …).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{0}` is not an arc: expected a kind (bang, singular, interior, free, saturated, coast), with (min) or (max) for a side")]
pub struct NotAnArc(String);

impl TryFrom<String> for ArcShape {
    type Error = NotAnArc;

    fn try_from(text: String) -> Result<ArcShape, NotAnArc> {
        let (kind, side) = match text.split_once('(') {
            Some((kind, "min)")) => (kind, Some(Side::Min)),
            Some((kind, "max)")) => (kind, Some(Side::Max)),
            Some(_) => return Err(NotAnArc(text)),
            None => (text.as_str(), None),
        };
        let kind = [
            ArcKind::Bang,
            ArcKind::Singular,
            ArcKind::Interior,
            ArcKind::Free,
            ArcKind::Saturated,
            ArcKind::Coast,
            ArcKind::Boundary,
        ]
        .into_iter()
        .find(|k| k.name() == kind)
        .ok_or_else(|| NotAnArc(text.clone()))?;
        Ok(ArcShape { kind, side })
    }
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
    let shape = |kind: ArcKind, bound: Option<f64>| ArcShape {
        kind,
        side: bound.map(|b| match at_upper_bound(b, (c.min, c.max)) {
            true => Side::Max,
            false => Side::Min,
        }),
    };
    ControlArcs {
        control: c.name.clone(),
        arcs: arcs
            .iter()
            .map(|&(kind, b)| arc_label(kind.name(), b))
            .collect(),
        pattern: arcs.iter().map(|&(kind, b)| shape(kind, b)).collect(),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arc_shape_reads_back_what_it_writes_and_refuses_anything_else() {
        for text in [
            "bang(max)",
            "bang(min)",
            "singular",
            "free",
            "saturated",
            "coast(min)",
        ] {
            let shape = ArcShape::try_from(text.to_string()).unwrap();
            assert_eq!(shape.to_string(), text);
        }
        let shape = ArcShape::try_from("bang(max)".to_string()).unwrap();
        assert_eq!((shape.kind, shape.side), (ArcKind::Bang, Some(Side::Max)));
        for bad in ["bang(1)", "bang(", "Bang", "", "bang(max)x"] {
            assert!(ArcShape::try_from(bad.to_string()).is_err(), "{bad}");
        }
        let json = serde_json::to_string(&shape).unwrap();
        assert_eq!(json, "\"bang(max)\"");
        assert_eq!(serde_json::from_str::<ArcShape>(&json).unwrap(), shape);
    }
}
