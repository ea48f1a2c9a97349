//! Malformed problem files, part 3: the dynamics expressions (group 4 of "Validation rules and
//! messages" in `docs/problem-format.md`): shapes of `inverse_mass` and `forces`, symmetry,
//! names allowed in each expression, controls that enter no equation, and the place of an
//! expression error inside its string (escapes, multi-line strings, line continuations).

#[path = "support/problem_text.rs"]
mod problem_text;

use problem_text::*;

// Line numbers count from the first line of each string; columns are characters from 1.

// ---------------------------------------------------------------------------------------------
// Shapes, symmetry and names
// ---------------------------------------------------------------------------------------------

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

const UNUSED_CONTROL_MECHANICS: &str = r#"name = "t"
[mechanics]
coordinates = ["q1", "q2"]
momenta = ["p1", "p2"]
inverse_mass = [["1", "0"], ["0", "1"]]
forces = ["u1", "0"]
[controls]
u1 = { min = -1, max = 1 }
u2 = { min = -1, max = 1 }
[initial]
q1 = 0
q2 = 0
p1 = 0
p2 = 0
[final]
q1 = 1
"#;

const UNUSED_CONTROL_GENERAL: &str = r#"name = "t"
[dynamics]
x = "v"
v = "u"
[controls]
w = { min = 0, max = 1 }
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

#[test]
fn control_that_appears_in_no_equation() {
    rejects(
        UNUSED_CONTROL_MECHANICS,
        Some((9, 1)),
        "control `u2` appears in no equation of the dynamics; remove it or use it",
    );
    rejects(
        UNUSED_CONTROL_GENERAL,
        Some((6, 1)),
        "control `w` appears in no equation of the dynamics; remove it or use it",
    );
}

// ---------------------------------------------------------------------------------------------
// Locations inside strings
// ---------------------------------------------------------------------------------------------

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

const ERROR_AFTER_LINE_CONTINUATIONS: &str = r#"name = "t"
[dynamics]
x = """
v + \
    \
   w2"""
v = "u"
[controls]
u = { min = -1, max = 1 }
[initial]
x = 1
v = 0
[final]
x = 0
"#;

const SYNTAX_ERROR_AFTER_LINE_CONTINUATION: &str = r#"name = "t"
[dynamics]
x = """v + \
      * 2"""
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
fn expression_error_after_line_continuations_in_a_multiline_string() {
    // A line-ending backslash and the white space after it decode to nothing: the error is at
    // the first character after the last one, not at the backslash.
    rejects(
        ERROR_AFTER_LINE_CONTINUATIONS,
        Some((6, 4)),
        "unknown symbol `w2` in dynamics[x]",
    );
    rejects(
        SYNTAX_ERROR_AFTER_LINE_CONTINUATION,
        Some((4, 7)),
        "in dynamics[x]: expected a number, a name or `(`, found `*`",
    );
}

/// Every malformed file above, to check that none makes validation panic.
const MALFORMED: &[&str] = &[
    INVERSE_MASS_ROWS,
    INVERSE_MASS_ROW_LENGTH,
    FORCES_COUNT,
    NON_SYMMETRIC,
    CONTROL_IN_INVERSE_MASS,
    CONTROL_IN_POTENTIAL,
    MOMENTUM_IN_POTENTIAL,
    UNKNOWN_SYMBOL_IN_FORCES,
    UNKNOWN_FUNCTION,
    WRONG_ARITY,
    UNUSED_CONTROL_MECHANICS,
    UNUSED_CONTROL_GENERAL,
    SYNTAX_IN_EXPRESSION,
    BAD_CHARACTER_IN_LITERAL_STRING,
    NON_ASCII_BEFORE_ERROR,
    ERROR_AFTER_ESCAPE,
    ERROR_IN_MULTILINE_STRING,
    ERROR_AFTER_LINE_CONTINUATIONS,
    SYNTAX_ERROR_AFTER_LINE_CONTINUATION,
];

#[test]
fn malformed_files_return_errors_without_panicking() {
    all_rejected_without_panicking(MALFORMED);
}
