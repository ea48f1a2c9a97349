//! The direct solve over a mesh sequence. On each mesh after the first, the interior-point
//! Newton method starts from the solution and multipliers interpolated from the previous mesh;
//! when that fails (and always on the first mesh, from the straight line or the given guess),
//! SCP runs until the
//! iterate is nearly feasible and the interior-point method takes over from its point, with
//! up to two more rounds of SCP at 10× tighter hand-over tolerances. On a coarse mesh a point that
//! did not converge is still passed on as the next mesh's start; only the last mesh decides.

pub(in crate::direct) mod carry;
pub(in crate::direct) mod degenerate;
pub mod diagnosis;
mod finish;
pub(in crate::direct) mod level;
pub(in crate::direct) mod rescale;
pub(in crate::direct) mod saddle;

use crate::direct::guessed_final_time;
use crate::direct::interior::{self, InteriorOutcome, InteriorStart, InteriorStop};
use crate::direct::mesh::carry::{carry, Carried};
use crate::direct::mesh::level::solve_level;
use crate::direct::program::Nlp;
use crate::direct::scp::{solve_on_mesh, MeshOutcome, MeshStop};
use crate::direct::{
    straight_line, DirectOptions, DirectSolution, DirectStatus, Interruption, MeshStatistics,
    Phase, ScpObserver, ScpSettings, SecondOrder, Trajectory,
};
use crate::model::Model;
use crate::problem::Problem;
use crate::transcription::{Mesh, NonFiniteDynamics, Scaling, Transcription};
use degenerate::StartPerturbation;
use finish::finish;
use std::time::Instant;

/// Rounds of SCP followed by the interior-point method on one mesh.
const HANDOVER_ROUNDS: usize = 3;

/// The mesh sequence, coarse first: `coarsest`, then N halved (rounding up) down to no fewer
/// than `coarsest` intervals, then N. Every sequence starts on the same coarse mesh, so the
/// hardest part of the solve (from the straight line) does not depend on N; for a mesh
/// coarser than that the sequence is `coarsest`, N (tried when the straight line on N itself
/// fails: a very coarse mesh is where the straight-line guess is worst).
fn mesh_sequence(intervals: usize, coarsest: usize, growth: usize) -> Vec<usize> {
    if coarsest > 0 && intervals < coarsest {
        return vec![coarsest, intervals];
    }
    let mut levels = vec![intervals];
    if coarsest > 0 && intervals > coarsest {
        let mut n = intervals;
        while n.div_ceil(growth) >= coarsest && n > 1 {
            n = n.div_ceil(growth);
            levels.push(n);
        }
        if levels.last() != Some(&coarsest) {
            levels.push(coarsest);
        }
    }
    levels.reverse();
    levels
}

/// The point reached on one mesh.
pub(in crate::direct) struct Settled {
    pub(in crate::direct) status: DirectStatus,
    pub(in crate::direct) y: Vec<f64>,
    pub(in crate::direct) multipliers: Vec<f64>,
    pub(in crate::direct) bounds: Vec<f64>,
    pub(in crate::direct) second_order: Option<SecondOrder>,
}

fn status_of_scp(stop: &MeshStop, (intervals, limit): (usize, f64)) -> Option<DirectStatus> {
    match stop {
        MeshStop::Converged | MeshStop::ReadyForNewton => None,
        MeshStop::IterationLimit => Some(DirectStatus::IterationLimit {
            phase: Phase::Scp,
            intervals,
        }),
        MeshStop::SubproblemFailed(s) if s.is_infeasible() => Some(DirectStatus::Unreachable {
            virtual_control: None,
            intervals,
        }),
        MeshStop::SubproblemFailed(s) => Some(DirectStatus::SubproblemFailed { status: *s }),
        MeshStop::SolverError(e) => Some(DirectStatus::SolverError { message: e.clone() }),
        MeshStop::NonFinite(e) => Some(DirectStatus::NonFiniteDynamics {
            node: e.node,
            time: e.time,
        }),
        MeshStop::Infeasible(v) => Some(DirectStatus::Unreachable {
            virtual_control: Some(*v),
            intervals,
        }),
        MeshStop::TimeCollapsed => Some(DirectStatus::TimeCollapsed),
        MeshStop::TimeLimit => Some(DirectStatus::TimeLimit { limit, intervals }),
    }
}

fn status_of_interior(
    stop: &InteriorStop<NonFiniteDynamics>,
    (intervals, limit): (usize, f64),
) -> DirectStatus {
    match stop {
        InteriorStop::Converged => DirectStatus::Converged,
        InteriorStop::IterationLimit => DirectStatus::IterationLimit {
            phase: Phase::Interior,
            intervals,
        },
        InteriorStop::LineSearchFailed => DirectStatus::LineSearchFailed { intervals },
        InteriorStop::NonFinite(e) => DirectStatus::NonFiniteDynamics {
            node: e.node,
            time: e.time,
        },
        InteriorStop::Factorisation(_) => DirectStatus::NewtonSystemFailed { intervals },
        InteriorStop::TimeLimit => DirectStatus::TimeLimit { limit, intervals },
    }
}

/// Runs the interior-point method and books its work.
fn run_interior(
    nlp: &mut Nlp,
    settings: &ScpSettings,
    start: InteriorStart,
    stats: &mut MeshStatistics,
    observer: &mut dyn ScpObserver,
) -> InteriorOutcome<NonFiniteDynamics> {
    let out = interior::solve(
        nlp,
        &settings.interior,
        settings.kkt_tolerance,
        start,
        observer,
    );
    stats.newton_iterations += out.iterations;
    stats.last_regularisation = out.regularisation;
    stats.crossover_steps += out.crossover_steps;
    stats.factorisations = out.factorisations;
    stats.solves = nlp.kkt.solves;
    stats.refinement_steps = nlp.kkt.refinements;
    out
}

fn settled_from(out: InteriorOutcome<NonFiniteDynamics>, at: (usize, f64)) -> Settled {
    Settled {
        status: status_of_interior(&out.stop, at),
        y: out.y,
        multipliers: out.lambda,
        bounds: out.bounds,
        second_order: out.second_order,
    }
}

/// SCP to the hand-over tolerances, then the interior-point method; when that fails, SCP
/// again with 10× tighter hand-over tolerances (`HANDOVER_ROUNDS` rounds in all).
fn settle(
    nlp: &mut Nlp,
    settings: &ScpSettings,
    y0: Vec<f64>,
    multipliers0: Vec<f64>,
    stats: &mut MeshStatistics,
    observer: &mut dyn ScpObserver,
) -> Settled {
    let tr = nlp.tr;
    let intervals = tr.mesh.intervals();
    if !tr.norm_groups.is_empty() {
        let start = (y0, multipliers0);
        return settle_by_scp(tr, settings, start, settings.trust_weight, stats, observer);
    }
    let mut handover = settings.handover_defect;
    let mut trust_weight = settings.trust_weight;
    let (mut y, mut multipliers) = (y0, multipliers0);
    let mut last = None;
    for _ in 0..HANDOVER_ROUNDS {
        let scp = solve_on_mesh(
            tr,
            settings,
            y,
            multipliers,
            trust_weight,
            Some(handover),
            observer,
        );
        stats.scp_iterations += scp.iterations;
        stats.conic_iterations += scp.conic_iterations;
        if let Some(status) = status_of_scp(&scp.stop, (intervals, settings.time_limit)) {
            return settled_by_scp(scp, status);
        }
        let start = InteriorStart {
            y: scp.y.clone(),
            lambda: scp.multipliers.clone(),
            bounds: scp.bound_multipliers.clone(),
            barrier: settings.interior.initial_barrier,
        };
        let out = run_interior(nlp, settings, start, stats, observer);
        if out.stop == InteriorStop::Converged {
            return settled_from(out, (intervals, settings.time_limit));
        }
        last = Some((
            settled_from(out, (intervals, settings.time_limit)),
            scp.y.clone(),
            scp.multipliers.clone(),
        ));
        handover *= 0.1;
        trust_weight = scp.trust_weight;
        y = scp.y;
        multipliers = scp.multipliers;
    }
    let (mut failed, y_scp, multipliers_scp) = last.expect("at least one round");
    // The SCP point is the better start for a next mesh than a failed Newton iterate.
    failed.y = y_scp;
    failed.multipliers = multipliers_scp;
    failed
}

/// SCP to its own convergence (step, defects and virtual controls within the SCP tolerances):
/// the settling of a problem with norm-bounded controls, whose second-order cones the convex
/// subproblem holds natively but the interior-point method and the crossover (box bounds only)
/// do not. No inertia is computed (`second_order` is `None`).
fn settle_by_scp(
    tr: &Transcription,
    settings: &ScpSettings,
    (y0, multipliers0): (Vec<f64>, Vec<f64>),
    trust_weight: f64,
    stats: &mut MeshStatistics,
    observer: &mut dyn ScpObserver,
) -> Settled {
    let intervals = tr.mesh.intervals();
    let scp = solve_on_mesh(tr, settings, y0, multipliers0, trust_weight, None, observer);
    stats.scp_iterations += scp.iterations;
    stats.conic_iterations += scp.conic_iterations;
    let status = status_of_scp(&scp.stop, (intervals, settings.time_limit))
        .unwrap_or(DirectStatus::Converged);
    settled_by_scp(scp, status)
}

/// The point where SCP stopped, with `status` (no inertia: the interior point did not run).
fn settled_by_scp(scp: MeshOutcome, status: DirectStatus) -> Settled {
    Settled {
        status,
        y: scp.y,
        multipliers: scp.multipliers,
        bounds: scp.bound_multipliers,
        second_order: None,
    }
}

/// [`solve_direct`](crate::direct::solve_direct) from the start of `options` as it stands.
pub(in crate::direct) fn solve_from_start(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    observer: &mut dyn ScpObserver,
) -> DirectSolution {
    let epsilon = options.settings.degenerate_perturbation;
    let start = first_trajectory(problem, model, options);
    let blind = degenerate::blind_states(problem, model, &start);
    let (mut out, perturbed) = if !blind.is_empty() && epsilon > 0.0 {
        let mut out = saddle::escape(
            problem,
            model,
            &perturbed_options(problem, options, &start, epsilon),
            observer,
        );
        out.start_perturbation = Some(StartPerturbation::Degenerate {
            blind_states: blind,
            amplitude: epsilon,
        });
        (out, true)
    } else {
        (saddle::escape(problem, model, options, observer), false)
    };
    if !perturbed && epsilon > 0.0 && degenerate::ended_unreachable(&out) {
        let retry = perturbed_options(problem, options, &start, epsilon);
        let mut second = saddle::escape(problem, model, &retry, observer);
        second.start_perturbation =
            Some(StartPerturbation::AfterUnreachable { amplitude: epsilon });
        saddle::absorb(&mut second, out);
        out = second;
    }
    out
}

/// `options` starting from `start` with its controls perturbed by `epsilon` (§2c, §2d).
pub(in crate::direct) fn perturbed_options(
    problem: &Problem,
    options: &DirectOptions,
    start: &Trajectory,
    epsilon: f64,
) -> DirectOptions {
    DirectOptions {
        guess: Some(saddle::perturbed_start(problem, start, epsilon)),
        ..options.clone()
    }
}

/// [`solve_direct`](crate::direct::solve_direct) without the escape from a saddle.
pub(in crate::direct) fn solve_sequence(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    observer: &mut dyn ScpObserver,
) -> DirectSolution {
    let intervals = options.intervals.max(1);
    let coarsest = options.settings.coarsest_intervals;
    let levels = mesh_sequence(intervals, coarsest, options.settings.mesh_growth);
    if levels.len() == 2 && levels[1] < levels[0] {
        // A mesh coarser than the usual start: from the straight line on it first, and only
        // when that fails from the solution on the usual coarsest mesh.
        let direct = solve_over(
            problem,
            model,
            options,
            vec![Mesh::uniform(intervals)],
            false,
            observer,
        );
        if direct.status == DirectStatus::Converged {
            return direct;
        }
        let mut via = solve_over(
            problem,
            model,
            options,
            levels.into_iter().map(Mesh::uniform).collect(),
            false,
            observer,
        );
        saddle::absorb(&mut via, direct);
        return via;
    }
    let meshes = levels.into_iter().map(Mesh::uniform).collect();
    solve_over(problem, model, options, meshes, false, observer)
}

/// Solves the discrete problem on one given (possibly non-uniform) mesh, from
/// `options.guess` (the straight line without one); `options.intervals` is ignored. The
/// interior-point method is tried first when there is a guess. The options are checked
/// first ([`DirectOptions::validate`]).
pub fn solve_direct_on_mesh(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    mesh: Mesh,
    observer: &mut dyn ScpObserver,
) -> Result<DirectSolution, crate::direct::InvalidSetting> {
    options.validate()?;
    Ok(solve_validated_on_mesh(
        problem, model, options, mesh, observer,
    ))
}

/// [`solve_direct_on_mesh`] with options already validated.
pub(crate) fn solve_validated_on_mesh(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    mesh: Mesh,
    observer: &mut dyn ScpObserver,
) -> DirectSolution {
    let warm = options.guess.is_some() && options.settings.newton_on_refined_meshes;
    solve_over(problem, model, options, vec![mesh], warm, observer)
}

/// The first trajectory: the user's guess, or the straight line in the guessed T.
pub(in crate::direct) fn first_trajectory(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
) -> Trajectory {
    let final_time = guessed_final_time(problem, model, options.final_time);
    match &options.guess {
        Some(g) => g.clone(),
        None => straight_line(
            problem,
            model,
            &Mesh::uniform(1).nodes,
            final_time,
            options.controls,
        ),
    }
}

/// One mesh from the carried start: when `warm`, the interior-point method (SCP from the
/// small `cone_warm_trust_weight` with norm groups), and the cold `settle` when that is not
/// asked for or does not converge.
pub(in crate::direct) fn settle_mesh(
    nlp: &mut Nlp,
    start: (Vec<f64>, Vec<f64>, Vec<f64>),
    warm: bool,
    settings: &ScpSettings,
    stats: &mut MeshStatistics,
    observer: &mut dyn ScpObserver,
) -> Settled {
    let (y0, lambda0, bounds0) = start;
    if warm && !nlp.tr.norm_groups.is_empty() {
        let start = (y0.clone(), lambda0.clone());
        let weight = settings.cone_warm_trust_weight;
        let settled = settle_by_scp(nlp.tr, settings, start, weight, stats, observer);
        if settled.status == DirectStatus::Converged {
            return settled;
        }
    }
    if warm && nlp.tr.norm_groups.is_empty() {
        let start = InteriorStart {
            y: y0.clone(),
            lambda: lambda0.clone(),
            bounds: bounds0,
            barrier: settings.interior.warm_barrier,
        };
        let out = run_interior(nlp, settings, start, stats, observer);
        if out.stop == InteriorStop::Converged {
            return settled_from(out, (nlp.tr.mesh.intervals(), settings.time_limit));
        }
    }
    settle(nlp, settings, y0, lambda0, stats, observer)
}

/// The observer of one direct solve with its time limit: interrupted once the limit is spent
/// (or when the observer around it says so).
struct Deadline<'a> {
    inner: &'a mut dyn ScpObserver,
    at: Instant,
}

impl ScpObserver for Deadline<'_> {
    fn iteration(&mut self, record: &crate::direct::IterationRecord) {
        self.inner.iteration(record);
    }
    fn interruption(&self) -> Option<Interruption> {
        // A stop asked for outranks the clock: it is what the caller will want to read.
        let spent = Instant::now() >= self.at;
        self.inner
            .interruption()
            .or(spent.then_some(Interruption::TimeLimit))
    }
}

fn solve_over(
    problem: &Problem,
    model: &Model,
    options: &DirectOptions,
    meshes: Vec<Mesh>,
    warm_first: bool,
    observer: &mut dyn ScpObserver,
) -> DirectSolution {
    let started = Instant::now();
    let settings = &options.settings;
    let limit = std::time::Duration::from_secs_f64(settings.time_limit);
    let observer = &mut Deadline {
        inner: observer,
        at: started
            .checked_add(limit)
            .unwrap_or(started + std::time::Duration::from_secs(1 << 32)),
    };
    let first = first_trajectory(problem, model, options);
    let scaling = Scaling::from_problem(problem, model, first.final_time);
    let minimum_time = settings.minimum_time_fraction * scaling.time_scale;
    let mut levels: Vec<usize> = meshes.iter().map(Mesh::intervals).collect();
    let mut carried = Carried {
        trajectory: first,
        ..Carried::empty()
    };
    let mut mesh_statistics = Vec::new();
    let mut result = None;
    let mut restoration = None;
    let mut perturbed = None;
    let mut cut_short = false;
    for (level, mesh) in meshes.into_iter().enumerate() {
        let mesh_started = Instant::now();
        let mut tr = Transcription::new(problem, model, mesh, scaling.clone(), minimum_time);
        tr.variation_weight = settings.control_variation_weight;
        let warm = (level > 0 && settings.newton_on_refined_meshes) || (level == 0 && warm_first);
        let out = solve_level(
            problem,
            &tr,
            &carried,
            (warm, level == 0),
            settings,
            observer,
        );
        let mut stats = out.stats;
        stats.wall_time = mesh_started.elapsed().as_secs_f64();
        mesh_statistics.push(stats);
        restoration = restoration.or(out.restoration);
        perturbed = perturbed.or(out.perturbed);
        carried = carry(&tr, &out.settled);
        result = Some((tr, out.settled));
        cut_short = observer.interruption().is_some() && level + 1 < levels.len();
        if out.unreachable || cut_short {
            // No T tried closed the defects on this mesh: finer meshes cannot change that.
            // Or the time is spent before the last mesh.
            levels.truncate(level + 1);
            break;
        }
    }
    let (tr, mut settled) = result.expect("mesh_sequence yields at least one mesh");
    let interruption = observer.interruption();
    if cut_short || (interruption.is_some() && settled.status != DirectStatus::Converged) {
        // Whatever the last stage said of its cut-short run, the interruption stopped it.
        let intervals = tr.mesh.intervals();
        settled.status = match interruption {
            Some(Interruption::Stopped) => DirectStatus::Stopped { intervals },
            _ => DirectStatus::TimeLimit {
                limit: settings.time_limit,
                intervals,
            },
        };
    }
    let mut solution = finish(
        problem,
        tr,
        settled,
        levels,
        mesh_statistics,
        started.elapsed().as_secs_f64(),
    );
    solution.restoration = restoration;
    solution.perturbed_start = perturbed;
    solution
}

#[cfg(test)]
mod tests {
    use super::mesh_sequence;

    #[test]
    fn sequences_start_on_the_coarsest_mesh() {
        assert_eq!(mesh_sequence(100, 25, 2), vec![25, 50, 100]);
        assert_eq!(mesh_sequence(37, 25, 2), vec![25, 37]);
        assert_eq!(mesh_sequence(150, 25, 2), vec![25, 38, 75, 150]);
        assert_eq!(mesh_sequence(10, 25, 2), vec![25, 10]);
        assert_eq!(mesh_sequence(25, 25, 2), vec![25]);
        assert_eq!(mesh_sequence(400, 0, 2), vec![400]);
        assert_eq!(mesh_sequence(1600, 25, 4), vec![25, 100, 400, 1600]);
    }
}
