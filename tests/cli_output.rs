//! `--out` never mixes two runs: an unusable directory is found before the solve (exit 2, the
//! file named) and leaves the previous run whole; a run replaces every file of the previous
//! one, also those it does not write (a stage that did not run, a figure without data).

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Output;

#[path = "support/cli.rs"]
mod cli;
use cli::{rigid_tmin, scratch};

/// Every entry of `dir` with its contents (`<dir>` for a directory).
fn contents(dir: &Path) -> BTreeMap<String, String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            let text = std::fs::read_to_string(&p).unwrap_or_else(|_| "<dir>".into());
            (name, text)
        })
        .collect()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).to_string()
}

const PROBLEM: &str = "problems/double_integrator.toml";

#[test]
fn a_directory_in_the_way_is_found_before_the_solve_and_the_old_run_stays_whole() {
    let dir = scratch("in-the-way");
    let d = dir.to_str().unwrap();
    let first = rigid_tmin(&["transcribe", PROBLEM, "--quiet", "--out", d]);
    assert!(first.status.success(), "{}", stderr(&first));
    // The previous run's structure.md replaced by a directory: the next run cannot write it.
    std::fs::remove_file(dir.join("structure.md")).unwrap();
    std::fs::create_dir(dir.join("structure.md")).unwrap();
    let before = contents(&dir);
    assert_eq!(before.len(), 11, "{:?}", before.keys());
    let second = rigid_tmin(&["transcribe", PROBLEM, "--intervals", "40", "--out", d]);
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    assert!(
        stderr(&second).contains("structure.md is a directory"),
        "{}",
        stderr(&second)
    );
    // Found before the solve: no progress, no summary.
    assert!(
        second.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&second.stdout)
    );
    assert_eq!(contents(&dir), before);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_file_as_out_is_named_as_a_file() {
    let dir = scratch("file");
    let file = dir.join("taken");
    std::fs::write(&file, "mine").unwrap();
    for target in [file.clone(), file.join("below")] {
        let out = rigid_tmin(&["transcribe", PROBLEM, "--out", target.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        let message = stderr(&out);
        assert!(
            message.contains(&format!("{} is a file, not a directory", file.display())),
            "{message}"
        );
        assert!(out.stdout.is_empty());
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_second_run_leaves_nothing_of_the_first_and_keeps_other_files() {
    let dir = scratch("replace");
    let d = dir.to_str().unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let first = rigid_tmin(&["transcribe", PROBLEM, "--quiet", "--out", d]);
    assert!(first.status.success(), "{}", stderr(&first));
    let second = rigid_tmin(&[
        "transcribe",
        PROBLEM,
        "--quiet",
        "--no-structure",
        "--no-figures",
        "--out",
        d,
    ]);
    assert!(second.status.success(), "{}", stderr(&second));
    let names: Vec<String> = contents(&dir).into_keys().collect();
    assert_eq!(names, ["notes.txt", "solution.json", "trajectory.csv"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plot_leaves_no_stale_figure() {
    let dir = scratch("plot");
    let full = dir.join("full");
    let bare = dir.join("bare");
    let figures = dir.join("figures");
    for (out, extra) in [(&full, None), (&bare, Some("--no-structure"))] {
        let mut args = vec!["transcribe", PROBLEM, "--quiet", "--no-figures"];
        args.extend(extra);
        args.extend(["--out", out.to_str().unwrap()]);
        let run = rigid_tmin(&args);
        assert!(run.status.success(), "{}", stderr(&run));
    }
    let f = figures.to_str().unwrap();
    let plot = |solution: &Path| {
        let out = rigid_tmin(&[
            "plot",
            solution.join("solution.json").to_str().unwrap(),
            "--out",
            f,
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        String::from_utf8_lossy(&out.stdout).lines().count()
    };
    assert_eq!(plot(&full), 5);
    let drawn = plot(&bare);
    assert!(drawn < 5, "a solution without costates has fewer figures");
    let names: Vec<String> = contents(&figures).into_keys().collect();
    assert_eq!(names.len(), drawn, "{names:?}");
    assert!(!names.iter().any(|n| n == "costates.svg"), "{names:?}");
    std::fs::remove_dir_all(&dir).ok();
}
