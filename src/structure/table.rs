//! Comparison with the problem file's `[reference]`: the final time, the switching times, the
//! subsystem times, a published table of states and costates, and (for a problem with state
//! constraints, whose published structure the polish cannot shoot) the published arcs.
//!
//! A table entry printed with d decimals is exact to `½·10⁻ᵈ`, and so is its time. An entry
//! agrees with the solution when `|printed - ours(t)| ≤ ½·10⁻ᵈ (1 + |d ours/dt|) + ε(t)`, ε
//! the solution's own error estimate (the change from the 2N solution when there is one).
//! Every entry that disagrees by more than that is listed: the published table is at fault
//! there, or the solution is.

use super::{arc_label, Arc, ArcKind, CostateEstimate, StructureAnalysis};
use crate::direct::DirectSolution;
use crate::pmp::costate_name;
use crate::problem::Problem;
use crate::problem::ReferenceArc;
use serde::{Deserialize, Serialize};

/// The flagged entries of one column that are listed (`TableComparison::flagged`); the
/// column's `ColumnSummary::flagged` counts them all. A long table that disagrees
/// everywhere (a different solution, a coarser precision than printed) would otherwise carry
/// an entry of about 100 bytes per printed number into every report and copy of the result:
/// 36 110 of them, 100 MB of reports, for a 1.8 MB table.
pub const LISTED_PER_COLUMN: usize = 100;

/// One scalar compared with its published value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// What is compared.
    pub quantity: String,
    /// The published value.
    pub reference: f64,
    /// Ours (NaN when there is nothing to compare with).
    pub ours: f64,
    /// `ours - reference`.
    pub difference: f64,
    /// The tolerance of `[reference]`.
    pub tolerance: f64,
    /// `|difference| ≤ tolerance`.
    pub within: bool,
}

/// A table entry that disagrees with the solution by more than its printed precision allows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableEntry {
    /// Row time.
    pub t: f64,
    /// Column name.
    pub column: String,
    /// As printed.
    pub printed: f64,
    /// Ours at t.
    pub ours: f64,
    /// `printed - ours`.
    pub deviation: f64,
    /// The deviation the printed precision allows.
    pub allowed: f64,
}

/// Per column of the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColumnSummary {
    /// Column name.
    pub column: String,
    /// Largest `|printed - ours|`.
    pub max_deviation: f64,
    /// Largest one over the entries that are not flagged.
    pub max_deviation_unflagged: f64,
    /// Entries compared.
    pub entries: usize,
    /// Entries flagged.
    pub flagged: usize,
}

/// The table part of the comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableComparison {
    /// Where the table comes from.
    pub source: String,
    /// The normalisation applied to our costates before comparing.
    pub normalization: Option<String>,
    /// Why it could not be applied, when it could not (the costates were compared unscaled).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normalization_failure: Option<String>,
    /// Printed decimals.
    pub decimals: u32,
    /// Per column.
    pub columns: Vec<ColumnSummary>,
    /// The entries that disagree by more than their precision allows, the first
    /// [`LISTED_PER_COLUMN`] of every column in time order.
    pub flagged: Vec<TableEntry>,
}

/// The whole comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceComparison {
    /// Where the numbers come from.
    pub source: String,
    /// Final time, switching times, subsystem times.
    pub values: Vec<Comparison>,
    /// The published table, when the file has one.
    pub table: Option<TableComparison>,
    /// The file's note.
    pub note: Option<String>,
    /// The published arcs of `[reference] structure` against the solution's, per control:
    /// only for a problem with state constraints (without them the polish shoots the
    /// published structure as it stands, a stronger check); absent otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub structure: Vec<StructureMatch>,
}

/// The published arcs of one control against the solution's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureMatch {
    /// The control.
    pub control: String,
    /// The published arcs, in time order (`bang(1)`, `boundary`, …).
    pub reference: Vec<String>,
    /// The solution's arcs, in time order (a boundary arc with its constraint).
    pub ours: Vec<String>,
    /// Whether they are the same arcs in the same order (a bound to rounding, a boundary
    /// arc's constraint when the published one names it).
    pub matches: bool,
}

/// Whether a published arc is the solution's arc `ours`.
fn same_arc(published: &ReferenceArc, ours: &Arc) -> bool {
    // `v - vmax <= 0` as `v-vmax`, `q1 <= 2.6` as `q1<=2.6`: written either way.
    let bare = |c: &str| {
        let c: String = c.chars().filter(|ch| !ch.is_whitespace()).collect();
        c.strip_suffix("<=0").map(str::to_string).unwrap_or(c)
    };
    match (published, ours.kind) {
        (ReferenceArc::Bang(b), ArcKind::Bang) => ours
            .bound
            .is_some_and(|o| (o - b).abs() <= 1e-9 * (1.0 + b.abs())),
        (ReferenceArc::Boundary(None), ArcKind::Boundary) => true,
        (ReferenceArc::Boundary(Some(c)), ArcKind::Boundary) => {
            ours.constraint.as_deref().map(bare) == Some(bare(c))
        }
        (ReferenceArc::Singular, k) => k == ArcKind::Singular,
        (ReferenceArc::Interior, k) => k == ArcKind::Interior,
        (ReferenceArc::Saturated, k) => k == ArcKind::Saturated,
        (ReferenceArc::Coast, k) => k == ArcKind::Coast,
        (ReferenceArc::Free, k) => k == ArcKind::Free,
        _ => false,
    }
}

/// `[reference] structure` against `source`'s arcs, for a problem with state constraints.
fn compare_structure(problem: &Problem, source: &dyn ReferenceSource) -> Vec<StructureMatch> {
    let constrained = !problem.path_constraints.is_empty()
        || problem
            .state_bounds
            .iter()
            .any(|b| b.min.is_some() || b.max.is_some());
    let Some(r) = problem.reference.as_ref().filter(|_| constrained) else {
        return Vec::new();
    };
    r.structure
        .iter()
        .filter_map(|(control, published)| {
            let ours = source.arcs(control)?;
            let matches = published.len() == ours.len()
                && published.iter().zip(&ours).all(|(p, o)| same_arc(p, o));
            Some(StructureMatch {
                control: control.clone(),
                reference: published.iter().map(ReferenceArc::describe).collect(),
                ours: ours.iter().map(describe_arc).collect(),
                matches,
            })
        })
        .collect()
}

/// The solution's arc in words, a boundary arc with its constraint.
fn describe_arc(a: &Arc) -> String {
    match (&a.kind, &a.constraint) {
        (ArcKind::Boundary, Some(c)) => format!("boundary({c})"),
        (kind, _) => arc_label(kind.name(), a.bound),
    }
}

/// Node values of a table column (a state or a costate) from a solution.
fn column_values(
    problem: &Problem,
    solution: &DirectSolution,
    costates: &CostateEstimate,
    column: &str,
) -> Option<Vec<f64>> {
    if let Some(i) = problem.state_index(column) {
        return Some(solution.trajectory.states.iter().map(|x| x[i]).collect());
    }
    let i = problem
        .states
        .iter()
        .position(|s| costate_name(&s.name, s.kind) == column)?;
    Some(costates.nodes.iter().map(|l| l[i]).collect())
}

/// Linear interpolation of node values and the slope of the interval containing t.
fn value_and_slope(times: &[f64], values: &[f64], t: f64) -> (f64, f64) {
    let last = times.len() - 1;
    let k = times
        .iter()
        .position(|&tk| tk > t)
        .map_or(last - 1, |k| k.max(1) - 1);
    let slope = (values[k + 1] - values[k]) / (times[k + 1] - times[k]);
    (values[k] + slope * (t - times[k]), slope)
}

/// What a comparison with `[reference]` reads from a solution.
pub trait ReferenceSource {
    /// T.
    fn final_time(&self) -> f64;
    /// The junction times of `control` (empty when unknown).
    fn switching_times(&self, control: &str) -> Vec<f64>;
    /// The own minimum time of the subsystem of these states, when known.
    fn subsystem_time(&self, states: &[String]) -> Option<f64>;
    /// A table column (a state, or a costate in the table's normalisation) at `t`: its value,
    /// its slope, and the solution's own error estimate there. `None` when the solution does
    /// not have that column.
    fn column(&self, name: &str, t: f64) -> Option<(f64, f64, f64)>;
    /// Why the table's costate normalisation could not be applied (the costates are then
    /// compared unscaled), if it could not.
    fn normalization_failure(&self) -> Option<String> {
        None
    }
    /// The arcs of `control` in time order, when the solution has them.
    fn arcs(&self, _control: &str) -> Option<Vec<Arc>> {
        None
    }
}

/// The direct solution as a [`ReferenceSource`]; `finer` is the same analysis on the 2N
/// mesh, used as the error estimate.
pub struct DirectSource<'a> {
    problem: &'a Problem,
    solution: &'a DirectSolution,
    analysis: &'a StructureAnalysis,
    prepared: Option<(Vec<f64>, CostateEstimate)>,
    fine: Option<(&'a DirectSolution, Vec<f64>, CostateEstimate)>,
    failure: Option<String>,
}

impl<'a> DirectSource<'a> {
    /// Prepares the costates in the table's normalisation (when the file has a table).
    pub fn new(
        problem: &'a Problem,
        solution: &'a DirectSolution,
        analysis: &'a StructureAnalysis,
        finer: Option<(&'a DirectSolution, &'a StructureAnalysis)>,
    ) -> DirectSource<'a> {
        let table = problem.reference.as_ref().and_then(|r| r.table.as_ref());
        let failure = std::cell::RefCell::new(None);
        let prepare = |sol: &DirectSolution, a: &StructureAnalysis| {
            let mut c = a.costates.clone();
            if let Some(n) = table.and_then(|t| t.normalize.as_ref()) {
                // The table's own normalisation; when it cannot be applied the comparison
                // runs on the unnormalised costates, and the report says why.
                if let Err(e) = c.normalise(n) {
                    failure.borrow_mut().get_or_insert(e);
                }
            }
            (
                sol.trajectory
                    .s
                    .iter()
                    .map(|s| s * sol.trajectory.final_time)
                    .collect::<Vec<f64>>(),
                c,
            )
        };
        let prepared = table.map(|_| prepare(solution, analysis));
        let fine = table.and(finer).map(|(s, a)| {
            let (t, c) = prepare(s, a);
            (s, t, c)
        });
        DirectSource {
            problem,
            solution,
            analysis,
            prepared,
            fine,
            failure: failure.into_inner().map(|e| e.to_string()),
        }
    }
}

impl ReferenceSource for DirectSource<'_> {
    fn normalization_failure(&self) -> Option<String> {
        self.failure.clone()
    }

    fn final_time(&self) -> f64 {
        self.solution.trajectory.final_time
    }

    fn arcs(&self, control: &str) -> Option<Vec<Arc>> {
        self.analysis
            .controls
            .iter()
            .find(|c| c.name == control)
            .map(|c| c.arcs.clone())
    }

    fn switching_times(&self, control: &str) -> Vec<f64> {
        self.analysis
            .controls
            .iter()
            .find(|c| c.name == control)
            .map(|c| c.switching_times.clone())
            .unwrap_or_default()
    }

    fn subsystem_time(&self, states: &[String]) -> Option<f64> {
        subsystem_time(self.problem, &self.analysis.subsystems, states)
    }

    fn column(&self, name: &str, t: f64) -> Option<(f64, f64, f64)> {
        let (times, costates) = self.prepared.as_ref()?;
        let ours = column_values(self.problem, self.solution, costates, name)?;
        let (v, slope) = value_and_slope(times, &ours, t);
        let error = self
            .fine
            .as_ref()
            .and_then(|(s, tf, c)| column_values(self.problem, s, c, name).map(|vf| (tf, vf)))
            .map_or(0.0, |(tf, vf)| (value_and_slope(tf, &vf, t).0 - v).abs());
        Some((v, slope, error))
    }
}

/// The own time of the subsystem with exactly these states.
pub fn subsystem_time(
    problem: &Problem,
    subsystems: &[super::SubsystemTime],
    states: &[String],
) -> Option<f64> {
    subsystems
        .iter()
        .find(|g| {
            let mut names: Vec<&str> = g
                .states
                .iter()
                .map(|&i| problem.states[i].name.as_str())
                .collect();
            let mut want: Vec<&str> = states.iter().map(String::as_str).collect();
            names.sort_unstable();
            want.sort_unstable();
            names == want
        })
        .and_then(|g| g.final_time)
}

/// Compares `source` with the problem's `[reference]`.
pub fn compare_reference(
    problem: &Problem,
    source: &dyn ReferenceSource,
) -> Option<ReferenceComparison> {
    let r = problem.reference.as_ref()?;
    let tolerance = r.tolerance.unwrap_or(0.0);
    let compare = |quantity: String, reference: f64, ours: f64| Comparison {
        quantity,
        reference,
        ours,
        difference: ours - reference,
        tolerance,
        within: (ours - reference).abs() <= tolerance,
    };
    let mut values = Vec::new();
    if let Some(t) = r.final_time {
        values.push(compare("T".into(), t, source.final_time()));
    }
    for (name, times) in &r.switching_times {
        let ours = source.switching_times(name);
        for &t in times {
            values.push(compare(format!("switch of {name}"), t, nearest(&ours, t)));
        }
    }
    for s in &r.subsystems {
        values.push(compare(
            format!("minimum time of {{{}}}", s.states.join(", ")),
            s.final_time,
            source.subsystem_time(&s.states).unwrap_or(f64::NAN),
        ));
    }
    let table = r.table.as_ref().map(|table| {
        let half = 0.5 * 10f64.powi(-(table.decimals as i32));
        let row_times = table.column("t").unwrap_or_default();
        let mut columns = Vec::new();
        let mut flagged = Vec::new();
        for name in table.columns.iter().skip(1) {
            let printed = table.column(name).unwrap_or_default();
            if source
                .column(name, row_times.first().copied().unwrap_or(0.0))
                .is_none()
            {
                continue;
            }
            let mut summary = ColumnSummary {
                column: name.clone(),
                max_deviation: 0.0,
                max_deviation_unflagged: 0.0,
                entries: printed.len(),
                flagged: 0,
            };
            for (&t, &p) in row_times.iter().zip(&printed) {
                let Some((v, slope, error)) = source.column(name, t) else {
                    continue;
                };
                let allowed = half * (1.0 + slope.abs()) + error;
                let deviation = p - v;
                summary.max_deviation = summary.max_deviation.max(deviation.abs());
                if deviation.abs() > allowed {
                    summary.flagged += 1;
                    if summary.flagged > LISTED_PER_COLUMN {
                        continue;
                    }
                    flagged.push(TableEntry {
                        t,
                        column: name.clone(),
                        printed: p,
                        ours: v,
                        deviation,
                        allowed,
                    });
                } else {
                    summary.max_deviation_unflagged =
                        summary.max_deviation_unflagged.max(deviation.abs());
                }
            }
            columns.push(summary);
        }
        TableComparison {
            source: table.source.clone().unwrap_or_else(|| r.source.clone()),
            normalization: table
                .normalize
                .as_ref()
                .map(|n| format!("{}({}) = {}", n.name, n.time, n.value)),
            normalization_failure: source.normalization_failure(),
            decimals: table.decimals,
            columns,
            flagged,
        }
    });
    Some(ReferenceComparison {
        source: r.source.clone(),
        values,
        table,
        note: r.note.clone(),
        structure: compare_structure(problem, source),
    })
}

/// The time of `times` nearest to `t` (NaN when there is none).
pub fn nearest(times: &[f64], t: f64) -> f64 {
    times
        .iter()
        .copied()
        .min_by(|a, b| (a - t).abs().total_cmp(&(b - t).abs()))
        .unwrap_or(f64::NAN)
}
