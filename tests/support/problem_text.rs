//! Helpers shared by the problem-file tests (`tests/problem_*.rs`, each including this file with
//! `#[path]`): loading the files of `problems/`, checking that a malformed text is rejected at
//! the right place, and integrating a model along a given control.

#![allow(dead_code)]

use rigid_tmin::model::Model;
use rigid_tmin::problem::{Problem, ProblemError};
use std::panic;

/// The path of `problems/<file>`.
pub fn problem_path(file: &str) -> String {
    format!("{}/problems/{file}", env!("CARGO_MANIFEST_DIR"))
}

/// Loads `problems/<file>`, panicking with the located error if it does not validate.
pub fn load(file: &str) -> Problem {
    let path = problem_path(file);
    Problem::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Parses `text` as `bad.toml`, expects an error at `location` whose message contains `needle`.
pub fn rejects(text: &str, location: Option<(usize, usize)>, needle: &str) -> ProblemError {
    let e = match Problem::parse("bad.toml", text) {
        Ok(_) => panic!("accepted a malformed file; expected an error containing {needle:?}"),
        Err(e) => e,
    };
    assert_eq!(e.path, "bad.toml");
    assert!(
        e.message.contains(needle),
        "message {:?} does not contain {needle:?}",
        e.message
    );
    assert_eq!(e.location, location, "wrong location for: {}", e.message);
    let shown = e.to_string();
    match location {
        Some((line, column)) => assert!(
            shown.starts_with(&format!("bad.toml:{line}:{column}: ")),
            "{shown}"
        ),
        None => assert!(shown.starts_with("bad.toml: "), "{shown}"),
    }
    e
}

/// Every text is rejected with a non-empty message, and none makes validation panic.
pub fn all_rejected_without_panicking(cases: &[&str]) {
    for (k, text) in cases.iter().enumerate() {
        let outcome = panic::catch_unwind(|| Problem::parse("bad.toml", text));
        match outcome {
            Err(_) => panic!("case {k} panicked:\n{text}"),
            Ok(Ok(_)) => panic!("case {k} was accepted:\n{text}"),
            Ok(Err(e)) => assert!(!e.message.is_empty(), "case {k}"),
        }
    }
}

/// Integrates `ẋ = f(x, u(t))` with the model by classical RK4 from `t0` over `duration`.
pub fn integrate(
    model: &Model,
    x: &mut [f64],
    t0: f64,
    duration: f64,
    steps: usize,
    control: &dyn Fn(f64) -> Vec<f64>,
) {
    let n = model.n_states();
    let mut ws = model.workspace();
    let mut jx = vec![0.0; model.jacobian_states.entries.len()];
    let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
    let mut rhs = |x: &[f64], t: f64| {
        let mut f = vec![0.0; n];
        model.evaluate(x, &control(t), &mut ws, &mut f, &mut jx, &mut ju);
        f
    };
    let h = duration / steps as f64;
    for k in 0..steps {
        let t = t0 + k as f64 * h;
        let at = |x: &[f64], k: &[f64], s: f64| -> Vec<f64> {
            x.iter().zip(k).map(|(a, b)| a + s * b).collect()
        };
        let k1 = rhs(x, t);
        let k2 = rhs(&at(x, &k1, h / 2.0), t + h / 2.0);
        let k3 = rhs(&at(x, &k2, h / 2.0), t + h / 2.0);
        let k4 = rhs(&at(x, &k3, h), t + h);
        for i in 0..n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/// Runs the bang-bang control of a one-control problem through its reference switching times,
/// starting at `first` (the other bound after each switch), and returns `x(T)`.
pub fn run_bang_bang(
    problem: &Problem,
    model: &Model,
    first: f64,
    steps_per_arc: usize,
) -> Vec<f64> {
    let reference = problem.reference.as_ref().expect("a reference");
    let t_final = reference.final_time.expect("a reference final time");
    let control = &problem.controls[0];
    let switches = &reference.switching_times[&control.name];
    let mut times = vec![0.0];
    times.extend(switches);
    times.push(t_final);
    let mut x = problem.initial.clone();
    let mut u = first;
    for w in times.windows(2) {
        integrate(model, &mut x, w[0], w[1] - w[0], steps_per_arc, &|_| {
            vec![u]
        });
        u = if u == control.max {
            control.min
        } else {
            control.max
        };
    }
    x
}

/// Every fixed final state of `problem` is reached by `x` to `tolerance`.
pub fn assert_reaches_target(problem: &Problem, x: &[f64], tolerance: f64) {
    for (i, target) in problem.final_state.iter().enumerate() {
        if let Some(target) = target {
            assert!(
                (x[i] - target).abs() < tolerance,
                "{}: {} ends at {} instead of {target}",
                problem.name,
                problem.states[i].name,
                x[i]
            );
        }
    }
}
