//! The direct solve over a mesh sequence: on each mesh, Newton from the interpolated solution
//! of the previous mesh when it converges, otherwise SCP until the hand-over tolerances and
//! then Newton. On the final mesh a failed Newton polish is followed by more SCP with 10×
//! tighter hand-over tolerances; on a coarse mesh the SCP point is simply passed on.

use super::polish::{kkt_residual, polish};
use super::ptr::{solve_on_mesh, MeshOutcome, MeshStop};
use super::{
    interpolate, straight_line, DirectOptions, DirectSolution, DirectStatus, ScpObserver,
    ScpSettings, Trajectory,
};
use crate::model::Model;
use crate::problem::Problem;
use crate::scp::estimate_final_time;
use crate::transcription::{Mesh, Scaling, Transcription};
use std::time::Instant;

/// The mesh sequence, coarse first: `coarsest`, then N halved (rounding up) down to no fewer
/// than `coarsest` intervals, then N. Every sequence starts on the same coarse mesh, so the
/// hardest part of the solve (from the straight line) does not depend on N.
fn mesh_sequence(intervals: usize, coarsest: usize) -> Vec<usize> {
    let mut levels = vec![intervals];
    if coarsest > 0 && intervals > coarsest {
        let mut n = intervals;
        while n.div_ceil(2) >= coarsest && n > 1 {
            n = n.div_ceil(2);
            levels.push(n);
        }
        if levels.last() != Some(&coarsest) {
            levels.push(coarsest);
        }
    }
    levels.reverse();
    levels
}

#[cfg(test)]
mod tests {
    use super::mesh_sequence;

    #[test]
    fn sequences_start_on_the_coarsest_mesh() {
        assert_eq!(mesh_sequence(100, 25), vec![25, 50, 100]);
        assert_eq!(mesh_sequence(37, 25), vec![25, 37]);
        assert_eq!(mesh_sequence(150, 25), vec![25, 38, 75, 150]);
        assert_eq!(mesh_sequence(10, 25), vec![10]);
        assert_eq!(mesh_sequence(400, 0), vec![400]);
    }
}

/// Iteration counts over the whole solve.
#[derive(Default)]
struct Counts {
    scp: usize,
    polish: usize,
    conic: u64,
    final_mesh: usize,
}

/// The point reached on one mesh.
struct Settled {
    status: DirectStatus,
    y: Vec<f64>,
    multipliers: Vec<f64>,
    bounds: Vec<f64>,
}

fn status_of(stop: &MeshStop) -> DirectStatus {
    match stop {
        MeshStop::Converged | MeshStop::ReadyToPolish => DirectStatus::Converged,
        MeshStop::IterationLimit => DirectStatus::IterationLimit,
        MeshStop::SubproblemFailed(s) if s.is_infeasible() => DirectStatus::Infeasible,
        MeshStop::SubproblemFailed(s) => DirectStatus::SubproblemFailed(*s),
        MeshStop::SolverError(e) => DirectStatus::SolverError(e.clone()),
        MeshStop::NonFinite(e) => DirectStatus::NonFiniteDynamics {
            node: e.node,
            time: e.time,
        },
        MeshStop::Infeasible(_) => DirectStatus::Infeasible,
        MeshStop::TimeCollapsed => DirectStatus::TimeCollapsed,
    }
}

/// SCP to the hand-over tolerances, then Newton; when Newton fails, more SCP with 10× tighter
/// hand-over tolerances (three rounds at most).
fn settle(
    tr: &Transcription,
    settings: &ScpSettings,
    y0: Vec<f64>,
    multipliers0: Vec<f64>,
    counts: &mut Counts,
    last: bool,
    observer: &mut dyn ScpObserver,
) -> Settled {
    let mut handoff = (settings.polish_step, settings.polish_defect);
    let mut trust_weight = settings.trust_weight;
    let (mut y, mut multipliers) = (y0, multipliers0);
    for round in 0..4 {
        let outcome: MeshOutcome = solve_on_mesh(
            tr,
            settings,
            y,
            multipliers,
            trust_weight,
            Some(handoff),
            observer,
        );
        counts.scp += outcome.iterations;
        counts.conic += outcome.conic_iterations;
        if last {
            counts.final_mesh += outcome.iterations;
        }
        let status = status_of(&outcome.stop);
        if status != DirectStatus::Converged {
            return Settled {
                status,
                y: outcome.y,
                multipliers: outcome.multipliers,
                bounds: outcome.bound_multipliers,
            };
        }
        let polished = polish(
            tr,
            settings,
            &outcome.y,
            &outcome.multipliers,
            &outcome.bound_multipliers,
            observer,
        );
        counts.polish += polished.iterations;
        if polished.converged {
            return Settled {
                status: DirectStatus::Converged,
                y: polished.y,
                multipliers: polished.multipliers,
                bounds: polished.bound_multipliers,
            };
        }
        // On a coarse mesh the point only has to be a good start for the next one.
        if round == 3 || !last {
            return Settled {
                status: if last {
                    DirectStatus::IterationLimit
                } else {
                    DirectStatus::Converged
                },
                y: outcome.y,
                multipliers: outcome.multipliers,
                bounds: outcome.bound_multipliers,
            };
        }
        handoff = (0.1 * handoff.0, 0.1 * handoff.1);
        trust_weight = outcome.trust_weight;
        y = outcome.y;
        multipliers = outcome.multipliers;
    }
    unreachable!("the loop returns in its last round")
}

/// Solves the discrete minimum-time problem on a uniform mesh of `options.intervals`.
pub fn solve_direct(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    observer: &mut dyn ScpObserver,
) -> DirectSolution {
    let levels = mesh_sequence(
        options.intervals.max(1),
        options.settings.coarsest_intervals,
    );
    let meshes = levels.into_iter().map(Mesh::uniform).collect();
    solve_over(problem, model, options, meshes, false, observer)
}

/// Solves the discrete problem on one given (possibly non-uniform) mesh, from
/// `options.guess` (the straight line without one); `options.intervals` is ignored. Newton
/// is tried first when there is a guess.
pub fn solve_direct_on_mesh(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    mesh: Mesh,
    observer: &mut dyn ScpObserver,
) -> DirectSolution {
    let newton_first = options.guess.is_some() && options.settings.newton_on_refined_meshes;
    solve_over(problem, model, options, vec![mesh], newton_first, observer)
}

fn solve_over(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    meshes: Vec<Mesh>,
    newton_first: bool,
    observer: &mut dyn ScpObserver,
) -> DirectSolution {
    let started = Instant::now();
    let settings = &options.settings;
    let final_time = options
        .final_time
        .or(problem.guess_final_time)
        .unwrap_or_else(|| estimate_final_time(problem, model));
    let mut current = match &options.guess {
        Some(g) => g.clone(),
        None => straight_line(
            problem,
            &Mesh::uniform(1).nodes,
            final_time,
            options.controls,
        ),
    };
    let scaling = Scaling::from_problem(problem, current.final_time.max(1e-6));
    let minimum_time = settings.minimum_time_fraction * current.final_time;
    let levels: Vec<usize> = meshes.iter().map(Mesh::intervals).collect();
    let mut multipliers_per_interval: Option<(Vec<f64>, Vec<Vec<f64>>)> = None;
    let mut counts = Counts::default();
    let mut result = None;
    for (level, mesh) in meshes.into_iter().enumerate() {
        let last = level + 1 == levels.len();
        let n = mesh.intervals();
        let mut tr =
            Transcription::new(problem, model, mesh.clone(), scaling.clone(), minimum_time);
        tr.variation_weight = settings.control_variation_weight;
        let traj = current.resample(&mesh.nodes);
        let y0 = tr.pack(&traj.states, &traj.controls, traj.final_time);
        let midpoints: Vec<f64> = (0..n)
            .map(|k| 0.5 * (mesh.nodes[k] + mesh.nodes[k + 1]))
            .collect();
        let y_mult = match &multipliers_per_interval {
            Some((at, values)) => interpolate(at, values, &midpoints).concat(),
            None => vec![0.0; tr.layout.defects()],
        };
        // On a refined mesh the interpolated solution is usually within Newton's reach: try
        // the polish first and fall back to SCP on this mesh when it fails.
        let mut settled = None;
        if (level > 0 && settings.newton_on_refined_meshes) || (level == 0 && newton_first) {
            let zero_bounds = vec![0.0; tr.layout.len()];
            let polished = polish(&tr, settings, &y0, &y_mult, &zero_bounds, observer);
            counts.polish += polished.iterations;
            if polished.converged {
                settled = Some(Settled {
                    status: DirectStatus::Converged,
                    y: polished.y,
                    multipliers: polished.multipliers,
                    bounds: polished.bound_multipliers,
                });
            }
        }
        let settled = match settled {
            Some(s) => s,
            None => settle(&tr, settings, y0, y_mult, &mut counts, last, observer),
        };
        current = unpack(&tr, &settled.y);
        let per_interval: Vec<Vec<f64>> = settled
            .multipliers
            .chunks(tr.layout.states)
            .map(|c| c.to_vec())
            .collect();
        multipliers_per_interval = Some((midpoints, per_interval));
        if last || settled.status != DirectStatus::Converged {
            result = Some((tr, settled));
            break;
        }
    }
    let (tr, settled) = result.expect("at least one mesh");
    let Settled {
        mut status,
        y,
        multipliers,
        bounds,
    } = settled;
    let kkt = kkt_residual(&tr, &y, &multipliers, &bounds);
    let time = tr.layout.time();
    // T at its lower bound is a collapse only when the target is (nearly) the start; else the
    // iterates ran into the bound with defects left: the target was not reached.
    let target_is_start = problem
        .initial
        .iter()
        .zip(&problem.final_state)
        .all(|(x0, xf)| xf.is_none_or(|xf| (xf - x0).abs() <= 1e-6 * (1.0 + x0.abs())));
    if status == DirectStatus::TimeCollapsed && !target_is_start {
        status = DirectStatus::Infeasible;
    }
    if status == DirectStatus::Converged && y[time] <= tr.lower[time] * (1.0 + 1e-9) {
        status = DirectStatus::TimeCollapsed;
    }
    let trajectory = unpack(&tr, &y);
    let mut ws = model.workspace();
    let max_defect = match tr.node_derivatives(&y, &mut ws) {
        Ok(nodes) => tr
            .defects_from(&y, &nodes)
            .iter()
            .enumerate()
            .map(|(r, d)| (d * tr.scaling.state_scale[r % tr.layout.states]).abs())
            .fold(0.0, f64::max),
        Err(_) => f64::NAN,
    };
    let (defect_multipliers, control_bound_multipliers) =
        unscale_multipliers(&tr, &multipliers, &bounds);
    DirectSolution {
        status,
        trajectory,
        intervals: tr.mesh.intervals(),
        defect_multipliers,
        control_bound_multipliers,
        max_defect,
        kkt_residual: kkt,
        control_variation_weight: tr.variation_weight,
        variation_penalty: tr.scaling.time_scale * tr.variation_penalty(&y),
        scp_iterations: counts.scp,
        final_mesh_iterations: counts.final_mesh,
        polish_iterations: counts.polish,
        conic_iterations: counts.conic,
        meshes: levels,
        wall_time: started.elapsed().as_secs_f64(),
    }
}

/// The trajectory of a scaled vector.
fn unpack(tr: &Transcription, y: &[f64]) -> Trajectory {
    let l = tr.layout;
    Trajectory {
        s: tr.mesh.nodes.clone(),
        states: (0..l.nodes)
            .map(|k| (0..l.states).map(|i| tr.state_value(y, k, i)).collect())
            .collect(),
        controls: (0..l.nodes)
            .map(|k| (0..l.controls).map(|j| tr.control_value(y, k, j)).collect())
            .collect(),
        final_time: tr.final_time(y),
    }
}

/// Multipliers for the Lagrangian `T + Σ λᵀζ + Σ ν u` in the problem's units.
fn unscale_multipliers(
    tr: &Transcription,
    multipliers: &[f64],
    bounds: &[f64],
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let l = tr.layout;
    let ts = tr.scaling.time_scale;
    let defects = (0..l.nodes - 1)
        .map(|k| {
            (0..l.states)
                .map(|i| multipliers[l.defect(k, i)] * ts / tr.scaling.state_scale[i])
                .collect()
        })
        .collect();
    let controls = (0..l.nodes)
        .map(|k| {
            (0..l.controls)
                .map(|j| bounds[l.control(k, j)] * ts / tr.scaling.control_scale[j])
                .collect()
        })
        .collect();
    (defects, controls)
}
