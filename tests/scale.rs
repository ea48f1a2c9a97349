//! Problems at hostile scales (tests/fixtures/scale): each certified at its analytic minimum
//! time through the binary, as a problem of ordinary size is. A far start (x₀ = 10¹², guess
//! T = 3), a strong control (|u| ≤ 10¹⁰), a weak one (|u| ≤ 10⁻²⁰⁰, T = 2·10¹⁰⁰), norm groups
//! of 5 and 10 components, and rest at the centre of a circular target.

#[path = "support/cli.rs"]
mod cli;

use cli::{certified, rigid_tmin, scratch, transcribe_json};

/// The fixture `name`'s path, relative to the crate.
fn fixture(name: &str) -> String {
    format!("tests/fixtures/scale/{name}.toml")
}

/// Runs `name` and asserts a certified extremal at `time` (relative `tolerance`).
fn certified_at(name: &str, time: f64, tolerance: f64) -> serde_json::Value {
    let v = transcribe_json(&fixture(name), &[]);
    assert!(certified(&v), "{name}: not certified: {}", v["certificate"]);
    let t = v["indirect"]["final_time"].as_f64().unwrap();
    assert!(
        ((t - time) / time).abs() <= tolerance,
        "{name}: T = {t:e}, expected {time:e}"
    );
    v
}

#[test]
fn a_start_a_million_times_too_short_is_solved_at_its_time_scale() {
    // T = 2 sqrt(1e12 / 1): the guess 3 grew past the restoration's reach before.
    let v = certified_at("far_start", 2e6, 1e-12);
    assert!(!v["direct"]["time_rescales"].as_array().unwrap().is_empty());
}

#[test]
fn a_control_bound_of_1e10_is_solved_below_the_guess_lower_bound() {
    // T = 2 sqrt(1 / 1e10) = 2e-5, under the lower bound 1e-3 · 3 of the guess.
    let v = certified_at("strong_control", 2e-5, 1e-12);
    assert!(!v["direct"]["time_rescales"].as_array().unwrap().is_empty());
}

#[test]
fn a_control_bound_of_1e_minus_200_is_polished_at_t_2e100() {
    // The shooting's first steps and its Jacobian's columns at the scale of T = 2e100.
    certified_at("weak_control", 2e100, 1e-12);
}

#[test]
fn norm_groups_of_5_and_10_components_move_along_the_line() {
    for name in ["norm_group_5", "norm_group_10"] {
        certified_at(name, 2.0, 1e-10);
    }
}

#[test]
fn rest_at_the_centre_of_a_circular_target_leaves_the_symmetric_start() {
    certified_at("circle_centre", 2.0 * 2f64.sqrt(), 1e-10);
}

#[test]
fn a_four_by_four_mass_matrix_of_cosines_is_certified_in_seconds() {
    let started = std::time::Instant::now();
    let v = transcribe_json(&fixture("mass_cosines_4"), &[]);
    let elapsed = started.elapsed().as_secs_f64();
    assert!(certified(&v), "not certified: {}", v["certificate"]);
    // Independent check: the direct solution at N = 100 is within its discretisation error.
    let direct = v["direct"]["final_time"].as_f64().unwrap();
    let polished = v["indirect"]["final_time"].as_f64().unwrap();
    assert!((direct - polished).abs() < 1e-3, "{direct} vs {polished}");
    assert!(elapsed < 10.0, "{elapsed:.1} s");
}

/// `analyze FILE --json`, parsed.
fn analysis(file: &str) -> serde_json::Value {
    serde_json::from_slice(&rigid_tmin(&["analyze", file, "--json"]).stdout).unwrap()
}

#[test]
fn a_mass_matrix_gives_canonical_equations_without_the_derivatives_of_its_inverse() {
    // The same system given by the inverse the tool computed: its momentum equations carry
    // the derivatives of adj(M)/det(M), the mass form the entries of dM/dq (numerics.md §1b).
    let file = fixture("mass_cosines_4");
    let mass = analysis(&file);
    let inverse: Vec<Vec<String>> =
        serde_json::from_value(mass["kinetic_energy"]["inverse_mass"].clone()).unwrap();
    let text = std::fs::read_to_string(&file).unwrap();
    let (start, end) = (
        text.find("mass = [").unwrap(),
        text.find("]\nforces").unwrap() + 2,
    );
    let rows: Vec<String> = inverse
        .iter()
        .map(|r| {
            format!(
                "    [{}],",
                r.iter()
                    .map(|e| format!("{e:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    let with_inverse = format!(
        "{}inverse_mass = [\n{}\n]\n{}",
        &text[..start],
        rows.join("\n"),
        &text[end..]
    );
    let path = scratch("scale-mass").join("inverse.toml");
    std::fs::write(&path, with_inverse).unwrap();
    let inverse = analysis(path.to_str().unwrap());
    for k in 1..=4 {
        let size = |v: &serde_json::Value| {
            v["sizes"]["costate_equations"][format!("lambda_q{k}")]
                .as_u64()
                .unwrap()
        };
        let (m, a) = (size(&mass), size(&inverse));
        assert!(
            3 * m < a,
            "lambda_q{k}: {m} nodes with mass, {a} with inverse_mass"
        );
    }
}

#[test]
fn a_long_reference_table_that_disagrees_lists_a_bounded_number_of_entries() {
    // 20 000 rows of x off by 0.1 everywhere: every entry flagged and counted, 100 listed.
    let mut text = std::fs::read_to_string("problems/double_integrator.toml").unwrap();
    text.push_str("\n[reference.table]\ndecimals = 6\ncolumns = [\"t\", \"x\"]\nrows = [\n");
    let n: u64 = 20_000;
    for k in 0..n {
        let t = 3.0 * k as f64 / n as f64;
        text.push_str(&format!("    [{t:.6}, {:.6}],\n", 5.0 + t));
    }
    text.push_str("]\n");
    let path = scratch("scale-table").join("table.toml");
    std::fs::write(&path, text).unwrap();
    let v = transcribe_json(path.to_str().unwrap(), &[]);
    let table = &v["structure"]["reference"]["table"];
    assert_eq!(table["columns"][0]["flagged"].as_u64(), Some(n));
    assert_eq!(table["flagged"].as_array().unwrap().len(), 100);
}
