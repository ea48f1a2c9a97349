//! Malformed problem files, part 4: boundary data, guess, transcription and reference, and the
//! checks at the initial state (groups 5-7 of "Validation rules and messages" in
//! `docs/problem-format.md`).

#[path = "support/problem_text.rs"]
mod problem_text;

use problem_text::*;

// Line numbers count from the first line of each string; columns are characters from 1.

// ---------------------------------------------------------------------------------------------
// 5. Boundary data
// ---------------------------------------------------------------------------------------------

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
        "[final] fixes no state and gives no constraints: the minimum time would be zero",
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

// ---------------------------------------------------------------------------------------------
// 6. Guess, transcription, reference
// ---------------------------------------------------------------------------------------------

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

#[test]
fn guess_controls_must_be_controls_within_their_bounds() {
    let base = "name = \"t\"\n[dynamics]\nx = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 1\n[final]\nx = 0\n[guess]\n";
    rejects(
        &format!("{base}controls = {{ w = 0.5 }}\n"),
        Some((11, 14)),
        "unknown control `w` in [guess] controls; controls: u",
    );
    rejects(
        &format!("{base}controls = {{ u = 3 }}\n"),
        Some((11, 18)),
        "guess.controls.u = 3 is outside the control's bounds [-1, 1]",
    );
    let ok = rigid_tmin::problem::Problem::parse(
        "t.toml",
        &format!("{base}controls = {{ u = -0.5 }}\n"),
    )
    .unwrap();
    assert_eq!(ok.guess_controls, vec![Some(-0.5)]);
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
        "invalid type: floating point `10.5`, expected an integer",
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
        "reference.tolerance must be a finite number at least 0",
    );
    for bad in ["nan", "inf"] {
        rejects(
            &NEGATIVE_TOLERANCE.replace("tolerance = -1", &format!("tolerance = {bad}")),
            Some((12, 13)),
            "reference.tolerance must be a finite number at least 0",
        );
    }
    rejects(
        SUBSYSTEM_NON_STATE,
        Some((12, 27)),
        "reference.subsystems: `u` is not a state",
    );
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

#[test]
fn reference_subsystems_need_distinct_states_and_a_time_within_the_whole() {
    let text = format!(
        "{REFERENCE_BASE}final_time = 4\n[[reference.subsystems]]\nstates = []\nfinal_time = 1\n"
    );
    rejects(
        &text,
        Some((17, 10)),
        "reference.subsystems[0].states is empty; list the states of the subsystem",
    );
    let text = format!(
        "{REFERENCE_BASE}final_time = 4\nsubsystems = [{{ states = [\"x\", \"v\", \"x\"], final_time = 1 }}]\n"
    );
    rejects(
        &text,
        Some((16, 37)),
        "reference.subsystems[0].states lists `x` twice",
    );
    let text = format!(
        "{REFERENCE_BASE}final_time = 4\n[[reference.subsystems]]\nstates = [\"x\"]\nfinal_time = 4\n[[reference.subsystems]]\nstates = [\"v\"]\nfinal_time = \"4 + 1/2\"\n"
    );
    rejects(
        &text,
        Some((21, 14)),
        "reference.subsystems[1].final_time = 4.5 is larger than reference.final_time = 4: the whole system cannot reach its target before one of its subsystems",
    );
    let text =
        format!("{REFERENCE_BASE}subsystems = [{{ states = [\"x\"], final_time = \"1 - 1\" }}]\n");
    rejects(
        &text,
        Some((15, 46)),
        "reference.subsystems[0].final_time must be positive, found 0",
    );
}

// ---------------------------------------------------------------------------------------------
// 7. Checks at the initial state
// ---------------------------------------------------------------------------------------------

/// The boundary values as expression strings; the next case gives them as TOML numbers.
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

/// Every malformed file above, to check that none makes validation panic.
const MALFORMED: &[&str] = &[
    INITIAL_MISSING,
    INITIAL_UNKNOWN_STATE,
    FINAL_NAMES_A_CONTROL,
    FINAL_EMPTY,
    STATE_BOUND_EMPTY,
    FINAL_OUTSIDE_BOUNDS,
    INITIAL_OUTSIDE_BOUNDS,
    GUESS_ZERO,
    GUESS_NEGATIVE,
    INTERVALS_ZERO,
    INTERVALS_NOT_INTEGER,
    SWITCHING_NON_CONTROL,
    NEGATIVE_TOLERANCE,
    SUBSYSTEM_NON_STATE,
    DIVISION_BY_ZERO_IN_DYNAMICS,
    DIVISION_BY_ZERO_NUMERIC_INITIAL,
    NOT_POSITIVE_DEFINITE,
];

#[test]
fn malformed_files_return_errors_without_panicking() {
    all_rejected_without_panicking(MALFORMED);
}
