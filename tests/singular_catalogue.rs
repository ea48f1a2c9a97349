//! The singular-arc verdicts on the catalogue and on constructed cases: impossible arcs,
//! undetermined controls, degenerate laws, non-affine controls, and sampling near the data.

use rigid_tmin::model::Model;
use rigid_tmin::pmp::{PontryaginSystem, SingularAnalysis};
use rigid_tmin::problem::Problem;

fn derive_file(name: &str) -> PontryaginSystem {
    let path = format!("{}/problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let problem = Problem::load(&path).expect("problem loads");
    PontryaginSystem::derive(&problem, &Model::new(&problem))
}

fn derive_text(text: &str) -> PontryaginSystem {
    let problem = Problem::parse("case.toml", text).expect("valid problem");
    PontryaginSystem::derive(&problem, &Model::new(&problem))
}

#[test]
fn rotor_and_double_integrator_have_no_singular_arc() {
    for name in ["rigid_rotor", "double_integrator"] {
        match &derive_file(name).singular[0] {
            SingularAnalysis::Vanishes { possible, .. } => {
                assert_eq!(*possible, Some(false), "{name}")
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn pendulum_singular_arc_is_impossible() {
    let system = derive_file("pendulum");
    let arc = system.singular[0].arc().expect("a formal law");
    assert_eq!(arc.possible, Some(false));
}

#[test]
fn brachistochrone_control_is_not_affine() {
    assert!(matches!(
        derive_file("brachistochrone").singular[0],
        SingularAnalysis::NotAffine
    ));
}

/// A pendulum with an independent slider: u's formal law is 0/0 on its surface.
#[test]
fn a_law_that_is_zero_over_zero_on_the_surface_is_flagged() {
    let system = derive_text(
        r#"
name = "pendulum and slider"
[mechanics]
coordinates = ["q", "s"]
momenta = ["p", "r"]
inverse_mass = [["1", "0"], ["0", "1"]]
potential = "1 - cos(q)"
forces = ["u", "w"]
[controls]
u = { min = -0.5, max = 0.5 }
w = { min = -1, max = 1 }
[initial]
q = 0
s = 0
p = 0
r = 0
[final]
q = "pi"
s = 1
p = 0
r = 0
"#,
    );
    let arc = system.singular[0].arc().expect("a formal law");
    assert_eq!(arc.order, 2);
    assert_eq!(arc.coefficient_vanishes_on_surface, Some(true));
}

/// States far from [0.3, 1.7] and dynamics undefined there: the verdict comes from points
/// near the problem's own data.
#[test]
fn the_surface_is_sampled_near_the_problem_data() {
    let system = derive_text(
        r#"
name = "shifted"
[mechanics]
coordinates = ["q1", "q2"]
momenta = ["p1", "p2"]
inverse_mass = [["1", "0"], ["0", "1/(1 + log(q1 - 3)^2)"]]
forces = ["u1", "u2"]
[controls]
u1 = { min = -1, max = 1 }
u2 = { min = -6, max = 6 }
[initial]
q1 = 5
q2 = 0
p1 = 2
p2 = 0
[final]
q1 = 6
q2 = 0.363
p1 = 0
p2 = 0
"#,
    );
    let arc = system.singular[1].arc().expect("u2 has a law");
    assert_eq!(arc.order, 1);
    assert_eq!(arc.possible, Some(true));
}
