//! The indirect polish of `rigid-tmin transcribe` as a user runs it: multiple shooting of the
//! maximum principle on the detected arc structure, its certificate, and the files it writes.
//! Every reference number is carried here, with its derivation or the problem file it is
//! copied from.

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};

fn command(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rigid-tmin"));
    c.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn rigid_tmin(args: &[&str]) -> Output {
    command(args).output().expect("the binary runs")
}

fn parse(args: &[&str], out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// `transcribe FILE --json --quiet --no-refine EXTRA...`
fn transcribe(file: &str, extra: &[&str]) -> Value {
    let mut args = vec!["transcribe", file, "--json", "--quiet", "--no-refine"];
    args.extend_from_slice(extra);
    parse(&args, &rigid_tmin(&args))
}

/// A fresh directory under the system's temporary directory, unique to this process and test.
fn scratch(test: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("rigid-tmin-shooting-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn num(v: &Value, what: &str) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("{what} is not a number: {v}"))
}

fn polished_time(v: &Value) -> f64 {
    num(&v["indirect"]["final_time"], "indirect.final_time")
}

fn direct_time(v: &Value) -> f64 {
    num(&v["direct"]["final_time"], "direct.final_time")
}

fn switches(v: &Value, control: &str) -> Vec<f64> {
    v["indirect"]["switching_times"][control]
        .as_array()
        .unwrap_or_else(|| panic!("no indirect switching times of {control}"))
        .iter()
        .map(|t| num(t, "a switching time"))
        .collect()
}

/// The arcs of the polished structure as (kind, bound, start, end).
fn arcs(v: &Value, control: &str) -> Vec<(String, Option<f64>, f64, f64)> {
    v["indirect"]["arcs"][control]
        .as_array()
        .unwrap_or_else(|| panic!("no indirect arcs of {control}"))
        .iter()
        .map(|a| {
            (
                a["kind"].as_str().expect("arc kind").to_string(),
                a["bound"].as_f64(),
                num(&a["start"], "arc start"),
                num(&a["end"], "arc end"),
            )
        })
        .collect()
}

fn kinds(v: &Value, control: &str) -> Vec<(String, Option<f64>)> {
    arcs(v, control)
        .into_iter()
        .map(|(k, b, _, _)| (k, b))
        .collect()
}

fn kind(k: &str, b: Option<f64>) -> (String, Option<f64>) {
    (k.to_string(), b)
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|s| s.as_str().expect("a string").to_string())
        .collect()
}

/// The polish converged and every check of the certificate passed; the certificate is not
/// empty, and lists failed checks before passed ones.
fn assert_certified(v: &Value, what: &str) {
    let indirect = &v["indirect"];
    assert_eq!(
        indirect["converged"],
        Value::Bool(true),
        "{what}: the polish did not converge: {}",
        indirect["reason"]
    );
    let checks = v["certificate"].as_array().expect("a certificate");
    assert!(!checks.is_empty(), "{what}: empty certificate");
    let passed: Vec<bool> = checks
        .iter()
        .map(|c| c["passed"].as_bool().expect("passed is a bool"))
        .collect();
    assert!(
        passed.windows(2).all(|w| !w[0] || w[1]),
        "{what}: failed checks are not listed first: {passed:?}"
    );
    for c in checks {
        let value = num(&c["value"], "check value");
        let tolerance = num(&c["tolerance"], "check tolerance");
        assert!(
            c["passed"] == Value::Bool(true) && value.is_finite() && tolerance.is_finite(),
            "{what}: check failed: {c}"
        );
    }
}

fn assert_close(what: &str, ours: f64, reference: f64, tolerance: f64) {
    assert!(
        (ours - reference).abs() <= tolerance,
        "{what}: {ours:.13} vs reference {reference:.13} (difference {:.3e} > {tolerance:.0e})",
        ours - reference
    );
}

#[test]
fn double_integrator_polish_reaches_one_plus_sqrt6_and_certifies_h_zero() {
    // problems/double_integrator.toml: from (1, 1) to rest, |u| <= 1; u = -1 until the
    // switching curve x = v^2/2 is met at t1 = 1 + sqrt(6)/2, then u = +1 for sqrt(6)/2.
    let t_ref = 1.0 + 6f64.sqrt();
    let switch_ref = 1.0 + 6f64.sqrt() / 2.0;
    let v = transcribe("problems/double_integrator.toml", &[]);
    assert_certified(&v, "double integrator");
    assert_close("T", polished_time(&v), t_ref, 1e-10);
    let s = switches(&v, "u");
    assert_eq!(s.len(), 1, "switches of u: {s:?}");
    assert_close("switch of u", s[0], switch_ref, 1e-10);
    assert_eq!(
        kinds(&v, "u"),
        vec![kind("bang", Some(-1.0)), kind("bang", Some(1.0))]
    );
    let h = v["certificate"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["kind"] == "hamiltonian")
        .expect("a `max |H|` check in the certificate");
    let h_value = num(&h["value"], "max |H|");
    assert!(h_value < 1e-8, "max |H| = {h_value:e}");
}

#[test]
fn brachistochrone_polish_matches_cycloid_on_one_interior_arc() {
    // problems/brachistochrone.toml [reference]: the cycloid through (0, 10) and (10, 5),
    // phi_f = 3.508368768524, r = 2.585999608433, T = phi_f sqrt(r/g) = 1.801603122453
    // (tolerance 1e-9 in the file).
    const T_REF: f64 = 1.801603122453;
    let v = transcribe("problems/brachistochrone.toml", &[]);
    assert_certified(&v, "brachistochrone");
    let t = polished_time(&v);
    assert_close("T", t, T_REF, 1e-9);
    let a = arcs(&v, "theta");
    assert_eq!(a.len(), 1, "arcs of theta: {a:?}");
    let (k, bound, start, end) = &a[0];
    assert_eq!(k, "interior", "arcs of theta: {a:?}");
    assert_eq!(*bound, None, "arcs of theta: {a:?}");
    assert!(start.abs() < 1e-12, "the arc starts at {start}");
    assert!((end - t).abs() < 1e-12, "the arc ends at {end}, T = {t}");
    assert!(switches(&v, "theta").is_empty());
}

#[test]
fn manipulator3_polish_is_mesh_independent_and_matches_the_independent_extremal() {
    // Three starting meshes, solved concurrently.
    let meshes = ["100", "200", "400"];
    let children: Vec<_> = meshes
        .iter()
        .map(|n| {
            let args = [
                "transcribe",
                "problems/manipulator3.toml",
                "--json",
                "--quiet",
                "--no-refine",
                "--intervals",
                n,
            ];
            let child = command(&args)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("the binary runs");
            (args, child)
        })
        .collect();
    let runs: Vec<Value> = children
        .into_iter()
        .map(|(args, child)| parse(&args, &child.wait_with_output().expect("the binary ends")))
        .collect();

    for (n, v) in meshes.iter().zip(&runs) {
        let what = format!("manipulator3 N = {n}");
        assert_certified(v, &what);
        assert_eq!(
            kinds(v, "u1"),
            vec![kind("bang", Some(-1.0)), kind("bang", Some(1.0))],
            "{what}"
        );
        assert_eq!(
            kinds(v, "u2"),
            vec![
                kind("bang", Some(-6.0)),
                kind("singular", None),
                kind("bang", Some(6.0)),
                kind("bang", Some(-6.0)),
            ],
            "{what}"
        );
        assert_eq!(kinds(v, "u3"), vec![kind("free", None)], "{what}");
        let indirect = &v["indirect"];
        assert_eq!(strings(&indirect["free_controls"]), vec!["u3"], "{what}");
        assert_eq!(
            strings(&indirect["shot_states"]),
            vec!["q1", "q2", "p1", "p2"],
            "{what}"
        );
        assert_eq!(indirect["unknowns"], indirect["conditions"], "{what}");
        let repairs = strings(&indirect["repairs"]);
        assert_eq!(repairs.len(), 1, "{what}: repairs {repairs:?}");
        assert!(
            repairs[0].contains("bang(-6)") && repairs[0].contains("u2"),
            "{what}: repair {:?}",
            repairs[0]
        );
    }

    // The polished extremal does not depend on the mesh the direct solve started from.
    let t0 = polished_time(&runs[0]);
    for (n, v) in meshes.iter().zip(&runs).skip(1) {
        assert_close(
            &format!("polished T from N = {n} vs N = 100"),
            polished_time(v),
            t0,
            1e-9,
        );
        for control in ["u1", "u2", "u3"] {
            let a = switches(&runs[0], control);
            let b = switches(v, control);
            assert_eq!(
                a.len(),
                b.len(),
                "switches of {control}: N = 100 {a:?}, N = {n} {b:?}"
            );
            for (x, y) in a.iter().zip(&b) {
                assert_close(
                    &format!("switch of {control} from N = {n} vs N = 100"),
                    *y,
                    *x,
                    1e-9,
                );
            }
        }
    }

    // The direct solutions lie above the extremal by O(h^2): each doubling of N divides the
    // gap by about 4 (measured 3.9 and 5.4).
    let gaps: Vec<f64> = runs
        .iter()
        .map(|v| direct_time(v) - polished_time(v))
        .collect();
    assert!(gaps.iter().all(|&g| g > 0.0), "T_direct - T: {gaps:?}");
    for w in gaps.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (3.0..=7.0).contains(&ratio),
            "T_direct - T = {gaps:?}: ratio {ratio} per doubling is not O(h^2)"
        );
    }

    // Independent reference (problems/manipulator3.toml [reference] note): shooting the
    // extremal u2 = -6 on [0, tau], singular u2 = 0 on [tau, t1], u2 = +6 on [t1, t3],
    // u2 = -6 on [t3, T]; u1 = -1 on [0, t2], +1 on [t2, T]; nine conditions in nine
    // unknowns, scipy DOP853 at rtol 1e-13, residual 6e-13.
    const T_REF: f64 = 3.9009407500;
    const TAU_REF: f64 = 7.216068e-5;
    const T1_REF: f64 = 2.6953581986;
    const T2_REF: f64 = 3.1155476926;
    const T3_REF: f64 = 3.2985663336;
    for (n, v) in meshes.iter().zip(&runs) {
        assert_close(&format!("T (N = {n})"), polished_time(v), T_REF, 1e-8);
        let s1 = switches(v, "u1");
        assert_eq!(s1.len(), 1, "N = {n}: switches of u1 {s1:?}");
        assert_close(&format!("t2 (N = {n})"), s1[0], T2_REF, 1e-7);
        let s2 = switches(v, "u2");
        assert_eq!(s2.len(), 3, "N = {n}: switches of u2 {s2:?}");
        assert_close(&format!("tau (N = {n})"), s2[0], TAU_REF, 1e-7);
        assert_close(&format!("t1 (N = {n})"), s2[1], T1_REF, 1e-7);
        assert_close(&format!("t3 (N = {n})"), s2[2], T3_REF, 1e-7);
        assert!(
            switches(v, "u3").is_empty(),
            "N = {n}: the free u3 switches"
        );
    }
}

#[test]
fn out_dir_gets_indirect_csv_and_certificate_md() {
    let dir = scratch("out_dir_gets_indirect_csv_and_certificate_md");
    let out = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
        "--no-refine",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("indirect.csv")).expect("indirect.csv");
    let certificate = std::fs::read_to_string(dir.join("certificate.md")).expect("certificate.md");
    let _ = std::fs::remove_dir_all(&dir);

    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,x,v,lambda_x,lambda_v,u,nu_u,H"));
    let rows: Vec<Vec<f64>> = lines
        .map(|line| {
            line.split(',')
                .map(|x| {
                    x.parse::<f64>()
                        .unwrap_or_else(|_| panic!("not a number `{x}` in `{line}`"))
                })
                .collect()
        })
        .collect();
    assert!(rows.len() >= 2, "{} data rows", rows.len());
    for row in &rows {
        assert_eq!(row.len(), 8, "row {row:?}");
        assert!(row.iter().all(|x| x.is_finite()), "row {row:?}");
    }
    let times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert!(
        times.windows(2).all(|w| w[0] <= w[1]),
        "the times decrease somewhere"
    );
    let t_ref = 1.0 + 6f64.sqrt();
    assert_eq!(times[0], 0.0);
    assert_close(
        "last time of indirect.csv",
        times[times.len() - 1],
        t_ref,
        1e-10,
    );
    // (x, v) start at (1, 1) and end at rest at the origin; H vanishes along the extremal.
    assert_close("x(0)", rows[0][1], 1.0, 1e-12);
    assert_close("v(0)", rows[0][2], 1.0, 1e-12);
    let last = &rows[rows.len() - 1];
    assert_close("x(T)", last[1], 0.0, 1e-9);
    assert_close("v(T)", last[2], 0.0, 1e-9);
    let h_max = rows.iter().map(|r| r[7].abs()).fold(0.0, f64::max);
    assert!(h_max < 1e-8, "max |H| in indirect.csv = {h_max:e}");

    assert!(
        certificate.contains("certified"),
        "certificate.md:\n{certificate}"
    );
}

#[test]
fn no_polish_leaves_out_indirect_certificate_and_csv() {
    let v = transcribe("problems/double_integrator.toml", &["--no-polish"]);
    let object = v.as_object().expect("a JSON object");
    assert!(object.contains_key("direct") && object.contains_key("structure"));
    assert!(!object.contains_key("indirect"), "keys {:?}", object.keys());
    assert!(
        !object.contains_key("certificate"),
        "keys {:?}",
        object.keys()
    );

    let dir = scratch("no_polish_leaves_out_indirect_certificate_and_csv");
    let out = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
        "--no-refine",
        "--no-polish",
    ]);
    let written = (
        dir.join("trajectory.csv").exists(),
        dir.join("indirect.csv").exists(),
        dir.join("certificate.md").exists(),
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        written,
        (true, false, false),
        "(trajectory.csv, indirect.csv, certificate.md) written"
    );
}

#[test]
fn pendulum_and_rigid_rotor_polish_within_their_reference_tolerance() {
    // problems/pendulum.toml [reference]: final_time = 7.5866935, tolerance = 1e-6 (numerical:
    // indirect shooting cross-checked by a direct search over bang-bang sequences), switches
    // of u at 2.3721756 and 6.3314505.
    const PENDULUM_T: f64 = 7.5866935;
    const PENDULUM_TOLERANCE: f64 = 1e-6;
    const PENDULUM_SWITCHES: [f64; 2] = [2.3721756, 6.3314505];
    // problems/rigid_rotor.toml [reference]: final_time = "2*sqrt(angle*I/C)" with angle = pi/2,
    // I = 2, C = 1, i.e. 2 sqrt(pi), the switch at sqrt(pi). The file gives no tolerance (the
    // reference is analytic), so the polish is held to 1e-10.
    let rotor_t = 2.0 * std::f64::consts::PI.sqrt();
    let rotor_switch = std::f64::consts::PI.sqrt();
    const ROTOR_TOLERANCE: f64 = 1e-10;

    let pendulum = transcribe("problems/pendulum.toml", &[]);
    assert_certified(&pendulum, "pendulum");
    assert_close(
        "pendulum T",
        polished_time(&pendulum),
        PENDULUM_T,
        PENDULUM_TOLERANCE,
    );
    let s = switches(&pendulum, "u");
    assert_eq!(s.len(), 2, "pendulum switches {s:?}");
    for (ours, reference) in s.iter().zip(PENDULUM_SWITCHES) {
        assert_close("pendulum switch", *ours, reference, PENDULUM_TOLERANCE);
    }
    assert_eq!(
        kinds(&pendulum, "u"),
        vec![
            kind("bang", Some(-0.5)),
            kind("bang", Some(0.5)),
            kind("bang", Some(-0.5))
        ]
    );

    let rotor = transcribe("problems/rigid_rotor.toml", &[]);
    assert_certified(&rotor, "rigid rotor");
    assert_close(
        "rigid rotor T",
        polished_time(&rotor),
        rotor_t,
        ROTOR_TOLERANCE,
    );
    let s = switches(&rotor, "u");
    assert_eq!(s.len(), 1, "rigid rotor switches {s:?}");
    assert_close("rigid rotor switch", s[0], rotor_switch, ROTOR_TOLERANCE);
    assert_eq!(
        kinds(&rotor, "u"),
        vec![kind("bang", Some(1.0)), kind("bang", Some(-1.0))]
    );
}
