//! True verdicts in bounded time (issue 26, items 4 and 5): an unreachable target is said to
//! be unreachable from a feasibility measure (the defects stop closing), not after the
//! iteration limit, whatever that limit; the direct solve stops at its wall-clock limit with a
//! verdict that says so; stage switches and options that cannot work together are refused;
//! a sweep never shows a failed stage's iterate as a final time, and locates a structure change
//! across a failed point; numbers stay in a bounded form at extreme scales.

#[path = "support/cli.rs"]
mod cli;
use cli::{rigid_tmin, scratch, write_file as write};
use std::time::Instant;

/// A brake that cannot brake: u ∈ [0, 1] and v must go from 1 to 0.
const BRAKE: &str = "name = \"brake\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n\
    [controls]\nu = { min = 0, max = 1 }\n[initial]\nx = 0\nv = 1\n[final]\nx = 1\nv = 0\n";

#[test]
fn an_unreachable_target_is_said_to_be_so_whatever_the_iteration_limit() {
    let dir = scratch("verdict-unreachable");
    let problem = write(&dir, "brake.toml", BRAKE);
    // Before: with this limit the run went past 120 s and ended "SCP iteration limit".
    let settings = write(&dir, "s.toml", "[direct]\nmax_iterations = 100000\n");
    let start = Instant::now();
    let out = rigid_tmin(&["transcribe", &problem, "--settings", &settings, "--quiet"]);
    let seconds = start.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("reached in no time tried") || stderr.contains("could not be closed"),
        "{stderr}"
    );
    assert!(!stderr.contains("iteration limit"), "{stderr}");
    // A generous bound for a debug-free build on a loaded machine (measured 2.2 s).
    assert!(seconds < 60.0, "took {seconds} s");
}

#[test]
fn the_direct_solve_stops_at_its_time_limit_and_says_so() {
    let dir = scratch("verdict-time-limit");
    let settings = write(&dir, "s.toml", "[direct]\ntime_limit = 0.02\n");
    let out = rigid_tmin(&[
        "transcribe",
        "problems/manipulator3.toml",
        "--settings",
        &settings,
        "--quiet",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("[direct] time_limit"), "{stderr}");
    for bad in ["0", "-1", "nan", "1e9"] {
        let settings = write(&dir, "bad.toml", &format!("[direct]\ntime_limit = {bad}\n"));
        let out = rigid_tmin(&[
            "transcribe",
            "problems/double_integrator.toml",
            "--settings",
            &settings,
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {stderr}");
        assert!(stderr.contains("direct.time_limit"), "{bad}: {stderr}");
    }
}

#[test]
fn several_starts_without_the_stages_that_judge_them_are_refused() {
    // Before: every start was reported failed and the run exited 0.
    for off in ["--no-polish", "--no-structure"] {
        let out = rigid_tmin(&[
            "transcribe",
            "problems/double_integrator.toml",
            "--starts",
            "4",
            off,
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{off}: {stderr}");
        assert!(stderr.contains("--starts must be 1"), "{off}: {stderr}");
    }
}

#[test]
fn a_third_vary_is_refused() {
    // Before: accepted, and half of its points were not drawn.
    let out = rigid_tmin(&[
        "sweep",
        "problems/double_integrator.toml",
        "--vary",
        "initial.x=1:2:2",
        "--vary",
        "initial.v=1:2:2",
        "--vary",
        "final.x=0:1:2",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("one or two keys"), "{stderr}");
}
