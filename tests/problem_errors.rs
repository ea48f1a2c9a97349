//! Problem files: every file in `problems/` loads and expands into a model whose reference
//! solution reaches the target; every validation rule rejects a malformed file with its place
//! (line, column) and a message naming the culprit.

use rigid_tmin::model::Model;
use rigid_tmin::problem::{Form, Problem, ProblemError, StateKind};
use std::panic;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

fn problem_path(file: &str) -> String {
    format!("{}/problems/{file}", env!("CARGO_MANIFEST_DIR"))
}

fn load(file: &str) -> Problem {
    let path = problem_path(file);
    Problem::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Parses `text` as `bad.toml`, expects an error at `location` whose message contains `needle`.
fn rejects(text: &str, location: Option<(usize, usize)>, needle: &str) -> ProblemError {
    let e = match Problem::parse("bad.toml", text) {
        Ok(_) => panic!("accepted a malformed file; expected an error containing {needle:?}"),
        Err(e) => e,
    };
    assert_eq!(e.path, "bad.toml");
    assert!(
        e.message.contains(needle),
        "message {:?} does not contain {needle:?}",
        e.message
    );
    assert_eq!(e.location, location, "wrong location for: {}", e.message);
    let shown = e.to_string();
    match location {
        Some((line, column)) => assert!(
            shown.starts_with(&format!("bad.toml:{line}:{column}: ")),
            "{shown}"
        ),
        None => assert!(shown.starts_with("bad.toml: "), "{shown}"),
    }
    e
}

/// Integrates `ẋ = f(x, u(t))` with the model by classical RK4 from `t0` over `duration`.
fn integrate(
    model: &Model,
    x: &mut [f64],
    t0: f64,
    duration: f64,
    steps: usize,
    control: &dyn Fn(f64) -> Vec<f64>,
) {
    let n = model.n_states();
    let mut ws = model.workspace();
    let mut jx = vec![0.0; model.jacobian_states.entries.len()];
    let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
    let mut rhs = |x: &[f64], t: f64| {
        let mut f = vec![0.0; n];
        model.evaluate(x, &control(t), &mut ws, &mut f, &mut jx, &mut ju);
        f
    };
    let h = duration / steps as f64;
    for k in 0..steps {
        let t = t0 + k as f64 * h;
        let at = |x: &[f64], k: &[f64], s: f64| -> Vec<f64> {
            x.iter().zip(k).map(|(a, b)| a + s * b).collect()
        };
        let k1 = rhs(x, t);
        let k2 = rhs(&at(x, &k1, h / 2.0), t + h / 2.0);
        let k3 = rhs(&at(x, &k2, h / 2.0), t + h / 2.0);
        let k4 = rhs(&at(x, &k3, h), t + h);
        for i in 0..n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/// Runs the bang-bang control of a one-control problem through its reference switching times,
/// starting at `first` (the other bound after each switch), and returns `x(T)`.
fn run_bang_bang(problem: &Problem, model: &Model, first: f64, steps_per_arc: usize) -> Vec<f64> {
    let reference = problem.reference.as_ref().expect("a reference");
    let t_final = reference.final_time.expect("a reference final time");
    let control = &problem.controls[0];
    let switches = &reference.switching_times[&control.name];
    let mut times = vec![0.0];
    times.extend(switches);
    times.push(t_final);
    let mut x = problem.initial.clone();
    let mut u = first;
    for w in times.windows(2) {
        integrate(model, &mut x, w[0], w[1] - w[0], steps_per_arc, &|_| {
            vec![u]
        });
        u = if u == control.max {
            control.min
        } else {
            control.max
        };
    }
    x
}

fn assert_reaches_target(problem: &Problem, x: &[f64], tolerance: f64) {
    for (i, target) in problem.final_state.iter().enumerate() {
        if let Some(target) = target {
            assert!(
                (x[i] - target).abs() < tolerance,
                "{}: {} ends at {} instead of {target}",
                problem.name,
                problem.states[i].name,
                x[i]
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The files in problems/
// ---------------------------------------------------------------------------------------------

#[test]
fn every_problem_file_loads_and_builds_its_model() {
    let dir = format!("{}/problems", env!("CARGO_MANIFEST_DIR"));
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("problems/ is readable") {
        let path = entry.expect("a directory entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let path = path.to_str().expect("a UTF-8 path").to_string();
        let problem = Problem::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let model = Model::new(&problem);
        assert_eq!(model.n_states(), problem.states.len(), "{path}");
        assert_eq!(model.n_controls(), problem.controls.len(), "{path}");
        assert_eq!(model.rhs.len(), problem.states.len(), "{path}");
        // The right-hand side is finite at the initial state with the controls mid-range.
        let u: Vec<f64> = problem
            .controls
            .iter()
            .map(|c| 0.5 * (c.min + c.max))
            .collect();
        let mut ws = model.workspace();
        let mut f = vec![0.0; model.n_states()];
        let mut jx = vec![0.0; model.jacobian_states.entries.len()];
        let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
        model.evaluate(&problem.initial, &u, &mut ws, &mut f, &mut jx, &mut ju);
        assert!(
            f.iter().chain(&jx).chain(&ju).all(|v| v.is_finite()),
            "{path}: f = {f:?}"
        );
        // Reference data are consistent (validation does not check this): T > 0 and the
        // switching times of each control increase inside (0, T).
        if let Some(r) = &problem.reference {
            let t_final = r.final_time.unwrap_or(f64::INFINITY);
            assert!(t_final > 0.0, "{path}: reference.final_time = {t_final}");
            for (control, times) in &r.switching_times {
                assert!(
                    times.windows(2).all(|w| w[0] < w[1])
                        && times.iter().all(|&t| 0.0 < t && t < t_final),
                    "{path}: reference.switching_times.{control} = {times:?}"
                );
            }
        }
        names.push(problem.name.clone());
    }
    names.sort();
    for expected in [
        "brachistochrone",
        "double_integrator",
        "manipulator3",
        "pendulum",
        "rigid_rotor",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} missing: {names:?}"
        );
    }
}

#[test]
fn complete_examples_in_the_format_documentation_load() {
    let path = format!("{}/docs/problem-format.md", env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(&path).expect("docs/problem-format.md is readable");
    let mut complete = 0;
    for block in doc.split("```toml\n").skip(1) {
        let text = block.split("```").next().unwrap_or("");
        if !text.starts_with("name = ") {
            continue;
        }
        let problem = Problem::parse("doc.toml", text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let model = Model::new(&problem);
        assert_eq!(model.n_states(), problem.states.len());
        complete += 1;
    }
    assert!(complete >= 2, "one complete example per form");
    let arm = doc
        .split("```toml\n")
        .find(|b| b.starts_with("name = \"two_link_arm\""))
        .and_then(|b| b.split("```").next())
        .expect("the two-link arm example");
    let arm = Problem::parse("arm.toml", arm).unwrap();
    let names: Vec<&str> = arm.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["q1", "q2", "p1", "p2"]);
    assert_eq!(arm.degrees_of_freedom(), Some(2));
}

#[test]
fn double_integrator_reference_is_analytic_and_reaches_the_origin() {
    let p = load("double_integrator.toml");
    assert!(matches!(p.form, Form::General { .. }));
    let r = p.reference.as_ref().unwrap();
    let s6 = 6f64.sqrt();
    assert!((r.final_time.unwrap() - (1.0 + s6)).abs() < 1e-15);
    assert_eq!(r.switching_times["u"].len(), 1);
    assert!((r.switching_times["u"][0] - (1.0 + s6 / 2.0)).abs() < 1e-15);
    // u = -1 then +1: RK4 is exact for this quadratic motion.
    let model = Model::new(&p);
    let x = run_bang_bang(&p, &model, -1.0, 10);
    assert_reaches_target(&p, &x, 1e-12);
}

#[test]
fn brachistochrone_cycloid_reaches_the_end_point() {
    let p = load("brachistochrone.toml");
    let t_final = p.reference.as_ref().unwrap().final_time.unwrap();
    assert!((t_final - 1.801603122453).abs() < 1e-12);
    let g = p.parameters.iter().find(|q| q.name == "g").unwrap().value;
    // The cycloid x = r (phi - sin phi), y = 10 - r (1 - cos phi) with phi = t sqrt(g/r) has
    // theta = phi/2; r = 5/(1 - cos phi_f) for the root phi_f of (phi - sin phi) = 2 (1 - cos phi).
    let r = 2.585999608433;
    let w = 0.5 * (g / r).sqrt();
    let theta = p.controls[0].clone();
    assert!(
        theta.min < 0.0 && theta.max > w * t_final,
        "the bounds must not bind"
    );
    let model = Model::new(&p);
    let mut x = p.initial.clone();
    integrate(&model, &mut x, 0.0, t_final, 4000, &|t| vec![w * t]);
    assert_reaches_target(&p, &x, 1e-8);
    assert!(
        (x[2] - (2.0 * g * 5.0f64).sqrt()).abs() < 1e-8,
        "energy: v = sqrt(2 g h)"
    );
}

#[test]
fn rigid_rotor_expands_the_mechanics_form_and_reaches_the_target() {
    let p = load("rigid_rotor.toml");
    let kinds: Vec<StateKind> = p.states.iter().map(|s| s.kind).collect();
    assert_eq!(kinds, [StateKind::Coordinate, StateKind::Momentum]);
    let r = p.reference.as_ref().unwrap();
    let pi = std::f64::consts::PI;
    assert!((r.final_time.unwrap() - 2.0 * pi.sqrt()).abs() < 1e-14);
    assert!((r.switching_times["u"][0] - pi.sqrt()).abs() < 1e-14);
    let model = Model::new(&p);
    // q' = p/I, p' = u with I = 2.
    let mut ws = model.workspace();
    let mut f = [0.0; 2];
    let mut jx = vec![0.0; model.jacobian_states.entries.len()];
    let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
    model.evaluate(&[0.3, 0.8], &[0.25], &mut ws, &mut f, &mut jx, &mut ju);
    assert!(
        (f[0] - 0.4).abs() < 1e-15 && (f[1] - 0.25).abs() < 1e-15,
        "{f:?}"
    );
    let x = run_bang_bang(&p, &model, 1.0, 10);
    assert_reaches_target(&p, &x, 1e-12);
}

#[test]
fn pendulum_expands_gravity_and_its_reference_swings_up() {
    let p = load("pendulum.toml");
    let model = Model::new(&p);
    // q' = p/(m l^2), p' = -m g l sin q + u with m = l = g = 1.
    let mut ws = model.workspace();
    let mut f = [0.0; 2];
    let mut jx = vec![0.0; model.jacobian_states.entries.len()];
    let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
    model.evaluate(&[0.3, 0.7], &[0.2], &mut ws, &mut f, &mut jx, &mut ju);
    assert!((f[0] - 0.7).abs() < 1e-15, "{f:?}");
    assert!((f[1] - (0.2 - 0.3f64.sin())).abs() < 1e-15, "{f:?}");
    assert_eq!(p.controls[0].max, 0.5);
    // u = -umax, +umax, -umax through the published switches ends upright at rest.
    let x = run_bang_bang(&p, &model, -0.5, 4000);
    assert_reaches_target(&p, &x, 1e-6);
}

// ---------------------------------------------------------------------------------------------
// Malformed files: one per validation rule. Line numbers count from the first line of each
// string; columns are characters from 1.
// ---------------------------------------------------------------------------------------------

const TOML_SYNTAX: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

#[test]
fn toml_syntax_error() {
    rejects(TOML_SYNTAX, Some((4, 7)), "invalid basic string");
}

const DUPLICATE_KEY: &str = r#"name = "t"
[dynamics]
x = "u"
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn duplicate_toml_key() {
    rejects(DUPLICATE_KEY, Some((4, 1)), "duplicate key");
}

const UNKNOWN_TOP_LEVEL_KEY: &str = r#"name = "t"
solver = "ipopt"
[dynamics]
x = "v"
v = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
v = 0
"#;

#[test]
fn unknown_top_level_key() {
    rejects(
        UNKNOWN_TOP_LEVEL_KEY,
        Some((2, 1)),
        "unknown field `solver`, expected one of `name`, `description`",
    );
}

const UNKNOWN_CONTROL_KEY: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u"
[controls]
u = { min = -1, max = 1, step = 0.1 }
[initial]
x = 1
v = 0
[final]
x = 0
v = 0
"#;

#[test]
fn unknown_key_inside_a_control_entry() {
    rejects(
        UNKNOWN_CONTROL_KEY,
        Some((6, 26)),
        "unknown field `step`, expected `min` or `max`",
    );
}

const MISSING_REQUIRED_KEY: &str = r#"name = "t"
[dynamics]
x = "u"
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn missing_required_table() {
    rejects(MISSING_REQUIRED_KEY, None, "missing field `controls`");
}

const WRONG_VALUE_TYPE: &str = r#"name = "t"
[dynamics]
x = true
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn value_neither_number_nor_expression() {
    rejects(
        WRONG_VALUE_TYPE,
        Some((3, 5)),
        "invalid type: boolean `true`, expected a number or an expression string",
    );
}

const EMPTY_NAME: &str = r#"name = " "
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn empty_problem_name() {
    rejects(EMPTY_NAME, Some((1, 8)), "`name` must not be empty");
}

const BOTH_FORMS: &str = r#"name = "t"
[mechanics]
coordinates = ["q"]
momenta = ["p"]
inverse_mass = [["1"]]
forces = ["u"]
[dynamics]
x = "v"
[controls]
u = { min = -1, max = 1 }
[initial]
q = 1
p = 0
[final]
q = 0
"#;

#[test]
fn both_mechanics_and_dynamics() {
    rejects(
        BOTH_FORMS,
        Some((7, 1)),
        "both [mechanics] and [dynamics] are given; a problem has exactly one of them",
    );
}

const NEITHER_FORM: &str = r#"name = "t"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn neither_mechanics_nor_dynamics() {
    rejects(
        NEITHER_FORM,
        None,
        "neither [mechanics] nor [dynamics] is given; a problem needs exactly one of them",
    );
}

const EMPTY_DYNAMICS: &str = r#"name = "t"
[dynamics]
[controls]
u = { min = -1, max = 1 }
[initial]
[final]
"#;

#[test]
fn dynamics_without_states() {
    rejects(
        EMPTY_DYNAMICS,
        Some((2, 1)),
        "[dynamics] needs at least one state",
    );
}

const NO_COORDINATES: &str = r#"name = "t"
[mechanics]
coordinates = []
momenta = []
inverse_mass = []
forces = []
[controls]
u = { min = -1, max = 1 }
[initial]
[final]
"#;

#[test]
fn mechanics_without_coordinates() {
    rejects(
        NO_COORDINATES,
        Some((2, 1)),
        "[mechanics] needs at least one coordinate",
    );
}

const COUNTS_MISMATCH: &str = r#"name = "t"
[mechanics]
coordinates = ["q1", "q2"]
momenta = ["p1"]
inverse_mass = [["1", "0"], ["0", "1"]]
forces = ["u", "0"]
[controls]
u = { min = -1, max = 1 }
[initial]
q1 = 0
[final]
q1 = 0
"#;

#[test]
fn mismatched_coordinates_and_momenta() {
    rejects(
        COUNTS_MISMATCH,
        Some((2, 1)),
        "[mechanics] has 2 coordinates but 1 momentum; give one momentum per coordinate",
    );
}

const INVERSE_MASS_ROWS: &str = r#"name = "t"
[mechanics]
coordinates = ["q1", "q2"]
momenta = ["p1", "p2"]
inverse_mass = [["1", "0"]]
forces = ["u", "0"]
[controls]
u = { min = -1, max = 1 }
[initial]
q1 = 0
[final]
q1 = 1
"#;

const INVERSE_MASS_ROW_LENGTH: &str = r#"name = "t"
[mechanics]
coordinates = ["q1", "q2"]
momenta = ["p1", "p2"]
inverse_mass = [["1", "0"], ["0"]]
forces = ["u", "0"]
[controls]
u = { min = -1, max = 1 }
[initial]
q1 = 0
[final]
q1 = 1
"#;

#[test]
fn wrong_inverse_mass_shape() {
    rejects(
        INVERSE_MASS_ROWS,
        Some((5, 16)),
        "inverse_mass must be 2×2 (one row per coordinate), found 1 row",
    );
    rejects(
        INVERSE_MASS_ROW_LENGTH,
        Some((5, 29)),
        "inverse_mass[1] must have 2 entries, found 1",
    );
}

const FORCES_COUNT: &str = r#"name = "t"
[mechanics]
coordinates = ["q1", "q2"]
momenta = ["p1", "p2"]
inverse_mass = [["1", "0"], ["0", "1"]]
forces = ["u"]
[controls]
u = { min = -1, max = 1 }
[initial]
q1 = 0
[final]
q1 = 1
"#;

#[test]
fn wrong_number_of_forces() {
    rejects(
        FORCES_COUNT,
        Some((6, 10)),
        "forces must have 2 entries (one per coordinate), found 1",
    );
}

const NON_SYMMETRIC: &str = r#"name = "t"
[parameters]
m = 2.0
[mechanics]
coordinates = ["q1", "q2"]
momenta = ["p1", "p2"]
inverse_mass = [["1", "cos(q2)/m"], ["sin(q2)/m", "1"]]
forces = ["u", "0"]
[controls]
u = { min = -1, max = 1 }
[initial]
q1 = 0
q2 = 0
p1 = 0
p2 = 0
[final]
q1 = 1
"#;

#[test]
fn non_symmetric_inverse_mass() {
    rejects(
        NON_SYMMETRIC,
        Some((7, 38)),
        "inverse_mass is not symmetric: [0][1] = `cos(q2)/m` but [1][0] = `sin(q2)/m`",
    );
}

const NOT_POSITIVE_DEFINITE: &str = r#"name = "t"
[mechanics]
coordinates = ["q1", "q2"]
momenta = ["p1", "p2"]
inverse_mass = [["1", "2"], ["2", "1"]]
forces = ["u", "0"]
[controls]
u = { min = -1, max = 1 }
[initial]
q1 = 0
q2 = 0
p1 = 0
p2 = 0
[final]
q1 = 1
"#;

#[test]
fn inverse_mass_not_positive_definite() {
    rejects(
        NOT_POSITIVE_DEFINITE,
        Some((5, 16)),
        "inverse_mass is not positive definite at the initial state (Cholesky pivot 1 is -3.000e0)",
    );
}

const INITIAL_MISSING: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
v = 0
"#;

#[test]
fn initial_state_missing() {
    rejects(
        INITIAL_MISSING,
        Some((7, 1)),
        "initial state missing for `v` (every state is fixed at t = 0)",
    );
}

const INITIAL_UNKNOWN_STATE: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
y = 2
[final]
x = 0
"#;

const FINAL_NAMES_A_CONTROL: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
u = 0
"#;

#[test]
fn boundary_values_name_a_non_state() {
    rejects(
        INITIAL_UNKNOWN_STATE,
        Some((8, 1)),
        "unknown state `y` in [initial]; states: x",
    );
    rejects(
        FINAL_NAMES_A_CONTROL,
        Some((9, 1)),
        "`u` is a control, not a state in [final]; states: x",
    );
}

const MIN_ABOVE_MAX: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = 2, max = "1/2" }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn bound_with_min_greater_than_max() {
    rejects(
        MIN_ABOVE_MAX,
        Some((5, 5)),
        "controls.u: min = 2 is greater than max = 0.5",
    );
}

const CONTROL_WITHOUT_MAX: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1 }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn control_missing_max() {
    rejects(
        CONTROL_WITHOUT_MAX,
        Some((5, 5)),
        "controls.u needs both `min` and `max` (controls are box-bounded)",
    );
}

const NO_CONTROLS: &str = r#"name = "t"
[dynamics]
x = "1"
[controls]
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn controls_table_empty() {
    rejects(
        NO_CONTROLS,
        Some((4, 1)),
        "[controls] needs at least one control with its bounds",
    );
}

const STATE_BOUND_EMPTY: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[state_bounds]
x = {}
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn state_bound_with_neither_min_nor_max() {
    rejects(
        STATE_BOUND_EMPTY,
        Some((7, 5)),
        "state_bounds.x gives neither `min` nor `max`",
    );
}

const NAME_TWICE: &str = r#"name = "t"
[parameters]
x = 3
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

const COORDINATE_TWICE: &str = r#"name = "t"
[mechanics]
coordinates = ["q", "q"]
momenta = ["p1", "p2"]
inverse_mass = [["1", "0"], ["0", "1"]]
forces = ["u", "0"]
[controls]
u = { min = -1, max = 1 }
[initial]
q = 0
[final]
q = 1
"#;

#[test]
fn a_name_used_twice() {
    rejects(
        NAME_TWICE,
        Some((5, 1)),
        "name `x` is used twice: as a parameter (line 3) and as a state",
    );
    rejects(
        COORDINATE_TWICE,
        Some((3, 21)),
        "name `q` is used twice: as a coordinate (line 3) and as a coordinate",
    );
}

const RESERVED_LAMBDA: &str = r#"name = "t"
[dynamics]
lambda_x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
lambda_x = 1
[final]
lambda_x = 0
"#;

const RESERVED_FUNCTION: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
sin = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

const RESERVED_NU: &str = r#"name = "t"
[mechanics]
coordinates = ["q"]
momenta = ["nu_q"]
inverse_mass = [["1"]]
forces = ["u"]
[controls]
u = { min = -1, max = 1 }
[initial]
q = 0
nu_q = 0
[final]
q = 1
"#;

const RESERVED_PI: &str = r#"name = "t"
[parameters]
pi = 3
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn reserved_names() {
    let e = rejects(
        RESERVED_LAMBDA,
        Some((3, 1)),
        "`lambda_x` is reserved (a constant, a function, or a costate name: lambda0, lambda_*, nu_*)",
    );
    assert!(e.message.ends_with("choose another name for a state"));
    rejects(
        RESERVED_FUNCTION,
        Some((5, 1)),
        "`sin` is reserved (a constant, a function, or a costate name",
    );
    rejects(RESERVED_NU, Some((4, 12)), "`nu_q` is reserved");
    rejects(RESERVED_PI, Some((3, 1)), "`pi` is reserved");
}

const INVALID_NAME: &str = r#"name = "t"
[dynamics]
"2x" = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
"2x" = 1
[final]
"2x" = 0
"#;

#[test]
fn name_that_is_not_an_identifier() {
    rejects(
        INVALID_NAME,
        Some((3, 1)),
        "`2x` is not a valid name for a state: use letters, digits and `_`, starting with a letter",
    );
}

const CONTROL_IN_INVERSE_MASS: &str = r#"name = "t"
[mechanics]
coordinates = ["q"]
momenta = ["p"]
inverse_mass = [["1/(2 + u)"]]
forces = ["u"]
[controls]
u = { min = -1, max = 1 }
[initial]
q = 0
p = 0
[final]
q = 1
"#;

#[test]
fn control_used_in_inverse_mass() {
    rejects(
        CONTROL_IN_INVERSE_MASS,
        Some((5, 26)),
        "`u` is a control, but inverse_mass[0][0] may use only coordinates and parameters",
    );
}

const CONTROL_IN_POTENTIAL: &str = r#"name = "t"
[mechanics]
coordinates = ["q"]
momenta = ["p"]
inverse_mass = [["1"]]
potential = "q^2/2 + u*q"
forces = ["u"]
[controls]
u = { min = -1, max = 1 }
[initial]
q = 0
p = 0
[final]
q = 1
"#;

const MOMENTUM_IN_POTENTIAL: &str = r#"name = "t"
[mechanics]
coordinates = ["q"]
momenta = ["p"]
inverse_mass = [["1"]]
potential = "p^2"
forces = ["u"]
[controls]
u = { min = -1, max = 1 }
[initial]
q = 0
p = 0
[final]
q = 1
"#;

#[test]
fn control_or_momentum_used_in_potential() {
    rejects(
        CONTROL_IN_POTENTIAL,
        Some((6, 22)),
        "`u` is a control, but potential may use only coordinates and parameters",
    );
    rejects(
        MOMENTUM_IN_POTENTIAL,
        Some((6, 14)),
        "`p` is a momentum, but potential may use only coordinates and parameters",
    );
}

const UNKNOWN_SYMBOL_IN_FORCES: &str = r#"name = "t"
[mechanics]
coordinates = ["q1", "q2", "q3"]
momenta = ["p1", "p2", "p3"]
inverse_mass = [["1", "0", "0"], ["0", "1", "0"], ["0", "0", "1"]]
forces = ["u1", "u2", "u3 - 0.1*q4"]
[controls]
u1 = { min = -1, max = 1 }
u2 = { min = -1, max = 1 }
u3 = { min = -1, max = 1 }
[initial]
q1 = 0
q2 = 0
q3 = 0
p1 = 0
p2 = 0
p3 = 0
[final]
q1 = 1
"#;

#[test]
fn unknown_symbol_in_forces() {
    rejects(
        UNKNOWN_SYMBOL_IN_FORCES,
        Some((6, 33)),
        "unknown symbol `q4` in forces[2]; known: q1 q2 q3 p1 p2 p3 u1 u2 u3 pi",
    );
}

const PARAMETER_USED_BEFORE_DEFINITION: &str = r#"name = "t"
[parameters]
a = "2*b"
b = 1
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

const STATE_IN_BOUND: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = "x" }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn constants_may_use_only_earlier_parameters() {
    rejects(
        PARAMETER_USED_BEFORE_DEFINITION,
        Some((3, 8)),
        "`b` is a parameter defined further down; parameter `a` may use only the parameters above it",
    );
    rejects(
        STATE_IN_BOUND,
        Some((5, 24)),
        "`x` is a state, but controls.u.max may use only parameters",
    );
}

const SYNTAX_IN_EXPRESSION: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u + * 2"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

const BAD_CHARACTER_IN_LITERAL_STRING: &str = r#"name = "t"
[dynamics]
x = "v"
v = 'u $ 2'
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

const NON_ASCII_BEFORE_ERROR: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u + θ"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

#[test]
fn expression_syntax_error_points_inside_the_string() {
    rejects(
        SYNTAX_IN_EXPRESSION,
        Some((4, 10)),
        "in dynamics[v]: expected a number, a name or `(`, found `*`",
    );
    rejects(
        BAD_CHARACTER_IN_LITERAL_STRING,
        Some((4, 8)),
        "in dynamics[v]: unexpected character `$`",
    );
    rejects(
        NON_ASCII_BEFORE_ERROR,
        Some((4, 10)),
        "in dynamics[v]: unexpected character `θ`",
    );
}

const UNKNOWN_FUNCTION: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u - sinc(x)"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

const WRONG_ARITY: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u - atan2(x)"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

#[test]
fn unknown_function_or_wrong_arity() {
    rejects(
        UNKNOWN_FUNCTION,
        Some((4, 10)),
        "unknown function `sinc`; known: sin cos tan asin acos atan sinh cosh tanh exp log abs sign sqrt atan2",
    );
    rejects(
        WRONG_ARITY,
        Some((4, 10)),
        "function `atan2` takes 2 arguments, found 1",
    );
}

/// The boundary values are written as expression strings here: with plain TOML numbers the
/// check is currently skipped (see `division_by_zero_in_dynamics_with_numeric_initial_values`).
const DIVISION_BY_ZERO_IN_DYNAMICS: &str = r#"name = "t"
[dynamics]
q1 = "q2"
q2 = "u + 1/(q1 - 1)"
[controls]
u = { min = -1, max = 1 }
[initial]
q1 = "1"
q2 = "0"
[final]
q1 = "2"
"#;

#[test]
fn division_by_zero_in_dynamics() {
    rejects(
        DIVISION_BY_ZERO_IN_DYNAMICS,
        Some((4, 6)),
        "dynamics[q2] is not finite (inf) at the initial state (q1 = 1, q2 = 0) with the controls at the middle of their bounds",
    );
}

const DIVISION_BY_ZERO_NUMERIC_INITIAL: &str = r#"name = "t"
[dynamics]
q1 = "q2"
q2 = "u + 1/(q1 - 1)"
[controls]
u = { min = -1, max = 1 }
[initial]
q1 = 1
q2 = 0
[final]
q1 = 2
"#;

#[test]

fn division_by_zero_in_dynamics_with_numeric_initial_values() {
    rejects(
        DIVISION_BY_ZERO_NUMERIC_INITIAL,
        Some((4, 6)),
        "dynamics[q2] is not finite (inf) at the initial state (q1 = 1, q2 = 0)",
    );
}

const DIVISION_BY_ZERO_IN_BOUND: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = "1/0" }
[initial]
x = 1
[final]
x = 0
"#;

const PARAMETER_OUTSIDE_DOMAIN: &str = r#"name = "t"
[parameters]
a = "sqrt(-1)"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 0
[final]
x = 1
"#;

#[test]
fn division_by_zero_in_a_constant() {
    rejects(
        DIVISION_BY_ZERO_IN_BOUND,
        Some((5, 23)),
        "controls.u.max is not a finite number (it evaluates to inf: division by zero or a value outside a function's domain)",
    );
    rejects(
        PARAMETER_OUTSIDE_DOMAIN,
        Some((3, 5)),
        "parameter `a` is not a finite number (it evaluates to NaN",
    );
}

const FINAL_OUTSIDE_BOUNDS: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u"
[controls]
u = { min = -1, max = 1 }
[state_bounds]
x = { min = -1, max = 2 }
[initial]
x = 1
v = 0
[final]
x = 3
"#;

const INITIAL_OUTSIDE_BOUNDS: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u"
[controls]
u = { min = -1, max = 1 }
[state_bounds]
v = { max = -0.5 }
[initial]
x = 1
v = 0
[final]
x = 3
"#;

#[test]
fn boundary_state_outside_state_bounds() {
    rejects(
        FINAL_OUTSIDE_BOUNDS,
        Some((13, 5)),
        "final.x = 3 lies outside state_bounds.x = [-1, 2]: the problem is infeasible",
    );
    rejects(
        INITIAL_OUTSIDE_BOUNDS,
        Some((11, 5)),
        "initial.v = 0 lies outside state_bounds.v = [-inf, -0.5]: the problem is infeasible",
    );
}

const FINAL_EMPTY: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
"#;

#[test]
fn final_fixes_no_state() {
    rejects(
        FINAL_EMPTY,
        Some((10, 1)),
        "[final] fixes no state: the minimum time would be zero; fix at least one final state",
    );
}

const GUESS_ZERO: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
[guess]
final_time = "1 - 1"
"#;

const GUESS_NEGATIVE: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
[guess]
final_time = -2.5
"#;

#[test]
fn guess_final_time_not_positive() {
    rejects(
        GUESS_ZERO,
        Some((11, 14)),
        "guess.final_time must be positive, found 0",
    );
    rejects(
        GUESS_NEGATIVE,
        Some((11, 14)),
        "guess.final_time must be positive, found -2.5",
    );
}

const INTERVALS_ZERO: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
[transcription]
intervals = 0
"#;

const INTERVALS_NOT_INTEGER: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
[transcription]
intervals = 10.5
"#;

#[test]
fn transcription_intervals_out_of_range() {
    rejects(
        INTERVALS_ZERO,
        Some((11, 13)),
        "transcription.intervals must be an integer from 1 to 10000000, found 0",
    );
    rejects(
        INTERVALS_NOT_INTEGER,
        Some((11, 13)),
        "invalid type: floating point `10.5`, expected i64",
    );
}

const SWITCHING_NON_CONTROL: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
[reference]
source = "none"
switching_times = { x = [0.5] }
"#;

#[test]
fn reference_switching_times_name_a_non_control() {
    rejects(
        SWITCHING_NON_CONTROL,
        Some((12, 21)),
        "reference.switching_times.x: `x` is not a control",
    );
}

const NEGATIVE_TOLERANCE: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
[reference]
source = "none"
tolerance = -1
"#;

const SUBSYSTEM_NON_STATE: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
[reference]
source = "none"
subsystems = [{ states = ["u"], final_time = 1 }]
"#;

#[test]
fn reference_tolerance_and_subsystems() {
    rejects(
        NEGATIVE_TOLERANCE,
        Some((12, 13)),
        "reference.tolerance must not be negative",
    );
    rejects(
        SUBSYSTEM_NON_STATE,
        Some((12, 27)),
        "reference.subsystems: `u` is not a state",
    );
}

// Locations inside strings with escapes or a trimmed first newline: currently off by one.

const ERROR_AFTER_ESCAPE: &str = r#"name = "t"
[dynamics]
x = "\tv + * 2"
v = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

#[test]

fn expression_error_after_an_escape_sequence() {
    // `\t` takes two characters in the file: the `*` is in column 12.
    rejects(ERROR_AFTER_ESCAPE, Some((3, 12)), "found `*`");
}

const ERROR_IN_MULTILINE_STRING: &str = r#"name = "t"
[dynamics]
x = """
v + 2 *"""
v = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

#[test]

fn expression_error_in_a_multiline_string() {
    // The expression ends after the `*` (column 7): the end is column 8 of line 4.
    rejects(
        ERROR_IN_MULTILINE_STRING,
        Some((4, 8)),
        "found end of expression",
    );
}

/// Every malformed file above, to check that none makes validation panic.
const MALFORMED: &[&str] = &[
    TOML_SYNTAX,
    DUPLICATE_KEY,
    UNKNOWN_TOP_LEVEL_KEY,
    UNKNOWN_CONTROL_KEY,
    MISSING_REQUIRED_KEY,
    WRONG_VALUE_TYPE,
    EMPTY_NAME,
    BOTH_FORMS,
    NEITHER_FORM,
    EMPTY_DYNAMICS,
    NO_COORDINATES,
    COUNTS_MISMATCH,
    INVERSE_MASS_ROWS,
    INVERSE_MASS_ROW_LENGTH,
    FORCES_COUNT,
    NON_SYMMETRIC,
    NOT_POSITIVE_DEFINITE,
    INITIAL_MISSING,
    INITIAL_UNKNOWN_STATE,
    FINAL_NAMES_A_CONTROL,
    MIN_ABOVE_MAX,
    CONTROL_WITHOUT_MAX,
    NO_CONTROLS,
    STATE_BOUND_EMPTY,
    NAME_TWICE,
    COORDINATE_TWICE,
    RESERVED_LAMBDA,
    RESERVED_FUNCTION,
    RESERVED_NU,
    RESERVED_PI,
    INVALID_NAME,
    CONTROL_IN_INVERSE_MASS,
    CONTROL_IN_POTENTIAL,
    MOMENTUM_IN_POTENTIAL,
    UNKNOWN_SYMBOL_IN_FORCES,
    PARAMETER_USED_BEFORE_DEFINITION,
    STATE_IN_BOUND,
    SYNTAX_IN_EXPRESSION,
    BAD_CHARACTER_IN_LITERAL_STRING,
    NON_ASCII_BEFORE_ERROR,
    UNKNOWN_FUNCTION,
    WRONG_ARITY,
    DIVISION_BY_ZERO_IN_DYNAMICS,
    DIVISION_BY_ZERO_IN_BOUND,
    PARAMETER_OUTSIDE_DOMAIN,
    FINAL_OUTSIDE_BOUNDS,
    INITIAL_OUTSIDE_BOUNDS,
    FINAL_EMPTY,
    GUESS_ZERO,
    GUESS_NEGATIVE,
    INTERVALS_ZERO,
    INTERVALS_NOT_INTEGER,
    SWITCHING_NON_CONTROL,
    NEGATIVE_TOLERANCE,
    SUBSYSTEM_NON_STATE,
    ERROR_AFTER_ESCAPE,
    ERROR_IN_MULTILINE_STRING,
];

#[test]
fn malformed_files_return_errors_without_panicking() {
    for (k, text) in MALFORMED.iter().enumerate() {
        let outcome = panic::catch_unwind(|| Problem::parse("bad.toml", text));
        match outcome {
            Err(_) => panic!("case {k} panicked:\n{text}"),
            Ok(Ok(_)) => panic!("case {k} was accepted:\n{text}"),
            Ok(Err(e)) => assert!(!e.message.is_empty(), "case {k}"),
        }
    }
    // Truncating a valid file anywhere must not panic either (errors or, rarely, success).
    let text = std::fs::read_to_string(problem_path("manipulator3.toml")).unwrap();
    for end in (0..text.len()).filter(|&i| text.is_char_boundary(i)) {
        let prefix = &text[..end];
        let outcome = panic::catch_unwind(|| Problem::parse("cut.toml", prefix));
        assert!(outcome.is_ok(), "panicked on the first {end} bytes");
    }
}

const REFERENCE_BASE: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
v = 0
[reference]
source = "test"
"#;

#[test]
fn reference_final_time_must_be_positive() {
    let text = format!("{REFERENCE_BASE}final_time = -1\n");
    rejects(
        &text,
        Some((15, 14)),
        "reference.final_time must be positive, found -1",
    );
}

#[test]
fn reference_switching_times_must_increase_inside_the_horizon() {
    let text = format!("{REFERENCE_BASE}final_time = 4\nswitching_times = {{ u = [3, 2] }}\n");
    rejects(
        &text,
        Some((16, 25)),
        "reference.switching_times.u must increase strictly and lie inside (0, 4), found [3.0, 2.0]",
    );
    let text = format!("{REFERENCE_BASE}final_time = 4\nswitching_times = {{ u = [5] }}\n");
    rejects(&text, Some((16, 25)), "lie inside (0, 4)");
}
