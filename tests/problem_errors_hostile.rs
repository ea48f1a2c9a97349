//! Hostile and careless problem files (issue 15): derivatives that swell, derivatives not
//! finite at the start, names that collide with output columns, a target already met, numbers
//! that overflow or are not numbers, and many parameters.

#[path = "support/problem_text.rs"]
mod problem_text;

use problem_text::*;
use rigid_tmin::problem::Problem;
use std::time::Instant;

/// A double integrator whose `v' = rhs`, from (x, v) = (1, 0) to the target `final`.
fn with_rhs(rhs: &str, fin: &str) -> String {
    format!(
        "name = \"hostile\"\n[dynamics]\nx = \"v\"\nv = \"{rhs}\"\n[controls]\nu = {{ min = -1, max = 1 }}\n[initial]\nx = 1.0\nv = 0.0\n[final]\n{fin}\n"
    )
}

fn product(n: usize) -> String {
    let factors: Vec<String> = (1..=n)
        .map(|k| format!("(1+{:.2}*x)", 0.01 * k as f64))
        .collect();
    format!("u*{}", factors.join("*"))
}

#[test]
fn derivatives_that_swell_are_rejected_quickly_and_named() {
    let start = Instant::now();
    let e = rejects(
        &with_rhs(&product(299), "x = 0.0\nv = 0.0"),
        Some((4, 5)),
        "dynamics[v] is too large to differentiate: its second derivatives grow past 2000000 nodes",
    );
    assert!(start.elapsed().as_secs_f64() < 20.0, "{e}");
    // A product of 40 factors is far below the limit and validates.
    Problem::parse("ok.toml", &with_rhs(&product(40), "x = 0.0\nv = 0.0")).unwrap();
}

#[test]
fn analyze_of_a_swelling_file_exits_2() {
    let path = std::env::temp_dir().join(format!("rigid-tmin-product-{}.toml", std::process::id()));
    std::fs::write(&path, with_rhs(&product(399), "x = 0.0\nv = 0.0")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .arg("analyze")
        .arg(&path)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("too large to differentiate"), "{err}");
}

#[test]
fn a_derivative_not_finite_at_the_initial_state_is_rejected() {
    rejects(
        &with_rhs("u + sqrt(x - 1)", "x = 2.0\nv = 0.0"),
        Some((4, 5)),
        "the derivative of dynamics[v] with respect to x is not finite (inf) at the initial state (x = 1, v = 0) with the controls at the middle of their bounds: the direct solve needs ∂f/∂x and ∂f/∂u there (division by zero)",
    );
    // sqrt(x) itself is fine at x = 1.
    Problem::parse("ok.toml", &with_rhs("u + sqrt(x)", "x = 2.0\nv = 0.0")).unwrap();
}

#[test]
fn output_column_names_are_reserved_for_states_and_controls() {
    let state_t = "name = \"n\"\n[dynamics]\nt = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nt = 0\n[final]\nt = 1\n";
    rejects(
        state_t,
        Some((3, 1)),
        "`t` is reserved for an output column (t the time, T the final time, H Pontryagin's function); choose another name for a state",
    );
    let control_h = "name = \"n\"\n[dynamics]\nx = \"H\"\n[controls]\nH = { min = -1, max = 1 }\n[initial]\nx = 0\n[final]\nx = 1\n";
    rejects(
        control_h,
        Some((5, 1)),
        "`H` is reserved for an output column",
    );
    let lambda = "name = \"n\"\n[dynamics]\nq1 = \"u\"\nlambda_q1 = \"q1\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nq1 = 0\nlambda_q1 = 0\n[final]\nq1 = 1\n";
    rejects(lambda, Some((4, 1)), "`lambda_q1` is reserved");
    // A parameter is no output column: `T` may name one.
    let parameter = "name = \"n\"\n[parameters]\nT = 2\n[dynamics]\nx = \"T*u\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 0\n[final]\nx = 1\n";
    Problem::parse("ok.toml", parameter).unwrap();
}

#[test]
fn control_characters_in_the_name_are_escaped() {
    let text = "name = \"a\\u001b[2Jb\\nc\"\n[dynamics]\nx = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 0\n[final]\nx = 1\n";
    let p = Problem::parse("ok.toml", text).unwrap();
    assert_eq!(p.name, "a\\u{1b}[2Jb\\nc");
}

#[test]
fn a_target_equal_to_the_start_is_rejected() {
    rejects(
        &with_rhs("u", "x = 1.0"),
        Some((10, 1)),
        "the target equals the start: every state fixed in [final] already has its final value at t = 0 (x = 1), so the minimum time is 0",
    );
    rejects(
        &with_rhs("u", "x = 1.0\nv = 0"),
        Some((10, 1)),
        "(x = 1, v = 0)",
    );
    // One fixed state that differs is a real target.
    Problem::parse("ok.toml", &with_rhs("u", "x = 1.0\nv = 0.5")).unwrap();
}

#[test]
fn numbers_that_overflow_or_are_not_numbers_are_named() {
    let with_parameter = |value: &str| {
        format!("name = \"n\"\n[parameters]\na = {value}\n[dynamics]\nx = \"a*u\"\n[controls]\nu = {{ min = -1, max = 1 }}\n[initial]\nx = 0\n[final]\nx = 1\n")
    };
    for overflow in ["\"2^2^2^2^2^2^2\"", "\"1e300*1e300\"", "\"exp(1000)\""] {
        rejects(
            &with_parameter(overflow),
            Some((3, 5)),
            "parameter `a` is not a finite number (it evaluates to inf: overflow",
        );
    }
    rejects(
        &with_parameter("\"1/0\""),
        Some((3, 5)),
        "(it evaluates to inf: division by zero)",
    );
    rejects(
        &with_parameter("\"sqrt(-1)\""),
        Some((3, 5)),
        "(it evaluates to NaN: a value outside a function's domain)",
    );
    rejects(
        &with_parameter("1979-05-27T07:32:00Z"),
        Some((3, 5)),
        "invalid type: date-time `1979-05-27T07:32:00Z`, expected a number or an expression string",
    );
    rejects(
        &with_parameter("99999999999999999999999999999"),
        Some((3, 5)),
        "is too large for a TOML integer",
    );
    // Large values in messages keep a bounded length.
    let e = rejects(
        &with_rhs("u", "x = 1e300\nv = 0.0")
            .replace("[final]", "[state_bounds]\nx = { max = 2 }\n[final]"),
        Some((13, 5)),
        "final.x = 1e300 lies outside state_bounds.x = [-inf, 2]",
    );
    assert!(e.message.len() < 200, "{}", e.message);
}

#[test]
fn many_parameters_validate_in_linear_time() {
    let mut text = String::from("name = \"n\"\n[parameters]\np0 = 1.0\n");
    for k in 1..80_000 {
        text.push_str(&format!("p{k} = \"p{} + 1\"\n", k - 1));
    }
    text.push_str("[dynamics]\nx = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 0\n[final]\nx = 1\n");
    let start = Instant::now();
    let p = Problem::parse("ok.toml", &text).unwrap();
    assert_eq!(p.parameters.len(), 80_000);
    assert_eq!(p.parameters[79_999].value, 80_000.0);
    // Quadratic validation took over a minute; linear takes well under a second.
    assert!(start.elapsed().as_secs_f64() < 15.0);
}
