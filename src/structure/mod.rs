//! The structure of the optimal control, inferred from a converged direct solution: costates
//! from the multipliers, H and the switching functions on the mesh, arcs and switching times
//! of every control, the independent subsystems and which one is critical, and the checks of
//! the maximum principle that the direct solution allows (docs/numerics.md §3-§5, §8).
//!
//! Maximum principle in the paper's form (eq. (4); eq. (12) for the manipulator): `H = λ0 + λᵀ f`, `λ0 ≤ 0`, H = 0 along a
//! minimum-time extremal, each control maximises H: on a bang arc `uₖ = u_max` where `νᵏ > 0`
//! and `u_min` where `νᵏ < 0`; on a singular arc `νᵏ ≡ 0` and Kelley's condition `L ≤ 0`
//! (eq. (10)) holds.

mod arcs;
pub mod boundary;
mod checks;
mod costates;
mod hypotheses;
mod limits;
pub mod metric;
mod norm_arcs;
mod refinement;
mod signals;
mod subsystems;
mod table;

pub use arcs::{arc_label, arc_sequence, classify, Arc, ArcKind, ArcSettings, ControlSeries};
pub use checks::{Check, CheckKind};
pub use costates::{CostateEstimate, NormalizationError};
pub use hypotheses::{hypotheses, Hypothesis, HypothesisSettings, Reading};
pub use metric::IndefiniteMetric;
pub use refinement::{compare_refinement, RefinementCheck, RefinementSettings, RefinementVerdict};
pub use signals::{SignalValues, Signals};
pub(crate) use subsystems::subsystem_times;
pub use subsystems::{
    mark_critical, restrict, restrict_trajectory, solve_subsystems, SubsystemTime,
};
pub use table::{
    compare_reference, nearest, subsystem_time, DirectSource, ReferenceComparison, ReferenceSource,
    TableEntry, LISTED_PER_COLUMN,
};

use crate::direct::DirectSolution;
use crate::model::Model;
use crate::pmp::PontryaginSystem;
use crate::problem::{Normalization, Problem};

/// Thresholds of the structure analysis.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StructureSettings {
    /// Arc classification thresholds.
    pub arcs: ArcSettings,
    /// Largest `|νᵏ| / max|νᵏ|` accepted on a singular arc, and largest wrong-sign one on a
    /// bang arc.
    pub switching_tolerance: f64,
    /// Largest `max|H| / |λ0|` accepted.
    pub hamiltonian_tolerance: f64,
    /// Largest `|∫H dt| / (|λ0| T)` accepted: the discrete stationarity in T holds to
    /// rounding when the costates are read right, so this is far tighter than
    /// `hamiltonian_tolerance`.
    pub hamiltonian_integral_tolerance: f64,
    /// What the refinement check (the structure read again on 2N) calls stable.
    pub refinement: RefinementSettings,
    /// Rescaling of the costates (default: λ0 = -1); set from `--normalize`, which names the
    /// problem's costates, not from settings files.
    #[serde(skip)]
    pub normalization: Option<Normalization>,
    /// Junction refinement: intervals within `junction_reach` of a junction are split into
    /// this many parts and the problem is solved again (1: off).
    pub junction_refinement: usize,
    /// See `junction_refinement`.
    pub junction_reach: usize,
    /// Subsystems whose own minimum times are within this relative distance of the largest
    /// are all critical (ties: their controls are all determined). At most
    /// `critical_consistency`.
    pub critical_tie: f64,
    /// Relative margin against the whole problem's T (below 1): a solved subsystem whose own
    /// time is below `(1 - c) T` is clearly not critical, whatever the other subsystems' solves
    /// gave; an own time above `(1 + c) T`, or every own time below `(1 - c) T`, contradicts
    /// the split and makes every subsystem critical ([`mark_critical`]).
    pub critical_consistency: f64,
    /// The alternative readings the polish tries where the direct solution is ambiguous.
    pub hypotheses: HypothesisSettings,
}

impl Default for StructureSettings {
    fn default() -> StructureSettings {
        StructureSettings {
            arcs: ArcSettings::default(),
            switching_tolerance: 1e-2,
            hamiltonian_tolerance: 1e-2,
            hamiltonian_integral_tolerance: 1e-8,
            refinement: RefinementSettings::default(),
            normalization: None,
            junction_refinement: 8,
            junction_reach: 2,
            critical_tie: 1e-6,
            critical_consistency: 1e-3,
            hypotheses: HypothesisSettings::default(),
        }
    }
}

/// The arcs of one control.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlStructure {
    /// The control's name.
    pub name: String,
    /// Its arcs, covering `[0, T]`.
    pub arcs: Vec<Arc>,
    /// The junction times between consecutive arcs.
    pub switching_times: Vec<f64>,
}

/// Everything the structure stage infers.
#[derive(Clone, Debug)]
pub struct StructureAnalysis {
    /// Per control.
    pub controls: Vec<ControlStructure>,
    /// The costates.
    pub costates: CostateEstimate,
    /// H at the nodes (node costates).
    pub hamiltonian: Vec<f64>,
    /// νᵏ at the nodes, `[control][node]`.
    pub switching: Vec<Vec<f64>>,
    /// H at the interval midpoints, trapezoid-consistent: the mean of H at the two nodes with
    /// the midpoint costate.
    pub midpoint_hamiltonian: Vec<f64>,
    /// νᵏ at the midpoints, `[control][interval]`, in the same way.
    pub midpoint_switching: Vec<Vec<f64>>,
    /// Kelley's L at the midpoints, `[control][interval]` (NaN without a singular arc).
    pub midpoint_kelley: Vec<Vec<f64>>,
    /// The singular law at the midpoints, `[control][interval]` (NaN without one).
    pub midpoint_singular_law: Vec<Vec<f64>>,
    /// `max |H|` over the midpoints.
    pub max_abs_hamiltonian: f64,
    /// `∫ H dt` by the midpoint values (the discrete stationarity in T makes it vanish).
    pub hamiltonian_integral: f64,
    /// Per subsystem, its own minimum time.
    pub subsystems: Vec<SubsystemTime>,
    /// The isolated contacts of the state constraints (their boundary arcs are arcs of kind
    /// `boundary` of the controls they fix).
    pub touch_points: Vec<boundary::TouchPoint>,
    /// The checks, failed ones first.
    pub checks: Vec<Check>,
}

impl StructureAnalysis {
    /// Analyses a converged direct solution. `subsystems` come from [`solve_subsystems`];
    /// the controls of non-critical ones are `free`.
    pub fn new(
        problem: &Problem,
        model: &Model,
        system: &PontryaginSystem,
        solution: &DirectSolution,
        subsystems: Vec<SubsystemTime>,
        settings: &StructureSettings,
    ) -> Result<StructureAnalysis, NormalizationError> {
        let mut costates = CostateEstimate::from_direct(model, solution);
        if let Some(n) = &settings.normalization {
            // The costates of a non-critical subsystem are not determined (its controls are
            // free): they cannot fix the scale of the others.
            let owner = subsystems.iter().find(|g| g.states.contains(&n.costate));
            if let Some(g) = owner.filter(|g| !g.critical) {
                let names: Vec<&str> = g
                    .states
                    .iter()
                    .map(|&i| problem.states[i].name.as_str())
                    .collect();
                return Err(NormalizationError::NonCritical {
                    costate: n.name.clone(),
                    states: names.join(", "),
                });
            }
            costates.normalise(n)?;
        }
        let traj = &solution.trajectory;
        let mut signals = Signals::new(system);
        let m = problem.controls.len();
        let nodes = traj.s.len();
        let at_nodes: Vec<SignalValues> = (0..nodes)
            .map(|k| {
                signals.evaluate(
                    &traj.states[k],
                    &traj.controls[k],
                    &costates.nodes[k],
                    costates.lambda0,
                )
            })
            .collect();
        let (mid_h, mid_s, mid_l, mid_law) = midpoint_signals(&mut signals, traj, &costates, m);
        let node_times = &costates.node_times;
        let hamiltonian_integral: f64 = (0..nodes - 1)
            .map(|k| (node_times[k + 1] - node_times[k]) * mid_h[k])
            .sum();
        let max_abs_hamiltonian = mid_h.iter().fold(0.0f64, |a, h| a.max(h.abs()));
        let mut controls = control_structures(
            problem,
            system,
            traj,
            &costates,
            &mid_s,
            &subsystems,
            settings,
        );
        let constraints = (problem, model, system.state_constraints.as_slice());
        let touch_points = boundary::mark(constraints, traj, &mut controls, &settings.arcs);
        let mut analysis = StructureAnalysis {
            controls,
            hamiltonian: at_nodes.iter().map(|v| v.hamiltonian).collect(),
            switching: (0..m)
                .map(|j| at_nodes.iter().map(|v| v.switching[j]).collect())
                .collect(),
            costates,
            midpoint_hamiltonian: mid_h,
            midpoint_switching: mid_s,
            midpoint_kelley: mid_l,
            midpoint_singular_law: mid_law,
            max_abs_hamiltonian,
            hamiltonian_integral,
            subsystems,
            touch_points,
            checks: Vec::new(),
        };
        analysis.checks = checks::run(problem, solution, &analysis, settings);
        Ok(analysis)
    }

    /// Whether every check passed.
    pub fn all_passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }
}

/// H, νᵏ, Kelley's L and the singular law at every interval midpoint: the average of the
/// interval's two nodes evaluated with the midpoint costate (docs/numerics.md §3).
#[allow(clippy::type_complexity)]
fn midpoint_signals(
    signals: &mut Signals,
    traj: &crate::direct::Trajectory,
    costates: &CostateEstimate,
    m: usize,
) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let nodes = traj.s.len();
    let mut mid_h = Vec::with_capacity(nodes - 1);
    let mut mid_s = vec![Vec::with_capacity(nodes - 1); m];
    let mut mid_l = vec![Vec::with_capacity(nodes - 1); m];
    let mut mid_law = vec![Vec::with_capacity(nodes - 1); m];
    for k in 0..nodes - 1 {
        let lam = &costates.midpoints[k];
        let a = signals.evaluate(&traj.states[k], &traj.controls[k], lam, costates.lambda0);
        let b = signals.evaluate(
            &traj.states[k + 1],
            &traj.controls[k + 1],
            lam,
            costates.lambda0,
        );
        mid_h.push(0.5 * (a.hamiltonian + b.hamiltonian));
        for j in 0..m {
            mid_s[j].push(0.5 * (a.switching[j] + b.switching[j]));
            mid_l[j].push(0.5 * (a.kelley[j] + b.kelley[j]));
            mid_law[j].push(0.5 * (a.singular_law[j] + b.singular_law[j]));
        }
    }
    (mid_h, mid_s, mid_l, mid_law)
}

/// The arcs of every control: `free` for a control of a subsystem that is not critical,
/// else classified from its interval averages and midpoint switching function.
fn control_structures(
    problem: &Problem,
    system: &PontryaginSystem,
    traj: &crate::direct::Trajectory,
    costates: &CostateEstimate,
    mid_s: &[Vec<f64>],
    subsystems: &[SubsystemTime],
    settings: &StructureSettings,
) -> Vec<ControlStructure> {
    let (m, nodes) = (problem.controls.len(), traj.s.len());
    let node_times = &costates.node_times;
    // Free: a control of a subsystem that is not critical (ties are all critical).
    let critical_controls: Vec<usize> = subsystems
        .iter()
        .filter(|s| s.critical)
        .flat_map(|s| s.controls.iter().copied())
        .collect();
    let any_critical = subsystems.iter().any(|s| s.critical);
    let t_final = traj.final_time;
    (0..m)
        .map(|j| {
            let c = &problem.controls[j];
            let free = any_critical && !critical_controls.contains(&j);
            let arcs = if free {
                vec![Arc {
                    kind: ArcKind::Free,
                    bound: None,
                    start: 0.0,
                    end: t_final,
                    intervals: (0, nodes - 2),
                    constraint: None,
                }]
            } else {
                let series = ControlSeries {
                    node_times: node_times.clone(),
                    midpoint_times: costates.midpoint_times.clone(),
                    averages: (0..nodes - 1)
                        .map(|k| 0.5 * (traj.controls[k][j] + traj.controls[k + 1][j]))
                        .collect(),
                    switching: mid_s[j].clone(),
                    lower: c.min,
                    upper: c.max,
                    entry: system.control_entry[j],
                };
                match problem.norm_groups.iter().find(|g| g.controls.contains(&j)) {
                    Some(group) => {
                        let averages: Vec<Vec<f64>> = (0..nodes - 1)
                            .map(|k| {
                                (group.controls.iter())
                                    .map(|&i| {
                                        0.5 * (traj.controls[k][i] + traj.controls[k + 1][i])
                                            / group.max
                                    })
                                    .collect()
                            })
                            .collect();
                        norm_arcs::classify_norm(node_times, &averages, &settings.arcs)
                    }
                    None => classify(&series, &settings.arcs),
                }
            };
            let switching_times = arcs.iter().skip(1).map(|a| a.start).collect();
            ControlStructure {
                name: c.name.clone(),
                arcs,
                switching_times,
            }
        })
        .collect()
}
