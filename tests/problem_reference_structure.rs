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
        "reference.structure.u: unknown arc `glide`; an arc is `bang(<bound>)`, `singular`, `interior`, `saturated`, `coast`, `boundary` or `free`",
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
        &with(r#"structure = { u = ["bang(-c)", "boundary"] }"#),
        Some((18, 32)),
        "reference.structure.u: `boundary` is an arc on which a state constraint is active, and the problem has none",
    );
    rejects(
        &with(r#"structure = { u = ["bang(1/0)", "bang(c)"] }"#),
        Some((18, 20)),
        "not a finite number",
    );
}

/// The speed-limited double integrator, with `[path]` replaced by `replacement` when given.
fn speed_limit(replacement: Option<&str>) -> rigid_tmin::problem::Problem {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/constrained/di_speed_limit.toml"
    );
    let mut text = std::fs::read_to_string(path).unwrap();
    if let Some(r) = replacement {
        text = text.replace("[path]\nconstraints = [\"v - vmax\"]\n", r);
    }
    rigid_tmin::problem::Problem::parse(path, &text).expect("valid")
}

#[test]
fn a_published_boundary_arc_is_compared_with_the_structure_stages() {
    use rigid_tmin::pipeline::{Pipeline, PipelineSettings, Start};
    let p = speed_limit(None);
    assert_eq!(
        p.reference.as_ref().unwrap().structure["u"],
        [
            ReferenceArc::Bang(1.0),
            ReferenceArc::Boundary(None),
            ReferenceArc::Bang(-1.0)
        ]
    );
    let pipeline = Pipeline::new(&p, PipelineSettings::default()).unwrap();
    let solution = pipeline.solve(&Start::intervals(100), &mut ());
    let stage = solution
        .structure
        .as_ref()
        .expect("a structure stage")
        .as_ref()
        .unwrap();
    let reference = stage.reference.as_ref().expect("a [reference] comparison");
    let m = &reference.structure[0];
    assert_eq!(m.control, "u");
    assert_eq!(m.reference, ["bang(1)", "boundary", "bang(-1)"]);
    assert_eq!(m.ours, ["bang(1)", "boundary(v - vmax <= 0)", "bang(-1)"]);
    assert!(m.matches);
    // Named, written either way.
    for (constraint, matches) in [
        ("v - vmax", true),
        ("v - vmax <= 0", true),
        ("x - 3", false),
    ] {
        let mut q = p.clone();
        let r = q.reference.as_mut().unwrap();
        r.structure["u"][1] = ReferenceArc::Boundary(Some(constraint.into()));
        let pipeline = Pipeline::new(&q, PipelineSettings::default()).unwrap();
        let solution = pipeline.solve(&Start::intervals(100), &mut ());
        let r = solution.structure.unwrap().unwrap().reference.unwrap();
        assert_eq!(r.structure[0].matches, matches, "{constraint}");
    }
}

#[test]
fn a_published_boundary_arc_is_refused_by_name_when_the_polish_would_shoot_it() {
    use rigid_tmin::pipeline::{Pipeline, PipelineSettings, Start};
    use rigid_tmin::shooting::{SetupError, ShootingError};
    // v <= 3 never bites: the free bang-bang extremal is certified, and then the published
    // structure (with its boundary arc) cannot be shot as it stands.
    let p = speed_limit(Some("[state_bounds]\nv = { max = 3.0 }\n"));
    let pipeline = Pipeline::new(&p, PipelineSettings::default()).unwrap();
    let solution = pipeline.solve(&Start::intervals(100), &mut ());
    let polish = solution
        .polish
        .as_ref()
        .expect("polished")
        .as_ref()
        .unwrap();
    match polish.indirect.reference_structure.as_ref() {
        Some(Err(ShootingError::Setup(SetupError::BoundaryArc { control, .. }))) => {
            assert_eq!(control, "u")
        }
        Some(Err(e)) => panic!("{e}"),
        Some(Ok(_)) => panic!("a boundary arc was shot"),
        None => panic!("the published structure was not tried"),
    }
}
