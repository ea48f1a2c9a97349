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

/// Clap's own refusals end with its pointer to `--help`; the value's rule comes before it.
fn refused_by_parser(args: &[&str], message: &str) {
    let out = rigid_tmin(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        stderr.contains(message),
        "{args:?}: expected {message:?}, got {stderr}"
    );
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
fn whole_number_options_say_what_they_take() {
    refused_by_parser(
        &["sweep", PROBLEM, "--vary", "initial.x=1,2", "--jobs", "-1"],
        "'-1' for '--jobs <JOBS>': must be a whole number (0 or more), found -1",
    );
    refused_by_parser(
        &["transcribe", PROBLEM, "--starts", "-2"],
        "'-2' for '--starts <STARTS>': must be a whole number (0 or more), found -2",
    );
    refused_by_parser(
        &["transcribe", PROBLEM, "--intervals", "1e3"],
        "'1e3' for '--intervals <INTERVALS>': must be a whole number (0 or more), found 1e3",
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

#[test]
fn an_unreachable_target_is_said_so_without_advice_already_followed() {
    // v from 1 to 0 with u in [0, 1]: the cart cannot brake. No T tried closes the defects.
    let dir = cli::scratch("unreachable");
    let file = dir.join("brake.toml");
    std::fs::write(
        &file,
        "name = \"brake\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n[controls]\nu = { min = 0, max = 1 }\n[initial]\nx = 0\nv = 1\n[final]\nx = 1\nv = 0\n",
    )
    .unwrap();
    let out = rigid_tmin(&["transcribe", file.to_str().unwrap(), "--quiet"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("the final state was reached in no time tried"),
        "{err}"
    );
    assert!(
        err.contains("what may help: the final state is most likely not reachable"),
        "{err}"
    );
    // The search grew T already, the portfolio tried the other starts.
    assert!(
        !err.contains("--final-time") && !err.contains("--starts"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
