//! The direct solution of the last mesh: the iterate in the problem's units, its multipliers,
//! and the certificate of the discrete optimum (KKT residual, second-order check).

use super::Settled;
use crate::direct::mesh::carry::{unpack, unscale_multipliers};
use crate::direct::residual::kkt_residual;
use crate::direct::{DirectSolution, DirectStatus, MeshStatistics};
use crate::problem::Problem;
use crate::transcription::Transcription;

/// The solution of the last mesh in the problem's units, with its certificate.
pub(super) fn finish(
    problem: &Problem,
    tr: Transcription,
    settled: Settled,
    levels: Vec<usize>,
    mesh_statistics: Vec<MeshStatistics>,
    wall_time: f64,
) -> DirectSolution {
    let Settled {
        mut status,
        y,
        multipliers,
        bounds,
        second_order,
    } = settled;
    let kkt = kkt_residual(&tr, &y, &multipliers, &bounds);
    let time = tr.layout.time();
    // T at its lower bound is a collapse only when the target is the start; else the
    // iterates ran into the bound with defects left: the target was not reached.
    let target_is_start = (0..problem.states.len()).all(|i| {
        problem.final_state[i]
            .is_none_or(|xf| (xf - problem.initial[i]).abs() <= 1e-12 * tr.scaling.state_scale[i])
    }) && tr.model.target.holds_at(&problem.initial);
    if status == DirectStatus::TimeCollapsed && !target_is_start {
        status = DirectStatus::Unreachable {
            virtual_control: None,
            intervals: tr.mesh.intervals(),
        };
    }
    if status == DirectStatus::Converged && y[time] <= tr.lower[time] * (1.0 + 1e-9) {
        status = DirectStatus::TimeCollapsed;
    }
    let trajectory = unpack(&tr, &y);
    let mut ws = tr.model.workspace();
    let mut rates = vec![0.0; tr.layout.nodes * tr.layout.states];
    let mut defects = vec![0.0; tr.constraints()];
    let evaluated = tr.defects_into(&y, &mut ws, &mut rates, &mut defects);
    let (max_defect, terminal_violation) = match evaluated {
        Ok(()) => {
            let (rows, terminal) = defects.split_at(tr.layout.defects());
            (
                rows.iter()
                    .enumerate()
                    .map(|(r, d)| (d * tr.scaling.state_scale[r % tr.layout.states]).abs())
                    .fold(0.0, f64::max),
                terminal[..tr.layout.targets]
                    .iter()
                    .zip(&tr.terminal_scale)
                    .map(|(g, c)| (g * c).abs())
                    .fold(0.0, f64::max),
            )
        }
        Err(_) => (f64::NAN, f64::NAN),
    };
    let (path_multipliers, path_violation) = path_results(&tr, &y, &multipliers);
    let (defect_multipliers, control_bound_multipliers) =
        unscale_multipliers(&tr, &multipliers, &bounds);
    let ts = tr.scaling.time_scale;
    let terminal_multipliers = multipliers
        .get(tr.layout.defects()..tr.layout.defects() + tr.layout.targets)
        .unwrap_or(&[])
        .iter()
        .zip(&tr.terminal_scale)
        // The Lagrangian's multipliers are −μ of the transversality condition λ(T) = Σ μ ∇g.
        .map(|(m, c)| -m * ts / c)
        .collect();
    let last = mesh_statistics.last().cloned().unwrap_or_default();
    DirectSolution {
        status,
        trajectory,
        intervals: tr.mesh.intervals(),
        defect_multipliers,
        control_bound_multipliers,
        terminal_multipliers,
        max_defect,
        terminal_violation,
        path_multipliers,
        path_violation,
        kkt_residual: kkt,
        second_order,
        control_variation_weight: tr.variation_weight,
        variation_penalty: tr.scaling.time_scale * tr.variation_penalty(&y),
        scp_iterations: mesh_statistics.iter().map(|m| m.scp_iterations).sum(),
        final_mesh_iterations: last.scp_iterations,
        newton_iterations: mesh_statistics
            .iter()
            .map(|m| m.newton_iterations + m.crossover_steps)
            .sum(),
        conic_iterations: mesh_statistics.iter().map(|m| m.conic_iterations).sum(),
        meshes: levels,
        mesh_statistics,
        unit_scaled: tr.scaling.unit_fallbacks(problem),
        wall_time,
        perturbed_start: None,
        start_perturbation: None,
        restoration: None,
        time_rescales: Vec::new(),
        constraint_diagnosis: None,
    }
}

/// The path constraints' multiplier densities `μ_c(t_k) = ν̂_{k,c} T_ref / (c_c ω_k T)` (the
/// scaled row `g/c_c + ŝ`, the objective `T̂ = T / T_ref`) and the largest `g_c(X_k)` (0 when
/// none is positive).
fn path_results(tr: &Transcription, y: &[f64], multipliers: &[f64]) -> (Vec<Vec<f64>>, f64) {
    let l = tr.layout;
    if l.path == 0 {
        return (Vec::new(), 0.0);
    }
    let t = tr.final_time(y);
    // A row whose slack is fixed is a constant (its states fixed too): its multiplier
    // enters no stationarity condition and means nothing.
    let density = |k: usize, c: usize| match multipliers.get(l.path_row(k, c)) {
        Some(nu) if tr.fixed[l.slack(k, c)].is_none() => {
            nu * tr.scaling.time_scale / (tr.path_scale[c] * tr.mesh.weight(k) * t)
        }
        _ => 0.0,
    };
    let multipliers = (0..l.nodes)
        .map(|k| (0..l.path).map(|c| density(k, c)).collect())
        .collect();
    let mut violation = 0.0f64;
    for k in 0..l.nodes {
        let x: Vec<f64> = (0..l.states).map(|i| tr.state_value(y, k, i)).collect();
        let (g, _) = tr.model.path.evaluate(&x);
        violation = g.iter().fold(violation, |m, &v| m.max(v));
    }
    (multipliers, violation)
}
