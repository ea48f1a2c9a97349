//! One shard run into its file, resumably.
//!
//! The file is written as the shard goes: the header first, then each point's line as soon as
//! its chunk has settled it (after the chunk's retries), and when the chunk's changes are
//! located, their lines and a line that closes the chunk; every line is one write, so an
//! interrupted run leaves at most one torn last line. Chunks are the unit of continuation
//! (their points continue from one another): running the same shard into the same file again
//! keeps every closed chunk whose file has this sweep's digest, re-solves the chunks that were
//! not closed, and ends the file complete. A file of another sweep or shard is refused, never
//! overwritten.

use super::error::ShardError;
use super::merge::same_spec;
use super::reader::{self, Header};
use super::{changes_and_close, chunk_lines, digest::digest, shard_chunks, ShardLine};
use crate::sweep::{ChunkOutcome, PointRecord, Sweep};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// A shard about to run: its chunks, and those kept from an earlier run of it.
pub struct ShardRun<'a> {
    sweep: &'a Sweep,
    shard: (usize, usize),
    digest: String,
    path: PathBuf,
    /// Every chunk of the shard.
    chunks: Vec<usize>,
    /// Closed chunks kept from the file.
    kept: BTreeMap<usize, ChunkOutcome>,
    /// Wall time of the earlier runs.
    before: f64,
    /// Whether the file was complete already.
    complete: bool,
}

/// What a shard run computed.
pub struct ShardOutcome {
    /// Every chunk's outcome, kept or solved.
    pub outcomes: Vec<ChunkOutcome>,
    /// The chunks of the shard.
    pub chunks: usize,
}

fn io_error(path: &Path, e: std::io::Error) -> ShardError {
    ShardError::Io {
        file: path.display().to_string(),
        message: e.to_string(),
    }
}

impl<'a> ShardRun<'a> {
    /// Shard `shard` of `sweep` into `path`: what an existing file there keeps. A file that is
    /// not a shard of this sweep and shard, or whose records do not check, is refused.
    pub fn open(
        sweep: &'a Sweep,
        shard: (usize, usize),
        path: &Path,
    ) -> Result<ShardRun<'a>, ShardError> {
        let mut run = ShardRun {
            sweep,
            shard,
            digest: digest(sweep),
            path: path.to_path_buf(),
            chunks: shard_chunks(sweep.chunks().len(), shard),
            kept: BTreeMap::new(),
            before: 0.0,
            complete: false,
        };
        let name = path.display().to_string();
        let text = match std::fs::read(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(run),
            Err(e) => return Err(io_error(path, e)),
            Ok(bytes) => {
                String::from_utf8(bytes).map_err(|_| ShardError::NoHeader { file: name.clone() })?
            }
        };
        let expect = |h: &Header| {
            if h.digest != run.digest || !same_spec(&h.layout.spec, &sweep.spec) {
                return Err(ShardError::NotThisSweep {
                    file: name.clone(),
                    found: h.digest.clone(),
                    expected: run.digest.clone(),
                });
            }
            if h.shard != shard {
                return Err(ShardError::OtherShard {
                    file: name.clone(),
                    found: format!("{}/{}", h.shard.0, h.shard.1),
                    expected: format!("{}/{}", shard.0, shard.1),
                });
            }
            Ok(())
        };
        let contents = reader::read(&name, &text, true, &expect)?;
        run.complete = contents.end.is_some();
        run.before = contents.end.unwrap_or(contents.elapsed);
        run.kept = contents.closed;
        Ok(run)
    }

    /// Chunks kept from the file, and their points.
    pub fn kept(&self) -> (usize, usize) {
        let points = self.kept.values().map(|o| o.points.len()).sum();
        (self.kept.len(), points)
    }

    /// Whether the file was complete: nothing is solved.
    pub fn complete(&self) -> bool {
        self.complete
    }

    /// Points left to solve.
    pub fn remaining_points(&self) -> usize {
        let chunks = self.sweep.chunks();
        self.todo().iter().map(|&c| chunks[c].points.len()).sum()
    }

    fn todo(&self) -> Vec<usize> {
        let todo = self.chunks.iter().filter(|c| !self.kept.contains_key(c));
        todo.copied().collect()
    }

    /// Solves the chunks not kept on `jobs` threads, writing the file as they finish; every
    /// finished point is passed to `progress`.
    pub fn run(
        self,
        jobs: usize,
        progress: &(dyn Fn(&PointRecord) + Sync),
    ) -> Result<ShardOutcome, ShardError> {
        let chunks = self.chunks.len();
        if self.complete {
            let outcomes = self.kept.into_values().collect();
            return Ok(ShardOutcome { outcomes, chunks });
        }
        let started = Instant::now();
        let writer = self.start()?;
        let elapsed = || self.before + started.elapsed().as_secs_f64();
        let each = |p: &PointRecord| {
            progress(p);
            writer.write(&ShardLine::Point(p.clone()).text());
        };
        let todo = self.todo();
        let all = self.sweep.chunks();
        let next = AtomicUsize::new(0);
        let solved: Mutex<Vec<ChunkOutcome>> = Mutex::new(Vec::new());
        std::thread::scope(|scope| {
            for _ in 0..jobs.clamp(1, todo.len().max(1)) {
                scope.spawn(|| loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&c) = todo.get(k).filter(|_| !writer.failed()) else {
                        break;
                    };
                    let outcome = self.sweep.run_chunk(&all[c], &each);
                    writer.write(&changes_and_close(c, &outcome, elapsed()));
                    if let Ok(mut s) = solved.lock() {
                        s.push(outcome);
                    }
                });
            }
        });
        writer.write(
            &ShardLine::End {
                wall_time: elapsed(),
            }
            .text(),
        );
        writer.finish()?;
        let mut outcomes: Vec<ChunkOutcome> = self.kept.into_values().collect();
        outcomes.extend(solved.into_inner().unwrap_or_default());
        Ok(ShardOutcome { outcomes, chunks })
    }

    /// The file with its header and the kept chunks, written aside and renamed into place
    /// (an interruption here leaves the previous file), opened for appending.
    fn start(&self) -> Result<LineWriter, ShardError> {
        let spec = &self.sweep.spec;
        let mut text = ShardLine::Header {
            digest: self.digest.clone(),
            spec: spec.clone(),
            shard: self.shard.0,
            shards: self.shard.1,
            chunks: self.chunks.clone(),
        }
        .text();
        for (&c, outcome) in &self.kept {
            text.push_str(&chunk_lines(c, outcome, self.before));
        }
        let name = self.path.file_name().map(|n| n.to_string_lossy());
        let aside = self.path.with_file_name(format!(
            ".{}.{}.partial",
            name.unwrap_or_default(),
            std::process::id()
        ));
        let written =
            std::fs::write(&aside, text).and_then(|_| std::fs::rename(&aside, &self.path));
        if let Err(e) = written {
            let _ = std::fs::remove_file(&aside);
            return Err(io_error(&self.path, e));
        }
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&self.path)
            .map_err(|e| io_error(&self.path, e))?;
        Ok(LineWriter {
            path: self.path.clone(),
            file: Mutex::new(file),
            error: Mutex::new(None),
        })
    }
}

/// The shard file open for appending, shared by the threads: one write per line, the first
/// error kept (and no more chunks started after it).
struct LineWriter {
    path: PathBuf,
    file: Mutex<std::fs::File>,
    error: Mutex<Option<std::io::Error>>,
}

impl LineWriter {
    fn write(&self, text: &str) {
        if self.failed() {
            return;
        }
        let result = match self.file.lock() {
            Ok(mut f) => f.write_all(text.as_bytes()).and_then(|_| f.flush()),
            Err(_) => Err(std::io::Error::other("a thread writing the file failed")),
        };
        if let (Err(e), Ok(mut error)) = (result, self.error.lock()) {
            error.get_or_insert(e);
        }
    }

    fn failed(&self) -> bool {
        self.error.lock().map_or(true, |e| e.is_some())
    }

    fn finish(self) -> Result<(), ShardError> {
        let error = self.error.into_inner().ok().flatten();
        let synced = self.file.into_inner().map(|f| f.sync_all());
        match (error, synced) {
            (Some(e), _) | (None, Ok(Err(e))) => Err(io_error(&self.path, e)),
            _ => Ok(()),
        }
    }
}
