//! Reading one shard file into its closed chunks, every line checked: a header first, points
//! and changes of the shard's own chunks, each chunk closed by a line after all its records,
//! an end line after every chunk is closed, nothing after it.

use super::check::Layout;
use super::digest::is_digest;
use super::error::{RecordProblem, ShardError};
use super::ShardLine;
use crate::sweep::{ChunkOutcome, PointRecord, StructureChange};
use std::collections::{BTreeMap, HashMap, HashSet};

/// The header of a shard file.
pub(super) struct Header {
    /// The sweep's digest.
    pub digest: String,
    /// `(I, N)`.
    pub shard: (usize, usize),
    /// The grid and the shard's chunks.
    pub layout: Layout,
}

/// What a shard file holds.
pub(super) struct Contents {
    /// Its header.
    pub header: Header,
    /// The closed chunks and their records, by chunk.
    pub closed: BTreeMap<usize, ChunkOutcome>,
    /// The shard's wall time when its last chunk was closed (0 without one).
    pub elapsed: f64,
    /// The end line's wall time, when the file is complete.
    pub end: Option<f64>,
}

/// The reader's state between lines.
struct Reader {
    contents: Option<Contents>,
    /// Records of chunks not closed yet.
    open: BTreeMap<usize, ChunkOutcome>,
    /// The line of every point read.
    points: HashMap<usize, usize>,
    /// Every change read.
    changes: HashSet<(usize, usize)>,
}

/// Reads `text`, the shard file `file`. With `torn_tail` a last line without its newline (a
/// write the interruption cut) is left out, and records of chunks not closed are dropped.
/// `expect` sees the header before any record is read (the resume refuses another sweep's
/// file there, before complaining about its records).
pub(super) fn read(
    file: &str,
    text: &str,
    torn_tail: bool,
    expect: &dyn Fn(&Header) -> Result<(), ShardError>,
) -> Result<Contents, ShardError> {
    let mut reader = Reader {
        contents: None,
        open: BTreeMap::new(),
        points: HashMap::new(),
        changes: HashSet::new(),
    };
    let body = match (torn_tail, text.rfind('\n')) {
        (true, Some(end)) => &text[..=end],
        (true, None) => "",
        (false, _) => text,
    };
    for (k, line) in body.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let at = |problem| ShardError::Record {
            file: file.to_string(),
            line: k + 1,
            problem,
        };
        let parsed = ShardLine::read(line).map_err(at)?;
        let header_before = reader.contents.is_some();
        reader.line(k + 1, parsed).map_err(at)?;
        if let (false, Some(c)) = (header_before, &reader.contents) {
            expect(&c.header)?;
        }
    }
    let Some(contents) = reader.contents else {
        return Err(ShardError::NoHeader {
            file: file.to_string(),
        });
    };
    if contents.end.is_none() && !torn_tail {
        return Err(ShardError::Unfinished {
            file: file.to_string(),
        });
    }
    Ok(contents)
}

impl Reader {
    /// One line (`number`, 1-based).
    fn line(&mut self, number: usize, line: ShardLine) -> Result<(), RecordProblem> {
        let Some(contents) = self.contents.as_mut() else {
            return match line {
                ShardLine::Header {
                    digest,
                    spec,
                    shard,
                    shards,
                    chunks,
                } => {
                    let layout = Layout::new(spec, (shard, shards), &chunks)?;
                    self.header(digest, (shard, shards), layout)
                }
                _ => Err(RecordProblem::BeforeHeader),
            };
        };
        if contents.end.is_some() {
            return Err(RecordProblem::AfterEnd);
        }
        match line {
            ShardLine::Header { .. } => Err(RecordProblem::SecondHeader),
            ShardLine::Point(p) => self.point(number, p),
            ShardLine::Change(c) => self.change(c),
            ShardLine::Chunk {
                chunk,
                points,
                changes,
                elapsed,
            } => self.close(chunk, (points, changes), elapsed),
            ShardLine::End { wall_time } => {
                let mine = contents.header.layout.mine.iter().filter(|m| **m).count();
                if contents.closed.len() != mine {
                    let closed = contents.closed.len();
                    return Err(RecordProblem::End(format!(
                        "{closed} of the shard's {mine} chunks are closed"
                    )));
                }
                if !(wall_time.is_nan() || wall_time >= 0.0) {
                    return Err(RecordProblem::End(format!("`wall_time` {wall_time}")));
                }
                contents.end = Some(wall_time);
                Ok(())
            }
        }
    }

    /// The header, its spec checked as `layout`: a digest of the form this tool writes.
    fn header(
        &mut self,
        digest: String,
        shard: (usize, usize),
        layout: Layout,
    ) -> Result<(), RecordProblem> {
        if !is_digest(&digest) {
            return Err(RecordProblem::Digest(digest));
        }
        self.contents = Some(Contents {
            header: Header {
                digest,
                shard,
                layout,
            },
            closed: BTreeMap::new(),
            elapsed: 0.0,
            end: None,
        });
        Ok(())
    }

    /// A point on line `number`: checked against the grid, of a chunk still open, not given
    /// before.
    fn point(&mut self, number: usize, p: PointRecord) -> Result<(), RecordProblem> {
        let Some(contents) = self.contents.as_ref() else {
            return Err(RecordProblem::BeforeHeader);
        };
        let (chunk, index) = (contents.header.layout.point(&p)?, p.index);
        if contents.closed.contains_key(&chunk) {
            return Err(RecordProblem::AfterItsChunk { index, chunk });
        }
        if let Some(&first) = self.points.get(&index) {
            return Err(RecordProblem::Duplicate { index, first });
        }
        self.points.insert(index, number);
        self.open.entry(chunk).or_default().points.push(p);
        Ok(())
    }

    /// A change: checked against the grid, of a chunk still open, not given before.
    fn change(&mut self, c: StructureChange) -> Result<(), RecordProblem> {
        let Some(contents) = self.contents.as_ref() else {
            return Err(RecordProblem::BeforeHeader);
        };
        let chunk = contents.header.layout.change(&c)?;
        let (below, above) = c.between;
        let bad = |reason: &str| RecordProblem::Change {
            below,
            above,
            field: "between",
            reason: reason.into(),
        };
        if contents.closed.contains_key(&chunk) {
            return Err(bad("comes after the line that closes its chunk"));
        }
        if !self.changes.insert(c.between) {
            return Err(bad("is given twice"));
        }
        self.open.entry(chunk).or_default().changes.push(c);
        Ok(())
    }

    /// The line that closes `chunk`, which says it has `points` points and `changes` changes.
    fn close(
        &mut self,
        chunk: usize,
        (points, changes): (usize, usize),
        elapsed: f64,
    ) -> Result<(), RecordProblem> {
        let bad = |reason: String| Err(RecordProblem::Chunk { chunk, reason });
        let Some(contents) = self.contents.as_mut() else {
            return Err(RecordProblem::BeforeHeader);
        };
        let layout = &contents.header.layout;
        if !layout.mine.get(chunk).copied().unwrap_or(false) {
            return bad("not one of this shard's chunks".into());
        }
        if contents.closed.contains_key(&chunk) {
            return bad("closed twice".into());
        }
        let outcome = self.open.remove(&chunk).unwrap_or_default();
        let expected = layout.chunks[chunk].points.len();
        if points != expected || outcome.points.len() != expected {
            return bad(format!(
                "closed with {} of its {expected} points above (the line says {points})",
                outcome.points.len()
            ));
        }
        if outcome.changes.len() != changes {
            return bad(format!(
                "closed with {} changes above, but the line says {changes}",
                outcome.changes.len()
            ));
        }
        if !(elapsed.is_finite() && elapsed >= 0.0) {
            return bad(format!("`elapsed` {elapsed} is not a wall time"));
        }
        contents.elapsed = contents.elapsed.max(elapsed);
        contents.closed.insert(chunk, outcome);
        Ok(())
    }
}
