//! `[path] constraints` (issue 28, items 1 and 2): read with located errors, analysed by the
//! maximum principle for pure state constraints (order, boundary control law, multiplier of a
//! boundary arc, junction conditions); their solution is in `tests/path_direct.rs`.
//! The expected orders and laws are derived by hand in the comments (independent of the tool).

#[path = "support/cli.rs"]
mod cli;
#[path = "support/problem_text.rs"]
mod problem_text;
use cli::{rigid_tmin, scratch, write_file as write};
use problem_text::rejects;
use rigid_tmin::model::Model;
use rigid_tmin::pmp::{BoundaryLaw, ConstraintOrder, LawBounds, PontryaginSystem};
use rigid_tmin::problem::Problem;

/// The double integrator from rest to rest at x = 1, with `[path]` lines to append.
fn double_integrator(path: &str) -> String {
    format!(
        "name = \"di\"\n[parameters]\nvmax = 0.5\n[dynamics]\nx = \"v\"\nv = \"u\"\n\
         [controls]\nu = {{ min = -1, max = 1 }}\n{path}\n[initial]\nx = 0.0\nv = 0.0\n\
         [final]\nx = 1.0\nv = 0.0\n"
    )
}

#[test]
fn a_path_constraint_is_refused_with_its_place_and_reason() {
    // Line 9 is the `constraints = [...]` line; the column is that of the string.
    rejects(
        &double_integrator("[path]\nconstraints = [\"v - u\"]"),
        Some((10, 16)),
        "contains the control `u`: a path constraint is a pure state constraint g(x) ≤ 0; constraints mixed in states and controls are not supported",
    );
    rejects(
        &double_integrator("[path]\nconstraints = [\"v - w\"]"),
        Some((10, 21)),
        "unknown symbol `w`",
    );
    rejects(
        &double_integrator("[path]\nconstraints = [\"vmax - 1\"]"),
        Some((10, 16)),
        "involves no state and is -0.5 ≤ 0 everywhere: it constrains nothing",
    );
    rejects(
        &double_integrator("[path]\nconstraints = [\"1 + vmax\"]"),
        Some((10, 16)),
        "no motion can satisfy it",
    );
    // x(0) = 0 violates 0.5 - x ≤ 0.
    rejects(
        &double_integrator("[path]\nconstraints = [\"0.5 - x\"]"),
        Some((10, 16)),
        "at the initial state: the problem is infeasible",
    );
    // x(T) = 1 violates x - 0.9 ≤ 0 (the final state is fixed in every component).
    rejects(
        &double_integrator("[path]\nconstraints = [\"x - 0.9\"]"),
        Some((10, 16)),
        "at the final state: the problem is infeasible",
    );
    rejects(
        &double_integrator("[path]\nconstraints = [\"v - vmax\", \"v - vmax\"]"),
        Some((10, 28)),
        "path.constraints[2] = `v - vmax` repeats path.constraints[1]",
    );
    rejects(
        &double_integrator("[path]\nconstraints = [\"1/(v - v)\"]"),
        Some((10, 16)),
        "involves no state and is not a finite number (inf: division by zero)",
    );
    // Defined at x(0) = (0, 0), not at x(T) = (1, 0).
    rejects(
        &double_integrator("[path]\nconstraints = [\"sqrt(0.5 - x) - 1\"]"),
        Some((10, 16)),
        "is not finite at the final state (NaN: a value outside a function's domain)",
    );
    rejects(
        &double_integrator("[path]\nconstraints = []"),
        Some((10, 15)),
        "path.constraints is empty",
    );
    rejects(
        &double_integrator("[path]\nlimits = [\"v\"]"),
        Some((10, 1)),
        "unknown field `limits`",
    );
}

fn analysed(text: &str) -> PontryaginSystem {
    let problem = Problem::parse("p.toml", text).unwrap_or_else(|e| panic!("{e}"));
    let model = Model::new(&problem);
    PontryaginSystem::derive(&problem, &model)
}

#[test]
fn a_speed_limit_is_of_order_one_and_a_position_limit_of_order_two() {
    // g = v - vmax: ġ = u (order 1), u = 0 on the arc, μ = -(dν/dt)/1 = λ_x (ν = λ_v,
    // dλ_v/dt = -λ_x). g = x - 2: ġ = v, g̈ = u (order 2), u = 0, μ = (d²ν/dt²)/1 = 0.
    let system = analysed(&double_integrator(
        "[path]\nconstraints = [\"v - vmax\", \"x - 2\"]",
    ));
    let ctx = &system.context;
    for (j, (q, multiplier)) in [(1, "lambda_x"), (2, "0")].into_iter().enumerate() {
        let a = &system.state_constraints[j];
        let ConstraintOrder::Order(arc) = &a.order else {
            panic!("constraint {j}: {:?}", a.order);
        };
        assert_eq!(arc.order, q);
        assert_eq!(arc.controls, [0]);
        let BoundaryLaw::Feedback {
            law,
            multiplier: Some(mu),
            within_bounds,
            ..
        } = &arc.law
        else {
            panic!("constraint {j}: {:?}", arc.law);
        };
        assert!(ctx.is_zero(*law), "{}", ctx.display(*law));
        assert_eq!(
            *within_bounds,
            LawBounds::Constant {
                value: 0.0,
                within: true
            }
        );
        assert_eq!(ctx.display(*mu), multiplier);
    }
}

#[test]
fn a_law_outside_the_bounds_and_a_joint_speed_limit_in_mechanics_form() {
    // v ≤ vmax + x with ẋ = v: ġ = u - v, so on the arc u = v = vmax + x, at least 0.5:
    // a law of the state. With dynamics v' = u + 3: ġ = u + 3, u = -3 outside [-1, 1].
    let system = analysed(&double_integrator(
        "[path]\nconstraints = [\"v - vmax - x\"]",
    ));
    let ConstraintOrder::Order(arc) = &system.state_constraints[0].order else {
        panic!()
    };
    assert!(matches!(
        arc.law,
        BoundaryLaw::Feedback {
            within_bounds: LawBounds::AlongTheArc,
            ..
        }
    ));
    let pushed = double_integrator("[path]\nconstraints = [\"v - vmax\"]")
        .replace("v = \"u\"", "v = \"u + 3\"");
    let system = analysed(&pushed);
    let ConstraintOrder::Order(arc) = &system.state_constraints[0].order else {
        panic!()
    };
    assert!(matches!(
        arc.law,
        BoundaryLaw::Feedback {
            within_bounds: LawBounds::Constant { value, within: false },
            ..
        } if value == -3.0
    ));
    // The seed's arm: q2' = p2 / (1 + q1²) ≤ 0.3, a joint speed in mechanics form. Its
    // derivative contains ṗ2 = u2 - ∂H/∂q2: order 1 in u2 alone, the law a function of the state.
    let seed = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/manipulator3.toml"
    ))
    .unwrap()
    .replace(
        "[initial]",
        "[path]\nconstraints = [\"p2/(1 + q1^2) - 0.3\"]\n\n[initial]",
    );
    let system = analysed(&seed);
    let ConstraintOrder::Order(arc) = &system.state_constraints[0].order else {
        panic!("{:?}", system.state_constraints[0].order)
    };
    assert_eq!((arc.order, arc.controls.as_slice()), (1, &[1usize][..]));
    assert!(matches!(
        arc.law,
        BoundaryLaw::Feedback {
            control: 1,
            multiplier: Some(_),
            within_bounds: LawBounds::AlongTheArc,
            ..
        }
    ));
}

#[test]
fn analyze_reports_the_constraints() {
    let dir = scratch("path-constraints");
    let file = write(
        &dir,
        "di.toml",
        &double_integrator("[path]\nconstraints = [\"v - vmax\", \"x - 2\"]"),
    );
    let out = rigid_tmin(&["analyze", &file]);
    let md = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{md}");
    assert!(md.contains("### 1. v - vmax <= 0"), "{md}");
    assert!(
        md.contains("Order 1: u appears first in d^1g/dt^1."),
        "{md}"
    );
    assert!(
        md.contains("Boundary control law: u = 0 (a constant within"),
        "{md}"
    );
    assert!(md.contains("mu = lambda_x"), "{md}");
    assert!(
        md.contains("Order 2: u appears first in d^2g/dt^2."),
        "{md}"
    );
    let out = rigid_tmin(&["analyze", &file, "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let first = &json["state_constraints"][0];
    assert_eq!(first["order"], 1);
    assert_eq!(first["law"], "u = 0");
    assert_eq!(first["multiplier"], "lambda_x");
    assert_eq!(first["law_bounds"], "within");
    // A problem without them has no such key (the catalogue's analysis is unchanged).
    let out = rigid_tmin(&["analyze", "problems/double_integrator.toml", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert!(json.get("state_constraints").is_none());
}

#[test]
fn state_bounds_are_analysed_as_state_constraints() {
    // -0.5 ≤ v ≤ 0.5 gives min - v ≤ 0 and v - max ≤ 0, both of order 1 with u = 0 on the arc
    // and μ = ∓λ_x (ġ = ∓u, dν/dt = -λ_x): after the path constraints, in state order.
    let text = double_integrator("[path]\nconstraints = [\"x - 2\"]").replace(
        "[initial]",
        "[state_bounds]\nv = { min = -0.5, max = 0.5 }\n[initial]",
    );
    let system = analysed(&text);
    use rigid_tmin::pmp::ConstraintSource;
    let sources: Vec<ConstraintSource> =
        system.state_constraints.iter().map(|a| a.source).collect();
    assert_eq!(
        sources,
        [
            ConstraintSource::Path(0),
            ConstraintSource::StateBound {
                state: 1,
                upper: false
            },
            ConstraintSource::StateBound {
                state: 1,
                upper: true
            },
        ]
    );
    let ctx = &system.context;
    for (a, mu) in system.state_constraints[1..]
        .iter()
        .zip(["-lambda_x", "lambda_x"])
    {
        let ConstraintOrder::Order(arc) = &a.order else {
            panic!("{:?}", a.order)
        };
        assert_eq!(arc.order, 1);
        let BoundaryLaw::Feedback {
            law,
            multiplier: Some(m),
            ..
        } = &arc.law
        else {
            panic!("{:?}", arc.law)
        };
        assert!(ctx.is_zero(*law));
        assert_eq!(ctx.display(*m), mu);
    }
}
