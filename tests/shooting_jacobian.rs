//! The shooting Jacobian is exact: the variational equations (with ∂u_sing/∂z on the singular
//! arc and the interior-arc sensitivity -H_uu⁻¹H_uz) agree with central differences of the
//! residual, on manipulator3's five-phase structure (bang, singular, three bang phases) and on
//! the brachistochrone's interior arc, and with the multipliers of a target manifold.

use rigid_tmin::model::Model;
use rigid_tmin::pmp::PontryaginSystem;
use rigid_tmin::problem::Problem;
use rigid_tmin::shooting::dop853::Settings;
use rigid_tmin::shooting::equations::ShootingProblem;
use rigid_tmin::shooting::flow::{ControlMode, Flow};
use rigid_tmin::shooting::functions::ShotVariables;

fn system(name: &str) -> (Problem, PontryaginSystem) {
    let path = format!("{}/problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let problem = Problem::load(&path).expect("problem loads");
    let model = Model::new(&problem);
    let system = PontryaginSystem::derive(&problem, &model);
    (problem, system)
}

/// The compiled flow of the shot subsystem `states` driven by the first controls of the system,
/// named and bounded as in `controls`.
fn flow(system: &PontryaginSystem, states: &[usize], controls: &[(&str, f64, f64)]) -> Flow {
    let shot = ShotVariables {
        states: states.to_vec(),
        controls: (0..controls.len()).collect(),
    };
    let names = controls.iter().map(|c| c.0.to_string()).collect();
    let bounds = controls.iter().map(|c| (c.1, c.2)).collect();
    Flow::new(system, shot, names, bounds).expect("the subsystem compiles")
}

/// Compares the Jacobian at `w` with central differences, column by column.
fn check(shooting: &mut ShootingProblem, w: &[f64]) {
    let (_, jacobian) = shooting.evaluate(w, true).expect("evaluates");
    let jacobian = jacobian.expect("requested");
    let mut worst = 0.0f64;
    for c in 0..w.len() {
        let h = 1e-6 * (1.0 + w[c].abs());
        let (mut a, mut b) = (w.to_vec(), w.to_vec());
        a[c] += h;
        b[c] -= h;
        let (ra, _) = shooting.evaluate(&a, false).expect("evaluates");
        let (rb, _) = shooting.evaluate(&b, false).expect("evaluates");
        for r in 0..ra.len() {
            let fd = (ra[r] - rb[r]) / (2.0 * h);
            let error = (jacobian[(r, c)] - fd).abs() / (1.0 + fd.abs());
            worst = worst.max(error);
            assert!(
                error < 1e-6,
                "row {r} ({:?}) column {c}: variational {} against differences {fd}",
                shooting.conditions[r],
                jacobian[(r, c)]
            );
        }
    }
    assert!(worst > 0.0, "the comparison compared something");
}

#[test]
fn manipulator3_jacobian_with_a_singular_arc_matches_differences() {
    let (_problem, system) = system("manipulator3");
    let mut flow = flow(
        &system,
        &[0, 1, 3, 4],
        &[("u1", -1.0, 1.0), ("u2", -6.0, 6.0)],
    );
    use ControlMode::{Fixed, Singular};
    let phases = vec![
        vec![Fixed(-1.0), Fixed(-6.0)],
        vec![Fixed(-1.0), Singular],
        vec![Fixed(-1.0), Fixed(6.0)],
        vec![Fixed(1.0), Fixed(6.0)],
        vec![Fixed(1.0), Fixed(-6.0)],
    ];
    let x0 = vec![1.0, 0.0, 2.0, 0.0];
    let xf = vec![Some(2.0), Some(0.363), Some(0.0), Some(0.0)];
    let mut shooting = ShootingProblem::new(&mut flow, phases, x0.clone(), xf, Settings::default());
    // A point near the extremal, not on it: the costates of the extremal at t = 0, durations
    // close to its own, interior starts from one sweep of the integrator, then perturbed.
    let durations = [7.2e-5, 2.6953, 0.4202, 0.1830, 0.6024];
    let mut starts = vec![[x0.clone(), vec![-0.8959, -1.209e-3, -2.7918, 2.2e-8]].concat()];
    for j in 1..durations.len() {
        starts.push(starts[j - 1].clone());
    }
    let w = shooting.pack(&starts, &[], &durations);
    let sweep = shooting.sweep(&w, false, false).expect("integrates");
    let mut chained = vec![starts[0].clone()];
    chained.extend(sweep.ends[..durations.len() - 1].iter().cloned());
    let mut w = shooting.pack(&chained, &[], &durations);
    for (i, v) in w.iter_mut().enumerate() {
        *v *= 1.0 + 1e-3 * ((i % 5) as f64 - 2.0) / 2.0;
    }
    assert_eq!(w.len(), shooting.unknowns());
    assert_eq!(shooting.conditions.len(), shooting.unknowns());
    check(&mut shooting, &w);
}

#[test]
fn brachistochrone_jacobian_on_an_interior_arc_matches_differences() {
    let (_problem, system) = system("brachistochrone");
    let mut flow = flow(
        &system,
        &[0, 1, 2],
        &[("theta", -std::f64::consts::FRAC_PI_2, std::f64::consts::PI)],
    );
    let phases = vec![vec![ControlMode::Interior]];
    let x0 = vec![0.0, 10.0, 0.0];
    let xf = vec![Some(10.0), Some(5.0), None];
    let mut shooting = ShootingProblem::new(&mut flow, phases, x0, xf, Settings::default());
    shooting.warm_starts = vec![vec![0.1]];
    // λ(0) near the cycloid's (λ_v(0) > 0 so that H is at a maximum in θ), T near 1.8.
    let w = vec![-0.055, 0.05, 0.1, 1.79];
    check(&mut shooting, &w);
}

#[test]
fn a_target_manifold_jacobian_with_its_multipliers_matches_differences() {
    // Two coupled nonlinear constraints on the free final states (x, y, vx), vy fixed: the
    // transversality rows carry μ ∂²g/∂x², the constraint rows ∇g, both through Φ and F.
    let text = r#"
name = "plane"
[dynamics]
x = "vx"
y = "vy"
vx = "ux"
vy = "uy"
[controls]
ux = { min = -1, max = 1 }
uy = { min = -1, max = 1 }
[initial]
x = 2.0
y = 2.0
vx = 0.0
vy = 0.0
[final]
vy = 0.0
constraints = ["x*y + sin(x) - 0.5", "x + vx^2*y - 1"]
"#;
    let problem = Problem::parse("plane.toml", text).expect("parses");
    let model = Model::new(&problem);
    let system = PontryaginSystem::derive(&problem, &model);
    let mut flow = flow(
        &system,
        &[0, 1, 2, 3],
        &[("ux", -1.0, 1.0), ("uy", -1.0, 1.0)],
    );
    use ControlMode::Fixed;
    let phases = vec![
        vec![Fixed(-1.0), Fixed(-1.0)],
        vec![Fixed(1.0), Fixed(-1.0)],
    ];
    let x0 = vec![2.0, 2.0, 0.0, 0.0];
    let xf = vec![None, None, None, Some(0.0)];
    let mut shooting = ShootingProblem::new(&mut flow, phases, x0.clone(), xf, Settings::default());
    assert_eq!(shooting.targets(), 2);
    shooting.multiplier_guess = vec![0.7, -0.4];
    let starts = vec![
        [x0, vec![0.3, 0.2, 0.9, 1.1]].concat(),
        vec![1.4, 1.3, -1.1, -0.9, 0.31, 0.18, -0.2, 0.1],
    ];
    let w = shooting.pack(&starts, &[], &[1.1, 0.9]);
    assert_eq!(shooting.multipliers(&w), vec![0.7, -0.4]);
    assert_eq!(shooting.conditions.len(), shooting.unknowns());
    check(&mut shooting, &w);
}

#[test]
fn a_saturated_arc_of_a_norm_group_jacobian_matches_differences() {
    // u = F ν/‖ν‖ turns with ν = (λ_vx, λ_vy): ∂u/∂z = (F/‖ν‖)(I − n nᵀ) ∂ν/∂z in Φ.
    let (_problem, system) = system("planar_intercept");
    let mut flow = flow(
        &system,
        &[0, 1, 2, 3],
        &[("ux", -1.0, 1.0), ("uy", -1.0, 1.0)],
    );
    let phases = vec![vec![ControlMode::Saturated, ControlMode::Saturated]];
    let x0 = vec![0.0, 0.0, 0.0, 1.0];
    let xf = vec![Some(2.0), Some(0.0), None, None];
    let mut shooting = ShootingProblem::new(&mut flow, phases, x0, xf, Settings::default());
    // λ(0) with λ_v(0) and λ_x not parallel, so that the thrust turns along the arc.
    let w = vec![0.4, -0.3, 0.6, 0.9, 2.4];
    assert_eq!(shooting.conditions.len(), shooting.unknowns());
    check(&mut shooting, &w);
}

#[test]
fn a_singular_arc_of_a_norm_group_and_the_backward_phase_after_it_match_differences() {
    // Saturated, singular (u_g = -B⁻¹A with ∂u/∂z = -B⁻¹ ∂(d²ν/dt²)/∂z), saturated shot backwards
    // from z(T): its unknowns are the end point, its Φ the backward sensitivity, its duration
    // moves its start by -F.
    let (_problem, system) = system("norm_singular");
    let mut flow = flow(&system, &[0, 1, 2], &[("uy", -1.0, 1.0), ("uw", -1.0, 1.0)]);
    use ControlMode::{Saturated, Singular};
    let phases = vec![
        vec![Saturated, Saturated],
        vec![Singular, Singular],
        vec![Saturated, Saturated],
    ];
    let x0 = vec![0.0, -0.3, -0.4];
    let xf = vec![Some(2.0), Some(0.36), Some(0.48)];
    let mut shooting = ShootingProblem::new(&mut flow, phases, x0.clone(), xf, Settings::default());
    assert_eq!(shooting.reversed, vec![false, false, true]);
    // Near the extremal (λ(0) = (1, 0.1, 0.1333), junctions at 1/3 and T - 0.4), not on it, so
    // that ν_g stays away from 0 on the saturated phases.
    let starts = vec![
        [x0, vec![1.02, 0.11, 0.12]].concat(),
        vec![0.31, 0.01, -0.02, 1.0, 0.02, -0.01],
        // The start of the backward phase is integrated, not an unknown: not packed.
        vec![f64::NAN; 6],
    ];
    let end = vec![2.0, 0.36, 0.48, 0.98, 0.3, 0.4];
    let w = shooting.pack(&starts, &end, &[0.3, 1.34, 0.36]);
    assert_eq!(w.len(), shooting.unknowns());
    let sweep = shooting.sweep(&w, false, false).expect("integrates");
    assert_eq!(
        sweep.ends[2], end,
        "the backward phase ends at its unknowns"
    );
    check(&mut shooting, &w);
}
