//! `[reference.table]`, a published table of the trajectory, and the costate normalisation
//! `<costate>(<time>) = <value>` (`docs/problem-format.md`, `[reference.table]` and group 6 of
//! "Validation rules and messages"): the seed problem's Table 1 loads as printed, the
//! normalisation parser accepts and rejects what it should, and each rule of the table rejects
//! a malformed file at the right place.

#[path = "support/problem_text.rs"]
mod problem_text;

use problem_text::*;
use rigid_tmin::problem::{parse_normalization, Normalization, Problem};

// ---------------------------------------------------------------------------------------------
// The seed problem's Table 1
// ---------------------------------------------------------------------------------------------

#[test]
fn manipulator_table_is_the_papers_table_1_as_printed() {
    let p = load("manipulator3.toml");
    let table = p
        .reference
        .as_ref()
        .and_then(|r| r.table.as_ref())
        .expect("manipulator3.toml has a [reference.table]");
    assert_eq!(
        table.columns,
        ["t", "q1", "q2", "p1", "p2", "lambda_q1", "nu_p1", "nu_p2"]
    );
    assert_eq!(table.rows.len(), 31);
    assert!(table.rows.iter().all(|row| row.len() == 8));
    assert_eq!(table.decimals, 3);
    assert!(table.source.as_deref().unwrap().starts_with("Table 1"));

    // The suspicious entry is kept as printed.
    let nu_p2 = table.column("nu_p2").unwrap();
    assert_eq!(nu_p2[12], -0.063);
    assert_eq!(table.rows[12][7], -0.063);
    assert_eq!(table.rows[12][0], 3.152);

    let t = table.times();
    assert_eq!(t.len(), 31);
    assert_eq!((t[0], t[10], t[20], t[30]), (2.695, 3.115, 3.298, 3.900));
    assert!(t.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(table.column("lambda_q1").unwrap()[10], -10.0);
    assert_eq!(table.column("q3"), None);

    assert_eq!(
        table.normalize,
        Some(Normalization {
            costate: 0,
            name: "lambda_q1".to_string(),
            time: 3.115,
            value: -10.0,
        })
    );
}

// ---------------------------------------------------------------------------------------------
// The normalisation parser
// ---------------------------------------------------------------------------------------------

fn manipulator() -> Problem {
    load("manipulator3.toml")
}

fn rejected(text: &str, needle: &str) {
    let p = manipulator();
    match parse_normalization(text, &p) {
        Ok(n) => panic!("{text:?} accepted as {n:?}; expected an error containing {needle:?}"),
        Err(e) => assert!(
            e.to_string().contains(needle),
            "{text:?}: {e:?} lacks {needle:?}"
        ),
    }
}

const FORM: &str = r#"expected <costate>(<time>) = <value>, e.g. "lambda_q1(3.1155) = -10""#;

#[test]
fn normalization_accepts_the_documented_syntax() {
    let p = manipulator();
    let n = parse_normalization("lambda_q1(3.1155)=-10", &p).unwrap();
    assert_eq!(
        n,
        Normalization {
            costate: 0,
            name: "lambda_q1".to_string(),
            time: 3.1155,
            value: -10.0,
        }
    );
    let n = parse_normalization(" nu_p2 ( 0 ) = 1e-3 ", &p).unwrap();
    assert_eq!(n.costate, p.state_index("p2").unwrap());
    assert_eq!(n.name, "nu_p2");
    assert_eq!((n.time, n.value), (0.0, 1e-3));
    let n = parse_normalization("lambda_q3(2.5E+0) = +4", &p).unwrap();
    assert_eq!((n.costate, n.time, n.value), (2, 2.5, 4.0));
}

#[test]
fn normalization_rejects_unknown_names() {
    rejected(
        "lambda_q9(1) = 1",
        r#"unknown costate "lambda_q9" (the costates are lambda_q1, lambda_q2, lambda_q3, nu_p1, nu_p2, nu_p3)"#,
    );
    rejected("nu_q1(1) = 1", r#"unknown costate "nu_q1""#);
    rejected(
        "q1(1) = 1",
        r#""q1" is a state, not a costate; its costate is lambda_q1"#,
    );
}

#[test]
fn normalization_rejects_missing_parts() {
    rejected("lambda_q1 3.1155 = -10", FORM);
    rejected("lambda_q1 3.1155 = -10", r#"no "(" after the costate name"#);
    rejected("lambda_q1(3.1155 = -10", r#"no ")" after the time"#);
    rejected("lambda_q1(3.1155) -10", r#"no "=" after ")""#);
    rejected("(3.1155) = -10", "no costate name");
    rejected("", FORM);
}

#[test]
fn normalization_rejects_bad_numbers() {
    rejected("lambda_q1(3.1155) = 0", "the value must be non-zero");
    rejected("lambda_q1(3.1155) = -0.0e5", "the value must be non-zero");
    rejected("lambda_q1(t2) = -10", r#"the time "t2" is not a number"#);
    rejected("lambda_q1() = -10", r#"the time "" is not a number"#);
    rejected(
        "lambda_q1(-1) = -10",
        "the time must be finite and ≥ 0, found -1",
    );
    rejected("lambda_q1(inf) = -10", "the time must be finite and ≥ 0");
    rejected(
        "lambda_q1(1) = -1/10",
        r#"the value "-1/10" is not a number"#,
    );
    rejected("lambda_q1(1) = NaN", "the value must be finite, found NaN");
}

#[test]
fn normalization_example_names_the_problems_own_costate() {
    let p = load("double_integrator.toml");
    let e = parse_normalization("x = 1", &p).unwrap_err().to_string();
    assert!(e.contains(r#"e.g. "lambda_x(3.1155) = -10""#), "{e}");
    let e = parse_normalization("lambda_q1(0) = 1", &p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("(the costates are lambda_x, lambda_v)"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Malformed tables
// ---------------------------------------------------------------------------------------------

// Line 17 is the table's header; each case appends its keys from line 18 on.
const BASE: &str = r#"name = "t"
[mechanics]
coordinates = ["q1"]
momenta = ["p1"]
inverse_mass = [["1"]]
forces = ["u"]
[controls]
u = { min = -1, max = 1 }
[initial]
q1 = 0
p1 = 0
[final]
q1 = 1
p1 = 0
[reference]
source = "test"
[reference.table]
"#;

fn with(keys: &str) -> String {
    format!("{BASE}{keys}")
}

const GOOD: &str =
    "decimals = 2\ncolumns = [\"t\", \"q1\", \"nu_p1\"]\nrows = [[0, 1.5, -2], [0.5, 1.25, 3]]\n";

#[test]
fn a_well_formed_table_loads_with_integers_as_numbers() {
    let p = Problem::parse("good.toml", &with(GOOD)).unwrap_or_else(|e| panic!("{e}"));
    let table = p.reference.unwrap().table.unwrap();
    assert_eq!(table.source, None);
    assert_eq!(table.normalize, None);
    assert_eq!(table.decimals, 2);
    assert_eq!(table.times(), [0.0, 0.5]);
    assert_eq!(table.column("nu_p1").unwrap(), [-2.0, 3.0]);
    assert_eq!(table.column("lambda_q1"), None);

    // One row is enough, and both TOML spellings of the table work.
    let inline = BASE.replace("[reference.table]\n", "")
        + "table = { decimals = 0, columns = [\"t\"], rows = [[0]], normalize = \"nu_p1(0) = 1\" }\n";
    let p = Problem::parse("inline.toml", &inline).unwrap_or_else(|e| panic!("{e}"));
    let table = p.reference.unwrap().table.unwrap();
    assert_eq!(table.rows, [[0.0]]);
    assert_eq!(table.normalize.unwrap().costate, 1);
}

#[test]
fn columns_start_with_t_and_name_states_or_costates_once() {
    let rows = "rows = [[0, 1]]\ndecimals = 3\n";
    rejects(
        &with(&format!("columns = [\"q1\", \"t\"]\n{rows}")),
        Some((18, 12)),
        "reference.table.columns[0] is `q1`; the first column must be `t`, the time",
    );
    rejects(
        &with(&format!("columns = [\"t\", \"q9\"]\n{rows}")),
        Some((18, 17)),
        "unknown column `q9` in reference.table.columns; the columns after `t` are states or costates: q1 p1 lambda_q1 nu_p1",
    );
    rejects(
        &with(&format!("columns = [\"t\", \"u\"]\n{rows}")),
        Some((18, 17)),
        "`u` is a control, not a state or a costate in reference.table.columns",
    );
    rejects(
        &with(&format!("columns = [\"t\", \"q1\", \"q1\"]\n{rows}")),
        Some((18, 23)),
        "reference.table.columns lists `q1` twice",
    );
    rejects(
        &with(&format!("columns = [\"t\", \"t\"]\n{rows}")),
        Some((18, 17)),
        "reference.table.columns lists `t` twice",
    );
    rejects(
        &with(&format!("columns = []\n{rows}")),
        Some((18, 11)),
        "reference.table.columns is empty; the first column must be `t`, followed by states or costates",
    );
}

#[test]
fn rows_have_one_finite_number_per_column() {
    let head = "decimals = 3\ncolumns = [\"t\", \"q1\", \"nu_p1\"]\n";
    rejects(
        &with(&format!("{head}rows = [[0, 1, 2], [1, 2]]\n")),
        Some((20, 20)),
        "reference.table.rows[1] has 2 entries, expected 3 (one per column)",
    );
    rejects(
        &with(&format!("{head}rows = [[0, 1, 2, 3]]\n")),
        Some((20, 9)),
        "reference.table.rows[0] has 4 entries, expected 3 (one per column)",
    );
    rejects(
        &with(&format!("{head}rows = [[0, nan, 2]]\n")),
        Some((20, 13)),
        "reference.table.rows[0][1] (column `q1`) is not a finite number, found NaN",
    );
    rejects(
        &with(&format!("{head}rows = [[0, 1, \"2\"]]\n")),
        Some((20, 16)),
        "invalid type: string \"2\", expected a number (an integer or a float; not an expression)",
    );
    rejects(
        &with(&format!("{head}rows = []\n")),
        Some((20, 8)),
        "reference.table.rows is empty; give at least one row",
    );
}

#[test]
fn times_are_non_negative_and_increase_strictly() {
    let head = "decimals = 3\ncolumns = [\"t\", \"q1\"]\n";
    rejects(
        &with(&format!("{head}rows = [\n  [0.5, 1],\n  [0.5, 2],\n]\n")),
        Some((22, 4)),
        "reference.table.rows[1]: t = 0.5 does not follow t = 0.5 of the row above; the times must increase strictly",
    );
    rejects(
        &with(&format!("{head}rows = [[1, 1], [2, 1], [1.5, 1]]\n")),
        Some((20, 26)),
        "reference.table.rows[2]: t = 1.5 does not follow t = 2 of the row above",
    );
    rejects(
        &with(&format!("{head}rows = [[-0.1, 1]]\n")),
        Some((20, 10)),
        "reference.table.rows[0]: t = -0.1 is negative; the times must be ≥ 0",
    );
}

#[test]
fn decimals_is_an_integer_from_0_to_15() {
    let rest = "columns = [\"t\"]\nrows = [[0]]\n";
    rejects(
        &with(&format!("decimals = 20\n{rest}")),
        Some((18, 12)),
        "reference.table.decimals must be an integer from 0 to 15, found 20",
    );
    rejects(
        &with(&format!("decimals = -1\n{rest}")),
        Some((18, 12)),
        "found -1",
    );
    rejects(
        &with(&format!("decimals = 3.0\n{rest}")),
        Some((18, 12)),
        "invalid type: floating point `3.0`, expected an integer",
    );
    rejects(
        &with(rest),
        Some((17, 1)),
        "missing key `decimals` in [reference.table]",
    );
}

#[test]
fn a_bad_normalization_is_reported_at_its_key() {
    let rest = "decimals = 3\ncolumns = [\"t\"]\nrows = [[0]]\n";
    rejects(
        &with(&format!("normalize = \"lambda_q1(1) = 0\"\n{rest}")),
        Some((18, 1)),
        "reference.table.normalize: the value must be non-zero",
    );
    rejects(
        &with(&format!("{rest}  normalize   =   \"lambda_q2(1) = 1\"\n")),
        Some((21, 3)),
        r#"reference.table.normalize: unknown costate "lambda_q2" (the costates are lambda_q1, nu_p1)"#,
    );
    rejects(
        &with(&format!("{rest}normalize = 'nu_p1 = 1'\n")),
        Some((21, 1)),
        r#"reference.table.normalize: no "(" after the costate name: expected <costate>(<time>) = <value>, e.g. "lambda_q1(3.1155) = -10"; found "nu_p1 = 1""#,
    );
    let dotted = BASE.replace("[reference.table]\n", "")
        + "table.decimals = 3\ntable.columns = [\"t\"]\ntable.rows = [[0]]\ntable.normalize = \"nu_p1(x) = 1\"\n";
    rejects(
        &dotted,
        Some((20, 7)),
        r#"reference.table.normalize: the time "x" is not a number"#,
    );
    rejects(
        &with(&format!("{rest}normalize = 1\n")),
        Some((21, 13)),
        "invalid type: integer `1`, expected a string",
    );
}

#[test]
fn unknown_keys_of_the_table_are_rejected() {
    rejects(
        &with("decimals = 3\ncolumns = [\"t\"]\nrows = [[0]]\nunits = \"s\"\n"),
        Some((21, 1)),
        "unknown field `units`, expected one of `source`, `normalize`, `decimals`, `columns`, `rows`",
    );
}
