//! Boundary arcs shot and certified by the indirect polish (issue 28, items 5 and 6): the
//! boundary law on the arc, the costates with the multiplier term `μ ∂g/∂x`, the entry
//! conditions `g = 0`, `νᵏ = 0`; the certificate's `g ≤ 0` along the extremal, `μ ≥ 0` and the
//! law within the bounds on every boundary arc. References: analytic, and the trapezoid of an
//! independent solver (CasADi + IPOPT) extrapolated in N (the problem files' `[reference]`).

#[path = "support/cli.rs"]
mod cli;
use cli::{rigid_tmin, scratch, write_file as write};

/// The JSON of `transcribe FILE --json --starts 1`, and the exit code.
fn solve(file: &str) -> (serde_json::Value, Option<i32>, String) {
    let out = rigid_tmin(&["transcribe", file, "--json", "--starts", "1"]);
    let json = serde_json::from_slice(&out.stdout).expect("JSON");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    (json, out.status.code(), stderr)
}

fn polished_time(json: &serde_json::Value) -> f64 {
    json["indirect"]["final_time"].as_f64().expect("T")
}

/// Every check of the certificate passed, and the state-constraint checks are among them.
fn certified(json: &serde_json::Value) {
    let checks = json["certificate"].as_array().expect("certificate");
    for c in checks {
        assert_eq!(c["passed"], true, "{c}");
    }
    let kinds: Vec<&str> = checks.iter().filter_map(|c| c["kind"].as_str()).collect();
    for kind in [
        "state_constraint",
        "boundary_arc",
        "boundary_multiplier",
        "boundary_bounds",
    ] {
        assert!(kinds.contains(&kind), "{kind} missing from {kinds:?}");
    }
}

#[test]
fn the_speed_limited_double_integrator_is_shot_to_its_analytic_solution() {
    // T = vmax + L/vmax = 5, junctions at vmax = 1 and L/vmax = 4 (analytic).
    for file in ["problems/constrained/di_speed_limit.toml", "bound"] {
        let file = match file {
            "bound" => {
                let text = std::fs::read_to_string("problems/constrained/di_speed_limit.toml")
                    .expect("file")
                    .replace(
                        "[path]\nconstraints = [\"v - vmax\"]",
                        "[state_bounds]\nv = { max = 1.0 }",
                    );
                write(&scratch("boundary-polish"), "bound.toml", &text)
            }
            f => f.to_string(),
        };
        let (json, code, stderr) = solve(&file);
        assert_eq!(code, Some(0), "{stderr}");
        certified(&json);
        let t = polished_time(&json);
        assert!((t - 5.0).abs() < 1e-12, "{t}");
        let times: Vec<f64> = json["indirect"]["switching_times"]["u"]
            .as_array()
            .expect("times")
            .iter()
            .map(|v| v.as_f64().expect("number"))
            .collect();
        assert_eq!(times.len(), 2);
        assert!(
            (times[0] - 1.0).abs() < 1e-10 && (times[1] - 4.0).abs() < 1e-10,
            "{times:?}"
        );
    }
}

#[test]
fn the_seed_arm_with_a_speed_limit_on_each_channel_is_certified_at_the_independent_optimum() {
    // IPOPT on the trapezoid, N = 100 … 6400, extrapolated: 3.9893550 ± 2e-7 (p1 ≥ -0.8, the
    // channel of u1) and 3.9072926 ± 5e-7 (q2' ≤ 0.5, the channel of the singular u2).
    for (file, want, tolerance) in [
        ("problems/constrained/seed2_speed_u1.toml", 3.9893550, 2e-7),
        ("problems/constrained/seed2_speed_u2.toml", 3.9072926, 5e-7),
    ] {
        let (json, code, stderr) = solve(file);
        assert_eq!(code, Some(0), "{file}: {stderr}");
        certified(&json);
        let t = polished_time(&json);
        assert!(
            (t - want).abs() <= tolerance,
            "{file}: T = {t}, IPOPT {want}"
        );
    }
}

#[test]
fn a_boundary_arc_with_two_controls_in_its_law_is_refused_by_name() {
    // omega1 - 0.5 of the two-link arm: omega1' holds both torques, the law fixes only a
    // combination of them (analyze says so): not shot, said so, exit 1.
    let (_, code, stderr) = solve("problems/constrained/two_link_arm_speed_u1.toml");
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains(
            "has a boundary arc of omega1 - 0.5 <= 0, which the indirect polish does not shoot"
        ),
        "{stderr}"
    );
}
