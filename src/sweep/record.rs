//! What a sweep records: one row per point (its structure, T, verdict and statistics) and one
//! entry per structure change between neighbouring points.

use serde::{Deserialize, Serialize};

pub use crate::pipeline::arcs::{same_arcs, structure_text, ControlArcs, Structure};

/// How a point was started.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PointStart {
    /// The whole pipeline from the straight line (the first point of a chunk).
    Direct,
    /// Indirect continuation from the previous point's extremal.
    Continuation,
    /// The continuation did not give a certified extremal of the same structure; the whole
    /// pipeline re-detected the structure.
    Redetected,
    /// Neither the pipeline nor continuation from a certified neighbour gave a certified
    /// extremal: the point was solved from a portfolio of starts (the best certified one).
    Portfolio,
}

/// The outcome of one point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The polished extremal passed every check of its certificate.
    Certified,
    /// The polish converged and some checks of the certificate failed.
    CertificateFailed,
    /// The polish ran and did not converge, or could not be set up.
    PolishFailed,
    /// The structure stage failed, or its checks failed so that the polish did not run.
    StructureFailed,
    /// The direct solve did not converge.
    DirectFailed,
    /// The problem at this point is invalid.
    Invalid,
}

impl Verdict {
    /// The word used in tables.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Certified => "certified",
            Verdict::CertificateFailed => "certificate failed",
            Verdict::PolishFailed => "polish failed",
            Verdict::StructureFailed => "structure failed",
            Verdict::DirectFailed => "direct failed",
            Verdict::Invalid => "invalid",
        }
    }
}

/// One point of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointRecord {
    /// Index in the grid (row-major, the last key fastest).
    pub index: usize,
    /// The value of every key.
    pub values: Vec<f64>,
    /// The outcome.
    pub verdict: Verdict,
    /// Why it is not certified (the failed checks, the stop reason), or `None`.
    pub reason: Option<String>,
    /// How it was started.
    pub start: PointStart,
    /// T: the polished extremal's when the polish converged, else the direct solution's.
    pub final_time: Option<f64>,
    /// T of the direct solve, when one ran at this point.
    pub direct_final_time: Option<f64>,
    /// The arcs and switching times of every control (polished, else direct).
    pub structure: Structure,
    /// Largest scaled residual of the shooting equations.
    pub shooting_residual: Option<f64>,
    /// Certificate checks passed and run.
    pub checks: (usize, usize),
    /// Levenberg–Marquardt iterations (continuation and polish).
    pub shooting_iterations: usize,
    /// SCP iterations and Newton steps of the direct solve (0 without one).
    pub direct_iterations: (usize, usize),
    /// Wall time of the point in seconds (its continuation and any direct solve).
    pub wall_time: f64,
}

/// An arc that appears or disappears at a structure change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArcChange {
    /// The control.
    pub control: String,
    /// The arc's label.
    pub arc: String,
    /// `born` (present after the change, in the direction of increasing key value) or `dies`.
    pub event: ArcEvent,
    /// Position among the control's arcs (0-based) in the structure where it exists.
    pub position: usize,
}

/// Whether an arc is born or dies at a change (in the direction of increasing value).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArcEvent {
    /// Absent below the change, present above it.
    Born,
    /// Present below the change, absent above it.
    Dies,
}

/// How a change was located.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Location {
    /// The middle of a bisection bracket narrower than the tolerance.
    Bisection,
    /// Where the durations of the arcs that differ go to zero (estimates from both sides that
    /// agree to the tolerance), inside a bracket that bisection could not close.
    ArcDuration,
}

/// A structure change between two neighbouring points of a line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureChange {
    /// The neighbours' indices (lower, upper value of the last key).
    pub between: (usize, usize),
    /// The key along which the change was located (the last key).
    pub key: String,
    /// The values of the other keys on this line.
    pub line_values: Vec<f64>,
    /// The located value of the key.
    pub located: f64,
    /// How it was located.
    pub method: Location,
    /// The final bracket `[lower, upper]` of the key.
    pub bracket: (f64, f64),
    /// Whether the bracket reached the tolerance with both sides certified.
    pub resolved: bool,
    /// Why the bisection stopped short, if it did.
    pub note: Option<String>,
    /// The smallest and largest trial values at which both structures were certified (they
    /// coincide there to the certificate's tolerances: the change is not sharp).
    pub overlap: Option<(f64, f64)>,
    /// The largest difference of T between the two structures at those values.
    pub overlap_time_difference: Option<f64>,
    /// The structures below and above the change.
    pub below: Structure,
    /// The structure above the change.
    pub above: Structure,
    /// The arcs born and dying.
    pub arcs: Vec<ArcChange>,
    /// Bisection steps.
    pub steps: usize,
}

impl StructureChange {
    /// The arcs in words: `bang(-6) of u2 born (arc 3)`.
    pub fn describe_arcs(&self) -> String {
        if self.arcs.is_empty() {
            return "the arcs are the same; their order changes".into();
        }
        self.arcs
            .iter()
            .map(|a| {
                let event = match a.event {
                    ArcEvent::Born => "born",
                    ArcEvent::Dies => "dies",
                };
                format!(
                    "{} of {} {event} (arc {})",
                    a.arc,
                    a.control,
                    a.position + 1
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The arcs born and dying from `below` to `above`: per control, the arcs outside a longest
/// common subsequence of the two label sequences.
pub fn arc_changes(below: &Structure, above: &Structure) -> Vec<ArcChange> {
    let mut out = Vec::new();
    for (b, a) in below.iter().zip(above) {
        let (keep_b, keep_a) = common_subsequence(&b.pattern, &a.pattern);
        for (i, arc) in b.arcs.iter().enumerate().filter(|(i, _)| !keep_b[*i]) {
            out.push(ArcChange {
                control: b.control.clone(),
                arc: arc.clone(),
                event: ArcEvent::Dies,
                position: i,
            });
        }
        for (i, arc) in a.arcs.iter().enumerate().filter(|(i, _)| !keep_a[*i]) {
            out.push(ArcChange {
                control: a.control.clone(),
                arc: arc.clone(),
                event: ArcEvent::Born,
                position: i,
            });
        }
    }
    out
}

/// Which elements of `x` and `y` are in one longest common subsequence.
fn common_subsequence<T: PartialEq>(x: &[T], y: &[T]) -> (Vec<bool>, Vec<bool>) {
    let (n, m) = (x.len(), y.len());
    let mut len = vec![vec![0usize; m + 1]; n + 1];
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            len[i][j] = if x[i] == y[j] {
                len[i + 1][j + 1] + 1
            } else {
                len[i + 1][j].max(len[i][j + 1])
            };
        }
    }
    let (mut keep_x, mut keep_y) = (vec![false; n], vec![false; m]);
    let (mut i, mut j) = (0, 0);
    while i < n && j < m {
        if x[i] == y[j] {
            keep_x[i] = true;
            keep_y[j] = true;
            i += 1;
            j += 1;
        } else if len[i + 1][j] >= len[i][j + 1] {
            i += 1;
        } else {
            j += 1;
        }
    }
    (keep_x, keep_y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::arcs::ArcShape;

    fn control(arcs: &[&str]) -> Structure {
        vec![ControlArcs {
            control: "u2".into(),
            arcs: arcs.iter().map(|s| s.to_string()).collect(),
            // bang(6) is at the upper bound 6, bang(-6) at the lower.
            pattern: arcs
                .iter()
                .map(|s| {
                    let shape = match s.split_once('(') {
                        Some((kind, value)) if value.starts_with('-') => format!("{kind}(min)"),
                        Some((kind, _)) => format!("{kind}(max)"),
                        None => s.to_string(),
                    };
                    ArcShape::try_from(shape).unwrap()
                })
                .collect(),
            switching_times: Vec::new(),
        }]
    }

    #[test]
    fn an_arc_born_in_the_middle_is_named_with_its_position() {
        let below = control(&["singular", "bang(6)", "bang(-6)"]);
        let above = control(&["singular", "bang(-6)", "bang(6)", "bang(-6)"]);
        let changes = arc_changes(&below, &above);
        assert_eq!(changes.len(), 1);
        assert_eq!(changes[0].event, ArcEvent::Born);
        assert_eq!(changes[0].arc, "bang(-6)");
        assert!(!same_arcs(&below, &above));
        let back = arc_changes(&above, &below);
        assert_eq!(back[0].event, ArcEvent::Dies);
    }
}
