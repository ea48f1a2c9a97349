//! Decisions on user input that must not depend on units or on terms that cancel: the
//! singular analysis of a control scaled by 1e-14 … 1e10 reaches one verdict, and a control
//! that enters only through an identity (`sin(w)^2 + cos(w)^2 - 1`) is rejected as having no
//! effect, where it used to be analysed as singular and fail the polish.

use rigid_tmin::model::Model;
use rigid_tmin::pmp::singular::SingularAnalysis;
use rigid_tmin::pmp::PontryaginSystem;
use rigid_tmin::problem::Problem;

fn double_integrator(rate: &str, extra_control: bool) -> Result<Problem, String> {
    let w = if extra_control {
        "w = { min = -1, max = 1 }\n"
    } else {
        ""
    };
    let text = format!(
        "name = \"di\"\n[dynamics]\nx = \"v\"\nv = \"{rate}\"\n[controls]\nu = {{ min = -1, max = 1 }}\n{w}[initial]\nx = 1.0\nv = 0.0\n[final]\nx = 0.0\nv = 0.0\n"
    );
    Problem::parse("di.toml", &text).map_err(|e| e.to_string())
}

/// The verdict on a singular arc of u, in words that do not depend on the numbers.
fn verdict(problem: &Problem) -> String {
    let system = PontryaginSystem::derive(problem, &Model::new(problem));
    match &system.singular[0] {
        SingularAnalysis::Vanishes { possible, .. } => format!("vanishes, possible {possible:?}"),
        other => format!("{other:?}").chars().take(40).collect(),
    }
}

#[test]
fn the_singular_verdict_does_not_depend_on_the_scale_of_the_control() {
    let reference = verdict(&double_integrator("u", false).unwrap());
    assert_eq!(reference, "vanishes, possible Some(false)");
    for scale in ["1e-14", "1e-10", "1e-3", "1e3", "1e10"] {
        let problem = double_integrator(&format!("{scale}*u"), false).unwrap();
        assert_eq!(verdict(&problem), reference, "u scaled by {scale}");
    }
}

#[test]
fn a_control_that_enters_only_through_an_identity_has_no_effect() {
    let e = double_integrator("u + sin(w)^2 + cos(w)^2 - 1", true).unwrap_err();
    assert!(
        e.contains("di.toml:7:1") && e.contains("control `w`") && e.contains("cancel"),
        "{e}"
    );
    // A control that is genuinely small is not cancelled.
    assert!(double_integrator("u + 1e-12*w", true).is_ok());
}

#[test]
fn an_inverse_mass_that_turns_indefinite_along_the_motion_is_a_warning() {
    use rigid_tmin::pipeline::{Pipeline, PipelineSettings, Start};
    // a22 = 1 - q1/2 is positive at the start and negative past q1 = 2 on the way to 3; q2 and
    // p2 stay 0, so q1 moves as a double integrator: q1 = t²/2 reaches 2 at t = 2, T = 2√3.
    let text = r#"
        name = "indefinite metric"
        [mechanics]
        coordinates = ["q1", "q2"]
        momenta = ["p1", "p2"]
        inverse_mass = [["1", "0"], ["0", "1 - 0.5*q1"]]
        potential = "0"
        forces = ["u1", "u2"]
        [controls]
        u1 = { min = -1, max = 1 }
        u2 = { min = -1, max = 1 }
        [initial]
        q1 = 0.0
        q2 = 0.0
        p1 = 0.0
        p2 = 0.0
        [final]
        q1 = 3.0
        q2 = 0.0
        p1 = 0.0
        p2 = 0.0
    "#;
    let problem = Problem::parse("indefinite.toml", text).unwrap();
    let settings = PipelineSettings {
        run_polish: false,
        refinement_check: false,
        ..PipelineSettings::default()
    };
    let solution = Pipeline::new(&problem, settings)
        .unwrap()
        .solve(&Start::intervals(60), &mut ());
    let Some(Ok(stage)) = &solution.structure else {
        panic!("structure stage")
    };
    let w = stage.indefinite_metric.as_ref().expect("a warning");
    assert!((2.0..2.2).contains(&w.time), "{w:?}");
    assert_eq!(w.pivot.0, 1);
    assert!(w.pivot.1 < 0.0);
    assert!(w
        .to_string()
        .contains("not positive definite along the solution"));
    // The seed's a(q) = diag(1, 1/(1 + q1²), 1) is positive definite everywhere.
    let seed = Problem::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/manipulator3.toml"
    ))
    .unwrap();
    let trajectory = &solution.direct.trajectory;
    assert!(rigid_tmin::structure::metric::indefinite_metric(&problem, trajectory).is_some());
    let direct = Pipeline::new(
        &seed,
        PipelineSettings {
            run_structure: false,
            run_polish: false,
            ..PipelineSettings::default()
        },
    )
    .unwrap()
    .solve(&Start::intervals(40), &mut ());
    assert!(
        rigid_tmin::structure::metric::indefinite_metric(&seed, &direct.direct.trajectory)
            .is_none()
    );
}
