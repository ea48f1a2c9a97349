//! Tests of the consistency checks of a saved solution (included from `read_solution.rs`).

use super::*;
use serde_json::{json, Value};

/// A minimal consistent solution: three nodes to T = 2, with costates on a finer mesh to
/// T = 2.5 and an extremal whose grid repeats its phase boundary.
fn sample() -> Value {
    json!({
        "problem": "p",
        "direct": {"final_time": 2.0, "intervals": 2, "iterations": 1, "converged": true,
            "status": "converged", "max_defect": 0.0, "kkt_residual": 0.0, "wall_time_s": 0.0,
            "final_mesh_iterations": 1, "conic_iterations": 1, "meshes": [2]},
        "trajectory": {"t": [0.0, 1.0, 2.0], "states": {"x": [1.0, 0.5, 0.0]},
            "controls": {"u": [-1.0, -1.0, 1.0]}},
        "defect_multipliers": {"x": [0.0, 0.0]},
        "costates": {"t": [0.0, 0.5, 2.5], "lambda_x": [1.0, null, 1.0]},
        "indirect": {"converged": true, "reason": "converged", "final_time": 2.0,
            "switching_times": {}, "arcs": {}, "residual": 0.0, "newton_iterations": 0,
            "wall_time_s": 0.0, "unknowns": 2, "conditions": 2, "shot_states": ["x"],
            "free_controls": [], "repairs": [], "condition_residuals": [],
            "integrator": {"rtol": 1e-12, "steps": 1, "rejected": 0, "evaluations": 1},
            "iterations": []},
        "indirect_trajectory": {"t": [0.0, 1.0, 1.0, 2.0], "states": {"x": [1.0, 0.5, 0.5, 0.0]},
            "costates": {"lambda_x": [1.0, 1.0, 1.0, 1.0]}, "controls": {"u": [-1.0, -1.0, 1.0, 1.0]},
            "switching_functions": {"u": [1.0, 0.0, 0.0, -1.0]}, "hamiltonian": [0.0, 0.0, 0.0, 0.0]},
    })
}

/// A change of the sample.
type Edit = Box<dyn FnOnce(&mut Value)>;

fn report(v: &Value) -> SolutionReport {
    crate::report::read::from_json(&v.to_string()).unwrap_or_else(|e| panic!("{e}"))
}

fn complaint(edit: impl FnOnce(&mut Value), purpose: SolutionUse) -> String {
    let mut v = sample();
    edit(&mut v);
    match check_solution(&report(&v), purpose) {
        Ok(()) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_consistent_solution_passes_for_both_uses() {
    let r = report(&sample());
    assert_eq!(check_solution(&r, SolutionUse::Figures), Ok(()));
    assert_eq!(check_solution(&r, SolutionUse::Guess), Ok(()));
}

#[test]
fn every_disagreement_is_named_by_its_field() {
    let figures = SolutionUse::Figures;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|v| v["trajectory"]["t"] = json!([0.0, 1.5, 1.0, 2.0])),
            "`trajectory.t` is not increasing (t[2] = 1 after t[1] = 1.5)",
        ),
        (
            Box::new(|v| v["trajectory"]["t"] = json!([0.0, 1.0, 1.0])),
            "`trajectory.t` is not increasing (t[2] = 1 after t[1] = 1)",
        ),
        (
            Box::new(|v| v["trajectory"]["t"] = json!([-1.0, 0.0, 2.0])),
            "`trajectory.t` starts at -1, not at 0",
        ),
        (
            Box::new(|v| v["trajectory"]["t"] = json!([0.0, 1.0, 1.9])),
            "`trajectory.t` ends at 1.9, not at the final time `direct.final_time` = 2",
        ),
        (
            Box::new(|v| v["direct"]["final_time"] = json!(-2.0)),
            "`direct.final_time` is -2: a final time must be a positive finite number",
        ),
        (
            Box::new(|v| v["direct"]["final_time"] = Value::Null),
            "`direct.final_time` is null: a final time must be a positive finite number",
        ),
        (
            Box::new(|v| v["trajectory"]["t"] = json!([0.0])),
            "`trajectory.t` has 1 node(s): a solution has at least 2 (t = 0 and t = T)",
        ),
        (
            Box::new(|v| v["trajectory"]["states"]["x"] = json!([1.0, 0.5])),
            "`trajectory.states.x` has 2 values where `trajectory.t` has 3",
        ),
        (
            Box::new(|v| v["trajectory"]["controls"]["u"][1] = Value::Null),
            "`trajectory.controls.u` is not finite at node 1 (null in the file)",
        ),
        (
            Box::new(|v| v["trajectory"]["t"][1] = Value::Null),
            "`trajectory.t` is not finite at node 1 (null in the file)",
        ),
        (
            Box::new(|v| v["costates"]["lambda_x"] = json!([1.0])),
            "`costates.lambda_x` has 1 values where `costates.t` has 3",
        ),
        (
            Box::new(|v| v["indirect_trajectory"]["t"] = json!([0.0, 1.0, 0.5, 2.0])),
            "`indirect_trajectory.t` is not increasing (t[2] = 0.5 after t[1] = 1)",
        ),
        (
            Box::new(|v| v["indirect_trajectory"]["hamiltonian"] = json!([0.0])),
            "`indirect_trajectory.hamiltonian` has 1 values where `indirect_trajectory.t` has 4",
        ),
        (
            Box::new(|v| v["indirect"]["final_time"] = json!(3.0)),
            "`indirect_trajectory.t` ends at 2, not at the final time `indirect.final_time` = 3",
        ),
    ];
    for (edit, expected) in cases {
        assert_eq!(complaint(edit, figures), expected);
    }
}

#[test]
fn a_guess_is_checked_on_its_trajectory_alone() {
    let guess = SolutionUse::Guess;
    let reversed = complaint(|v| v["trajectory"]["t"] = json!([2.0, 1.0, 0.0]), guess);
    assert_eq!(
        reversed,
        "`trajectory.t` is not increasing (t[1] = 1 after t[0] = 2)"
    );
    // The figures' series are not the guess's concern, nor are the values of the states
    // (checked where the problem's states are taken, naming the guess).
    let mut v = sample();
    v["costates"]["lambda_x"] = json!([1.0]);
    v["trajectory"]["states"]["x"][1] = Value::Null;
    assert_eq!(check_solution(&report(&v), guess), Ok(()));
}

#[test]
fn rounding_of_the_ends_is_accepted() {
    let mut v = sample();
    v["trajectory"]["t"] = json!([1e-16, 1.0, 2.0 * (1.0 + 1e-15)]);
    assert_eq!(check_solution(&report(&v), SolutionUse::Figures), Ok(()));
}

#[test]
fn a_file_that_is_not_a_solution_names_its_missing_field() {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-read-solution-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("solution.json");
    let mut v = sample();
    v["trajectory"].as_object_mut().unwrap().remove("t");
    std::fs::write(&file, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    let e = read_solution(&file, SolutionUse::Figures).unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(e, SolutionFileError::NotASolution { .. }),
        "{text}"
    );
    assert!(text.contains("solution.json:"), "{text}");
    assert!(
        text.ends_with(
            "not a solution written by rigid-tmin transcribe: `trajectory.t` is missing"
        ),
        "{text}"
    );
    let e = read_solution(&dir.join("absent.json"), SolutionUse::Guess).unwrap_err();
    assert!(e.to_string().contains("absent.json: cannot read it"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
