//! `[reference] structure`, a published arc structure per control (`docs/problem-format.md`):
//! the seed problem's structure (18) loads, and each rule rejects a malformed file at the right
//! place.

#[path = "support/problem_text.rs"]
mod problem_text;

use problem_text::*;
use rigid_tmin::problem::ReferenceArc;

#[test]
fn manipulator_structure_is_the_papers_structure_18() {
    let p = load("manipulator3.toml");
    let r = p.reference.as_ref().expect("a [reference]");
    assert_eq!(
        r.structure["u1"],
        [ReferenceArc::Bang(-1.0), ReferenceArc::Bang(1.0)]
    );
    assert_eq!(
        r.structure["u2"],
        [
            ReferenceArc::Singular,
            ReferenceArc::Bang(6.0),
            ReferenceArc::Bang(-6.0)
        ]
    );
    assert!(!r.structure.contains_key("u3"));
}

/// A double integrator whose `[reference]` ends with `line` (line 17 of the file).
fn with(line: &str) -> String {
    format!(
        r#"name = "di"
[parameters]
c = 2.0
[dynamics]
x = "v"
v = "u"
[controls]
u = {{ min = "-c", max = "c" }}
[initial]
x = 1.0
v = 0.0
[final]
x = 0.0
v = 0.0
[reference]
source = "test"
switching_times = {{ u = [1.0] }}
{line}
"#
    )
}

#[test]
fn a_structure_with_expressions_for_its_bounds_loads() {
    let p = rigid_tmin::problem::Problem::parse(
        "ok.toml",
        &with(r#"structure = { u = ["bang(-c)", " bang(c) "] }"#),
    )
    .expect("valid");
    assert_eq!(
        p.reference.unwrap().structure["u"],
        [ReferenceArc::Bang(-2.0), ReferenceArc::Bang(2.0)]
    );
}

#[test]
fn structure_rules_reject_at_the_right_place() {
    rejects(
        &with(r#"structure = { w = ["bang(-c)", "bang(c)"] }"#),
        Some((18, 15)),
        "reference.structure.w: `w` is not a control; controls: u",
    );
    rejects(
        &with(r#"structure = { u = ["bang(-c)", "glide"] }"#),
        Some((18, 32)),
        "reference.structure.u: unknown arc `glide`; an arc is `bang(<bound>)`, `singular`, `interior`, `saturated`, `coast` or `free`",
    );
    rejects(
        &with(r#"structure = { u = ["bang(-c)", "coast"] }"#),
        Some((18, 32)),
        "reference.structure.u: `coast` is an arc of a norm-bounded group, and u is in none",
    );
    rejects(
        &with(r#"structure = { u = ["bang(1)", "bang(c)"] }"#),
        Some((18, 20)),
        "reference.structure.u: `bang(1)` is not at a bound of u (min -2, max 2)",
    );
    rejects(
        &with(r#"structure = { u = ["bang(-c)", "singular", "bang(c)"] }"#),
        Some((18, 19)),
        "reference.structure.u has 3 arcs but reference.switching_times.u has 1 times",
    );
    rejects(
        &with(r#"structure = { u = [] }"#),
        Some((18, 19)),
        "reference.structure.u is empty",
    );
    rejects(
        &with(r#"structure = { u = ["bang(1/0)", "bang(c)"] }"#),
        Some((18, 20)),
        "not a finite number",
    );
}
