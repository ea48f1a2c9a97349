//! Shards: a deterministic slice of a sweep's chunks, its results as JSON lines, and the merge
//! of all shards into the result an unsharded run gives.
//!
//! Shard `i` of `n` (1-based) takes the chunks `c` with `c mod n = i - 1`; the chunks do not
//! depend on `n`, so the union of the shards is the unsharded sweep. A shard file holds a
//! header line (the sweep's [digest](digest::digest) and spec, and the shard), then, as each
//! chunk finishes, its points, its changes and a line that closes it, and an end line; a file
//! without its end line is an unfinished shard, which running the same shard again completes
//! from its closed chunks ([`run`]).
//!
//! Shard files are input: the merge ([`merge()`]) and the resume check every record against
//! the grid of the header (index in range and in the shard, values on the grid, a certified
//! point with a finite positive T and every check passed, changes between points of one line
//! inside their values) and refuse a file naming its line and field.

mod check;
pub mod digest;
mod error;
mod merge;
mod reader;
pub mod run;

pub use error::{RecordProblem, ShardCountError, ShardError};
pub use merge::merge;

use super::{ChunkOutcome, PointRecord, StructureChange, SweepSpec};
use serde::{Deserialize, Serialize};

/// One line of a shard file, tagged by its `record` field. Read by [`ShardLine::read`]: the
/// tool's own JSON reader (`null` as NaN) does not pass through serde's tagged enums.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum ShardLine {
    /// The first line.
    Header {
        /// The sweep's digest (problem, settings, grid).
        digest: String,
        /// The sweep.
        spec: SweepSpec,
        /// This shard, 1-based.
        shard: usize,
        /// Number of shards.
        shards: usize,
        /// The chunks it solves.
        chunks: Vec<usize>,
    },
    /// A point.
    Point(PointRecord),
    /// A structure change.
    Change(StructureChange),
    /// A chunk is finished: every point and change of it is on the lines above.
    Chunk {
        /// The chunk.
        chunk: usize,
        /// Its points.
        points: usize,
        /// Its changes.
        changes: usize,
        /// Wall time of the shard, in seconds, when the chunk finished (over every run that
        /// contributed to the file).
        elapsed: f64,
    },
    /// The last line: the shard is complete.
    End {
        /// Wall time of the shard in seconds.
        wall_time: f64,
    },
}

/// The fields of a header line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HeaderFields {
    digest: String,
    spec: SweepSpec,
    shard: usize,
    shards: usize,
    chunks: Vec<usize>,
}

/// The fields of a chunk line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ChunkFields {
    chunk: usize,
    points: usize,
    changes: usize,
    elapsed: f64,
}

/// The fields of an end line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EndFields {
    wall_time: f64,
}

impl ShardLine {
    /// Parses one line: its `record` tag, then the rest as that record with
    /// [`crate::json::from_value`].
    pub fn read(line: &str) -> Result<ShardLine, RecordProblem> {
        use crate::json::from_value;
        let mut value: serde_json::Value =
            serde_json::from_str(line).map_err(|e| RecordProblem::Json(e.to_string()))?;
        let tag = value
            .as_object_mut()
            .and_then(|o| o.remove("record"))
            .ok_or(RecordProblem::NoRecord)?;
        let unknown = || RecordProblem::UnknownRecord(tag.to_string());
        let record = ["header", "point", "change", "chunk", "end"]
            .into_iter()
            .find(|t| tag.as_str() == Some(*t))
            .ok_or_else(unknown)?;
        let error = |e: crate::json::ReadError| RecordProblem::Fields {
            record,
            message: e.to_string(),
        };
        Ok(match record {
            "header" => {
                let h: HeaderFields = from_value(value).map_err(error)?;
                ShardLine::Header {
                    digest: h.digest,
                    spec: h.spec,
                    shard: h.shard,
                    shards: h.shards,
                    chunks: h.chunks,
                }
            }
            "point" => ShardLine::Point(from_value(value).map_err(error)?),
            "change" => ShardLine::Change(from_value(value).map_err(error)?),
            "chunk" => {
                let c: ChunkFields = from_value(value).map_err(error)?;
                ShardLine::Chunk {
                    chunk: c.chunk,
                    points: c.points,
                    changes: c.changes,
                    elapsed: c.elapsed,
                }
            }
            "end" => {
                let e: EndFields = from_value(value).map_err(error)?;
                ShardLine::End {
                    wall_time: e.wall_time,
                }
            }
            _ => return Err(unknown()),
        })
    }

    /// The line's JSON text, with its newline.
    pub fn text(&self) -> String {
        // Serialising these plain records cannot fail; an empty line would fail the merge.
        serde_json::to_string(self).unwrap_or_default() + "\n"
    }
}

/// Reads the shard file `file` (its `text`) and checks every line as the merge does, or with
/// `resuming` as a resumed run does (a torn last line and chunks not closed are dropped, and
/// a file without its end line is accepted); the number of closed chunks. Neither reading
/// indexes by, nor allocates by, a number of the file: every index is checked against the
/// grid of the header, whose size is bounded by [`crate::sweep::MAX_POINTS`]. The fuzz
/// target `shard_file` feeds arbitrary bytes through it.
pub fn check_file(file: &str, text: &str, resuming: bool) -> Result<usize, ShardError> {
    reader::read(file, text, resuming, &|_| Ok(())).map(|c| c.closed.len())
}

/// Checks that shard `i` of `n` has chunks to solve: at most as many shards as chunks.
pub fn check_shard_count(
    (shard, shards): (usize, usize),
    chunks: usize,
    chunk: usize,
) -> Result<(), ShardCountError> {
    if shards > chunks {
        return Err(ShardCountError {
            shard,
            shards,
            chunks,
            chunk,
        });
    }
    Ok(())
}

/// The chunks of shard `i` of `n` among `chunks` chunks.
pub fn shard_chunks(chunks: usize, (i, n): (usize, usize)) -> Vec<usize> {
    (0..chunks).filter(|c| c % n == i - 1).collect()
}

/// The lines of one finished chunk: its points, its changes, the line that closes it.
pub fn chunk_lines(chunk: usize, outcome: &ChunkOutcome, elapsed: f64) -> String {
    let mut text = String::new();
    for p in &outcome.points {
        text.push_str(&ShardLine::Point(p.clone()).text());
    }
    text.push_str(&changes_and_close(chunk, outcome, elapsed));
    text
}

/// The changes of a finished chunk and the line that closes it (its points are written as
/// they finish).
fn changes_and_close(chunk: usize, outcome: &ChunkOutcome, elapsed: f64) -> String {
    let mut text = String::new();
    for c in &outcome.changes {
        text.push_str(&ShardLine::Change(c.clone()).text());
    }
    let close = ShardLine::Chunk {
        chunk,
        points: outcome.points.len(),
        changes: outcome.changes.len(),
        elapsed,
    };
    text + &close.text()
}

/// A whole shard file: the header, every chunk (`(chunk, outcome)`), the end line.
pub fn shard_lines(
    (digest, spec): (&str, &SweepSpec),
    (shard, shards): (usize, usize),
    chunks: &[usize],
    outcomes: &[(usize, ChunkOutcome)],
    wall_time: f64,
) -> String {
    let mut text = ShardLine::Header {
        digest: digest.to_string(),
        spec: spec.clone(),
        shard,
        shards,
        chunks: chunks.to_vec(),
    }
    .text();
    for (c, o) in outcomes {
        text.push_str(&chunk_lines(*c, o, wall_time));
    }
    text + &ShardLine::End { wall_time }.text()
}

#[cfg(test)]
mod tests;
