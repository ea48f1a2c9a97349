//! Outcomes the command line must state plainly: equal subsystem times make every subsystem
//! critical (no control is free); a polish that does not converge exits 1 and its shooting
//! point is neither tabulated nor drawn; a failed structure stage keeps the direct result.

use std::path::PathBuf;
use std::process::{Command, Output};

fn rigid_tmin(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("rigid-tmin-outcome-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn two_subsystems_with_equal_times_are_both_critical_and_both_shot() {
    let dir = scratch("tie");
    let file = dir.join("tie.toml");
    std::fs::write(
        &file,
        "name = \"tie\"\n[dynamics]\nx = \"v\"\nv = \"u\"\ny = \"w\"\nw = \"z\"\n[controls]\nu = { min = -1, max = 1 }\nz = { min = -1, max = 1 }\n[initial]\nx = 1\nv = 0\ny = 1\nw = 0\n[final]\nx = 0\nv = 0\ny = 0\nw = 0\n",
    )
    .unwrap();
    let out = rigid_tmin(&[
        "transcribe",
        file.to_str().unwrap(),
        "--json",
        "--quiet",
        "--no-refine",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for g in v["structure"]["subsystems"].as_array().unwrap() {
        assert_eq!(g["critical"], true, "{g}");
    }
    assert!(v["indirect"]["free_controls"]
        .as_array()
        .unwrap()
        .is_empty());
    assert!((v["indirect"]["final_time"].as_f64().unwrap() - 2.0).abs() < 1e-10);
    for c in ["u", "z"] {
        let t = v["indirect"]["switching_times"][c].as_array().unwrap();
        assert_eq!(t.len(), 1);
        assert!((t[0].as_f64().unwrap() - 1.0).abs() < 1e-10);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_polish_that_does_not_converge_exits_1_and_is_not_drawn() {
    // v' = u² - 1/2 with |u| ≤ 1 on 5 intervals, started from u = +1 then -1: the discrete
    // optimum reached is too coarse to show the structure (an interior arc u = 0, then
    // bang(-1); from 6 intervals on it is found and certified) and reads bang(1) → bang(-1),
    // whose shooting has no solution. (From u = 0 the linearisation does not see u at all:
    // ∂(u² - 1/2)/∂u = 0.) The polish of the readings on 2N, which finds the structure on 10
    // intervals, is turned off here.
    let dir = scratch("unconverged");
    let file = dir.join("usq.toml");
    std::fs::write(
        &file,
        "name = \"usq\"\n[dynamics]\nx = \"v\"\nv = \"u^2 - 0.5\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 1\nv = 0\n[final]\nx = 0\nv = 0\n[solver.structure.hypotheses]\nrefine_on_failure = false\n",
    )
    .unwrap();
    let (n, t) = (10, 2.9);
    let node_t: Vec<f64> = (0..=n).map(|k| t * k as f64 / n as f64).collect();
    let u: Vec<f64> = (0..=n).map(|k| if k < 9 { 1.0 } else { -1.0 }).collect();
    let (mut x, mut v) = (vec![1.0], vec![0.0]);
    for k in 0..n {
        x.push(x[k] + t / n as f64 * v[k]);
        v.push(v[k] + t / n as f64 * (u[k] * u[k] - 0.5));
    }
    let guess = serde_json::json!({
        "problem": "usq",
        "direct": {"final_time": t, "intervals": n, "iterations": 0, "converged": false,
            "status": "guess", "max_defect": 0.0, "kkt_residual": 0.0, "wall_time_s": 0.0,
            "final_mesh_iterations": 0, "conic_iterations": 0, "meshes": [n]},
        "trajectory": {"t": node_t, "states": {"x": x, "v": v}, "controls": {"u": u}},
        "defect_multipliers": {"x": vec![0.0; n], "v": vec![0.0; n]},
    });
    let guess_file = dir.join("guess.json");
    std::fs::write(&guess_file, guess.to_string()).unwrap();
    let out_dir = dir.join("out");
    let out = rigid_tmin(&[
        "transcribe",
        file.to_str().unwrap(),
        "--quiet",
        "--guess",
        guess_file.to_str().unwrap(),
        "--intervals",
        "5",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("did not converge") || err.contains("not certified"),
        "{err}"
    );
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("solution.json")).unwrap())
            .unwrap();
    assert_eq!(saved["indirect"]["converged"], false);
    assert!(!out_dir.join("indirect.csv").exists());
    assert!(saved.get("indirect_trajectory").is_none());
    let states = std::fs::read_to_string(out_dir.join("states.svg")).unwrap();
    assert!(!states.contains("(indirect)"));
    let certificate = std::fs::read_to_string(out_dir.join("certificate.md")).unwrap();
    assert!(certificate.contains("NOT CONVERGED"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_failed_structure_stage_keeps_the_direct_result_and_removes_stale_files() {
    let dir = scratch("stale");
    let out_dir = dir.join("out");
    let out_path = out_dir.to_str().unwrap();
    let first = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--quiet",
        "--no-refine",
        "--out",
        out_path,
    ]);
    assert!(first.status.success());
    assert!(out_dir.join("certificate.md").exists());
    // A normalisation far outside [0, T] makes the structure stage fail.
    let second = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--quiet",
        "--intervals",
        "50",
        "--normalize",
        "lambda_x(100) = -10",
        "--out",
        out_path,
    ]);
    assert_eq!(second.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&second.stderr).contains("structure stage failed"));
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("solution.json")).unwrap())
            .unwrap();
    assert_eq!(saved["direct"]["intervals"], 50);
    for stale in [
        "structure.md",
        "structure.json",
        "certificate.md",
        "indirect.csv",
        "costates.svg",
    ] {
        assert!(!out_dir.join(stale).exists(), "{stale} survived");
    }
    assert!(out_dir.join("states.svg").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_normalisation_by_a_costate_of_a_non_critical_subsystem_is_refused() {
    let out = rigid_tmin(&[
        "transcribe",
        "problems/manipulator3.toml",
        "--quiet",
        "--no-refine",
        "--no-polish",
        "--intervals",
        "50",
        "--normalize",
        "nu_p3(1.0) = -1",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nu_p3 belongs to the non-critical subsystem {q3, p3}"),
        "{err}"
    );
}
