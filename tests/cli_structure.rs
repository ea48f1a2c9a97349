//! The structure stage of `rigid-tmin transcribe` as a user runs it: arcs, switching times,
//! subsystem times, checks, refinement, and the comparison with the paper's Table 1.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn rigid_tmin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

fn json(args: &[&str]) -> Value {
    let out = rigid_tmin(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn arcs(v: &Value, control: &str) -> Vec<(String, Option<f64>)> {
    v["structure"]["controls"][control]
        .as_array()
        .expect("arcs")
        .iter()
        .map(|a| (a["kind"].as_str().unwrap().to_string(), a["bound"].as_f64()))
        .collect()
}

fn switches(v: &Value, control: &str) -> Vec<f64> {
    v["structure"]["switching_times"][control]
        .as_array()
        .expect("switching times")
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect()
}

fn kind(k: &str, b: Option<f64>) -> (String, Option<f64>) {
    (k.to_string(), b)
}

#[test]
fn manipulator3_structure_at_200_intervals() {
    let out_dir: PathBuf =
        std::env::temp_dir().join(format!("rigid-tmin-structure-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out_dir);
    std::fs::create_dir_all(&out_dir).unwrap();
    let v = json(&[
        "transcribe",
        "problems/manipulator3.toml",
        "--intervals",
        "200",
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(
        arcs(&v, "u1"),
        vec![kind("bang", Some(-1.0)), kind("bang", Some(1.0))]
    );
    let s1 = switches(&v, "u1");
    assert!((s1[0] - 3.1155).abs() < 0.005, "u1 switch {s1:?}");
    assert_eq!(
        arcs(&v, "u2"),
        vec![
            kind("singular", None),
            kind("bang", Some(6.0)),
            kind("bang", Some(-6.0))
        ]
    );
    let s2 = switches(&v, "u2");
    assert!((s2[0] - 2.695).abs() < 0.005, "u2 switches {s2:?}");
    assert!((s2[1] - 3.2986).abs() < 0.005, "u2 switches {s2:?}");
    assert_eq!(arcs(&v, "u3"), vec![kind("free", None)]);

    // The {q3, p3} subsystem: its own time is the analytic sqrt(8/3) up to the O(h²) error
    // of the discretisation, and it is not critical.
    let groups = v["structure"]["subsystems"].as_array().unwrap();
    let q3 = groups
        .iter()
        .find(|g| g["states"] == serde_json::json!(["q3", "p3"]))
        .expect("the {q3, p3} subsystem");
    let own = q3["final_time"].as_f64().unwrap();
    assert!((own - (8.0f64 / 3.0).sqrt()).abs() < 2e-4, "own time {own}");
    assert_eq!(q3["critical"], false);
    assert!(groups.iter().any(|g| g["critical"] == true));

    // Every check of the maximum principle passes, and the structure is stable under
    // refinement to 400 intervals.
    for c in v["structure"]["checks"].as_array().unwrap() {
        assert_eq!(c["passed"], true, "check failed: {c}");
    }
    assert_eq!(v["structure"]["refinement"]["verdict"], "stable");

    // Table 1: the costate columns agree within 0.02 after rescaling to λ1(t2) = -10, except
    // the one misprinted ν2 entry (t = 3.152, printed -0.063), which the report points out.
    let table = &v["structure"]["reference"]["table"];
    for c in table["columns"].as_array().unwrap() {
        let name = c["column"].as_str().unwrap();
        if ["lambda_q1", "nu_p1", "nu_p2"].contains(&name) {
            let dev = c["max_deviation_unflagged"].as_f64().unwrap();
            assert!(dev < 0.02, "{name}: {dev}");
        }
    }
    let costate_flags: Vec<(f64, String)> = table["flagged"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| ["lambda_q1", "nu_p1", "nu_p2"].contains(&e["column"].as_str().unwrap()))
        .map(|e| {
            (
                e["t"].as_f64().unwrap(),
                e["column"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(costate_flags, vec![(3.152, "nu_p2".to_string())]);

    // Costates on the mesh, in the paper's convention: H = λ0 + λᵀf vanishes.
    let t = v["costates"]["t"].as_array().unwrap();
    assert_eq!(t.len(), v["costates"]["nu_p1"].as_array().unwrap().len());
    assert!(v["structure"]["max_abs_hamiltonian"].as_f64().unwrap() < 1e-2);

    for file in [
        "structure.md",
        "structure.json",
        "solution.json",
        "trajectory.csv",
    ] {
        assert!(out_dir.join(file).exists(), "{file} not written");
    }
    let md = std::fs::read_to_string(out_dir.join("structure.md")).unwrap();
    assert!(md.contains("| 3.152 | nu_p2 | -0.063 |"), "{md}");
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn double_integrator_switches_once_at_its_analytic_time() {
    let v = json(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--intervals",
        "100",
        "--json",
        "--no-refine",
    ]);
    let s = switches(&v, "u");
    assert_eq!(s.len(), 1, "{s:?}");
    let exact = 1.0 + 6.0f64.sqrt() / 2.0;
    assert!((s[0] - exact).abs() < 1e-3, "switch {} vs {exact}", s[0]);
}

#[test]
fn brachistochrone_angle_is_interior_not_singular() {
    let v = json(&[
        "transcribe",
        "problems/brachistochrone.toml",
        "--intervals",
        "50",
        "--json",
        "--no-refine",
    ]);
    let arcs = v["structure"]["controls"]
        .as_object()
        .unwrap()
        .values()
        .next()
        .unwrap()
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(arcs.len(), 1, "{arcs:?}");
    assert_eq!(arcs[0]["kind"], "interior");
}

#[test]
fn normalisation_rescales_the_costates() {
    let v = json(&[
        "transcribe",
        "problems/manipulator3.toml",
        "--intervals",
        "100",
        "--json",
        "--no-refine",
        "--normalize",
        "lambda_q1(3.1155)=-10",
    ]);
    let t: Vec<f64> = serde_json::from_value(v["costates"]["t"].clone()).unwrap();
    let l: Vec<f64> = serde_json::from_value(v["costates"]["lambda_q1"].clone()).unwrap();
    let k = t.partition_point(|&x| x <= 3.1155) - 1;
    let w = (3.1155 - t[k]) / (t[k + 1] - t[k]);
    let at = (1.0 - w) * l[k] + w * l[k + 1];
    assert!((at + 10.0).abs() < 1e-9, "lambda_q1(3.1155) = {at}");
    assert!(v["structure"]["lambda0"].as_f64().unwrap() < 0.0);

    let bad = rigid_tmin(&[
        "transcribe",
        "problems/manipulator3.toml",
        "--normalize",
        "lambda_q9(1)=1",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("--normalize") && err.contains("lambda_q9"),
        "{err}"
    );
}
