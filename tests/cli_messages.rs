//! Messages of the command line name its options and the value found: a negative number
//! given to an option is read as that option's value (not taken for an option itself) and
//! rejected by its own rule.

#[path = "support/cli.rs"]
mod cli;
use cli::rigid_tmin;

fn rejected(args: &[&str], message: &str) {
    let out = rigid_tmin(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        stderr.trim_end().ends_with(message),
        "{args:?}: expected {message:?}, got {stderr}"
    );
    assert!(!stderr.contains("-- -1"), "{stderr}");
}

const PROBLEM: &str = "problems/double_integrator.toml";

#[test]
fn negative_values_reach_the_rules_of_their_options() {
    rejected(
        &["transcribe", PROBLEM, "--final-time", "-1"],
        "error: --final-time must be a positive number, found -1",
    );
    rejected(
        &["transcribe", PROBLEM, "--variation-weight", "-1e-3"],
        "error: --variation-weight must be a non-negative number, found -0.001",
    );
    rejected(
        &["transcribe", PROBLEM, "--variation-weight", "nan"],
        "error: --variation-weight must be a non-negative number, found NaN",
    );
}

#[test]
fn bench_names_the_option_out_of_range() {
    rejected(
        &["bench", PROBLEM, "--intervals", "25,0"],
        "error: --intervals: every value must be from 1 to 10000000, found 0",
    );
    rejected(
        &["bench", PROBLEM, "--repeat", "0"],
        "error: --repeat must be at least 1, found 0",
    );
    rejected(
        &["bench", PROBLEM, "--polish-intervals", "0"],
        "error: --polish-intervals must be from 1 to 10000000, found 0",
    );
}
