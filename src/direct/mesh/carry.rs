//! What a mesh hands to the next (the solution and its multipliers as functions of time) and
//! the unscaling of a mesh's solution into the problem's units.

use crate::direct::guess::{interpolate, Trajectory};
use crate::direct::mesh::Settled;
use crate::transcription::Transcription;

/// What a mesh passes to the next: the solution, and the multipliers as functions of time
/// (defect multipliers at the interval midpoints, bound multipliers per unit weight at the
/// nodes).
pub(in crate::direct) struct Carried {
    pub(in crate::direct) trajectory: Trajectory,
    pub(in crate::direct) midpoints: Vec<f64>,
    pub(in crate::direct) defect_multipliers: Vec<Vec<f64>>,
    /// Scaled multipliers of the terminal constraints (the same rows on every mesh).
    pub(in crate::direct) terminal_multipliers: Vec<f64>,
    /// Multipliers of the path rows per unit weight at the nodes (empty without them).
    pub(in crate::direct) path_densities: Vec<Vec<f64>>,
    pub(in crate::direct) bound_densities: Vec<Vec<f64>>,
    pub(in crate::direct) time_bound: f64,
}

impl Carried {
    /// Nothing carried: a straight-line trajectory of no nodes, no multipliers (replace
    /// `trajectory`).
    pub(in crate::direct) fn empty() -> Carried {
        Carried {
            trajectory: crate::direct::guess::Trajectory {
                s: Vec::new(),
                states: Vec::new(),
                controls: Vec::new(),
                final_time: 0.0,
            },
            midpoints: Vec::new(),
            defect_multipliers: Vec::new(),
            terminal_multipliers: Vec::new(),
            path_densities: Vec::new(),
            bound_densities: Vec::new(),
            time_bound: 0.0,
        }
    }
}

/// The scaled start of a mesh: the resampled trajectory and the carried multipliers.
pub(in crate::direct) fn start_on(
    tr: &Transcription,
    carried: &Carried,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mesh = &tr.mesh;
    let l = tr.layout;
    let traj = carried.trajectory.resample(&mesh.nodes);
    let y = tr.pack(&traj.states, &traj.controls, traj.final_time);
    let midpoints: Vec<f64> = (0..mesh.intervals())
        .map(|k| 0.5 * (mesh.nodes[k] + mesh.nodes[k + 1]))
        .collect();
    let lambda = if carried.defect_multipliers.is_empty() {
        vec![0.0; tr.constraints()]
    } else {
        let mut lambda =
            interpolate(&carried.midpoints, &carried.defect_multipliers, &midpoints).concat();
        lambda.extend(&carried.terminal_multipliers);
        if carried.path_densities.is_empty() {
            lambda.resize(tr.constraints(), 0.0);
        } else {
            let density = interpolate(&carried.trajectory.s, &carried.path_densities, &mesh.nodes);
            for (k, row) in density.iter().enumerate() {
                lambda.extend(row.iter().map(|d| d * mesh.weight(k)));
            }
        }
        lambda
    };
    let mut bounds = vec![0.0; l.len()];
    if !carried.bound_densities.is_empty() {
        let density = interpolate(&carried.trajectory.s, &carried.bound_densities, &mesh.nodes);
        for k in 0..l.nodes {
            for a in 0..l.per_node() {
                bounds[k * l.per_node() + a] = density[k][a] * mesh.weight(k);
            }
            for c in 0..l.path {
                bounds[l.slack(k, c)] = density[k][l.per_node() + c] * mesh.weight(k);
            }
        }
    }
    bounds[l.time()] = carried.time_bound;
    (y, lambda, bounds)
}

/// What the next mesh inherits from `settled` on `tr`.
pub(in crate::direct) fn carry(tr: &Transcription, settled: &Settled) -> Carried {
    let l = tr.layout;
    let mesh = &tr.mesh;
    Carried {
        trajectory: unpack(tr, &settled.y),
        midpoints: (0..mesh.intervals())
            .map(|k| 0.5 * (mesh.nodes[k] + mesh.nodes[k + 1]))
            .collect(),
        defect_multipliers: settled.multipliers[..l.defects().min(settled.multipliers.len())]
            .chunks(l.states.max(1))
            .map(|c| c.to_vec())
            .collect(),
        terminal_multipliers: settled
            .multipliers
            .get(l.defects()..l.defects() + l.targets)
            .unwrap_or(&[])
            .to_vec(),
        path_densities: match settled.multipliers.len() == l.rows() && l.path > 0 {
            true => (0..l.nodes)
                .map(|k| {
                    (0..l.path)
                        .map(|c| settled.multipliers[l.path_row(k, c)] / mesh.weight(k))
                        .collect()
                })
                .collect(),
            false => Vec::new(),
        },
        bound_densities: (0..l.nodes)
            .map(|k| {
                (0..l.per_node())
                    .map(|a| settled.bounds[k * l.per_node() + a])
                    .chain((0..l.path).map(|c| settled.bounds[l.slack(k, c)]))
                    .map(|b| b / mesh.weight(k))
                    .collect()
            })
            .collect(),
        time_bound: settled.bounds[l.time()],
    }
}

/// The trajectory of a scaled vector.
pub(in crate::direct) fn unpack(tr: &Transcription, y: &[f64]) -> Trajectory {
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
pub(in crate::direct) fn unscale_multipliers(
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
