//! The merge of a sweep's shard files into the result of the unsharded run: every shard of
//! one sweep (the same digest and spec) exactly once, each complete, every record checked.

use super::error::ShardError;
use super::reader::{read, Contents};
use crate::sweep::{ChunkOutcome, SweepResult, SweepSpec};

/// Whether two specs describe the same sweep: equal but for the file's path (the digest
/// holds the file's content; the same content under another path is the same sweep).
pub(super) fn same_spec(a: &SweepSpec, b: &SweepSpec) -> bool {
    SweepSpec {
        file: b.file.clone(),
        ..a.clone()
    } == *b
}

/// Merges shard files (name and text each) into the sweep's result.
pub fn merge(files: &[(String, String)]) -> Result<SweepResult, ShardError> {
    let mut first: Option<(&str, Contents)> = None;
    // The file of every shard read.
    let mut seen: Vec<Option<&str>> = Vec::new();
    let mut outcomes: Vec<ChunkOutcome> = Vec::new();
    let mut wall_time = 0.0;
    for (name, text) in files {
        let contents = read(name, text, false, &|_| Ok(()))?;
        let (shard, shards) = contents.header.shard;
        match &first {
            None => seen = vec![None; shards],
            Some((first_name, f)) => {
                let (a, b) = (&f.header, &contents.header);
                if a.digest != b.digest || !same_spec(&a.layout.spec, &b.layout.spec) {
                    return Err(ShardError::DifferentSweep {
                        file: name.clone(),
                        first: first_name.to_string(),
                        digest: b.digest.clone(),
                        expected: a.digest.clone(),
                    });
                }
                if seen.len() != shards {
                    return Err(ShardError::ShardCount {
                        file: name.clone(),
                        shard,
                        shards,
                        expected: seen.len(),
                    });
                }
            }
        }
        if let Some(other) = seen[shard - 1] {
            return Err(ShardError::GivenTwice {
                file: name.clone(),
                first: other.to_string(),
                shard,
                shards,
            });
        }
        seen[shard - 1] = Some(name);
        wall_time += contents.end.unwrap_or(0.0);
        if first.is_none() {
            first = Some((name, contents));
        } else {
            outcomes.extend(contents.closed.into_values());
        }
    }
    let Some((_, mut contents)) = first else {
        return Err(ShardError::NoFiles);
    };
    if let Some(missing) = seen.iter().position(Option::is_none) {
        return Err(ShardError::Missing {
            shard: missing + 1,
            shards: seen.len(),
        });
    }
    outcomes.extend(std::mem::take(&mut contents.closed).into_values());
    let spec = contents.header.layout.spec;
    Ok(SweepResult::assemble(spec, outcomes, wall_time))
}
