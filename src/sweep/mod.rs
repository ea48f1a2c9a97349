//! Parameter sweeps with continuation and structure tracking.
//!
//! A sweep solves a family of problems that differ in some numbers of one file (a parameter,
//! a boundary value, a control bound: [`SweepKey`]) over a grid of values, and reports how the
//! optimal time and the arc structure change with them.
//!
//! Along every line of the grid (the last key varying) the points are solved in order. The
//! first point of a chunk runs the whole pipeline (direct solve, structure, polish,
//! certificate); each later point starts from its neighbour's polished extremal by indirect
//! continuation ([`crate::shooting::continue_extremal`]): the same phases, the neighbour's
//! shooting unknowns as the Newton start. The continuation is accepted only when its extremal
//! is certified and keeps every phase (no arc collapsed) and the free subsystems stay faster
//! than it; otherwise the structure has changed (a switching function of the wrong sign: an arc
//! is born; a duration gone to zero: an arc dies) and the whole pipeline re-detects it there.
//!
//! Where two neighbours' structures differ, the value of the change is located by bisection
//! on the key: the midpoint is solved by continuation from either side, and the side whose
//! structure holds there moves to it, until the bracket is narrower than
//! [`SweepSettings::bisection_tolerance`]. The arcs born and dying are named by comparing the
//! two structures' arc sequences (a longest common subsequence per control).
//!
//! The chunks depend only on the grid and [`SweepSettings::chunk`], never on the number of
//! threads or shards, so a sharded run computes exactly what an unsharded one does.

mod grid;
mod locate;
mod point;
mod record;
pub mod shard;

pub use crate::pipeline::arcs::indirect_structure;
pub use grid::{Axis, Chunk, Grid, SweepKey, MAX_POINTS};
pub use point::{Branch, Solved};
pub use record::{
    arc_changes, same_arcs, structure_text, ArcChange, ArcEvent, ControlArcs, Location,
    PointRecord, PointStart, Structure, StructureChange, Verdict,
};

use crate::direct::InvalidSetting;
use crate::pipeline::PipelineSettings;
use crate::problem::Problem;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Why a sweep cannot be set up or assembled.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// A key that names no number of the file.
    #[error("{key}: {reason}")]
    Key {
        /// The key as written.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// Values that cannot be used.
    #[error("{key}: {reason}")]
    Values {
        /// The key.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The problem at one point of the grid is invalid (a value outside a bound, a minimum
    /// above a maximum, …).
    #[error("{key}: at {assignment} the problem is invalid: {message}")]
    InvalidPoint {
        /// The first varied key.
        key: String,
        /// Every key's value at the point.
        assignment: String,
        /// The validation message.
        message: String,
    },
    /// More than two keys: the table and the figure of a sweep are a line or a plane.
    #[error("a sweep varies one or two keys (a line or a plane of values), found {0}")]
    TooManyKeys(usize),
    /// No key to vary.
    #[error("a sweep needs a key to vary")]
    NoKeys,
    /// More points than [`MAX_POINTS`].
    #[error("the grid has {0} points, more than the {MAX_POINTS} a sweep may have")]
    TooLarge(usize),
    /// The base file is not a valid problem.
    #[error("{0}")]
    Base(String),
    /// A sweep setting out of range.
    #[error("{0}")]
    Setting(#[from] InvalidSetting),
}

/// The settings of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSettings {
    /// Intervals N of every direct solve.
    pub intervals: usize,
    /// Points per continuation chunk (each chunk starts with a direct solve; chunks run in
    /// parallel).
    pub chunk: usize,
    /// Width of the bracket, in the key's units, to which a structure change is located.
    pub bisection_tolerance: f64,
    /// At most this many bisection steps per change.
    pub bisection_steps: usize,
    /// Levenberg–Marquardt iterations of one continuation at most (a start from a neighbour
    /// converges in a few, or the structure has changed).
    pub continuation_iterations: usize,
    /// A continued phase may not shrink below this fraction of its duration at the
    /// neighbour in one step: a larger drop means the arc died between the two values.
    pub phase_shrink_limit: f64,
    /// The pipeline at every point.
    pub pipeline: PipelineSettings,
    /// A point that neither the pipeline nor continuation from a certified neighbour
    /// certifies is solved from a portfolio of this many starts (1: never).
    pub rescue_starts: usize,
}

impl SweepSettings {
    /// Defaults: the given N, chunks of 8, changes located to 1e-6 in at most 60 steps.
    pub fn new(intervals: usize, pipeline: PipelineSettings) -> SweepSettings {
        SweepSettings {
            intervals,
            chunk: 8,
            bisection_tolerance: 1e-6,
            bisection_steps: 60,
            phase_shrink_limit: 0.1,
            continuation_iterations: 25,
            pipeline,
            rescue_starts: crate::portfolio::PortfolioSettings::default().starts,
        }
    }

    /// Checks every setting.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        let bad = |name: &'static str, value: String, requirement: &'static str| {
            Err(InvalidSetting {
                name: name.into(),
                value,
                requirement: requirement.into(),
            })
        };
        if self.intervals < 2 {
            return bad("intervals", self.intervals.to_string(), "at least 2");
        }
        if self.chunk == 0 {
            return bad("chunk", "0".into(), "at least 1");
        }
        if !(self.bisection_tolerance.is_finite() && self.bisection_tolerance > 0.0) {
            return bad(
                "bisection_tolerance",
                self.bisection_tolerance.to_string(),
                "finite and positive",
            );
        }
        if !(self.phase_shrink_limit > 0.0 && self.phase_shrink_limit < 1.0) {
            return bad(
                "phase_shrink_limit",
                self.phase_shrink_limit.to_string(),
                "between 0 and 1",
            );
        }
        if self.continuation_iterations == 0 {
            return bad("continuation_iterations", "0".into(), "at least 1");
        }
        if self.bisection_steps == 0 {
            return bad("bisection_steps", "0".into(), "at least 1");
        }
        if !(1..=crate::portfolio::MAX_STARTS).contains(&self.rescue_starts) {
            return bad(
                "rescue_starts",
                self.rescue_starts.to_string(),
                "an integer from 1 to 256",
            );
        }
        self.pipeline.validate()
    }
}

/// What identifies a sweep: the same in every shard of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// The problem's name.
    pub problem: String,
    /// The problem file.
    pub file: String,
    /// The varied keys.
    pub keys: Vec<String>,
    /// The values of every key.
    pub axes: Vec<Vec<f64>>,
    /// The controls, in file order.
    pub controls: Vec<String>,
    /// Intervals N of the direct solves.
    pub intervals: usize,
    /// Points per chunk.
    pub chunk: usize,
    /// The bisection tolerance.
    pub bisection_tolerance: f64,
}

/// The points and changes of some chunks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChunkOutcome {
    /// One record per point of the chunk.
    pub points: Vec<PointRecord>,
    /// The structure changes located in the chunk (including the one to the next chunk).
    pub changes: Vec<StructureChange>,
}

/// Counts over the points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    /// Points.
    pub points: usize,
    /// Certified points.
    pub certified: usize,
    /// Points started by continuation, by the direct stage, re-detected.
    pub starts: (usize, usize, usize),
    /// Points solved from a portfolio of starts after everything else failed.
    #[serde(default)]
    pub portfolio: usize,
    /// Structure changes (located or not).
    pub changes: usize,
    /// Wall time of the run in seconds (the sum over shards for a merged run).
    pub wall_time: f64,
}

/// A whole sweep: the spec, every point, every change.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepResult {
    /// What was swept.
    pub spec: SweepSpec,
    /// The counts.
    pub summary: SweepSummary,
    /// The points, in grid order.
    pub points: Vec<PointRecord>,
    /// The changes, in grid order.
    pub changes: Vec<StructureChange>,
}

impl SweepResult {
    /// Assembles chunk outcomes (of all chunks, in any order) into the result.
    pub fn assemble(spec: SweepSpec, outcomes: Vec<ChunkOutcome>, wall_time: f64) -> Self {
        let mut points: Vec<PointRecord> = Vec::new();
        let mut changes: Vec<StructureChange> = Vec::new();
        for o in outcomes {
            points.extend(o.points);
            changes.extend(o.changes);
        }
        points.sort_by_key(|p| p.index);
        changes.sort_by_key(|c| c.between);
        let count = |s: PointStart| points.iter().filter(|p| p.start == s).count();
        let summary = SweepSummary {
            points: points.len(),
            certified: points
                .iter()
                .filter(|p| p.verdict == Verdict::Certified)
                .count(),
            starts: (
                count(PointStart::Continuation),
                count(PointStart::Direct),
                count(PointStart::Redetected),
            ),
            portfolio: count(PointStart::Portfolio),
            changes: changes.len(),
            wall_time,
        };
        SweepResult {
            spec,
            summary,
            points,
            changes,
        }
    }

    /// Whether every point is certified.
    pub fn all_certified(&self) -> bool {
        self.summary.certified == self.summary.points
    }
}

/// A sweep, set up and checked: the base file, the grid, the settings.
pub struct Sweep {
    table: toml::Table,
    /// What is swept.
    pub spec: SweepSpec,
    /// The grid.
    pub grid: Grid,
    /// The settings.
    pub settings: SweepSettings,
}

impl Sweep {
    /// Sets up a sweep of the problem file `text` (read from `path`) over `axes`: every key
    /// must name a number of the file, no key may be varied twice, and the problem must be
    /// valid at every point of the grid.
    pub fn new(
        path: &str,
        text: &str,
        axes: Vec<Axis>,
        mut settings: SweepSettings,
    ) -> Result<Sweep, SweepError> {
        settings.validate()?;
        // The file's `[reference]` belongs to its own values, not to the sweep's.
        settings.pipeline.shooting.check_reference = false;
        let base = Problem::parse(path, text).map_err(|e| SweepError::Base(e.to_string()))?;
        let table: toml::Table =
            toml::from_str(text).map_err(|e| SweepError::Base(format!("{path}: {e}")))?;
        if axes.is_empty() {
            return Err(SweepError::NoKeys);
        }
        if axes.len() > 2 {
            return Err(SweepError::TooManyKeys(axes.len()));
        }
        let states: Vec<&str> = base.states.iter().map(|s| s.name.as_str()).collect();
        for (i, a) in axes.iter().enumerate() {
            a.key.check(&table)?;
            a.key.check_state(&states)?;
            if axes[..i].iter().any(|b| b.key == a.key) {
                return Err(SweepError::Key {
                    key: a.key.to_string(),
                    reason: "the key is varied twice".into(),
                });
            }
        }
        let grid = Grid { axes };
        let points = grid
            .axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .unwrap_or(usize::MAX);
        if points > MAX_POINTS {
            return Err(SweepError::TooLarge(points));
        }
        let spec = SweepSpec {
            problem: base.name.clone(),
            file: path.to_string(),
            keys: grid.axes.iter().map(|a| a.key.to_string()).collect(),
            axes: grid.axes.iter().map(|a| a.values.clone()).collect(),
            controls: base.controls.iter().map(|c| c.name.clone()).collect(),
            intervals: settings.intervals,
            chunk: settings.chunk,
            bisection_tolerance: settings.bisection_tolerance,
        };
        let sweep = Sweep {
            table,
            spec,
            grid,
            settings,
        };
        for i in 0..sweep.grid.len() {
            sweep.problem_at(&sweep.grid.values(i))?;
        }
        Ok(sweep)
    }

    /// `key = value, …` of a point.
    pub fn assignment(&self, values: &[f64]) -> String {
        self.spec
            .keys
            .iter()
            .zip(values)
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The problem at the values `values` of the keys (without the file's `[reference]`).
    pub fn problem_at(&self, values: &[f64]) -> Result<Problem, SweepError> {
        let mut table = self.table.clone();
        for (axis, &v) in self.grid.axes.iter().zip(values) {
            axis.key.set(&mut table, v);
        }
        table.remove("reference");
        let invalid = |message: String| SweepError::InvalidPoint {
            key: self.spec.keys[0].clone(),
            assignment: self.assignment(values),
            message,
        };
        let text = toml::to_string(&table).map_err(|e| invalid(e.to_string()))?;
        Problem::parse(&self.spec.file, &text).map_err(|e| invalid(e.message))
    }

    /// The chunks of the grid.
    pub fn chunks(&self) -> Vec<Chunk> {
        self.grid.chunks(self.settings.chunk)
    }

    /// Solves the chunks `which` (indices into [`Sweep::chunks`]) on `jobs` threads; every
    /// finished point is passed to `progress`.
    pub fn run(
        &self,
        which: &[usize],
        jobs: usize,
        progress: &(dyn Fn(&PointRecord) + Sync),
    ) -> Vec<ChunkOutcome> {
        let chunks = self.chunks();
        let next = AtomicUsize::new(0);
        let results: Mutex<Vec<ChunkOutcome>> = Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for _ in 0..jobs.clamp(1, which.len().max(1)) {
                scope.spawn(|| loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&c) = which.get(k) else { break };
                    let Some(chunk) = chunks.get(c) else { continue };
                    let outcome = self.run_chunk(chunk, progress);
                    if let Ok(mut r) = results.lock() {
                        r.push(outcome);
                    }
                });
            }
        });
        results.into_inner().unwrap_or_default()
    }

    /// Solves the whole grid on `jobs` threads.
    pub fn run_all(&self, jobs: usize, progress: &(dyn Fn(&PointRecord) + Sync)) -> SweepResult {
        let started = Instant::now();
        let all: Vec<usize> = (0..self.chunks().len()).collect();
        let outcomes = self.run(&all, jobs, progress);
        SweepResult::assemble(self.spec.clone(), outcomes, started.elapsed().as_secs_f64())
    }

    /// One chunk: its points by continuation from the first, the failed ones tried again from
    /// a certified neighbour (in this chunk or the chunks on either side), then from a
    /// portfolio of starts; then the changes between neighbours (and to the next chunk's first
    /// point, solved as its own chunk solves it first).
    pub fn run_chunk(
        &self,
        chunk: &Chunk,
        progress: &(dyn Fn(&PointRecord) + Sync),
    ) -> ChunkOutcome {
        let mut solved: Vec<Solved> = Vec::new();
        for &i in &chunk.points {
            let from = solved.last().and_then(|s| s.branch.as_ref());
            solved.push(self.solve_point(i, from));
        }
        let next = chunk.next.map(|i| self.solve_point(i, None));
        self.rescue(chunk, &mut solved, next.as_ref());
        self.rescue_by_portfolio(chunk, &mut solved);
        for s in &solved {
            progress(&s.record);
        }
        // Neighbours in the sense of certified points: a change across a failed point is
        // located between the certified points on either side of it.
        let line: Vec<&Solved> = solved
            .iter()
            .chain(next.iter())
            .filter(|s| s.branch.is_some())
            .collect();
        let changes = line
            .windows(2)
            .filter_map(|w| self.change_between(w[0], w[1]))
            .collect();
        ChunkOutcome {
            points: solved.into_iter().map(|s| s.record).collect(),
            changes,
        }
    }

    /// Failed points of a chunk, solved again by continuation from a certified neighbour:
    /// forward from the previous chunk's last point (solved here by the whole pipeline) for
    /// the failures that begin the chunk, backward from the next chunk's first point (`next`)
    /// for those that end it, and backward from every certified point to the failures before
    /// it. A failed retry keeps the point's first record.
    fn rescue(&self, chunk: &Chunk, solved: &mut [Solved], next: Option<&Solved>) {
        let failed = |s: &Solved| s.branch.is_none();
        if let (Some(b), Some(last)) = (
            next.and_then(|n| n.branch.as_ref()),
            solved.len().checked_sub(1),
        ) {
            let mut from = Some(b.clone());
            for k in (0..=last).rev() {
                let Some(b) = from.as_ref().filter(|_| failed(&solved[k])) else {
                    break;
                };
                let retry = self.continued(chunk.points[k], b);
                from = retry.as_ref().and_then(|r| r.branch.clone());
                if let Some(retry) = retry {
                    solved[k] = retry;
                }
            }
        }
        if let (Some(p), true) = (chunk.previous, solved.first().is_some_and(failed)) {
            let mut from = self.solve_point(p, None).branch;
            for (k, &i) in chunk.points.iter().enumerate() {
                let Some(b) = from.as_ref().filter(|_| failed(&solved[k])) else {
                    break;
                };
                let retry = self.continued(i, b);
                from = retry.as_ref().and_then(|r| r.branch.clone());
                if let Some(retry) = retry {
                    solved[k] = retry;
                }
            }
        }
        for k in (1..solved.len()).rev() {
            if let (Some(b), true) = (solved[k].branch.as_ref(), failed(&solved[k - 1])) {
                if let Some(retry) = self.continued(chunk.points[k - 1], b) {
                    solved[k - 1] = retry;
                }
            }
        }
    }

    /// The points of a chunk still failed after [`Sweep::rescue`], in order: each solved from a
    /// portfolio of `rescue_starts` starts, and a certified one continued to its failed
    /// neighbours on both sides before the next portfolio runs.
    fn rescue_by_portfolio(&self, chunk: &Chunk, solved: &mut [Solved]) {
        if self.settings.rescue_starts < 2 {
            return;
        }
        let portfolio = crate::portfolio::PortfolioSettings {
            starts: self.settings.rescue_starts,
            ..Default::default()
        };
        for k in 0..solved.len() {
            if solved[k].branch.is_some() {
                continue;
            }
            let index = chunk.points[k];
            let values = self.grid.values(index);
            let Ok(problem) = self.problem_at(&values) else {
                continue;
            };
            let (s, n) = (&self.settings.pipeline, self.settings.intervals);
            let retry = point::solve_portfolio_point(&problem, s, &portfolio, n, (index, &values));
            if retry.branch.is_none() {
                continue;
            }
            solved[k] = retry;
            self.spread(chunk, solved, k);
        }
    }

    /// Continues the certified point `k` of the chunk to its failed neighbours, forward and
    /// backward, as far as each continuation is accepted.
    fn spread(&self, chunk: &Chunk, solved: &mut [Solved], k: usize) {
        for step in [1isize, -1] {
            let mut at = k;
            while let Some(next) = at.checked_add_signed(step).filter(|&j| j < solved.len()) {
                let Some(from) = solved[at].branch.clone() else {
                    break;
                };
                if solved[next].branch.is_some() {
                    break;
                }
                match self.continued(chunk.points[next], &from) {
                    Some(retry) => solved[next] = retry,
                    None => break,
                }
                at = next;
            }
        }
    }

    /// Point `index`, by continuation from `from` when given and accepted, else by the whole
    /// pipeline.
    pub fn solve_point(&self, index: usize, from: Option<&Branch>) -> Solved {
        let started = Instant::now();
        let values = self.grid.values(index);
        let problem = match self.problem_at(&values) {
            Ok(p) => p,
            Err(e) => return Solved::invalid(index, &values, e.to_string()),
        };
        let (s, n) = (&self.settings.pipeline, self.settings.intervals);
        let continued = from.and_then(|b| self.continue_to(&problem, (index, &values), b, 2));
        let mut solved = continued.unwrap_or_else(|| {
            let start = if from.is_some() {
                PointStart::Redetected
            } else {
                PointStart::Direct
            };
            point::solve_direct_point(&problem, s, n, (index, &values), start)
        });
        solved.record.wall_time = started.elapsed().as_secs_f64();
        solved
    }

    /// Point `index` by continuation from `from` only: `None` when it is not accepted.
    fn continued(&self, index: usize, from: &Branch) -> Option<Solved> {
        let started = Instant::now();
        let values = self.grid.values(index);
        let problem = self.problem_at(&values).ok()?;
        let mut solved = self.continue_to(&problem, (index, &values), from, 2)?;
        solved.record.wall_time = started.elapsed().as_secs_f64();
        Some(solved)
    }

    /// The continuation from `from` to `values`, in one step or, when that is not accepted,
    /// through the midpoint of the last key (halving up to `depth` times): a step too long
    /// for Newton is not a structure change.
    fn continue_to(
        &self,
        problem: &Problem,
        (index, values): (usize, &[f64]),
        from: &Branch,
        depth: usize,
    ) -> Option<Solved> {
        if let Some(s) = point::solve_continued(problem, &self.settings, (index, values), from) {
            return Some(s);
        }
        let target = *values.last()?;
        if depth == 0 || from.value == target {
            return None;
        }
        let mut middle = values.to_vec();
        *middle.last_mut()? = 0.5 * (from.value + target);
        let halfway = self.problem_at(&middle).ok()?;
        let half = self.continue_to(&halfway, (usize::MAX, &middle), from, depth - 1)?;
        self.continue_to(problem, (index, values), half.branch.as_ref()?, depth - 1)
    }
}
