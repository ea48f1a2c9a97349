//! The shard reader and the merge's checks: any bytes as one or more shard files (split at
//! the byte 0xFF, which UTF-8 never holds) must be read, resumed from or merged into a sweep
//! or refused with an error, never a panic, a hang or memory allocated by a number of the
//! file (a shard count, a chunk length, an index).
#![no_main]

use libfuzzer_sys::fuzz_target;
use rigid_tmin::sweep::shard::{check_file, merge, ShardLine};

fuzz_target!(|data: &[u8]| {
    let files: Vec<(String, String)> = data
        .split(|&b| b == 0xFF)
        .take(8)
        .enumerate()
        .filter_map(|(k, part)| {
            let text = std::str::from_utf8(part).ok()?;
            Some((format!("shard-{k}.jsonl"), text.to_string()))
        })
        .collect();
    for (name, text) in &files {
        for line in text.lines() {
            if let Ok(line) = ShardLine::read(line) {
                // What is read is written back as one line that reads again.
                let again = ShardLine::read(line.text().trim_end());
                assert!(again.is_ok(), "{line:?} written as {:?}", line.text());
            }
        }
        let merged = check_file(name, text, false);
        let resumed = check_file(name, text, true);
        // A file the merge accepts is one a resumed run accepts too.
        assert!(merged.is_err() || resumed.is_ok(), "{merged:?} {resumed:?}");
    }
    if let Ok(result) = merge(&files) {
        assert_eq!(result.summary.points, result.points.len());
    }
});
