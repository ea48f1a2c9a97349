//! Pins the seed paper (Obradović 1992): the derived system of the 3-DOF manipulator must be
//! eq. (11), (12), (13a)-(13f), (17a), (17b), (17d), with u2 singular of order 1.

use rigid_tmin::expr::{ExprId, SymbolId};
use rigid_tmin::model::Model;
use rigid_tmin::pmp::{ControlEntry, PontryaginSystem, SingularAnalysis};
use rigid_tmin::problem::Problem;
use std::collections::HashMap;

fn manipulator() -> (Problem, Model, PontryaginSystem) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/manipulator3.toml");
    let problem = Problem::load(path).expect("manipulator3.toml loads");
    let model = Model::new(&problem);
    let system = PontryaginSystem::derive(&problem, &model);
    (problem, model, system)
}

/// Deterministic points in the state-costate-control space (q1 kept away from 0).
fn points(system: &PontryaginSystem, count: usize) -> Vec<HashMap<SymbolId, f64>> {
    let mut seed: u64 = 0x1234_5678_9ABC_DEF1;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let names = [
        "q1",
        "q2",
        "q3",
        "p1",
        "p2",
        "p3",
        "lambda_q1",
        "lambda_q2",
        "lambda_q3",
        "nu_p1",
        "nu_p2",
        "nu_p3",
        "u1",
        "u2",
        "u3",
        "lambda0",
    ];
    (0..count)
        .map(|_| {
            let mut values: HashMap<SymbolId, f64> = system.parameters.iter().copied().collect();
            for name in names {
                let s = system.context.symbol_id(name).expect(name);
                values.insert(s, -3.0 + 6.0 * next());
            }
            values
        })
        .collect()
}

fn value(system: &PontryaginSystem, e: ExprId, at: &HashMap<SymbolId, f64>) -> f64 {
    system.context.evaluate(e, &|s| at[&s])
}

/// Evaluates a paper formula written with the paper's names (q1, lambda1, nu1, ...).
fn paper(system: &PontryaginSystem, formula: &str, at: &HashMap<SymbolId, f64>) -> f64 {
    let renamed = formula
        .replace("lambda1", "lambda_q1")
        .replace("lambda2", "lambda_q2")
        .replace("lambda3", "lambda_q3")
        .replace("nu1", "nu_p1")
        .replace("nu2", "nu_p2")
        .replace("nu3", "nu_p3");
    let mut ctx = system.context.clone();
    let e = ctx
        .parse_expression(&renamed)
        .expect("paper formula parses");
    ctx.evaluate(e, &|s| at.get(&s).copied().unwrap_or(f64::NAN))
}

fn assert_close(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
        "{what}: derived {got}, paper {want}"
    );
}

#[test]
fn canonical_equations_are_eq_11_exactly() {
    let (_, model, _) = manipulator();
    let mut ctx = model.context.clone();
    let eq11 = [
        "p1",
        "p2/(1 + q1^2)",
        "p3",
        "q1/(1 + q1^2)^2*p2^2 + u1",
        "u2",
        "u3 - B3",
    ];
    for (i, text) in eq11.iter().enumerate() {
        let expected = ctx.parse_expression(text).unwrap();
        assert_eq!(
            model.rhs[i],
            expected,
            "state {i}: derived {} but eq. (11) reads {text}",
            model.context.display(model.rhs[i])
        );
    }
}

#[test]
fn hamiltonian_is_eq_12() {
    let (_, _, system) = manipulator();
    let eq12 = "lambda0 + lambda1*p1 + lambda2*p2/(1 + q1^2) + lambda3*p3 + nu1*(q1*p2^2/(1 + q1^2)^2 + u1) + nu2*u2 + nu3*(u3 - B3)";
    for at in points(&system, 20) {
        assert_close(
            value(&system, system.hamiltonian, &at),
            paper(&system, eq12, &at),
            "H",
        );
    }
}

#[test]
fn costate_system_is_eq_13() {
    let (_, _, system) = manipulator();
    let eq13 = [
        "2*p2*q1/(1 + q1^2)^2*lambda2 + (3*q1^2 - 1)*p2^2/(1 + q1^2)^3*nu1",
        "0",
        "0",
        "-lambda1",
        "-lambda2/(1 + q1^2) - 2*q1*p2/(1 + q1^2)^2*nu1",
        "-lambda3",
    ];
    let names = [
        "lambda_q1",
        "lambda_q2",
        "lambda_q3",
        "nu_p1",
        "nu_p2",
        "nu_p3",
    ];
    for (i, name) in names.iter().enumerate() {
        assert_eq!(system.name(system.costates[i]), *name);
    }
    assert!(system.context.is_zero(system.costate_equations[1]));
    assert!(system.context.is_zero(system.costate_equations[2]));
    for at in points(&system, 50) {
        for (i, formula) in eq13.iter().enumerate() {
            assert_close(
                value(&system, system.costate_equations[i], &at),
                paper(&system, formula, &at),
                &format!("(13{})", ['a', 'b', 'c', 'd', 'e', 'f'][i]),
            );
        }
    }
}

#[test]
fn singular_arc_of_u2_is_eq_17() {
    let (_, _, system) = manipulator();
    assert!(system
        .control_entry
        .iter()
        .all(|e| *e == ControlEntry::Affine));
    let arc = system.singular[1].arc().expect("u2 has a singular arc");
    assert_eq!(arc.order, 1);
    assert_eq!(arc.possible, Some(true));
    assert_eq!(arc.coefficient_vanishes_on_surface, Some(false));
    assert_eq!(arc.derivatives.len(), 3);
    let eq17a = "nu2";
    let eq17b = "(-(1 + q1^2)*lambda2 - 2*q1*p2*nu1)/(1 + q1^2)^2";
    let eq17c = "(-2*q1*p1*lambda2 - 2*p1*p2*nu1 - 2*q1*u2*nu1 + 2*q1*p2*lambda1)/(1 + q1^2)^2";
    let eq17d = "2*q1*nu1/(1 + q1^2)^2";
    for at in points(&system, 50) {
        assert_close(
            value(&system, system.switching_functions[1], &at),
            paper(&system, eq17a, &at),
            "(17a)",
        );
        assert_close(
            value(&system, arc.derivatives[1], &at),
            paper(&system, eq17b, &at),
            "(17b)",
        );
        assert_close(
            value(&system, arc.kelley, &at),
            paper(&system, eq17d, &at),
            "(17d)",
        );
        // The printed (17c) is the derivative of (17b)'s numerator only; the full second
        // derivative adds -(17b)·d/dt log (1 + q1^2)^2 = -(17b)·4 q1 p1/(1 + q1^2).
        let full = paper(&system, eq17c, &at)
            - paper(&system, eq17b, &at) * paper(&system, "4*q1*p1/(1 + q1^2)", &at);
        assert_close(value(&system, arc.derivatives[2], &at), full, "d2/dt2 nu2");
    }
}

#[test]
fn singular_law_gives_u2_zero_on_the_initial_arc() {
    let (_, _, system) = manipulator();
    let arc = system.singular[1].arc().unwrap();
    let p2 = system.context.symbol_id("p2").unwrap();
    let lambda2 = system.context.symbol_id("lambda_q2").unwrap();
    for mut at in points(&system, 20) {
        at.insert(p2, 0.0);
        at.insert(lambda2, 0.0);
        assert_eq!(value(&system, arc.law, &at), 0.0);
    }
    // Off the surface the law is not identically zero.
    let at = &points(&system, 1)[0];
    assert!(value(&system, arc.law, at).abs() > 1e-6);
}

#[test]
fn u1_is_order_two_and_u3_is_undetermined() {
    let (_, _, system) = manipulator();
    let u1 = system.singular[0]
        .arc()
        .expect("u1 has a formal singular arc");
    assert_eq!(u1.order, 2, "the paper notes q = 2 for a singular u1");
    match &system.singular[2] {
        SingularAnalysis::Vanishes {
            derivatives,
            possible,
        } => {
            assert_eq!(derivatives.len(), 2);
            assert_eq!(*possible, Some(true));
        }
        other => panic!("u3 should never appear in the derivatives of nu3: {other:?}"),
    }
}

#[test]
fn third_dof_is_an_independent_subsystem() {
    let (problem, _, system) = manipulator();
    let names: Vec<Vec<&str>> = system
        .subsystems
        .iter()
        .map(|s| {
            s.states
                .iter()
                .map(|&i| problem.states[i].name.as_str())
                .collect()
        })
        .collect();
    assert_eq!(names, vec![vec!["q1", "q2", "p1", "p2"], vec!["q3", "p3"]]);
    assert_eq!(system.subsystems[0].controls, vec![0, 1]);
    assert_eq!(system.subsystems[1].controls, vec![2]);
}
