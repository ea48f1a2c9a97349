//! Norm-bounded controls, `[controls] thrust = { norm = ["ux", "uy"], max = "F" }`.
//!
//! The convex subproblem holds `‖u_k‖ ≤ F` as a second-order cone at every node (SCP is the
//! last stage on each mesh: the interior-point method and the crossover handle boxes only),
//! the structure stage labels the arcs where the norm is at its bound `saturated`, and the
//! polish shoots them with `u = F ν/‖ν‖`. `problems/planar_intercept.toml` has the analytic
//! `T² = 2 + 2√5`; `problems/zermelo_norm.toml` is Zermelo's problem (Bryson & Ho §2.7) with the
//! boat's velocity as a norm-bounded control, the published T = 1 + √3 of its heading form.

#[path = "support/cli.rs"]
mod cli;

use cli::{certified, rigid_tmin, scratch, transcribe_json};

fn final_time(v: &serde_json::Value, stage: &str) -> f64 {
    v[stage]["final_time"].as_f64().expect("a final time")
}

#[test]
fn the_planar_intercept_is_saturated_throughout_and_certified_in_the_analytic_time() {
    let v = transcribe_json("problems/planar_intercept.toml", &[]);
    let analytic = (2.0 + 2.0 * 5f64.sqrt()).sqrt();
    assert!(certified(&v), "{}", v["certificate"]);
    let t = final_time(&v, "indirect");
    assert!(
        (t - analytic).abs() < 1e-12,
        "T = {t:.15} against {analytic:.15}"
    );
    // Constant thrust is integrated exactly by the trapezoid; SCP stops at its cone tolerance.
    assert!((final_time(&v, "direct") - analytic).abs() < 1e-6);
    for u in ["ux", "uy"] {
        let arcs = v["indirect"]["arcs"][u].as_array().expect("arcs");
        assert_eq!(arcs.len(), 1, "{u}: {arcs:?}");
        assert_eq!(arcs[0]["kind"], "saturated", "{u}: {arcs:?}");
    }
    let kinds: Vec<&str> = v["certificate"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["kind"].as_str())
        .collect();
    assert!(kinds.contains(&"saturated_direction"), "{kinds:?}");
    // The thrust direction is (2, -T)/|(2, -T)| and its norm is F = 1 along the polish.
    let path = &v["indirect_trajectory"]["controls"];
    let (ux, uy) = (
        path["ux"].as_array().unwrap(),
        path["uy"].as_array().unwrap(),
    );
    let norm = (2.0f64.powi(2) + analytic.powi(2)).sqrt();
    for (a, b) in ux.iter().zip(uy) {
        let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
        assert!((a.hypot(b) - 1.0).abs() < 1e-12);
        assert!((a - 2.0 / norm).abs() < 1e-9 && (b + analytic / norm).abs() < 1e-9);
    }
}

#[test]
fn zermelo_with_a_norm_bounded_velocity_is_the_heading_problem() {
    let v = transcribe_json("problems/zermelo_norm.toml", &[]);
    assert!(certified(&v), "{}", v["certificate"]);
    let published = 1.0 + 3f64.sqrt();
    let t = final_time(&v, "indirect");
    assert!(
        (t - published).abs() < 1e-10,
        "T = {t:.15} against {published:.15}"
    );
    // At the nodes a saturated u is V (cos θ, sin θ): the same discrete problem as the heading
    // form, so the same T(100).
    let heading = transcribe_json("problems/zermelo.toml", &[]);
    let (a, b) = (final_time(&v, "direct"), final_time(&heading, "direct"));
    assert!((a - b).abs() < 1e-8, "{a} against {b}");
}

#[test]
fn analyze_prints_the_law_of_a_saturated_arc() {
    let out = rigid_tmin(&["analyze", "problems/planar_intercept.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("thrust: |(ux, uy)| <= 1"), "{text}");
    assert!(
        text.contains("(ux, uy) = 1 * nu/|nu| with nu = (lambda_vx, lambda_vy)"),
        "{text}"
    );
    let json = rigid_tmin(&["analyze", "--json", "problems/planar_intercept.toml"]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("JSON");
    assert_eq!(v["norm_groups"][0]["components"][1], "uy");
}

#[test]
fn malformed_norm_groups_are_refused_with_their_place() {
    let text = std::fs::read_to_string("problems/planar_intercept.toml").unwrap();
    let line = "thrust = { norm = [\"ux\", \"uy\"], max = \"F\" }";
    assert!(text.contains(line));
    // (replacement [controls] lines, message, line offset from [controls], column)
    let cases: [(&str, &str, usize, usize); 7] = [
        (
            "thrust = { norm = [\"ux\", \"ux\"], max = \"F\" }",
            "must not be named twice or boxed as well",
            1,
            26,
        ),
        (
            "ux = { min = -1, max = 1 }\nthrust = { norm = [\"ux\", \"uy\"], max = \"F\" }",
            "must not be named twice or boxed as well",
            2,
            20,
        ),
        (
            "thrust = { norm = [\"ux\", \"uy\"], min = 0, max = \"F\" }",
            "bounded by `max` alone",
            1,
            39,
        ),
        ("thrust = { norm = [\"ux\", \"uy\"] }", "needs `max`", 1, 10),
        (
            "thrust = { norm = [\"ux\", \"uy\"], max = \"-F\" }",
            "must be positive",
            1,
            39,
        ),
        (
            "thrust = { norm = [\"ux\"], max = \"F\" }",
            "at least two components",
            1,
            19,
        ),
        (
            "thrust = { norm = [\"ux\", \"F\"], max = \"F\" }",
            "is a parameter",
            1,
            26,
        ),
    ];
    let dir = scratch("norm-bad");
    let controls_row = text.lines().position(|l| l == "[controls]").unwrap() + 1;
    for (i, (replacement, message, offset, column)) in cases.iter().enumerate() {
        let bad = text.replace(line, replacement);
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(&path, &bad).unwrap();
        let out = rigid_tmin(&[
            "transcribe",
            path.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{replacement}: {err}");
        let at = format!("bad{i}.toml:{}:{column}: ", controls_row + offset);
        assert!(err.contains(&at), "{replacement}: {err} (expected {at})");
        assert!(err.contains(message), "{replacement}: {err}");
    }
    // Not affine in a component; a norm in [state_bounds].
    let curved = text.replace("vx = \"ux\"", "vx = \"ux^2\"");
    let path = dir.join("curved.toml");
    std::fs::write(&path, curved).unwrap();
    let out = rigid_tmin(&["analyze", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not affine in `ux`"));
    let boxed = text.replace(
        "[initial]",
        "[state_bounds]\nx = { norm = [\"y\"], max = 1 }\n\n[initial]",
    );
    let path = dir.join("state_norm.toml");
    std::fs::write(&path, boxed).unwrap();
    let out = rigid_tmin(&["analyze", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("a state bound is { min, max }"));
}

#[test]
fn rest_to_rest_turns_the_thrust_over_where_its_switching_functions_vanish() {
    // From rest at the origin to rest at (2, 0): full thrust towards the target, then away,
    // the direction turning over at T/2 where ν = (λ_vx, λ_vy) passes through 0; T = 2√2.
    let text = std::fs::read_to_string("problems/planar_intercept.toml").unwrap();
    let text = text
        .replace("vy = 1.0", "vy = 0.0")
        .replace("[final]\n", "[final]\nvx = 0.0\nvy = 0.0\n");
    let text = &text[..text.find("[reference]").unwrap()];
    let path = scratch("norm-rest").join("rest.toml");
    std::fs::write(&path, text).unwrap();
    let v = transcribe_json(path.to_str().unwrap(), &[]);
    assert!(certified(&v), "{}", v["certificate"]);
    let t = final_time(&v, "indirect");
    assert!((t - 2.0 * 2f64.sqrt()).abs() < 1e-12, "T = {t:.15}");
    let flip = v["structure"]["switching_times"]["ux"][0].as_f64();
    assert!(
        flip.is_some_and(|s| (s - t / 2.0).abs() < 1e-2),
        "{}",
        v["structure"]
    );
}

#[test]
fn a_three_component_group_is_the_planar_intercept_in_space() {
    // The intercept with a third axis that need not move: the same T, the thrust in the plane.
    let text = std::fs::read_to_string("problems/planar_intercept.toml").unwrap();
    let text = text
        .replace("vy = \"uy\"\n", "vy = \"uy\"\nz = \"vz\"\nvz = \"uz\"\n")
        .replace("norm = [\"ux\", \"uy\"]", "norm = [\"ux\", \"uy\", \"uz\"]")
        .replace("vy = 1.0\n", "vy = 1.0\nz = 0.0\nvz = 0.0\n")
        .replace(
            "[final]\nx = 2.0\ny = 0.0\n",
            "[final]\nx = 2.0\ny = 0.0\nz = 0.0\n",
        );
    let path = scratch("norm-space").join("space.toml");
    std::fs::write(&path, &text).unwrap();
    let v = transcribe_json(path.to_str().unwrap(), &[]);
    assert!(certified(&v), "{}", v["certificate"]);
    let t = final_time(&v, "indirect");
    let analytic = (2.0 + 2.0 * 5f64.sqrt()).sqrt();
    assert!(
        (t - analytic).abs() < 1e-10,
        "T = {t:.15} against {analytic:.15}"
    );
    let uz = v["indirect_trajectory"]["controls"]["uz"]
        .as_array()
        .unwrap();
    assert!(uz.iter().all(|u| u.as_f64().unwrap().abs() < 1e-9));
}
