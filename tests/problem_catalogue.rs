//! The problem catalogue: every file in `problems/` loads and expands into a model whose reference
//! solution reaches the target, and the complete examples of `docs/problem-format.md` load.

#[path = "support/problem_text.rs"]
mod problem_text;

use problem_text::*;
use rigid_tmin::model::Model;
use rigid_tmin::problem::{Form, Problem, StateKind};

#[test]
fn every_problem_file_loads_and_builds_its_model() {
    let dir = format!("{}/problems", env!("CARGO_MANIFEST_DIR"));
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("problems/ is readable") {
        let path = entry.expect("a directory entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let path = path.to_str().expect("a UTF-8 path").to_string();
        let problem = Problem::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let model = Model::new(&problem);
        assert_eq!(model.n_states(), problem.states.len(), "{path}");
        assert_eq!(model.n_controls(), problem.controls.len(), "{path}");
        assert_eq!(model.rhs.len(), problem.states.len(), "{path}");
        // The right-hand side is finite at the initial state with the controls mid-range.
        let u: Vec<f64> = problem
            .controls
            .iter()
            .map(|c| 0.5 * (c.min + c.max))
            .collect();
        let mut ws = model.workspace();
        let mut f = vec![0.0; model.n_states()];
        let mut jx = vec![0.0; model.jacobian_states.entries.len()];
        let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
        model.evaluate(&problem.initial, &u, &mut ws, &mut f, &mut jx, &mut ju);
        assert!(
            f.iter().chain(&jx).chain(&ju).all(|v| v.is_finite()),
            "{path}: f = {f:?}"
        );
        // Reference data are consistent: T > 0, the switching times of each control increase
        // inside (0, T), and no subsystem needs longer than the whole system.
        if let Some(r) = &problem.reference {
            let t_final = r.final_time.unwrap_or(f64::INFINITY);
            assert!(t_final > 0.0, "{path}: reference.final_time = {t_final}");
            for (control, times) in &r.switching_times {
                assert!(
                    times.windows(2).all(|w| w[0] < w[1])
                        && times.iter().all(|&t| 0.0 < t && t < t_final),
                    "{path}: reference.switching_times.{control} = {times:?}"
                );
            }
            for s in &r.subsystems {
                assert!(
                    !s.states.is_empty() && 0.0 < s.final_time && s.final_time <= t_final,
                    "{path}: reference.subsystems {s:?}"
                );
            }
        }
        names.push(problem.name.clone());
    }
    names.sort();
    for expected in [
        "brachistochrone",
        "double_integrator",
        "manipulator3",
        "pendulum",
        "rigid_rotor",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} missing: {names:?}"
        );
    }
}

#[test]
fn complete_examples_in_the_format_documentation_load() {
    let path = format!("{}/docs/problem-format.md", env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(&path).expect("docs/problem-format.md is readable");
    let mut complete = 0;
    for block in doc.split("```toml\n").skip(1) {
        let text = block.split("```").next().unwrap_or("");
        if !text.starts_with("name = ") {
            continue;
        }
        let problem = Problem::parse("doc.toml", text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let model = Model::new(&problem);
        assert_eq!(model.n_states(), problem.states.len());
        complete += 1;
    }
    assert!(complete >= 2, "one complete example per form");
    let arm = doc
        .split("```toml\n")
        .find(|b| b.starts_with("name = \"two_link_arm\""))
        .and_then(|b| b.split("```").next())
        .expect("the two-link arm example");
    let arm = Problem::parse("arm.toml", arm).unwrap();
    let names: Vec<&str> = arm.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["q1", "q2", "p1", "p2"]);
    assert_eq!(arm.degrees_of_freedom(), Some(2));
}

#[test]
fn double_integrator_reference_is_analytic_and_reaches_the_origin() {
    let p = load("double_integrator.toml");
    assert!(matches!(p.form, Form::General { .. }));
    let r = p.reference.as_ref().unwrap();
    let s6 = 6f64.sqrt();
    assert!((r.final_time.unwrap() - (1.0 + s6)).abs() < 1e-15);
    assert_eq!(r.switching_times["u"].len(), 1);
    assert!((r.switching_times["u"][0] - (1.0 + s6 / 2.0)).abs() < 1e-15);
    // u = -1 then +1: RK4 is exact for this quadratic motion.
    let model = Model::new(&p);
    let x = run_bang_bang(&p, &model, -1.0, 10);
    assert_reaches_target(&p, &x, 1e-12);
}

#[test]
fn brachistochrone_cycloid_reaches_the_end_point() {
    let p = load("brachistochrone.toml");
    let t_final = p.reference.as_ref().unwrap().final_time.unwrap();
    assert!((t_final - 1.801603122453).abs() < 1e-12);
    let g = p.parameters.iter().find(|q| q.name == "g").unwrap().value;
    // The cycloid x = r (phi - sin phi), y = 10 - r (1 - cos phi) with phi = t sqrt(g/r) has
    // theta = phi/2; r = 5/(1 - cos phi_f) for the root phi_f of (phi - sin phi) = 2 (1 - cos phi).
    let r = 2.585999608433;
    let w = 0.5 * (g / r).sqrt();
    let theta = p.controls[0].clone();
    assert!(
        theta.min < 0.0 && theta.max > w * t_final,
        "the bounds must not bind"
    );
    let model = Model::new(&p);
    let mut x = p.initial.clone();
    integrate(&model, &mut x, 0.0, t_final, 4000, &|t| vec![w * t]);
    assert_reaches_target(&p, &x, 1e-8);
    assert!(
        (x[2] - (2.0 * g * 5.0f64).sqrt()).abs() < 1e-8,
        "energy: v = sqrt(2 g h)"
    );
}

#[test]
fn rigid_rotor_expands_the_mechanics_form_and_reaches_the_target() {
    let p = load("rigid_rotor.toml");
    let kinds: Vec<StateKind> = p.states.iter().map(|s| s.kind).collect();
    assert_eq!(kinds, [StateKind::Coordinate, StateKind::Momentum]);
    let r = p.reference.as_ref().unwrap();
    let pi = std::f64::consts::PI;
    assert!((r.final_time.unwrap() - 2.0 * pi.sqrt()).abs() < 1e-14);
    assert!((r.switching_times["u"][0] - pi.sqrt()).abs() < 1e-14);
    let model = Model::new(&p);
    // q' = p/I, p' = u with I = 2.
    let mut ws = model.workspace();
    let mut f = [0.0; 2];
    let mut jx = vec![0.0; model.jacobian_states.entries.len()];
    let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
    model.evaluate(&[0.3, 0.8], &[0.25], &mut ws, &mut f, &mut jx, &mut ju);
    assert!(
        (f[0] - 0.4).abs() < 1e-15 && (f[1] - 0.25).abs() < 1e-15,
        "{f:?}"
    );
    let x = run_bang_bang(&p, &model, 1.0, 10);
    assert_reaches_target(&p, &x, 1e-12);
}

#[test]
fn pendulum_expands_gravity_and_its_reference_swings_up() {
    let p = load("pendulum.toml");
    let model = Model::new(&p);
    // q' = p/(m l^2), p' = -m g l sin q + u with m = l = g = 1.
    let mut ws = model.workspace();
    let mut f = [0.0; 2];
    let mut jx = vec![0.0; model.jacobian_states.entries.len()];
    let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
    model.evaluate(&[0.3, 0.7], &[0.2], &mut ws, &mut f, &mut jx, &mut ju);
    assert!((f[0] - 0.7).abs() < 1e-15, "{f:?}");
    assert!((f[1] - (0.2 - 0.3f64.sin())).abs() < 1e-15, "{f:?}");
    assert_eq!(p.controls[0].max, 0.5);
    // u = -umax, +umax, -umax through the published switches ends upright at rest.
    let x = run_bang_bang(&p, &model, -0.5, 4000);
    assert_reaches_target(&p, &x, 1e-6);
}

#[test]
fn manipulator3_third_degree_of_freedom_reaches_its_target_in_the_subsystem_time() {
    let p = load("manipulator3.toml");
    let reference = p.reference.as_ref().unwrap();
    let t_final = (8.0f64 / 3.0).sqrt();
    let subsystem = reference
        .subsystems
        .iter()
        .find(|s| s.states == ["q3", "p3"])
        .expect("the {q3, p3} subsystem");
    assert!(
        (subsystem.final_time - t_final).abs() < 1e-15,
        "{}",
        subsystem.final_time
    );
    let parameter = |name: &str| p.parameters.iter().find(|q| q.name == name).unwrap().value;
    let (c3, b3) = (parameter("c3"), parameter("B3"));
    let (q3, p3) = (p.state_index("q3").unwrap(), p.state_index("p3").unwrap());
    assert_eq!((p.initial[q3], p.initial[p3]), (0.0, 0.0));
    assert_eq!(
        (p.final_state[q3], p.final_state[p3]),
        (Some(1.0), Some(0.0))
    );
    let u3 = p.control_index("u3").unwrap();
    let n_controls = p.controls.len();
    let only_u3 = move |value: f64| {
        move |_: f64| {
            let mut u = vec![0.0; n_controls];
            u[u3] = value;
            u
        }
    };
    // Rest to rest over a distance 1: accelerate at c3 - B3 = 1 until t1 = sqrt(1.5) (covering
    // 3/4 of the way at speed sqrt(1.5)), then brake at -c3 - B3 = -3 for sqrt(1.5)/3. The
    // {q3, p3} rows of the model are q3' = p3, p3' = u3 - B3, so RK4 is exact on each arc.
    assert_eq!((c3, b3), (2.0, 1.0));
    let t1 = 1.5f64.sqrt();
    let model = Model::new(&p);
    let mut x = p.initial.clone();
    integrate(&model, &mut x, 0.0, t1, 20, &only_u3(c3));
    assert!(
        (x[q3] - 0.75).abs() < 1e-12 && (x[p3] - t1).abs() < 1e-12,
        "{x:?}"
    );
    integrate(&model, &mut x, t1, t_final - t1, 20, &only_u3(-c3));
    assert!((x[q3] - 1.0).abs() < 1e-9, "q3(T) = {}", x[q3]);
    assert!(x[p3].abs() < 1e-9, "p3(T) = {}", x[p3]);
}
