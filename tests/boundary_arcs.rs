//! Boundary arcs and touch points of state constraints read from the direct solution (issue
//! 28, item 4), against the analytic structures of two problems and the active set of an
//! independent solver's solution.

#[path = "support/cli.rs"]
mod cli;
use cli::rigid_tmin;

/// The structure object of `transcribe FILE --json --starts 1`.
fn structure(file: &str) -> serde_json::Value {
    let out = rigid_tmin(&["transcribe", file, "--json", "--starts", "1"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    json["structure"].clone()
}

fn kinds(arcs: &serde_json::Value) -> Vec<String> {
    arcs.as_array()
        .expect("arcs")
        .iter()
        .map(|a| a["kind"].as_str().expect("kind").to_string())
        .collect()
}

#[test]
fn a_speed_limit_is_ridden_on_a_boundary_arc_between_two_bang_arcs() {
    // Analytic: u = +1 on [0, 1], the boundary arc v = vmax (u = 0) on [1, 4], u = -1 on [4, 5].
    let s = structure("problems/constrained/di_speed_limit.toml");
    let arcs = &s["controls"]["u"];
    assert_eq!(kinds(arcs), ["bang", "boundary", "bang"], "{arcs}");
    assert_eq!(arcs[1]["constraint"], "v - vmax <= 0");
    let times: Vec<f64> = s["switching_times"]["u"]
        .as_array()
        .expect("times")
        .iter()
        .map(|t| t.as_f64().expect("number"))
        .collect();
    assert_eq!(times.len(), 2);
    assert!(
        (times[0] - 1.0).abs() < 1e-2 && (times[1] - 4.0).abs() < 1e-2,
        "{times:?}"
    );
    // Read as a boundary arc, not as a singular one: no Kelley check on it fails.
    assert_eq!(s["all_checks_passed"], true, "{}", s["checks"]);
    assert!(s.get("touch_points").is_none());
}

#[test]
fn an_obstacle_passed_at_its_top_is_a_touch_point() {
    // Analytic: uy = +1, -1, +1 switching at T/4 and 3T/4, the disc touched at its top at
    // t = T/2 = 2 sqrt(1.3) = 2.2803509 (problems/constrained/point_obstacle.toml).
    let s = structure("problems/constrained/point_obstacle.toml");
    assert_eq!(kinds(&s["controls"]["uy"]), ["bang", "bang", "bang"]);
    assert!(!kinds(&s["controls"]["ux"]).contains(&"boundary".to_string()));
    let touch = &s["touch_points"][0];
    assert_eq!(touch["constraint"], "r^2 - (x - cx)^2 - (y - cy)^2 <= 0");
    let t = touch["time"].as_f64().expect("number");
    assert!((t - 2.0 * 1.3f64.sqrt()).abs() < 5e-3, "{t}");
}

#[test]
fn a_joint_speed_limit_of_the_arm_is_a_boundary_arc_where_the_independent_solver_rides_it() {
    // CasADi + IPOPT on the same trapezoid at N = 1600: omega1 - omega2 - 1.2 <= 0 active on
    // [2.4451, 2.7802] (first and last active node); u2 is the control that follows the law.
    let s = structure("problems/constrained/two_link_arm_speed_u2.toml");
    let arcs = s["controls"]["u2"].as_array().expect("arcs").clone();
    let boundary: Vec<&serde_json::Value> =
        arcs.iter().filter(|a| a["kind"] == "boundary").collect();
    assert_eq!(boundary.len(), 1, "{arcs:?}");
    let (start, end) = (
        boundary[0]["start"].as_f64().expect("number"),
        boundary[0]["end"].as_f64().expect("number"),
    );
    assert!(
        (start - 2.4451).abs() < 1e-2 && (end - 2.7802).abs() < 1e-2,
        "[{start}, {end}]"
    );
    assert!(!kinds(&s["controls"]["u1"]).contains(&"boundary".to_string()));
}
