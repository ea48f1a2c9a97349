//! Final values modulo a period, `[final] th = { value = v, modulo = P }`: the terminal
//! constraint `sin(π (th − v)/P) = 0` (docs/numerics.md §15), its errors with file, line and
//! column, and a turn that is shortest the other way round.

#[path = "support/problem_text.rs"]
mod problem_text;

use problem_text::*;
use rigid_tmin::pipeline::{Pipeline, PipelineSettings, Start};
use rigid_tmin::problem::Problem;

const BASE: &str = "name = \"t\"\n[dynamics]\nth = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nth = 0\n[final]\n";

fn with(final_line: &str) -> String {
    format!("{BASE}{final_line}\n")
}

#[test]
fn a_periodic_final_value_is_a_terminal_constraint_with_its_period() {
    let p = Problem::parse(
        "p.toml",
        &with("th = { value = \"3*pi/2\", modulo = \"2*pi\" }"),
    )
    .unwrap();
    assert_eq!(p.final_state, vec![None]);
    let c = &p.terminal[0];
    let periodic = c.periodic.as_ref().expect("periodic");
    assert_eq!(periodic.state, 0);
    assert!((periodic.value - 1.5 * std::f64::consts::PI).abs() < 1e-15);
    assert!((periodic.period - 2.0 * std::f64::consts::PI).abs() < 1e-15);
    // g vanishes on every branch v + kP and nowhere between.
    let g = |th: f64| {
        p.context.evaluate(c.expr, &|s| {
            if s == p.states[0].symbol {
                Some(th)
            } else {
                None
            }
            .unwrap_or(f64::NAN)
        })
    };
    for k in -2..=2 {
        let branch = periodic.value + k as f64 * periodic.period;
        assert!(g(branch).abs() < 1e-14, "{k}: {}", g(branch));
        assert!(g(branch + 0.5 * periodic.period).abs() > 0.99);
    }
}

#[test]
fn the_shortest_turn_ends_on_the_nearest_branch() {
    // th' = u, |u| ≤ 1, from 0 to 3π/2 modulo 2π: turning back by π/2 is shortest (T = π/2,
    // u = -1), not forward by 3π/2.
    let p = Problem::parse(
        "p.toml",
        &with("th = { value = \"3*pi/2\", modulo = \"2*pi\" }"),
    )
    .unwrap();
    let pipeline = Pipeline::new(&p, PipelineSettings::default()).unwrap();
    let solution = pipeline.solve(&Start::intervals(40), &mut ());
    let extremal = solution.extremal().expect("certified");
    assert!((extremal.final_time - std::f64::consts::FRAC_PI_2).abs() < 1e-10);
}

#[test]
fn a_period_that_is_not_positive_is_named_with_its_place() {
    rejects(
        &with("th = { value = 1, modulo = 0 }"),
        Some((9, 28)),
        "final.th.modulo must be a positive period, found 0",
    );
    rejects(
        &with("th = { value = 1, modulo = \"-2*pi\" }"),
        Some((9, 28)),
        "final.th.modulo must be a positive period",
    );
}

#[test]
fn a_periodic_table_with_a_missing_or_unknown_key_is_refused() {
    rejects(
        &with("th = { value = 1 }"),
        Some((9, 6)),
        "missing key `modulo` in final.th",
    );
    rejects(
        &with("th = { value = 1, modulo = 6, turns = 2 }"),
        Some((9, 31)),
        "unknown field `turns`, expected `value` or `modulo`",
    );
    rejects(
        &with("th = { value = \"1/0\", modulo = 6 }"),
        Some((9, 16)),
        "final.th.value is not a finite number",
    );
}
