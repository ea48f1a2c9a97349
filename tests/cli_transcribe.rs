//! `rigid-tmin transcribe` as a user runs it: summary, JSON, files, warm start, failures.

use std::path::PathBuf;
use std::process::Command;

fn rigid_tmin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn summary_and_progress_lines() {
    let out = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--intervals",
        "40",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let progress = String::from_utf8(out.stderr).unwrap();
    // Progress on standard error, the results alone on standard output.
    assert!(
        progress.contains("SCP   1"),
        "no progress lines:\n{progress}"
    );
    assert!(
        progress.contains("shooting LM  1"),
        "no polish progress:\n{progress}"
    );
    assert!(
        !text.contains("SCP   1") && !text.contains("shooting LM"),
        "{text}"
    );
    assert!(text.starts_with("double_integrator: converged"), "{text}");
    assert!(text.contains("converged to the discrete optimum"));
    for key in [
        "final time T",
        "iterations",
        "max defect",
        "KKT residual",
        "wall time",
    ] {
        assert!(text.contains(key), "summary lacks `{key}`:\n{text}");
    }
}

#[test]
fn json_output_and_files() {
    let dir = scratch("json");
    let out = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--intervals",
        "30",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let d = &v["direct"];
    for key in [
        "final_time",
        "intervals",
        "iterations",
        "converged",
        "max_defect",
        "kkt_residual",
        "wall_time_s",
    ] {
        assert!(d.get(key).is_some(), "direct.{key} missing");
    }
    assert_eq!(d["intervals"], 30);
    assert_eq!(d["converged"], true);
    let t = v["trajectory"]["t"].as_array().unwrap();
    assert_eq!(t.len(), 31);
    assert_eq!(v["trajectory"]["states"]["v"].as_array().unwrap().len(), 31);
    assert_eq!(
        v["trajectory"]["controls"]["u"].as_array().unwrap().len(),
        31
    );
    let tf = d["final_time"].as_f64().unwrap();
    assert!((t[30].as_f64().unwrap() - tf).abs() < 1e-12);
    assert!((tf - (1.0 + 6f64.sqrt())).abs() < 0.05);

    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("solution.json")).unwrap()).unwrap();
    assert_eq!(saved["direct"]["final_time"], d["final_time"]);
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,x,v,u"));
    assert_eq!(lines.count(), 31);
    assert!(!dir.join(".solution.json.partial").exists());

    // Warm start from the saved solution on a finer mesh.
    let warm = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--intervals",
        "60",
        "--json",
        "--guess",
        dir.join("solution.json").to_str().unwrap(),
    ]);
    assert!(warm.status.success());
    let w: serde_json::Value = serde_json::from_slice(&warm.stdout).unwrap();
    assert_eq!(w["direct"]["converged"], true);
    assert_eq!(w["direct"]["intervals"], 60);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn unreachable_target_fails_clearly_and_marks_the_iterate() {
    let dir = scratch("infeasible");
    let file = dir.join("unreachable.toml");
    std::fs::write(
        &file,
        "name = \"unreachable\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n[state_bounds]\nv = { min = 0, max = 2 }\n[initial]\nx = 1\nv = 1\n[final]\nx = 0\nv = 0\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = rigid_tmin(&[
        "transcribe",
        file.to_str().unwrap(),
        "--intervals",
        "30",
        "--quiet",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("unreachable"), "{err}");
    assert!(!err.contains("panicked"));
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("solution.json")).unwrap())
            .unwrap();
    assert_eq!(saved["direct"]["converged"], false);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn degenerate_problems_fail_with_reasons() {
    let dir = scratch("degenerate");
    // A target equal to the start (minimum time 0) is invalid input, found at validation.
    let collapse = dir.join("collapse.toml");
    std::fs::write(&collapse, "name = \"c\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 1\nv = 1\n[final]\nx = 1\nv = 1\n").unwrap();
    let out = rigid_tmin(&["transcribe", collapse.to_str().unwrap(), "--quiet"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("the target equals the start"));
    let cases = [
        (
            "domain.toml",
            "name = \"d\"\n[dynamics]\nx = \"v\"\nv = \"u + 1e-9*sqrt(x)\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 1\nv = 0\n[final]\nx = -1\nv = 0\n",
            "not finite at node",
        ),
    ];
    for (name, text, needle) in cases {
        let file = dir.join(name);
        std::fs::write(&file, text).unwrap();
        let out = rigid_tmin(&["transcribe", file.to_str().unwrap(), "--quiet"]);
        assert_eq!(out.status.code(), Some(1), "{name}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert!(err.contains(needle), "{name}: {err}");
    }
    let out = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--final-time",
        "-1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}

/// The double integrator with a `[solver]` table (the table starts on line 13).
fn with_solver(table: &str) -> String {
    format!(
        "name = \"di\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n[controls]\nu = {{ min = -1, max = 1 }}\n\
         [initial]\nx = 1.0\nv = 1.0\n[final]\nx = 0.0\nv = 0.0\n{table}"
    )
}

#[test]
fn a_solver_table_in_the_problem_file_sets_the_pipeline_and_is_checked() {
    let dir = scratch("solver-table");
    let good = dir.join("good.toml");
    std::fs::write(&good, with_solver("[solver]\nrun_polish = false\n")).unwrap();
    let out = rigid_tmin(&["transcribe", good.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        v.get("structure").is_some() && v.get("indirect").is_none(),
        "{v}"
    );
    // A settings file overrides the table key by key.
    let settings = dir.join("s.toml");
    std::fs::write(&settings, "run_polish = true\n").unwrap();
    let out = rigid_tmin(&[
        "transcribe",
        good.to_str().unwrap(),
        "--json",
        "--settings",
        settings.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v.get("indirect").is_some());
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, with_solver("[solver.direct]\nno_such = 1\n")).unwrap();
    let out = rigid_tmin(&["transcribe", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml:13:2: [solver]: unknown field `no_such`"),
        "{err}"
    );
    let out_of_range = dir.join("range.toml");
    std::fs::write(
        &out_of_range,
        with_solver("[solver.shooting]\ncollapse = -1.0\n"),
    )
    .unwrap();
    let out = rigid_tmin(&["transcribe", out_of_range.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("shooting.collapse"));
}
