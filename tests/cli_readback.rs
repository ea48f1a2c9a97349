//! The tool reads the files it writes: a solution with non-finite values (JSON `null`) is
//! drawn by `plot` and, where the guess needs no such value, used by `--guess`; a guess whose
//! trajectory is not finite is refused naming the field, not with a serde type error.

use rigid_tmin::report::direct::SolutionReport;
use std::path::Path;

#[path = "support/cli.rs"]
mod cli;
use cli::{rigid_tmin, scratch};

const PROBLEM: &str = "problems/double_integrator.toml";

/// A solved double integrator's report.
fn solved(dir: &Path) -> SolutionReport {
    let out = rigid_tmin(&[
        "transcribe",
        PROBLEM,
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(dir.join("solution.json")).unwrap()).unwrap()
}

fn write(report: &SolutionReport, path: &Path) {
    let json = serde_json::to_string_pretty(report).unwrap();
    assert!(
        json.contains("null"),
        "serde_json writes non-finite numbers as null"
    );
    std::fs::write(path, json).unwrap();
}

#[test]
fn a_solution_with_non_finite_values_is_plotted_and_used_as_a_guess() {
    let dir = scratch("nan");
    let mut report = solved(&dir.join("run"));
    // Non-finite where a computation can leave one: a costate, a check's value, the KKT residual.
    let costates = report.costates.as_mut().unwrap();
    costates.series.values_mut().next().unwrap()[3] = f64::NAN;
    report.direct.kkt_residual = f64::INFINITY;
    report.certificate.as_mut().unwrap()[0].value = f64::NAN;
    let file = dir.join("nan.json");
    write(&report, &file);
    let figures = dir.join("figures");
    let out = rigid_tmin(&[
        "plot",
        file.to_str().unwrap(),
        "--out",
        figures.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(figures.join("costates.svg").exists());
    let out = rigid_tmin(&[
        "transcribe",
        PROBLEM,
        "--quiet",
        "--guess",
        file.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_guess_with_a_non_finite_state_is_refused_naming_it() {
    let dir = scratch("guess");
    let mut report = solved(&dir.join("run"));
    report.trajectory.states.get_mut("v").unwrap()[5] = f64::NAN;
    let file = dir.join("bad.json");
    write(&report, &file);
    let out = rigid_tmin(&[
        "transcribe",
        PROBLEM,
        "--quiet",
        "--guess",
        file.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("`trajectory.states.v` in the guess is not finite at node 5"),
        "{stderr}"
    );
    assert!(!stderr.contains("invalid type"), "{stderr}");
    std::fs::remove_dir_all(&dir).ok();
}
