//! `rigid-tmin bench`: the regression dashboard over every problem file (`--all` at small N:
//! every problem converges, is certified and meets its `[reference]`), and the benchmark of
//! one problem (convergence order of T(N) near 2, the files of `--out`).

use serde_json::Value;
use std::process::Command;

fn rigid_tmin(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn dashboard_covers_every_problem_file_and_each_meets_its_reference() {
    let (code, stdout, stderr) =
        rigid_tmin(&["bench", "--all", "problems", "--intervals", "60", "--json"]);
    assert_eq!(code, 0, "{stderr}\n{stdout}");
    let rows: Vec<Value> = serde_json::from_str(&stdout).expect("JSON");
    let mut files: Vec<String> =
        std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/problems"))
            .expect("problems/")
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|f| f.ends_with(".toml"))
            .collect();
    files.sort();
    assert_eq!(rows.len(), files.len());
    for (row, file) in rows.iter().zip(&files) {
        assert!(row["file"].as_str().unwrap().ends_with(file.as_str()));
        assert_eq!(row["intervals"], 60);
        assert!(row["failure"].is_null(), "{file}: {}", row["failure"]);
        assert_eq!(row["certified"], true, "{file}");
        let (met, total) = (
            row["reference"][0].as_u64().unwrap(),
            row["reference"][1].as_u64().unwrap(),
        );
        assert!(total > 0, "{file} has reference values");
        assert_eq!(met, total, "{file}: {}", row["reference_failures"]);
        let direct = row["direct_final_time"].as_f64().unwrap();
        let polished = row["polished_final_time"].as_f64().unwrap();
        // T(N) - T* = O(h²): 1 % at N = 60 for a file resolved on 100 intervals or fewer, in
        // proportion to (its own N / 60)² for one that needs more (the far oscillator's eight
        // arcs: 200 intervals, 3 % at N = 60).
        let path = format!("{}/problems/{file}", env!("CARGO_MANIFEST_DIR"));
        let own = rigid_tmin::problem::Problem::load(&path)
            .unwrap()
            .intervals
            .unwrap_or(100)
            .max(100) as f64;
        assert!(
            (direct - polished).abs() < 1e-2 * polished * (own / 100.0).powi(2),
            "{file}: {direct} vs {polished}"
        );
    }
}

#[test]
fn benchmark_of_the_double_integrator_converges_at_second_order_and_writes_its_files() {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-bench-{}", std::process::id()));
    let out = dir.to_string_lossy().into_owned();
    let (code, stdout, stderr) = rigid_tmin(&[
        "bench",
        "problems/double_integrator.toml",
        "--intervals",
        "25,50,100,200",
        "--polish-intervals",
        "50",
        "--out",
        &out,
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("| N | T(N) |"), "{stdout}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bench.json")).expect("bench.json"))
            .expect("JSON");
    let t_star = report["polish"]["final_time"].as_f64().unwrap();
    assert!((t_star - (1.0 + 6f64.sqrt())).abs() < 1e-10);
    let order = report["orders"]["final_time"].as_f64().unwrap();
    assert!((order - 2.0).abs() < 0.3, "order {order}");
    let meshes = report["meshes"].as_array().unwrap();
    assert_eq!(meshes.len(), 4);
    for m in meshes {
        assert!(m["error"].as_f64().unwrap() > 0.0, "T(N) lies above T*");
        assert!(m["wall_time_s"].as_f64().unwrap() > 0.0);
    }
    assert!(report["cross_check"]["difference"].as_f64().unwrap() < 1e-10);
    let svg = std::fs::read_to_string(dir.join("bench.svg")).expect("bench.svg");
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(svg.matches("class=\"series\"").count() >= 5);
    assert!(std::fs::read_to_string(dir.join("bench.md"))
        .unwrap()
        .contains("Accuracy per second"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn dashboard_goes_on_past_an_invalid_file_with_a_row_of_its_error() {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-bench-all-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("a_broken.toml"), "name = \"broken\"\n[dynamics\n").unwrap();
    std::fs::copy(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/double_integrator.toml"
        ),
        dir.join("b_double.toml"),
    )
    .unwrap();
    let d = dir.to_string_lossy().into_owned();
    let (code, stdout, stderr) = rigid_tmin(&["bench", "--all", &d, "--intervals", "40"]);
    assert_eq!(code, 2, "an unusable file is invalid input: {stderr}");
    assert!(
        stderr.contains("1 of 2 files could not be used"),
        "{stderr}"
    );
    let rows: Vec<&str> = stdout.lines().filter(|l| l.starts_with("| ")).collect();
    assert_eq!(rows.len(), 3, "header and two rows: {stdout}");
    assert!(
        rows[1].starts_with("| a_broken.toml | **not usable**: ")
            && rows[1].contains("a_broken.toml:2:"),
        "{}",
        rows[1]
    );
    assert!(
        rows[2].starts_with("| b_double.toml | double_integrator |") && rows[2].contains("pass"),
        "{}",
        rows[2]
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_mesh_too_coarse_for_the_cross_check_prints_no_nan() {
    // Without the polish of the readings on 2N that rescues a failed polish (it would take
    // the cross-check from N = 4).
    let text = std::fs::read_to_string("problems/double_integrator.toml").unwrap()
        + "\n[solver.structure.hypotheses]\nrefine_on_failure = false\n";
    let dir = std::env::temp_dir().join(format!("rigid-tmin-coarse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("double_integrator.toml");
    std::fs::write(&file, text).unwrap();
    let (code, stdout, stderr) = rigid_tmin(&["bench", file.to_str().unwrap(), "--intervals", "2"]);
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(code, 0, "{stderr}");
    assert!(!stdout.contains("NaN"), "{stdout}");
    assert!(stdout.contains("not cross-checked"), "{stdout}");
    assert!(
        !stdout.contains("No indirect polish"),
        "the pipeline's polish converged; only the cross-check failed: {stdout}"
    );
}
