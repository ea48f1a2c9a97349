//! Shards: the partition of the chunks and the merge's checks of every file and record.

use super::*;
use crate::sweep::{PointStart, Verdict};

#[test]
fn shards_partition_the_chunks_and_their_count_is_bounded() {
    let all: Vec<usize> = (1..=3).flat_map(|i| shard_chunks(7, (i, 3))).collect();
    let mut sorted = all.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, (0..7).collect::<Vec<_>>());
    assert!(check_shard_count((1, 5), 4, 8).is_err());
    assert!(check_shard_count((1, 4), 4, 8).is_ok());
}

const DIGEST: &str = "0123456789abcdef";

fn spec() -> SweepSpec {
    SweepSpec {
        problem: "p".into(),
        file: "p.toml".into(),
        keys: vec!["final.x".into()],
        axes: vec![vec![1.0, 2.0]],
        controls: vec!["u".into()],
        intervals: 10,
        chunk: 1,
        bisection_tolerance: 1e-6,
    }
}

fn point(index: usize) -> PointRecord {
    PointRecord {
        index,
        values: vec![1.0 + index as f64],
        verdict: Verdict::Certified,
        reason: None,
        start: PointStart::Direct,
        final_time: Some(2.0),
        direct_final_time: Some(2.1),
        structure: Vec::new(),
        shooting_residual: Some(1e-15),
        checks: (3, 3),
        shooting_iterations: 4,
        direct_iterations: (1, 2),
        wall_time: 0.5,
    }
}

fn shard_of(i: usize, spec: &SweepSpec, points: Vec<PointRecord>) -> (String, String) {
    let outcome = ChunkOutcome {
        points,
        changes: Vec::new(),
    };
    let text = shard_lines((DIGEST, spec), (i, 2), &[i - 1], &[(i - 1, outcome)], 0.5);
    (format!("shard-{i}-of-2.jsonl"), text)
}

fn shard(i: usize, spec: &SweepSpec) -> (String, String) {
    shard_of(i, spec, vec![point(i - 1)])
}

fn message(files: &[(String, String)]) -> String {
    merge(files).unwrap_err().to_string()
}

#[test]
fn shards_merge_only_when_complete_and_of_one_sweep() {
    let (a, b) = (shard(1, &spec()), shard(2, &spec()));
    let merged = merge(&[b.clone(), a.clone()]).unwrap();
    assert_eq!(merged.points.len(), 2);
    assert_eq!(merged.points[0].index, 0);
    assert_eq!(merged.summary.wall_time, 1.0);
    assert!(message(std::slice::from_ref(&a)).contains("shard 2/2 is missing"));
    assert!(message(&[a.clone(), a.clone()]).contains("given twice"));
    let cut = (
        b.0.clone(),
        b.1.lines().take(2).collect::<Vec<_>>().join("\n"),
    );
    assert!(message(&[a.clone(), cut]).contains("unfinished"));
    let mut other = spec();
    other.intervals = 20;
    assert!(message(&[a.clone(), shard(2, &other)]).contains("different sweep"));
    // The same spec under another path, another digest: a different sweep.
    let digest = (b.0.clone(), b.1.replace(DIGEST, "fedcba9876543210"));
    let e = message(&[a.clone(), digest]);
    assert!(
        e.contains("shard-2-of-2.jsonl: a shard of a different sweep"),
        "{e}"
    );
    let moved = (b.0.clone(), b.1.replace("p.toml", "/elsewhere/p.toml"));
    assert!(merge(&[a.clone(), moved]).is_ok());
    assert!(message(&[a, ("x".into(), "{}".into())]).contains("x:1"));
    assert_eq!(message(&[]), "no shard files");
}

/// The message of merging shard 1 with shard 2's text edited by `edit`.
fn edited(edit: impl Fn(&str) -> String) -> String {
    let b = shard(2, &spec());
    message(&[shard(1, &spec()), (b.0, edit(&b.1))])
}

#[test]
fn every_record_is_checked_against_the_grid_and_named_by_file_line_and_field() {
    let line2 = |from: &str, to: &str| {
        let (from, to) = (from.to_string(), to.to_string());
        move |text: &str| {
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            lines[1] = lines[1].replace(&from, &to);
            lines.join("\n") + "\n"
        }
    };
    for (edit, expected) in [
        (
            line2("\"index\":1", "\"index\":999"),
            "shard-2-of-2.jsonl:2: point index 999 is outside the grid of 2 points",
        ),
        (
            line2("\"index\":1", "\"index\":0"),
            "shard-2-of-2.jsonl:2: point index 0 belongs to chunk 0",
        ),
        (
            line2("\"values\":[2.0]", "\"values\":[2.5]"),
            "shard-2-of-2.jsonl:2: point index 1: `values` [2.5]",
        ),
        (
            line2("\"final_time\":2.0", "\"final_time\":null"),
            "shard-2-of-2.jsonl:2: point index 1: `final_time` is null: a certified point has a finite positive T",
        ),
        (
            line2("\"final_time\":2.0", "\"final_time\":-5"),
            "`final_time` is -5",
        ),
        (line2("\"checks\":[3,3]", "\"checks\":[2,3]"), "`checks` 2 of 3"),
        (line2("\"checks\":[3,3]", "\"checks\":[4,3]"), "more passed than run"),
        (line2("\"wall_time\":0.5", "\"wall_time\":-1"), "`wall_time` -1"),
        (line2("\"verdict\":\"certified\"", "\"verdict\":\"great\""), ":2: point record"),
    ] {
        let e = edited(&edit);
        assert!(e.contains(expected), "{expected}: {e}");
    }
    let junk_change = "{\"record\":\"change\",\"between\":[1,0]}";
    let e = edited(|t| t.replacen("\n", &format!("\n{junk_change}\n"), 1));
    assert!(e.contains("shard-2-of-2.jsonl:2: change record"), "{e}");
    let huge = edited(|t| t.replace("\"shards\":2", "\"shards\":18446744073709551615"));
    assert!(
        huge.contains("more shards than the grid's 2 chunks"),
        "{huge}"
    );
    let e = edited(|t| t.replace("\"chunks\":[1]", "\"chunks\":[0]"));
    assert!(
        e.contains("`chunks` are not the chunks of shard 2/2"),
        "{e}"
    );
    let e = edited(|t| t.replace("\"axes\":[[1.0,2.0]]", "\"axes\":[[1.0,1.0]]"));
    assert!(e.contains("listed twice"), "{e}");
    let e = edited(|t| t.replace(DIGEST, "not-a-digest"));
    assert!(e.contains("`digest`"), "{e}");
    let e = edited(|t| t.replace("\"changes\":0", "\"changes\":1"));
    assert!(e.contains("chunk 1: closed with 0 changes above"), "{e}");
    let e = edited(|t| {
        t.lines()
            .filter(|l| !l.contains("\"point\""))
            .collect::<Vec<_>>()
            .join("\n")
    });
    assert!(e.contains("chunk 1: closed with 0 of its 1 points"), "{e}");
    // A chunk length of 2^64 - 1 (a two-key grid: every line but the first ends past it).
    let e = edited(|t| {
        t.replacen("\"chunk\":1,", "\"chunk\":18446744073709551615,", 1)
            .replace(
                "\"keys\":[\"final.x\"]",
                "\"keys\":[\"final.v\",\"final.x\"]",
            )
            .replace("\"axes\":[[1.0,2.0]]", "\"axes\":[[0.0,1.0],[1.0,2.0]]")
    });
    assert!(e.contains(":2: point index 1 belongs to chunk 0"), "{e}");
    let e = edited(|t| format!("{t}{t}"));
    assert!(e.contains(":5: a record after the end line"), "{e}");
}

fn change(between: (usize, usize)) -> StructureChange {
    StructureChange {
        between,
        key: "final.x".into(),
        line_values: Vec::new(),
        located: 1.5,
        method: crate::sweep::Location::Bisection,
        bracket: (1.4, 1.6),
        resolved: true,
        note: None,
        overlap: None,
        overlap_time_difference: None,
        below: Vec::new(),
        above: Vec::new(),
        arcs: Vec::new(),
        steps: 3,
    }
}

#[test]
fn a_change_must_lie_between_points_of_one_line_of_its_shard() {
    let with = |c: StructureChange| {
        let outcome = ChunkOutcome {
            points: vec![point(0)],
            changes: vec![c],
        };
        let text = shard_lines((DIGEST, &spec()), (1, 2), &[0], &[(0, outcome)], 0.5);
        merge(&[("s1".into(), text), shard(2, &spec())])
    };
    assert_eq!(with(change((0, 1))).unwrap().changes.len(), 1);
    let mut outside = change((0, 1));
    outside.located = 2.5;
    outside.bracket = (1.4, 2.6);
    let mut unresolved = change((0, 1));
    unresolved.resolved = false;
    let mut key = change((0, 1));
    key.key = "final.y".into();
    for (c, expected) in [
        (change((1, 0)), "s1:3: point index 1 belongs to chunk 1"),
        (
            change((0, 0)),
            "s1:3: change between points 0 and 0: `between`",
        ),
        (outside, "`bracket` [1.4, 2.6] is not inside [1, 2]"),
        (unresolved, "`resolved`"),
        (key, "`key`"),
    ] {
        let e = with(c).unwrap_err().to_string();
        assert!(e.contains(expected), "{expected}: {e}");
    }
}

#[test]
fn a_non_finite_number_written_as_null_merges() {
    let spec = spec();
    let mut nan = point(1);
    nan.wall_time = f64::NAN;
    let b = shard_of(2, &spec, vec![nan]);
    assert!(b.1.contains("\"wall_time\":null"));
    let merged = merge(&[shard(1, &spec), b]).unwrap();
    assert!(merged.points[1].wall_time.is_nan());
}

#[test]
fn a_torn_last_line_and_open_chunks_are_dropped_when_resuming() {
    let (_, text) = shard(2, &spec());
    let lines: Vec<&str> = text.lines().collect();
    // Header, point, chunk line, then half of an end line.
    let torn = format!(
        "{}\n{}\n{}\n{{\"record\":\"en",
        lines[0], lines[1], lines[2]
    );
    let c = reader::read("s", &torn, true, &|_| Ok(())).unwrap();
    assert_eq!((c.closed.len(), c.end), (1, None));
    // Only the point: its chunk is not closed, so nothing is kept.
    let open = format!("{}\n{}\n", lines[0], lines[1]);
    let c = reader::read("s", &open, true, &|_| Ok(())).unwrap();
    assert!(c.closed.is_empty());
    assert!(reader::read("s", &open, false, &|_| Ok(())).is_err());
}
