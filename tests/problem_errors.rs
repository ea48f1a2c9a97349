//! Malformed problem files, part 1: TOML syntax and schema, the name and the parameters
//! (groups 1-2 of "Validation rules and messages" in `docs/problem-format.md`). Each rule rejects
//! a file with its place (line, column) and a message naming the culprit. The other parts:
//! `problem_errors_declarations.rs`, `problem_errors_expressions.rs`, `problem_errors_values.rs`.

#[path = "support/problem_text.rs"]
mod problem_text;

use problem_text::*;
use rigid_tmin::problem::Problem;

// Line numbers count from the first line of each string; columns are characters from 1.

// ---------------------------------------------------------------------------------------------
// 1. TOML syntax and schema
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
optimiser = "ipopt"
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
        "unknown field `optimiser`, expected one of `name`, `description`",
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
        "unknown field `step`, expected one of `min`, `max`, `norm`",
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

const MISSING_NAME: &str = r#"[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn missing_top_level_table_or_key() {
    rejects(
        MISSING_REQUIRED_KEY,
        None,
        "missing table [controls]; every problem has [controls], [initial] and [final]",
    );
    rejects(MISSING_NAME, None, "missing key `name` at the top level");
}

const MISSING_FORCES: &str = r#"name = "t"
[mechanics]
coordinates = ["q"]
momenta = ["p"]
inverse_mass = [["1"]]
[controls]
u = { min = -1, max = 1 }
[initial]
q = 0
p = 0
[final]
q = 1
"#;

const MISSING_FORCES_DOTTED: &str = r#"name = "t"
mechanics.coordinates = ["q"]
mechanics.momenta = ["p"]
mechanics.inverse_mass = [["1"]]
[controls]
u = { min = -1, max = 1 }
[initial]
q = 0
p = 0
[final]
q = 1
"#;

const MISSING_SOURCE: &str = r#"name = "t"
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
[reference]
final_time = 1
"#;

const MISSING_SUBSYSTEM_TIME: &str = r#"name = "t"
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
[[reference.subsystems]]
states = ["x"]
final_time = 1
[[reference.subsystems]]
states = ["x"]
"#;

const MISSING_SUBSYSTEM_TIME_INLINE: &str = r#"name = "t"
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
subsystems = [{ states = ["x"] }]
"#;

#[test]
fn missing_key_names_its_table_and_points_at_it() {
    rejects(
        MISSING_FORCES,
        Some((2, 1)),
        "missing key `forces` in [mechanics]",
    );
    rejects(
        MISSING_FORCES_DOTTED,
        Some((2, 1)),
        "missing key `forces` in [mechanics]",
    );
    rejects(
        MISSING_SOURCE,
        Some((10, 1)),
        "missing key `source` in [reference]",
    );
    rejects(
        MISSING_SUBSYSTEM_TIME,
        Some((15, 1)),
        "missing key `final_time` in reference.subsystems[1]",
    );
    rejects(
        MISSING_SUBSYSTEM_TIME_INLINE,
        Some((12, 15)),
        "missing key `final_time` in reference.subsystems[0]",
    );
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

const CONTROL_NOT_A_TABLE: &str = r#"name = "t"
[dynamics]
x = "u1"
[controls]
u1 = true
[initial]
x = 1
[final]
x = 0
"#;

const TOLERANCE_AN_EXPRESSION: &str = r#"name = "t"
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
tolerance = "1/1000"
"#;

const COORDINATES_NOT_AN_ARRAY: &str = r#"name = "t"
[mechanics]
coordinates = "q"
momenta = ["p"]
inverse_mass = [["1"]]
forces = ["u"]
[controls]
u = { min = -1, max = 1 }
[initial]
q = 0
p = 0
[final]
q = 1
"#;

const PARAMETERS_NOT_A_TABLE: &str = r#"name = "t"
parameters = [1, 2]
[dynamics]
x = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

const MECHANICS_NOT_A_TABLE: &str = r#"name = "t"
mechanics = 3
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
[final]
x = 0
"#;

#[test]
fn wrong_types_are_named_in_toml_words() {
    rejects(
        CONTROL_NOT_A_TABLE,
        Some((5, 6)),
        "invalid type: boolean `true`, expected a table { min = ..., max = ... }",
    );
    rejects(
        TOLERANCE_AN_EXPRESSION,
        Some((12, 13)),
        "invalid type: string \"1/1000\", expected a number (an integer or a float; not an expression)",
    );
    rejects(
        COORDINATES_NOT_AN_ARRAY,
        Some((3, 15)),
        "invalid type: string \"q\", expected an array",
    );
    rejects(
        PARAMETERS_NOT_A_TABLE,
        Some((2, 14)),
        "invalid type: array, expected a table",
    );
    rejects(
        MECHANICS_NOT_A_TABLE,
        Some((2, 13)),
        "invalid type: integer `3`, expected a table [mechanics] with coordinates, momenta, mass or inverse_mass, forces and optionally potential",
    );
    for text in [
        CONTROL_NOT_A_TABLE,
        TOLERANCE_AN_EXPRESSION,
        COORDINATES_NOT_AN_ARRAY,
        PARAMETERS_NOT_A_TABLE,
        MECHANICS_NOT_A_TABLE,
    ] {
        let message = Problem::parse("bad.toml", text).unwrap_err().message;
        for rust in ["struct", "Raw", "i64", "f64", "sequence", " map"] {
            assert!(!message.contains(rust), "{rust:?} in {message:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Name and parameters
// ---------------------------------------------------------------------------------------------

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

const PARAMETER_USES_ITSELF: &str = r#"name = "t"
[parameters]
c = "c + 1"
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
fn parameter_used_in_its_own_definition() {
    let e = rejects(
        PARAMETER_USES_ITSELF,
        Some((3, 6)),
        "`c` is used in its own definition; parameter `c` may use only the parameters above it",
    );
    assert!(!e.message.contains("further down"), "{}", e.message);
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
        "controls.u.max is not a finite number (it evaluates to inf: division by zero)",
    );
    rejects(
        PARAMETER_OUTSIDE_DOMAIN,
        Some((3, 5)),
        "parameter `a` is not a finite number (it evaluates to NaN",
    );
}

/// Every malformed file above, to check that none makes validation panic.
const MALFORMED: &[&str] = &[
    TOML_SYNTAX,
    DUPLICATE_KEY,
    UNKNOWN_TOP_LEVEL_KEY,
    UNKNOWN_CONTROL_KEY,
    MISSING_REQUIRED_KEY,
    MISSING_NAME,
    MISSING_FORCES,
    MISSING_FORCES_DOTTED,
    MISSING_SOURCE,
    MISSING_SUBSYSTEM_TIME,
    MISSING_SUBSYSTEM_TIME_INLINE,
    WRONG_VALUE_TYPE,
    CONTROL_NOT_A_TABLE,
    TOLERANCE_AN_EXPRESSION,
    COORDINATES_NOT_AN_ARRAY,
    PARAMETERS_NOT_A_TABLE,
    MECHANICS_NOT_A_TABLE,
    EMPTY_NAME,
    PARAMETER_USED_BEFORE_DEFINITION,
    STATE_IN_BOUND,
    PARAMETER_USES_ITSELF,
    DIVISION_BY_ZERO_IN_BOUND,
    PARAMETER_OUTSIDE_DOMAIN,
];

#[test]
fn malformed_files_return_errors_without_panicking() {
    all_rejected_without_panicking(MALFORMED);
    // Truncating a valid file anywhere must not panic either (errors or, rarely, success).
    let text = std::fs::read_to_string(problem_path("manipulator3.toml")).unwrap();
    for end in (0..text.len()).filter(|&i| text.is_char_boundary(i)) {
        let prefix = &text[..end];
        let outcome = std::panic::catch_unwind(|| Problem::parse("cut.toml", prefix));
        assert!(outcome.is_ok(), "panicked on the first {end} bytes");
    }
}
