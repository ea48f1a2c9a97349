//! Why a shard cannot be chosen, read, merged or resumed: typed, in the user's words, with the
//! file and line of the record at fault where there is one.

/// More shards than chunks: some shards would have nothing to solve.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("shard {shard}/{shards}: the sweep has {chunks} chunk(s) of {chunk} point(s), so at most {chunks} shard(s)")]
pub struct ShardCountError {
    /// I.
    pub shard: usize,
    /// N.
    pub shards: usize,
    /// The sweep's chunks.
    pub chunks: usize,
    /// Points per chunk.
    pub chunk: usize,
}

/// What is wrong with one record (line) of a shard file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RecordProblem {
    /// Not a line of JSON.
    #[error("not JSON: {0}")]
    Json(String),
    /// A JSON line that is not an object with a `record` field.
    #[error("not a shard record (no `record` field)")]
    NoRecord,
    /// A `record` that is none of `header`, `point`, `change`, `chunk`, `end`.
    #[error("unknown record {0}")]
    UnknownRecord(String),
    /// A record with a field missing, unknown or of the wrong type.
    #[error("{record} record: {message}")]
    Fields {
        /// The record's tag.
        record: &'static str,
        /// What the reader found wrong.
        message: String,
    },
    /// A header after the first.
    #[error("a second header")]
    SecondHeader,
    /// A record before the header.
    #[error("a record before the header")]
    BeforeHeader,
    /// A record after the end line.
    #[error("a record after the end line")]
    AfterEnd,
    /// A header whose `digest` is not one this tool writes.
    #[error(
        "the header's `digest` {0:?} is not 16 hexadecimal digits (written by another version?)"
    )]
    Digest(String),
    /// A header whose `spec` is not a sweep.
    #[error("the header's `spec`: {0}")]
    Spec(String),
    /// A header whose shard numbers are impossible.
    #[error("the header's shard {shard}/{shards}: {reason}")]
    ShardNumber {
        /// I.
        shard: usize,
        /// N.
        shards: usize,
        /// What is wrong.
        reason: String,
    },
    /// A header whose `chunks` are not those of its shard.
    #[error("the header's `chunks` are not the chunks of shard {shard}/{shards} of this grid")]
    Chunks {
        /// I.
        shard: usize,
        /// N.
        shards: usize,
    },
    /// A point whose index is outside the grid.
    #[error("point index {index} is outside the grid of {points} points")]
    IndexOutside {
        /// The index.
        index: usize,
        /// The grid's points.
        points: usize,
    },
    /// A point of another shard's chunk.
    #[error("point index {index} belongs to chunk {chunk}, which is not one of this shard's")]
    NotThisShard {
        /// The index.
        index: usize,
        /// Its chunk.
        chunk: usize,
    },
    /// A point given twice.
    #[error("point index {index} is given twice (also on line {first})")]
    Duplicate {
        /// The index.
        index: usize,
        /// The line of its first record.
        first: usize,
    },
    /// A point after the line that closed its chunk.
    #[error("point index {index} comes after the line that closes its chunk {chunk}")]
    AfterItsChunk {
        /// The index.
        index: usize,
        /// Its chunk.
        chunk: usize,
    },
    /// A field of a point that contradicts the grid or the verdict.
    #[error("point index {index}: `{field}` {reason}")]
    Point {
        /// The index.
        index: usize,
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A field of a change that contradicts the grid.
    #[error("change between points {below} and {above}: `{field}` {reason}")]
    Change {
        /// The lower neighbour's index.
        below: usize,
        /// The upper neighbour's index.
        above: usize,
        /// The field.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A chunk line that does not close a chunk of this shard with all its records.
    #[error("chunk {chunk}: {reason}")]
    Chunk {
        /// The chunk.
        chunk: usize,
        /// What is wrong.
        reason: String,
    },
    /// An end line with negative or non-finite wall time, or before every chunk is closed.
    #[error("end line: {0}")]
    End(String),
}

/// Why shard files cannot be merged, or a shard file resumed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShardError {
    /// A record at fault.
    #[error("{file}:{line}: {problem}")]
    Record {
        /// The shard file.
        file: String,
        /// The line (1-based).
        line: usize,
        /// What is wrong.
        problem: RecordProblem,
    },
    /// A file without a header line.
    #[error("{file}: not a shard file (no header)")]
    NoHeader {
        /// The file.
        file: String,
    },
    /// A file without its end line.
    #[error(
        "{file}: the shard is unfinished (no end line); run the same shard again to complete it"
    )]
    Unfinished {
        /// The file.
        file: String,
    },
    /// A shard of a different sweep (problem, settings or grid) than the first file's.
    #[error("{file}: a shard of a different sweep than {first} (digest {digest}, not {expected}): the problem, the settings or the grid differ")]
    DifferentSweep {
        /// The file.
        file: String,
        /// The file it was compared with.
        first: String,
        /// Its digest.
        digest: String,
        /// The first file's digest.
        expected: String,
    },
    /// A shard of a different number of shards than the others.
    #[error("{file}: shard {shard}/{shards}, but other files are of {expected} shards")]
    ShardCount {
        /// The file.
        file: String,
        /// I.
        shard: usize,
        /// N.
        shards: usize,
        /// The others' N.
        expected: usize,
    },
    /// The same shard in two files.
    #[error("{file}: shard {shard}/{shards} is given twice (also in {first})")]
    GivenTwice {
        /// The file.
        file: String,
        /// The first file with it.
        first: String,
        /// I.
        shard: usize,
        /// N.
        shards: usize,
    },
    /// No shard files at all.
    #[error("no shard files")]
    NoFiles,
    /// A shard without a file.
    #[error("shard {shard}/{shards} is missing")]
    Missing {
        /// I.
        shard: usize,
        /// N.
        shards: usize,
    },
    /// A shard file to resume that belongs to another sweep: it is not overwritten.
    #[error("{file} holds a shard of a different sweep (digest {found}, this sweep's {expected}): the problem, the settings or the grid changed since it was written; it is left as it is: remove it or write to another directory")]
    NotThisSweep {
        /// The file.
        file: String,
        /// Its digest.
        found: String,
        /// This sweep's.
        expected: String,
    },
    /// A shard file to resume that is of another shard than its name says.
    #[error("{file} holds shard {found}, not {expected}: it is left as it is: remove it or write to another directory")]
    OtherShard {
        /// The file.
        file: String,
        /// Its shard `I/N`.
        found: String,
        /// The shard being run.
        expected: String,
    },
    /// The shard file could not be read or written (exit 1: not the user's input).
    #[error("{file}: {message}")]
    Io {
        /// The file.
        file: String,
        /// The system's reason.
        message: String,
    },
}

impl ShardError {
    /// Whether this is the system's failure rather than invalid input.
    pub fn is_io(&self) -> bool {
        matches!(self, ShardError::Io { .. })
    }
}
