//! The checks of a shard file's records against the grid its header describes: a header's
//! spec must be a sweep the tool could have run, and every point and change must be one the
//! sweep of that spec, in that shard, could have written.

use super::error::RecordProblem;
use super::shard_chunks;
use crate::sweep::{Axis, Chunk, Grid, PointRecord, StructureChange, SweepKey, SweepSpec};
use crate::sweep::{Verdict, MAX_POINTS};

/// The grid of a header's spec, its chunks, and which of them the shard solves.
pub(super) struct Layout {
    /// The spec.
    pub spec: SweepSpec,
    /// The grid.
    pub grid: Grid,
    /// The chunks of the grid.
    pub chunks: Vec<Chunk>,
    /// The chunk of every point.
    pub chunk_of: Vec<usize>,
    /// Whether each chunk is this shard's.
    pub mine: Vec<bool>,
}

/// The spec as a grid: keys that parse, as many axes as keys, every axis non-empty with
/// finite distinct values, at most [`MAX_POINTS`] points, a chunk of at least one point.
fn grid_of(spec: &SweepSpec) -> Result<Grid, RecordProblem> {
    if spec.keys.is_empty() || spec.keys.len() != spec.axes.len() {
        return Err(RecordProblem::Spec(format!(
            "{} keys and {} axes (need as many, at least one)",
            spec.keys.len(),
            spec.axes.len()
        )));
    }
    let mut points = 1usize;
    let mut axes = Vec::new();
    for (k, (key, values)) in spec.keys.iter().zip(&spec.axes).enumerate() {
        let key =
            SweepKey::parse(key).map_err(|e| RecordProblem::Spec(format!("`keys[{k}]`: {e}")))?;
        if axes.iter().any(|a: &Axis| a.key == key) {
            return Err(RecordProblem::Spec(format!(
                "`keys[{k}]`: {key} is varied twice"
            )));
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(RecordProblem::Spec(format!(
                "`axes[{k}]`: the value {v} is not finite"
            )));
        }
        let mut sorted = values.clone();
        sorted.sort_by(f64::total_cmp);
        if sorted.windows(2).any(|w| w[0] == w[1]) {
            return Err(RecordProblem::Spec(format!(
                "`axes[{k}]`: a value is listed twice"
            )));
        }
        points = points
            .checked_mul(values.len())
            .filter(|&n| n <= MAX_POINTS && n > 0)
            .ok_or_else(|| {
                RecordProblem::Spec(format!(
                    "the grid is empty or has more than {MAX_POINTS} points"
                ))
            })?;
        axes.push(Axis {
            key,
            values: values.clone(),
        });
    }
    if spec.chunk == 0 {
        return Err(RecordProblem::Spec("`chunk` is 0".into()));
    }
    if spec.intervals < 2 {
        return Err(RecordProblem::Spec(format!(
            "`intervals` is {}",
            spec.intervals
        )));
    }
    if !(spec.bisection_tolerance.is_finite() && spec.bisection_tolerance > 0.0) {
        return Err(RecordProblem::Spec(
            "`bisection_tolerance` is not finite and positive".into(),
        ));
    }
    Ok(Grid { axes })
}

/// How a structure of a record names its controls wrongly.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
enum Naming {
    /// A name that is not a control of the sweep.
    #[error("names `{0}`, not a control of the sweep")]
    NotAControl(String),
    /// A control named twice.
    #[error("names `{0}` twice")]
    Twice(String),
}

impl Layout {
    /// The layout of shard `shard` of `shards` of `spec`, checked: `chunks` must be the
    /// shard's chunks, and there may be no more shards than chunks.
    pub fn new(
        spec: SweepSpec,
        (shard, shards): (usize, usize),
        chunks: &[usize],
    ) -> Result<Layout, RecordProblem> {
        let grid = grid_of(&spec)?;
        let all = grid.chunks(spec.chunk);
        let number = |reason: String| RecordProblem::ShardNumber {
            shard,
            shards,
            reason,
        };
        if shard == 0 || shard > shards {
            return Err(number("need 1 ≤ I ≤ N".into()));
        }
        if shards > all.len() {
            return Err(number(format!(
                "more shards than the grid's {} chunks",
                all.len()
            )));
        }
        if chunks != shard_chunks(all.len(), (shard, shards)) {
            return Err(RecordProblem::Chunks { shard, shards });
        }
        let mut chunk_of = vec![0; grid.len()];
        for (c, chunk) in all.iter().enumerate() {
            chunk.points.iter().for_each(|&i| chunk_of[i] = c);
        }
        let mut mine = vec![false; all.len()];
        chunks.iter().for_each(|&c| mine[c] = true);
        Ok(Layout {
            spec,
            grid,
            chunks: all,
            chunk_of,
            mine,
        })
    }

    /// The chunk of point `index` when it is a point of this shard.
    fn own_chunk(&self, index: usize) -> Result<usize, RecordProblem> {
        let points = self.grid.len();
        let chunk = *self
            .chunk_of
            .get(index)
            .ok_or(RecordProblem::IndexOutside { index, points })?;
        if !self.mine[chunk] {
            return Err(RecordProblem::NotThisShard { index, chunk });
        }
        Ok(chunk)
    }

    /// Checks a point record; its chunk.
    pub fn point(&self, p: &PointRecord) -> Result<usize, RecordProblem> {
        let chunk = self.own_chunk(p.index)?;
        let bad = |field: &'static str, reason: String| RecordProblem::Point {
            index: p.index,
            field,
            reason,
        };
        let expected = self.grid.values(p.index);
        if p.values != expected {
            return Err(bad(
                "values",
                format!(
                    "{:?} are not the grid's values {expected:?} there",
                    p.values
                ),
            ));
        }
        if p.checks.0 > p.checks.1 {
            return Err(bad(
                "checks",
                format!("{} of {}: more passed than run", p.checks.0, p.checks.1),
            ));
        }
        if !(p.wall_time.is_nan() || p.wall_time >= 0.0) {
            return Err(bad("wall_time", format!("{} is negative", p.wall_time)));
        }
        let names = |s: &[super::super::ControlArcs]| self.controls_named(s);
        names(&p.structure).map_err(|r| bad("structure", r.to_string()))?;
        if p.verdict == Verdict::Certified {
            match p.final_time {
                Some(t) if t.is_finite() && t > 0.0 => {}
                t => {
                    let t = t.map_or("null".to_string(), |t| t.to_string());
                    return Err(bad(
                        "final_time",
                        format!("is {t}: a certified point has a finite positive T"),
                    ));
                }
            }
            if p.checks.1 == 0 || p.checks.0 != p.checks.1 {
                return Err(bad(
                    "checks",
                    format!(
                        "{} of {}: a certified point passed every check of its certificate",
                        p.checks.0, p.checks.1
                    ),
                ));
            }
        }
        Ok(chunk)
    }

    /// Every control of a structure is one of the sweep's, once.
    fn controls_named(&self, structure: &[super::super::ControlArcs]) -> Result<(), Naming> {
        for (k, c) in structure.iter().enumerate() {
            if !self.spec.controls.contains(&c.control) {
                return Err(Naming::NotAControl(c.control.clone()));
            }
            if structure[..k].iter().any(|d| d.control == c.control) {
                return Err(Naming::Twice(c.control.clone()));
            }
        }
        Ok(())
    }

    /// Checks a change record; the chunk of its lower neighbour (which locates it).
    pub fn change(&self, c: &StructureChange) -> Result<usize, RecordProblem> {
        let (a, b) = c.between;
        let bad = |field: &'static str, reason: String| RecordProblem::Change {
            below: a,
            above: b,
            field,
            reason,
        };
        let chunk = self.own_chunk(a)?;
        let line = self.grid.axes.last().map_or(1, |axis| axis.values.len());
        if !(a < b && b < self.grid.len() && a / line == b / line) {
            return Err(bad(
                "between",
                "are not two points of one line of the grid, lower first".into(),
            ));
        }
        let last = self.spec.keys.len() - 1;
        if c.key != self.spec.keys[last] {
            return Err(bad(
                "key",
                format!("`{}` is not the last key {}", c.key, self.spec.keys[last]),
            ));
        }
        let va = self.grid.values(a);
        if c.line_values != va[..last] {
            return Err(bad(
                "line_values",
                format!("{:?} are not the line's {:?}", c.line_values, &va[..last]),
            ));
        }
        let vb = self.grid.values(b)[last];
        let (lo, hi) = (va[last].min(vb), va[last].max(vb));
        bracket_within(c, (lo, hi), &bad)?;
        if c.overlap_time_difference
            .is_some_and(|d| d < 0.0 || d.is_nan())
        {
            return Err(bad("overlap_time_difference", "is negative".into()));
        }
        if c.resolved == c.note.is_some() {
            return Err(bad(
                "resolved",
                "contradicts `note` (a change is resolved when nothing stopped it)".into(),
            ));
        }
        self.controls_named(&c.below)
            .map_err(|r| bad("below", r.to_string()))?;
        self.controls_named(&c.above)
            .map_err(|r| bad("above", r.to_string()))?;
        if let Some(arc) = c
            .arcs
            .iter()
            .find(|arc| !self.spec.controls.contains(&arc.control))
        {
            return Err(bad(
                "arcs",
                format!("names `{}`, not a control of the sweep", arc.control),
            ));
        }
        Ok(chunk)
    }
}

/// The bracket `[l, u]` of a change, its located point and its overlap all inside `[lo, hi]`
/// (the two grid values it lies between), in order.
fn bracket_within(
    c: &StructureChange,
    (lo, hi): (f64, f64),
    bad: &dyn Fn(&'static str, String) -> RecordProblem,
) -> Result<(), RecordProblem> {
    let inside = |x: f64| lo <= x && x <= hi;
    let (l, u) = c.bracket;
    if !(inside(l) && inside(u) && l <= u) {
        return Err(bad(
            "bracket",
            format!("[{l}, {u}] is not inside [{lo}, {hi}]"),
        ));
    }
    if !(l <= c.located && c.located <= u) {
        return Err(bad(
            "located",
            format!("{} is not inside the bracket [{l}, {u}]", c.located),
        ));
    }
    if let Some((p, q)) = c
        .overlap
        .filter(|&(p, q)| !(inside(p) && inside(q) && p <= q))
    {
        return Err(bad(
            "overlap",
            format!("[{p}, {q}] is not inside [{lo}, {hi}]"),
        ));
    }
    Ok(())
}
