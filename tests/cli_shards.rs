//! Shard files as hostile input and as an interruptible run, as a user runs them: the merge
//! refuses a shard of an edited problem (the digest) and a record off the grid, naming the
//! file, line and field; `--shard` is bounded by the number of chunks; a Slurm array with a
//! step maps its tasks to shards; an interrupted shard resumes from its finished chunks into
//! the file an uninterrupted run writes, and a shard file of another sweep is left alone.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SLURM: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
];

/// The binary with `args` and the Slurm variables `env` (and no others).
fn run_with(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_rigid-tmin"));
    command.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    for name in SLURM {
        command.env_remove(name);
    }
    command.envs(env.iter().copied());
    command.output().expect("the binary runs")
}

fn run(args: &[&str]) -> Output {
    run_with(args, &[])
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A sweep of six one-point chunks of the double integrator (a few milliseconds a point).
fn sweep(problem: &str, out: &Path) -> Vec<String> {
    [
        "sweep",
        problem,
        "--vary",
        "initial.x=1:2:6",
        "--chunk",
        "1",
        "--intervals",
        "40",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

fn with<'a>(base: &'a [String], more: &[&'a str]) -> Vec<&'a str> {
    base.iter()
        .map(String::as_str)
        .chain(more.iter().copied())
        .collect()
}

const PROBLEM: &str = "problems/double_integrator.toml";

#[test]
fn the_merge_refuses_a_shard_of_an_edited_problem_and_records_off_the_grid() {
    let dir = scratch("shards-digest");
    let problem = dir.join("di.toml");
    let text = std::fs::read_to_string(PROBLEM).unwrap();
    std::fs::write(&problem, &text).unwrap();
    let out = dir.join("out");
    let args = sweep(problem.to_str().unwrap(), &out);
    assert!(run(&with(&args, &["--shard", "1/2"])).status.success());
    // The problem edited between the two shards: the same spec, another digest.
    std::fs::write(&problem, text.replace("v = 1.0", "v = 1.1")).unwrap();
    assert!(run(&with(&args, &["--shard", "2/2"])).status.success());
    let merge = |what: &str| {
        let merged = run(&["sweep", "merge", out.to_str().unwrap()]);
        assert_eq!(merged.status.code(), Some(2), "{what}: {}", stderr(&merged));
        stderr(&merged)
    };
    let e = merge("edited problem");
    assert!(
        e.contains("shard-2-of-2.jsonl: a shard of a different sweep than"),
        "{e}"
    );
    assert!(
        e.contains("the problem, the settings or the grid differ"),
        "{e}"
    );
    // Shard 2 again from the original file: the merge goes through.
    std::fs::write(&problem, &text).unwrap();
    std::fs::remove_file(out.join("shard-2-of-2.jsonl")).unwrap();
    assert!(run(&with(&args, &["--shard", "2/2"])).status.success());
    let merged = run(&["sweep", "merge", out.to_str().unwrap()]);
    assert!(merged.status.success(), "{}", stderr(&merged));
    // One record edited at a time in shard 2 (points 1, 3, 5; line 2 is point 1).
    let file = out.join("shard-2-of-2.jsonl");
    let good = std::fs::read_to_string(&file).unwrap();
    let line2 = good.lines().nth(1).unwrap().to_string();
    let t = line2.split("\"final_time\":").nth(1).unwrap();
    let t = format!("\"final_time\":{}", t.split(',').next().unwrap());
    let edits: [(&str, &str, &str); 5] = [
        (
            "\"index\":1,",
            "\"index\":6,",
            ":2: point index 6 is outside the grid of 6 points",
        ),
        (
            "\"index\":1,",
            "\"index\":2,",
            ":2: point index 2 belongs to chunk 2",
        ),
        (
            "\"values\":[1.2]",
            "\"values\":[1.25]",
            ":2: point index 1: `values` [1.25]",
        ),
        (
            &t,
            "\"final_time\":null",
            ":2: point index 1: `final_time` is null",
        ),
        (
            &t,
            "\"final_time\":-3.5",
            ":2: point index 1: `final_time` is -3.5",
        ),
    ];
    for (from, to, expected) in edits {
        std::fs::write(&file, good.replacen(from, to, 1)).unwrap();
        let e = merge(to);
        assert!(
            e.contains(&format!("shard-2-of-2.jsonl{expected}")),
            "{to}: {e}"
        );
    }
    let junk = "{\"record\":\"change\",\"between\":\"x\"}\n";
    std::fs::write(&file, good.replacen('\n', &format!("\n{junk}"), 1)).unwrap();
    let e = merge("junk change");
    assert!(e.contains("shard-2-of-2.jsonl:2: change record"), "{e}");
    std::fs::write(&file, &good).unwrap();
    std::fs::copy(&file, out.join("shard-2-of-2-copy.jsonl")).unwrap();
    assert!(merge("duplicate").contains("shard 2/2 is given twice"));
}

#[test]
fn the_shard_count_is_bounded_by_the_chunks_before_anything_is_solved() {
    let dir = scratch("shards-count");
    let args = sweep(PROBLEM, &dir);
    for shard in ["1/18446744073709551615", "1/99999999999", "7/7"] {
        let out = run(&with(&args, &["--shard", shard]));
        assert_eq!(out.status.code(), Some(2), "{shard}");
        let e = stderr(&out);
        assert!(
            e.contains(&format!("shard {shard}: the sweep has 6 chunk(s)")),
            "{e}"
        );
        assert!(
            e.contains("at most 6 shard(s)") && !e.contains("certified"),
            "{e}"
        );
    }
    let out = run(&with(&args, &["--shard", "1/99999999999999999999999"]));
    assert_eq!(out.status.code(), Some(2));
    assert!(std::fs::read_dir(&dir).unwrap().next().is_none());
}

#[test]
fn a_slurm_array_with_a_step_maps_its_tasks_to_shards() {
    let dir = scratch("shards-slurm");
    let args = sweep(PROBLEM, &dir);
    let args = with(&args, &[]);
    // --array=5-9:2: tasks 5, 7, 9 are shards 1, 2, 3 of 3.
    for (task, shard) in [("5", 1), ("7", 2), ("9", 3)] {
        let env = [
            (SLURM[0], task),
            (SLURM[1], "3"),
            (SLURM[2], "5"),
            (SLURM[3], "9"),
            (SLURM[4], "2"),
        ];
        let out = run_with(&args, &env);
        assert!(out.status.success(), "task {task}: {}", stderr(&out));
        assert!(
            dir.join(format!("shard-{shard}-of-3.jsonl")).exists(),
            "task {task}"
        );
    }
    let merged = run(&["sweep", "merge", dir.to_str().unwrap()]);
    assert!(merged.status.success(), "{}", stderr(&merged));
    // A task off the array, a count that is not the array's: refused, named.
    for (env, expected) in [
        (
            [
                (SLURM[0], "6"),
                (SLURM[1], "3"),
                (SLURM[2], "5"),
                (SLURM[3], "9"),
                (SLURM[4], "2"),
            ],
            "SLURM_ARRAY_TASK_ID=6 is not a task of the array 5-9:2",
        ),
        (
            [
                (SLURM[0], "5"),
                (SLURM[1], "4"),
                (SLURM[2], "5"),
                (SLURM[3], "9"),
                (SLURM[4], "2"),
            ],
            "SLURM_ARRAY_TASK_COUNT=4, but the array 5-9:2 has 3 tasks",
        ),
    ] {
        let out = run_with(&args, &env);
        assert_eq!(out.status.code(), Some(2), "{expected}");
        assert!(stderr(&out).contains(expected), "{}", stderr(&out));
    }
}

/// A shard file's lines without their timing fields.
fn untimed(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("wall_time");
            o.remove("elapsed");
            v
        })
        .collect()
}

#[test]
fn an_interrupted_shard_resumes_from_its_finished_chunks() {
    let whole = scratch("shards-whole");
    let args = sweep(PROBLEM, &whole);
    let out = run(&with(&args, &["--shard", "1/1"]));
    assert!(out.status.success(), "{}", stderr(&out));
    let name = "shard-1-of-1.jsonl";
    let complete = std::fs::read_to_string(whole.join(name)).unwrap();
    // Cut after the 2nd chunk line, with half of the next line torn off.
    let cut = scratch("shards-cut");
    let lines: Vec<&str> = complete.lines().collect();
    let second = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.contains("\"record\":\"chunk\""))
        .nth(1)
        .unwrap()
        .0;
    let kept = lines[..=second].join("\n") + "\n" + &lines[second + 1][..40];
    std::fs::write(cut.join(name), &kept).unwrap();
    let args = sweep(PROBLEM, &cut);
    let out = run(&with(&args, &["--shard", "1/1"]));
    assert!(out.status.success(), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(
        e.contains("resuming: 2 finished chunk(s), 2 point(s) kept"),
        "{e}"
    );
    assert_eq!(
        e.matches("certified T =").count(),
        4,
        "only the other chunks: {e}"
    );
    assert!(e.contains("[3/6]") && !e.contains("[1/6]"), "{e}");
    let resumed = std::fs::read_to_string(cut.join(name)).unwrap();
    assert_eq!(untimed(&resumed), untimed(&complete));
    // Complete already: nothing solved, the file as it is.
    let out = run(&with(&args, &["--shard", "1/1"]));
    assert!(
        stderr(&out).contains("complete already"),
        "{}",
        stderr(&out)
    );
    assert_eq!(std::fs::read_to_string(cut.join(name)).unwrap(), resumed);
    // A shard file of another sweep in the way: refused, left as it is.
    let other = [&args[..3], &["initial.x=1:2:3".to_string()], &args[4..]].concat();
    let out = run(&with(&other, &["--shard", "1/1"]));
    assert_eq!(out.status.code(), Some(2));
    let e = stderr(&out);
    assert!(
        e.contains("holds a shard of a different sweep") && e.contains("it is left as it is"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(cut.join(name)).unwrap(), resumed);
}
