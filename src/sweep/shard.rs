//! Shards: a deterministic slice of a sweep's chunks, its results as JSON lines, and the merge
//! of all shards into the result an unsharded run gives.
//!
//! Shard `i` of `n` (1-based) takes the chunks `c` with `c mod n = i - 1`; the chunks do not
//! depend on `n`, so the union of the shards is the unsharded sweep. A shard file holds a
//! header line (the sweep's spec and the shard), one line per point and per change, and an end
//! line; a file without its end line is an unfinished shard.

use super::{ChunkOutcome, PointRecord, StructureChange, SweepError, SweepResult, SweepSpec};
use serde::{Deserialize, Serialize};

/// One line of a shard file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum ShardLine {
    /// The first line.
    Header {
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
    /// The last line: the shard is complete.
    End {
        /// Wall time of the shard in seconds.
        wall_time: f64,
    },
}

/// Reads `i/n` (1 ≤ i ≤ n).
pub fn parse_shard(text: &str) -> Result<(usize, usize), String> {
    let (i, n) = text
        .split_once('/')
        .ok_or_else(|| format!("--shard {text}: expected I/N, e.g. 2/8"))?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| format!("--shard {text}: I is not a whole number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("--shard {text}: N is not a whole number"))?;
    if n == 0 || i == 0 || i > n {
        return Err(format!("--shard {text}: need 1 ≤ I ≤ N"));
    }
    Ok((i, n))
}

/// The shard of a Slurm job array: `SLURM_ARRAY_TASK_ID` (relative to
/// `SLURM_ARRAY_TASK_MIN`, so that `--array=0-7` and `--array=1-8` both work) of
/// `SLURM_ARRAY_TASK_COUNT`; `None` outside a job array.
pub fn shard_from_slurm(
    var: impl Fn(&str) -> Option<String>,
) -> Option<Result<(usize, usize), String>> {
    let id = var("SLURM_ARRAY_TASK_ID")?;
    let count = var("SLURM_ARRAY_TASK_COUNT")?;
    let min = var("SLURM_ARRAY_TASK_MIN").unwrap_or_else(|| "0".into());
    let parse = |name: &str, v: &str| {
        v.trim()
            .parse::<usize>()
            .map_err(|_| format!("{name}={v} is not a whole number"))
    };
    Some((|| {
        let (id, count, min) = (
            parse("SLURM_ARRAY_TASK_ID", &id)?,
            parse("SLURM_ARRAY_TASK_COUNT", &count)?,
            parse("SLURM_ARRAY_TASK_MIN", &min)?,
        );
        let i = id.checked_sub(min).ok_or_else(|| {
            format!("SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}")
        })?;
        parse_shard(&format!("{}/{count}", i + 1))
    })())
}

/// The chunks of shard `i` of `n` among `chunks` chunks.
pub fn shard_chunks(chunks: usize, (i, n): (usize, usize)) -> Vec<usize> {
    (0..chunks).filter(|c| c % n == i - 1).collect()
}

/// The shard file of `outcomes`.
pub fn shard_lines(
    spec: &SweepSpec,
    (shard, shards): (usize, usize),
    chunks: &[usize],
    outcomes: &[ChunkOutcome],
    wall_time: f64,
) -> String {
    let mut lines = vec![ShardLine::Header {
        spec: spec.clone(),
        shard,
        shards,
        chunks: chunks.to_vec(),
    }];
    for o in outcomes {
        lines.extend(o.points.iter().cloned().map(ShardLine::Point));
        lines.extend(o.changes.iter().cloned().map(ShardLine::Change));
    }
    lines.push(ShardLine::End { wall_time });
    let mut text = String::new();
    for l in &lines {
        // Serialising these plain records cannot fail; an empty line would fail the merge.
        text.push_str(&serde_json::to_string(l).unwrap_or_default());
        text.push('\n');
    }
    text
}

/// Merges shard files (name and text each) into the sweep's result: every shard of one sweep
/// exactly once, each complete, every point present once.
pub fn merge(files: &[(String, String)]) -> Result<SweepResult, SweepError> {
    let fail = |m: String| Err(SweepError::Merge(m));
    let mut spec: Option<SweepSpec> = None;
    let mut seen: Vec<bool> = Vec::new();
    let mut outcome = ChunkOutcome::default();
    let mut wall = 0.0;
    for (name, text) in files {
        let mut header = None;
        let mut ended = false;
        for (number, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let parsed: ShardLine = serde_json::from_str(line)
                .map_err(|e| SweepError::Merge(format!("{name}:{}: {e}", number + 1)))?;
            match parsed {
                ShardLine::Header {
                    spec: s,
                    shard,
                    shards,
                    ..
                } => {
                    if header.is_some() {
                        return fail(format!("{name}:{}: a second header", number + 1));
                    }
                    match &spec {
                        None => {
                            spec = Some(s);
                            seen = vec![false; shards];
                        }
                        Some(first) if *first != s => {
                            return fail(format!("{name}: a shard of a different sweep"))
                        }
                        Some(_) if seen.len() != shards => {
                            return fail(format!(
                                "{name}: shard {shard}/{shards}, but other files are of {} shards",
                                seen.len()
                            ))
                        }
                        Some(_) => {}
                    }
                    if shard == 0 || shard > shards || seen[shard - 1] {
                        return fail(format!(
                            "{name}: shard {shard}/{shards} is given twice or is out of range"
                        ));
                    }
                    seen[shard - 1] = true;
                    header = Some(shard);
                }
                _ if header.is_none() => {
                    return fail(format!("{name}:{}: a record before the header", number + 1))
                }
                ShardLine::Point(p) => outcome.points.push(p),
                ShardLine::Change(c) => outcome.changes.push(c),
                ShardLine::End { wall_time } => {
                    wall += wall_time;
                    ended = true;
                }
            }
        }
        if header.is_none() {
            return fail(format!("{name}: not a shard file (no header)"));
        }
        if !ended {
            return fail(format!("{name}: the shard is unfinished (no end line)"));
        }
    }
    let Some(spec) = spec else {
        return fail("no shard files".into());
    };
    if let Some(missing) = seen.iter().position(|s| !s) {
        return fail(format!("shard {}/{} is missing", missing + 1, seen.len()));
    }
    let expected: usize = spec.axes.iter().map(Vec::len).product();
    let mut indices: Vec<usize> = outcome.points.iter().map(|p| p.index).collect();
    indices.sort_unstable();
    indices.dedup();
    if indices.len() != outcome.points.len() || indices.len() != expected {
        return fail(format!(
            "the shards hold {} points ({} distinct) of a grid of {expected}",
            outcome.points.len(),
            indices.len()
        ));
    }
    Ok(SweepResult::assemble(spec, vec![outcome], wall))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_chunks_and_slurm_ids_are_relative_to_the_array_start() {
        let all: Vec<usize> = (1..=3).flat_map(|i| shard_chunks(7, (i, 3))).collect();
        let mut sorted = all.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..7).collect::<Vec<_>>());
        assert_eq!(parse_shard("2/3"), Ok((2, 3)));
        for bad in ["0/3", "4/3", "1/0", "a/2", "3"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        let env = |id: &'static str, min: &'static str| {
            move |k: &str| match k {
                "SLURM_ARRAY_TASK_ID" => Some(id.to_string()),
                "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
                "SLURM_ARRAY_TASK_MIN" => Some(min.to_string()),
                _ => None,
            }
        };
        assert_eq!(shard_from_slurm(env("0", "0")), Some(Ok((1, 4))));
        assert_eq!(shard_from_slurm(env("4", "1")), Some(Ok((4, 4))));
        assert!(shard_from_slurm(env("9", "0")).unwrap().is_err());
        assert_eq!(shard_from_slurm(|_| None), None);
    }
}
