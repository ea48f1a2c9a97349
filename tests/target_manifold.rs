//! Target manifolds, `[final] constraints = [...]`: the final state free on `g(x(T)) = 0`.
//!
//! `problems/circle_target.toml` (rest at (2, 2) to rest on the unit circle, box-bounded
//! planar double integrator) has the analytic minimum time `T = 2 sqrt(2 - sqrt(2)/2)`, switches
//! at T/2 and the final point `(1/√2, 1/√2)` (derivation in the file). The direct stage meets the
//! constraint as a nonlinear terminal row, the polish shoots with the multiplier among the
//! unknowns, and the certificate checks `g(x(T)) = 0` and `λ(T) ∈ span ∇g` afresh.

#[path = "support/cli.rs"]
mod cli;

use cli::{certified, rigid_tmin, scratch, transcribe_json};
use rigid_tmin::model::Model;
use rigid_tmin::problem::Problem;

const CIRCLE: &str = include_str!("../problems/circle_target.toml");

fn analytic_time() -> f64 {
    2.0 * (2.0 - std::f64::consts::SQRT_2 / 2.0).sqrt()
}

fn last(v: &serde_json::Value) -> f64 {
    v.as_array()
        .and_then(|a| a.last())
        .and_then(|x| x.as_f64())
        .expect("a number array")
}

#[test]
fn the_circle_target_is_reached_in_the_analytic_time_and_certified() {
    let v = transcribe_json("problems/circle_target.toml", &[]);
    let manifold = &v["direct"]["target_manifold"];
    assert!(
        manifold["max_violation"].as_f64().unwrap() < 1e-12,
        "{manifold}"
    );
    assert_eq!(manifold["multipliers"].as_array().unwrap().len(), 1);
    // The trapezoid's O(h) bang-bang error at N = 100.
    let direct_time = v["direct"]["final_time"].as_f64().unwrap();
    assert!(
        (direct_time - analytic_time()).abs() < 1e-3,
        "{direct_time}"
    );
    assert!(certified(&v), "{}", v["certificate"]);
    let kinds: Vec<&str> = v["certificate"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["kind"].as_str())
        .collect();
    assert!(kinds.contains(&"target_manifold") && kinds.contains(&"manifold_transversality"));
    let indirect = &v["indirect"];
    let t = indirect["final_time"].as_f64().unwrap();
    assert!(
        (t - analytic_time()).abs() < 1e-12,
        "T = {t:.15} against {:.15}",
        analytic_time()
    );
    for u in ["ux", "uy"] {
        let switches = indirect["switching_times"][u].as_array().unwrap();
        assert_eq!(switches.len(), 1);
        assert!((switches[0].as_f64().unwrap() - t / 2.0).abs() < 1e-12);
    }
    let path = &v["indirect_trajectory"];
    let (x, y) = (last(&path["states"]["x"]), last(&path["states"]["y"]));
    let r = std::f64::consts::FRAC_1_SQRT_2;
    assert!((x - r).abs() < 1e-12 && (y - r).abs() < 1e-12, "({x}, {y})");
    // λ(T) = μ ∇g = 2 μ (x, y).
    let mu = indirect["terminal_multipliers"][0].as_f64().unwrap();
    let (lx, ly) = (
        last(&path["costates"]["lambda_x"]),
        last(&path["costates"]["lambda_y"]),
    );
    assert!((lx - 2.0 * mu * x).abs() < 1e-12 && (ly - 2.0 * mu * y).abs() < 1e-12);
}

#[test]
fn the_circle_target_does_not_depend_on_the_units() {
    // Lengths in centimetres: the circle of radius 100, the bounds ×100; T is the same.
    let text = CIRCLE
        .replace("x = 2.0\ny = 2.0", "x = 200.0\ny = 200.0")
        .replace("\"x^2 + y^2 - 1\"]", "\"x^2 + y^2 - 10000\"]")
        .replace("min = -1, max = 1", "min = -100, max = 100");
    let path = scratch("manifold-units").join("circle_cm.toml");
    std::fs::write(&path, text).unwrap();
    let v = transcribe_json(path.to_str().unwrap(), &[]);
    let base = transcribe_json("problems/circle_target.toml", &[]);
    let (a, b) = (
        v["direct"]["final_time"].as_f64().unwrap(),
        base["direct"]["final_time"].as_f64().unwrap(),
    );
    assert!((a - b).abs() < 1e-9 * b, "{a} against {b}");
    assert!(certified(&v));
    let t = v["indirect"]["final_time"].as_f64().unwrap();
    assert!((t - analytic_time()).abs() < 1e-10, "{t}");
}

#[test]
fn the_straight_line_starts_on_the_manifold() {
    let problem = Problem::parse("circle_target.toml", CIRCLE).expect("parses");
    let model = Model::new(&problem);
    let end = model.target_point(&problem);
    let r = std::f64::consts::FRAC_1_SQRT_2;
    assert!((end[0] - r).abs() < 1e-12 && (end[1] - r).abs() < 1e-12);
    assert_eq!(&end[2..], &[0.0, 0.0]);
}

#[test]
fn analyze_prints_the_transversality_conditions() {
    let out = rigid_tmin(&["analyze", "problems/circle_target.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("x^2 + y^2 - 1 = 0 at t = T    [multiplier mu_1]"),
        "{text}"
    );
    assert!(text.contains("lambda_x(T) = 2*x*mu_1"), "{text}");
    assert!(text.contains("lambda_y(T) = 2*y*mu_1"), "{text}");
    let json = rigid_tmin(&["analyze", "--json", "problems/circle_target.toml"]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("JSON");
    assert_eq!(v["final_conditions"]["constraints"][0], "x^2 + y^2 - 1");
    assert_eq!(
        v["final_conditions"]["transversality"]["lambda_x"],
        "2*x*mu_1"
    );
    assert!(v["final_conditions"]["transversality"]
        .get("lambda_vx")
        .is_none());
}

/// `transcribe` of `text` written to a file: (exit code, stderr).
fn transcribe_file(name: &str, text: &str) -> (i32, String) {
    let dir = scratch(&format!("manifold-{name}"));
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let out_dir = dir.join("out");
    let out = rigid_tmin(&[
        "transcribe",
        path.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn malformed_terminal_constraints_are_refused_with_their_place() {
    let final_table = "[final]\nvx = 0.0\nvy = 0.0\nconstraints = [\"x^2 + y^2 - 1\"]";
    assert!(CIRCLE.contains(final_table));
    // (line, message, column): the column of the offending string (16, after `constraints = [`),
    // of the name inside it, or of the array (15).
    let cases: [(&str, &str, usize); 8] = [
        ("constraints = [\"x - x\"]", "is identically zero", 16),
        (
            "constraints = [\"vx - 1\"]",
            "contradicts the fixed final state",
            16,
        ),
        ("constraints = [\"vx^2 + vy\"]", "constrains nothing", 16),
        ("constraints = [\"2\"]", "can never hold", 16),
        ("constraints = [\"x + ux\"]", "is a control", 21),
        ("constraints = [\"x + z\"]", "unknown", 21),
        ("constraints = []", "is empty", 15),
        (
            "constraints = [\"x - 1\", \"y - 1\", \"x + y - 2\"]",
            "overdetermined",
            15,
        ),
    ];
    for (i, (line, message, column)) in cases.iter().enumerate() {
        let final_new = format!("[final]\nvx = 0.0\nvy = 0.0\n{line}");
        let text = CIRCLE.replace(final_table, &final_new);
        let (code, err) = transcribe_file(&format!("bad{i}.toml"), &text);
        assert_eq!(code, 2, "{line}: {err}");
        let row = text
            .lines()
            .position(|l| l == *line)
            .map(|r| r + 1)
            .expect("the line is in the file");
        assert!(
            err.contains(&format!("bad{i}.toml:{row}:{column}: ")),
            "{line}: {err} (line {row}, column {column})"
        );
        assert!(err.contains(message), "{line}: {err}");
    }
}

#[test]
fn an_array_for_a_state_and_an_unreached_start_are_refused() {
    let final_table = "[final]\nvx = 0.0\nvy = 0.0\nconstraints = [\"x^2 + y^2 - 1\"]";
    let text = CIRCLE.replace(
        final_table,
        "[final]\nvx = [\"1\"]\nvy = 0.0\nconstraints = [\"x^2 + y^2 - 1\"]",
    );
    let (code, err) = transcribe_file("array.toml", &text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("belongs to the key `constraints`"), "{err}");
    // Starting on the circle at rest: every final condition holds at t = 0.
    let text = CIRCLE.replace("x = 2.0\ny = 2.0", "x = 0.6\ny = 0.8");
    let (code, err) = transcribe_file("met.toml", &text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("the target equals the start"), "{err}");
}

#[test]
fn a_fixed_final_coordinate_written_as_a_constraint_gives_the_same_time() {
    // Mechanics form: the seed with q1(T) = 2 given as the constraint q1 - 2 = 0 instead.
    let seed = std::fs::read_to_string("problems/manipulator3.toml").unwrap();
    let fixed = "[final]\nq1 = 2.0\n";
    assert!(seed.contains(fixed));
    let text = seed.replace(fixed, "[final]\nconstraints = [\"q1 - 2\"]\n");
    let path = scratch("manifold-seed").join("seed.toml");
    std::fs::write(&path, text).unwrap();
    let v = transcribe_json(path.to_str().unwrap(), &[]);
    let base = transcribe_json("problems/manipulator3.toml", &[]);
    assert!(certified(&v), "{}", v["certificate"]);
    let (a, b) = (
        v["indirect"]["final_time"].as_f64().unwrap(),
        base["indirect"]["final_time"].as_f64().unwrap(),
    );
    assert!((a - b).abs() < 1e-12 * b, "{a} against {b}");
    // λ_q1(T) = μ: the direct and the polished multiplier agree in sign and size.
    let direct = v["direct"]["target_manifold"]["multipliers"][0]
        .as_f64()
        .unwrap();
    let polished = v["indirect"]["terminal_multipliers"][0].as_f64().unwrap();
    assert!(
        (direct - polished).abs() < 1e-2 * polished.abs(),
        "{direct} against {polished}"
    );
}

#[test]
fn a_constraint_undefined_at_the_start_is_accepted() {
    // ∂/∂x sqrt(x² + y²) is not finite at the origin, but g is evaluated at x(T) only.
    let text = CIRCLE
        .replace("x = 2.0\ny = 2.0", "x = 0.0\ny = 0.0")
        .replace("\"x^2 + y^2 - 1\"]", "\"sqrt(x^2 + y^2) - 1\"]");
    assert!(Problem::parse("origin.toml", &text).is_ok());
}
