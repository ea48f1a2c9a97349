//! `rigid-tmin sweep` as a user runs it: the outputs, a sweep in three shards run as
//! separate processes and merged into exactly the unsharded outputs, a failing point that
//! does not stop the sweep, a 2-D grid, and bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

fn rigid_tmin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The result without its wall times (the only numbers two runs may differ in).
fn without_wall_times(mut v: serde_json::Value) -> serde_json::Value {
    v["summary"].as_object_mut().unwrap().remove("wall_time");
    for p in v["points"].as_array_mut().unwrap() {
        p.as_object_mut().unwrap().remove("wall_time");
    }
    v
}

const SWEEP: [&str; 8] = [
    "sweep",
    "problems/manipulator3.toml",
    "--vary",
    "final.q2=0.3,0.35,0.4",
    "--chunk",
    "1",
    "--intervals",
    "100",
];

#[test]
fn three_shards_in_separate_processes_merge_into_the_unsharded_outputs() {
    let whole = scratch("sweep-whole");
    let out = rigid_tmin(&[&SWEEP[..], &["--out", whole.to_str().unwrap()]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let shards = scratch("sweep-shards");
    let runs: Vec<_> = (1..=3)
        .map(|i| {
            Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
                .args(SWEEP)
                .args(["--out", shards.to_str().unwrap()])
                .env("SLURM_ARRAY_TASK_ID", (i - 1).to_string())
                .env("SLURM_ARRAY_TASK_COUNT", "3")
                .env("SLURM_ARRAY_TASK_MIN", "0")
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .spawn()
                .unwrap()
        })
        .collect();
    for mut r in runs {
        assert!(r.wait().unwrap().success());
    }
    for i in 1..=3 {
        assert!(shards.join(format!("shard-{i}-of-3.jsonl")).exists());
    }
    let merged = rigid_tmin(&["sweep", "merge", shards.to_str().unwrap()]);
    assert!(
        merged.status.success(),
        "{}",
        String::from_utf8_lossy(&merged.stderr)
    );
    let (a, b) = (
        json(&whole.join("sweep.json")),
        json(&shards.join("sweep.json")),
    );
    for (p, q) in a["points"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["points"].as_array().unwrap())
    {
        let (s, t) = (
            p["final_time"].as_f64().unwrap(),
            q["final_time"].as_f64().unwrap(),
        );
        assert!((s - t).abs() <= 1e-10);
    }
    assert_eq!(without_wall_times(a.clone()), without_wall_times(b));
    // The other outputs: one CSV row per point, the Markdown names the change, the diagram
    // has T and the switching times.
    let csv = std::fs::read_to_string(shards.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .starts_with("final.q2,T,verdict,start,arcs u1,switches u1"));
    let md = std::fs::read_to_string(shards.join("sweep.md")).unwrap();
    assert!(
        md.contains("bang(-6) of u2 dies (arc 1), bang(6) of u2 born (arc 1)"),
        "{md}"
    );
    let svg = std::fs::read_to_string(shards.join("sweep.svg")).unwrap();
    assert!(svg.contains("data-name=\"T (certified)\"") && svg.contains("data-name=\"u2\""));
    assert_eq!(a["changes"].as_array().unwrap().len(), 1);
    // A shard missing: named, exit 2.
    std::fs::remove_file(shards.join("shard-2-of-3.jsonl")).unwrap();
    let broken = rigid_tmin(&["sweep", "merge", shards.to_str().unwrap()]);
    assert_eq!(broken.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&broken.stderr).contains("shard 2/3 is missing"));
}

#[test]
fn a_failing_point_is_a_row_with_its_reason_and_the_sweep_goes_on() {
    // With u2 ≤ 0 the angle q2 cannot reach 0.363: that point fails, the next is solved.
    let out = rigid_tmin(&[
        "sweep",
        "problems/manipulator3.toml",
        "--vary",
        "controls.u2.max=0,6",
        "--intervals",
        "30",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    assert_ne!(points[0]["verdict"], "certified");
    assert!(!points[0]["reason"].as_str().unwrap().is_empty());
    assert_eq!(points[1]["verdict"], "certified");
}

#[test]
fn a_two_key_grid_is_drawn_as_a_heat_map() {
    let dir = scratch("sweep-grid");
    let out = rigid_tmin(&[
        "sweep",
        "problems/manipulator3.toml",
        "--vary",
        "final.q2=0.3,0.4",
        "--vary",
        "final.q1=1.9,2.1",
        "--intervals",
        "60",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let v = json(&dir.join("sweep.json"));
    assert_eq!(
        v["points"].as_array().unwrap().len(),
        4,
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        v["spec"]["keys"],
        serde_json::json!(["final.q2", "final.q1"])
    );
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).unwrap();
    assert_eq!(svg.matches("<rect x=").count(), 4);
    assert!(svg.contains("T of manipulator3 over final.q2 (rows) and final.q1 (columns)"));
}

#[test]
fn bad_keys_values_and_shards_exit_2_naming_the_key() {
    for (vary, expected) in [
        ("final.q9=0:1:3", "--vary final.q9: [final] has no `q9`"),
        ("final.q2=0:1:0", "--vary final.q2: COUNT 0: an empty range"),
        ("final.q2=2:2:5", "--vary final.q2: START equals STOP"),
        (
            "controls.u1.min=-1,2",
            "--vary controls.u1.min: at controls.u1.min = 2",
        ),
        ("controls.u1.mid=1", "--vary controls.u1.mid"),
        (
            "parameters.c9=1",
            "--vary parameters.c9: [parameters] has no `c9`",
        ),
        (
            "initial.p1=1,x",
            "--vary initial.p1: `x` is not a finite number",
        ),
        (
            "state_bounds.q9.max=1",
            "--vary state_bounds.q9.max: unknown state `q9`; states: q1 q2 q3 p1 p2 p3",
        ),
        (
            "state_bounds.q1.mid=1",
            "--vary state_bounds.q1.mid: a state has the bounds min and max",
        ),
    ] {
        let out = rigid_tmin(&["sweep", "problems/manipulator3.toml", "--vary", vary]);
        assert_eq!(out.status.code(), Some(2), "{vary}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expected), "{vary}: {err}");
    }
    let out = rigid_tmin(&[
        "sweep",
        "problems/manipulator3.toml",
        "--vary",
        "final.q2=0.3",
        "--shard",
        "4/3",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--shard 4/3"));
}
