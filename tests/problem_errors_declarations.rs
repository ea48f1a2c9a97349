//! Malformed problem files, part 2: the form (`[mechanics]` or `[dynamics]`) and the declarations
//! of states and controls, with the rules on names (group 3 of "Validation rules and messages" in
//! `docs/problem-format.md`).

#[path = "support/problem_text.rs"]
mod problem_text;

use problem_text::*;

// Line numbers count from the first line of each string; columns are characters from 1.

// ---------------------------------------------------------------------------------------------
// 3. Form and declarations
// ---------------------------------------------------------------------------------------------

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

/// Every malformed file above, to check that none makes validation panic.
const MALFORMED: &[&str] = &[
    BOTH_FORMS,
    NEITHER_FORM,
    EMPTY_DYNAMICS,
    NO_COORDINATES,
    COUNTS_MISMATCH,
    NO_CONTROLS,
    INVALID_NAME,
    RESERVED_LAMBDA,
    RESERVED_FUNCTION,
    RESERVED_NU,
    RESERVED_PI,
    NAME_TWICE,
    COORDINATE_TWICE,
    MIN_ABOVE_MAX,
    CONTROL_WITHOUT_MAX,
];

#[test]
fn malformed_files_return_errors_without_panicking() {
    all_rejected_without_panicking(MALFORMED);
}
