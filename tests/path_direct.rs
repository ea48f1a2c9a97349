//! Path constraints in the direct stage (issue 28, item 3): `g(X_k) ≤ 0` at every node as
//! rows of the transcription with slacks, against the analytic optimum and the discrete
//! optimum of an independent solver (IPOPT, `tests/reference/path_constraints.toml`), and the
//! same limit written as a state bound.

#[path = "support/cli.rs"]
mod cli;
use cli::{rigid_tmin, scratch, write_file as write};
use rigid_tmin::direct::{
    solve_direct, ControlGuess, DirectOptions, DirectSolution, DirectStatus, ScpSettings, Silent,
};
use rigid_tmin::model::Model;
use rigid_tmin::problem::Problem;

const SPEED_LIMIT: &str = "problems/constrained/di_speed_limit.toml";

fn load(path: &str) -> Problem {
    Problem::load(&format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).expect("valid problem")
}

/// IPOPT's discrete optimum of `problem` at N.
fn reference(problem: &str, intervals: usize) -> f64 {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/path_constraints.toml"
    );
    let table: toml::Table =
        toml::from_str(&std::fs::read_to_string(path).expect("reference file")).expect("TOML");
    table[problem]["final_time"][&intervals.to_string()]
        .as_float()
        .unwrap_or_else(|| panic!("no reference for {problem} at N = {intervals}"))
}

/// The plain discrete problem (no control-variation penalty, as IPOPT solved it).
fn solve(problem: &Problem, intervals: usize) -> DirectSolution {
    let options = DirectOptions {
        intervals,
        settings: ScpSettings {
            control_variation_weight: 0.0,
            ..ScpSettings::default()
        },
        guess: None,
        final_time: None,
        controls: ControlGuess::Zero,
    };
    let model = Model::new(problem);
    let s = solve_direct(problem, &model, &options, &mut Silent).expect("valid options");
    assert_eq!(s.status, DirectStatus::Converged, "{}", s.status.describe());
    assert!(s.kkt_residual <= 1e-9, "KKT residual {}", s.kkt_residual);
    assert!(s.max_defect <= 1e-9, "max defect {}", s.max_defect);
    s
}

#[test]
fn a_speed_limit_is_met_at_the_independent_discrete_optimum() {
    let problem = load(SPEED_LIMIT);
    let mut errors = Vec::new();
    for n in [50, 100, 200] {
        let s = solve(&problem, n);
        let t = s.trajectory.final_time;
        let want = reference("di_speed_limit", n);
        assert!((t - want).abs() <= 1e-9, "N = {n}: T = {t}, IPOPT {want}");
        // Every node within the limit: v ≤ vmax = 1.
        assert!(s.path_violation <= 1e-12, "max g = {}", s.path_violation);
        let vmax = s.trajectory.states.iter().fold(0.0f64, |m, x| m.max(x[1]));
        assert!(vmax <= 1.0 + 1e-12, "max v = {vmax}");
        // The multipliers are densities ≥ 0, positive on the boundary arc [1, 4] only.
        // The trapezoid's alternate from node to node along the arc (a null mode of the
        // discrete adjoint: u_k inside its bounds makes λ_v of neighbouring intervals
        // cancel), so neighbours are averaged: μ = λ_x = 1/vmax there (analytic, H = 0).
        let mu: Vec<f64> = s.path_multipliers.iter().map(|m| m[0]).collect();
        assert!(mu.iter().all(|&m| m >= -1e-12), "{mu:?}");
        let at = |t: f64| (t / s.trajectory.final_time * n as f64).round() as usize;
        let (mid, before) = (at(2.5), at(0.5));
        let mean = 0.5 * (mu[mid] + mu[mid + 1]);
        assert!(
            (mean - 1.0).abs() <= 2e-2,
            "N = {n}: mean μ at t = 2.5 is {mean}"
        );
        assert!(mu[before].abs() <= 1e-9, "μ at t = 0.5 is {}", mu[before]);
        errors.push(t - 5.0);
    }
    // Against the analytic T = vmax + L/vmax = 5: second order in h.
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!((3.5..=4.5).contains(&ratio), "errors {errors:?}");
    }
}

#[test]
fn a_state_bound_and_the_same_path_constraint_have_one_discrete_optimum() {
    let text = std::fs::read_to_string(format!("{}/{SPEED_LIMIT}", env!("CARGO_MANIFEST_DIR")))
        .expect("file");
    let bounded = text.replace(
        "[path]\nconstraints = [\"v - vmax\"]",
        "[state_bounds]\nv = { max = 1.0 }",
    );
    assert_ne!(bounded, text);
    let as_bound = Problem::parse("bounded.toml", &bounded).expect("valid");
    let as_path = load(SPEED_LIMIT);
    let (a, b) = (solve(&as_bound, 100), solve(&as_path, 100));
    let (ta, tb) = (a.trajectory.final_time, b.trajectory.final_time);
    assert!((ta - tb).abs() <= 1e-10, "bound {ta}, path {tb}");
    // (Not the states: along the arc the discrete optimum is not unique — the nodes' speeds
    // may alternate below the limit at the same T.)
    for s in [&a, &b] {
        assert!(s.trajectory.states.iter().all(|x| x[1] <= 1.0 + 1e-12));
    }
}

#[test]
fn transcribe_reports_the_path_constraints_of_the_direct_solution() {
    let dir = scratch("path-direct");
    let file = write(
        &dir,
        "di.toml",
        &std::fs::read_to_string(format!("{}/{SPEED_LIMIT}", env!("CARGO_MANIFEST_DIR")))
            .expect("file"),
    );
    let out = rigid_tmin(&["transcribe", &file, "--no-structure", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let path = &json["direct"]["path_constraints"];
    assert_eq!(path["constraints"][0], "v - vmax");
    assert_eq!(
        path["multipliers"]["v - vmax"].as_array().map(Vec::len),
        Some(101)
    );
    assert!(path["max_violation"].as_f64().expect("number") <= 1e-12);
    // A catalogue problem's JSON has no such key.
    let out = rigid_tmin(&["transcribe", "problems/double_integrator.toml", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert!(json["direct"].get("path_constraints").is_none());
}

/// A wall no admissible motion respects: from x = 0 at speed 1 toward the wall at 0.3, full
/// braking (u = −1) still travels v²/2 = 0.5 (analytic), so x ≤ 0.3 cannot hold. Without the
/// wall the optimum (u = −1, then +1) reaches x = 0.5 at t = 1, T = 1 + √2.
#[test]
fn a_limit_no_motion_meets_is_reported_infeasible_with_its_name() {
    let dir = scratch("path-infeasible");
    let file = write(
        &dir,
        "wall.toml",
        "name = \"wall\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n\
         [initial]\nx = 0.0\nv = 1.0\n[final]\nx = 0.0\nv = 0.0\n[path]\nconstraints = [\"x - 0.3\"]\n\
         [transcription]\nintervals = 50\n",
    );
    let out = rigid_tmin(&["transcribe", &file]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("infeasible: no motion meeting the state constraints"),
        "{stderr}"
    );
    // The relaxed motion's x peaks near 0.5: the wall is crossed by about 0.2.
    assert!(stderr.contains("x - 0.3 <= 0 (crossed by 0.19"), "{stderr}");
    assert!(
        stderr.contains("a limit of x - 0.3 <= 0 must give"),
        "{stderr}"
    );
    // No portfolio: no start changes a constraint that admits no motion.
    assert!(!stderr.contains("portfolio"), "{stderr}");
    let out = rigid_tmin(&["transcribe", &file, "--json", "--no-structure"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let why = &json["direct"]["infeasible_state_constraints"];
    assert_eq!(why["constraints"][0]["constraint"], "x - 0.3 <= 0");
    let relaxed = why["relaxed_time"].as_f64().expect("number");
    assert!((relaxed - (1.0 + 2f64.sqrt())).abs() < 1e-2, "{relaxed}");
    let crossed = why["constraints"][0]["relaxed_violation"]
        .as_f64()
        .expect("number");
    assert!((crossed - 0.2).abs() < 1e-2, "{crossed}");
    // A state bound is named as written.
    let bounded = write(
        &dir,
        "bound.toml",
        "name = \"bound\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n\
         [initial]\nx = 0.0\nv = 1.0\n[final]\nx = 0.0\nv = 0.0\n[state_bounds]\nx = { max = 0.3 }\n\
         [transcription]\nintervals = 50\n",
    );
    let out = rigid_tmin(&["transcribe", &bounded]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("x <= 0.3 (crossed by 0.19"), "{stderr}");
}
