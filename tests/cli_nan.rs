//! Honest exit codes and no NaN in text: a run without the polish whose structure checks fail
//! exits 1; a reference value the solution has nothing to compare with (no switch, no such
//! subsystem) reads "not found", never "NaN".

use std::process::Output;

#[path = "support/cli.rs"]
mod cli;
use cli::rigid_tmin;

fn text(out: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn failed_structure_checks_without_the_polish_exit_1() {
    // On 3 intervals the structure read from manipulator3 fails max |H| and ν on the singular arc.
    let out = rigid_tmin(&[
        "transcribe",
        "problems/manipulator3.toml",
        "--intervals",
        "3",
        "--no-polish",
        "--quiet",
    ]);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("check(s) of the maximum principle on the direct solution fail"),
        "{stderr}"
    );
    // Where the checks pass, --no-polish still succeeds.
    let out = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--no-polish",
        "--quiet",
    ]);
    assert!(out.status.success(), "{}", text(&out).1);
}

#[test]
fn a_switch_the_coarse_solution_lacks_is_not_found_not_nan() {
    let out = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--intervals",
        "3",
    ]);
    let (stdout, stderr) = text(&out);
    assert!(!stdout.contains("NaN"), "{stdout}");
    assert!(stdout.contains("switch of u not found"), "{stdout}");
    assert_eq!(out.status.code(), Some(0), "{stderr}");
}

#[test]
fn a_reference_subsystem_that_is_not_one_is_not_found_not_nan() {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-nan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("sub.toml");
    std::fs::write(
        &file,
        "name = \"sub\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 1.0\nv = 1.0\n[final]\nx = 0.0\nv = 0.0\n[reference]\nsource = \"test\"\nfinal_time = \"1 + sqrt(6)\"\nsubsystems = [{ states = [\"x\"], final_time = 1.0 }]\n",
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = rigid_tmin(&[
        "transcribe",
        file.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(!stdout.contains("NaN"), "{stdout}");
    assert!(stdout.contains("minimum time of {x} not found"), "{stdout}");
    assert!(
        stdout.contains("over 1 values"),
        "only T is compared: {stdout}"
    );
    for name in ["structure.md", "certificate.md"] {
        let md = std::fs::read_to_string(out_dir.join(name)).unwrap();
        assert!(!md.contains("NaN"), "{name}: {md}");
        assert!(
            md.contains("| minimum time of {x} | 1 | not found |"),
            "{name}: {md}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
