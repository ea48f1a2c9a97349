//! Settings are input too: every setting has a range with an upper end (a tolerance that
//! would make a check meaningless, a size that cannot be held, an iteration count without an
//! end are refused), combinations are checked together, and every message names the file, the
//! line and column of the value and its table — from a settings file, from a problem file's
//! `[solver]` table and from `sweep --settings` alike, with exit 2 before anything is solved.

#[path = "support/cli.rs"]
mod cli;
use cli::{rigid_tmin, scratch};

/// The run is refused with exit 2 and a message that contains every one of `needles`.
fn refused(args: &[&str], needles: &[&str]) {
    let out = rigid_tmin(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    for needle in needles {
        assert!(
            stderr.contains(needle),
            "{args:?}: no {needle:?} in {stderr}"
        );
    }
    assert!(
        !stderr.contains("panicked") && !stderr.contains("{ "),
        "{args:?}: {stderr}"
    );
    assert!(out.stdout.is_empty(), "{args:?}: something was printed");
}

fn settings_file(name: &str, text: &str) -> String {
    let dir = scratch(&format!("hostile-settings-{name}"));
    let path = dir.join("settings.toml");
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

const SEED: &str = "problems/manipulator3.toml";
const DI: &str = "problems/double_integrator.toml";

#[test]
fn tolerances_that_would_certify_anything_are_refused() {
    // Before: with these at 1e300 the seed arm printed "certificate 12 of 12 checks pass" with
    // T = 3.8996, below the optimum 3.90094, and exit 0.
    let file = settings_file(
        "loose",
        "[shooting.newton]\ntolerance = 1e300\n[shooting.tolerances]\nhamiltonian = 1e300\n",
    );
    refused(
        &["transcribe", SEED, "--settings", &file],
        &[
            &format!("{file}:2:13:"),
            "shooting.newton.tolerance must be a positive number at most 1e-6",
            "found 1e300",
        ],
    );
    let file = settings_file("structure", "[structure]\nswitching_tolerance = 1e9\n");
    refused(
        &["transcribe", DI, "--settings", &file],
        &[&format!("{file}:2:23:"), "structure.switching_tolerance"],
    );
    let file = settings_file("defects", "[direct]\ndefect_tolerance = 0.5\n");
    refused(
        &["transcribe", DI, "--settings", &file],
        &["direct.defect_tolerance must be a positive number at most 1e-4"],
    );
}

#[test]
fn sizes_and_iteration_counts_are_bounded_before_anything_is_allocated() {
    for (key, table) in [
        ("grid_points", "shooting"),
        ("repair_grid_points", "shooting"),
        ("junction_refinement", "structure"),
    ] {
        for value in ["100000000", "1000000000000"] {
            let file = settings_file(key, &format!("[{table}]\n{key} = {value}\n"));
            refused(
                &["transcribe", DI, "--settings", &file],
                &[&format!("{table}.{key} must be an integer from"), value],
            );
        }
    }
    let file = settings_file("iterations", "[direct]\nmax_iterations = 1000000000\n");
    refused(
        &["transcribe", DI, "--settings", &file],
        &["direct.max_iterations must be an integer from 1 to 100000"],
    );
    refused(
        &["transcribe", SEED, "--intervals", "10000000"],
        &[
            "--intervals 10000000",
            "GB needed for",
            "this machine has available",
            "intervals fit",
        ],
    );
}

#[test]
fn integrator_settings_are_checked_at_the_door() {
    for (line, name) in [
        ("max_step = 0.0", "shooting.integrator.max_step"),
        ("initial_step = nan", "shooting.integrator.initial_step"),
        ("max_steps = 0", "shooting.integrator.max_steps"),
        ("rtol = 1.0", "shooting.integrator.rtol"),
    ] {
        let file = settings_file(name, &format!("[shooting.integrator]\n{line}\n"));
        refused(
            &["transcribe", DI, "--settings", &file],
            &[&format!("{file}:2:"), name],
        );
    }
}

#[test]
fn stage_switches_that_cannot_work_together_are_refused() {
    // Before: the polish was skipped without a word.
    let file = settings_file("stages", "run_structure = false\nrun_polish = true\n");
    refused(
        &["transcribe", DI, "--settings", &file],
        &["run_polish must be false when run_structure is false"],
    );
    // The command line's --no-structure implies no polish: that works.
    let out = rigid_tmin(&["transcribe", DI, "--no-structure", "--quiet"]);
    assert_eq!(out.status.code(), Some(0));
}

#[test]
fn a_solver_table_and_a_sweep_settings_file_are_checked_alike() {
    let dir = scratch("hostile-settings-solver");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/double_integrator.toml"
    ))
    .unwrap();
    let problem = dir.join("di.toml");
    let with = format!("{text}\n[solver.shooting]\ngrid_points = 1e8\n");
    std::fs::write(&problem, &with).unwrap();
    let line = with.lines().count();
    let path = problem.to_str().unwrap();
    // A float where an integer belongs is a type error, located by the TOML reader.
    refused(&["transcribe", path], &[path, "grid_points"]);
    let with = format!("{text}\n[solver.shooting]\ngrid_points = 100000000\n");
    std::fs::write(&problem, &with).unwrap();
    refused(
        &["transcribe", path],
        &[
            &format!("{path}:{line}:15:"),
            "[solver].shooting.grid_points must be an integer from 2 to 200000",
        ],
    );
    let file = settings_file("sweep", "[shooting.newton]\njunction_tolerance = 10.0\n");
    refused(
        &[
            "sweep",
            DI,
            "--vary",
            "controls.u.max=1:2:3",
            "--settings",
            &file,
        ],
        &[
            &format!("{file}:2:22:"),
            "shooting.newton.junction_tolerance",
        ],
    );
}
