//! `rigid-tmin analyze` as a user runs it: Markdown and JSON output, exit codes, errors.

use rigid_tmin::expr::Context;
use std::process::Command;

fn rigid_tmin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

#[test]
fn analyze_prints_the_pontryagin_system() {
    let out = rigid_tmin(&["analyze", "problems/manipulator3.toml"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "H = lambda0 + ",
        "dnu_p1/dt = -lambda_q1",
        "dH/du2 = nu_p2",
        "u2 can be singular, of order 1",
        "L = 2*q1*nu_p1/(1 + q1^2)^2",
        "{q1, q2, p1, p2} driven by {u1, u2}",
        "{q3, p3} driven by {u3}",
    ] {
        assert!(text.contains(needle), "missing `{needle}` in\n{text}");
    }
}

#[test]
fn analyze_json_has_the_documented_fields_and_parseable_expressions() {
    let out = rigid_tmin(&["analyze", "--json", "problems/manipulator3.toml"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    for key in [
        "states",
        "controls",
        "costates",
        "hamiltonian",
        "costate_equations",
        "switching_functions",
        "singular",
        "subsystems",
    ] {
        assert!(v.get(key).is_some(), "missing field {key}");
    }
    assert_eq!(v["states"].as_array().unwrap().len(), 6);
    assert_eq!(v["costates"][3], "nu_p1");
    assert_eq!(v["singular"]["u2"]["order"], 1);
    assert!(v["singular"]["u3"].is_null());
    assert_eq!(
        v["subsystems"],
        serde_json::json!([["q1", "q2", "p1", "p2"], ["q3", "p3"]])
    );
    // Every expression string parses back with the tool's own parser.
    let mut ctx = Context::new();
    let mut strings = vec![v["hamiltonian"].as_str().unwrap().to_string()];
    for table in ["costate_equations", "switching_functions", "dynamics"] {
        for (_, e) in v[table].as_object().unwrap() {
            strings.push(e.as_str().unwrap().to_string());
        }
    }
    for key in ["law", "L"] {
        strings.push(v["singular"]["u2"][key].as_str().unwrap().to_string());
    }
    for s in strings {
        ctx.parse_expression(&s)
            .unwrap_or_else(|e| panic!("`{s}` does not parse back: {e}"));
    }
}

#[test]
fn a_malformed_file_exits_with_a_located_message() {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(
        &path,
        "name = \"bad\"\n[dynamics]\nx = \"v\"\nv = \"u + q4\"\n[controls]\nu = { min = -1, max = 1 }\n[initial]\nx = 0\nv = 0\n[final]\nx = 1\n",
    )
    .unwrap();
    let out = rigid_tmin(&["analyze", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("bad.toml:4:10: unknown symbol `q4` in dynamics[v]; known: x v u pi"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
    let out = rigid_tmin(&["analyze", "does/not/exist.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8(out.stderr)
        .unwrap()
        .contains("cannot read the problem file"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn printed_equations_evaluate_like_the_paper() {
    let out = rigid_tmin(&["analyze", "--json", "problems/manipulator3.toml"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let pairs = [
        (
            v["costate_equations"]["lambda_q1"].as_str().unwrap(),
            "2*p2*q1/(1 + q1^2)^2*lambda_q2 + (3*q1^2 - 1)*p2^2/(1 + q1^2)^3*nu_p1",
        ),
        (
            v["costate_equations"]["nu_p2"].as_str().unwrap(),
            "-lambda_q2/(1 + q1^2) - 2*q1*p2/(1 + q1^2)^2*nu_p1",
        ),
        (
            v["singular"]["u2"]["L"].as_str().unwrap(),
            "2*q1*nu_p1/(1 + q1^2)^2",
        ),
    ];
    let mut ctx = Context::new();
    for (printed, paper) in pairs {
        let a = ctx.parse_expression(printed).unwrap();
        let b = ctx.parse_expression(paper).unwrap();
        for k in 0..10 {
            let at =
                |s: rigid_tmin::expr::SymbolId| 0.3 + 0.17 * (k as f64) - 0.11 * s.index() as f64;
            let (x, y) = (ctx.evaluate(a, &at), ctx.evaluate(b, &at));
            assert!(
                (x - y).abs() <= 1e-12 * (1.0 + y.abs()),
                "`{printed}` = {x} but the paper's `{paper}` = {y}"
            );
        }
    }
    // The singular law, as printed, vanishes on the initial arc p2 = lambda_q2 = 0.
    let law = ctx
        .parse_expression(v["singular"]["u2"]["law"].as_str().unwrap())
        .unwrap();
    let p2 = ctx.symbol_id("p2").unwrap();
    let l2 = ctx.symbol_id("lambda_q2").unwrap();
    let at = |s: rigid_tmin::expr::SymbolId| if s == p2 || s == l2 { 0.0 } else { 1.3 };
    assert_eq!(ctx.evaluate(law, &at), 0.0);
}
