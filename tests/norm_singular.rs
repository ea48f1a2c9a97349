//! Singular arcs and coasts of a norm-bounded group, where the whole vector `ν_g ≡ 0`.
//!
//! `problems/norm_coast.toml` (the offset of a cart steered straight to the centre line, held
//! there with the rate 0, steered out: analytic T = 2 + (a³ + b³)/3) and
//! `problems/norm_singular.toml` (the same in a cross wind, held at the centre line against the
//! wind with the singular control −(0.3, 0.4): T = 2 + (h³ + k³)/4.5). Both are derived in their
//! files from a pointwise lower bound on `|r(t)|`, independently of the maximum principle.

#[path = "support/cli.rs"]
mod cli;

use cli::{certified, rigid_tmin, scratch, transcribe_json};
use serde_json::Value;

fn number(v: &Value) -> f64 {
    v.as_f64().expect("a number")
}

fn kinds(v: &Value, stage: &str, control: &str) -> Vec<String> {
    let arcs = match stage {
        "indirect" => &v["indirect"]["arcs"][control],
        _ => &v["structure"]["controls"][control],
    };
    arcs.as_array()
        .unwrap_or_else(|| panic!("{stage} arcs of {control}: {}", v[stage]))
        .iter()
        .map(|a| a["kind"].as_str().expect("a kind").to_string())
        .collect()
}

fn switches(v: &Value, control: &str) -> Vec<f64> {
    (v["indirect"]["switching_times"][control].as_array())
        .expect("switching times")
        .iter()
        .map(number)
        .collect()
}

fn check_value(v: &Value, kind: &str) -> f64 {
    let checks = v["certificate"].as_array().expect("a certificate");
    let check = checks
        .iter()
        .find(|c| c["kind"] == kind)
        .unwrap_or_else(|| panic!("no {kind} check in {checks:?}"));
    number(&check["value"])
}

/// The polished controls at the trajectory times strictly inside `(a, b)`.
fn controls_inside(v: &Value, a: f64, b: f64) -> Vec<(f64, f64)> {
    let path = &v["indirect_trajectory"];
    let times = path["t"].as_array().expect("times");
    let (uy, uw) = (&path["controls"]["uy"], &path["controls"]["uw"]);
    (0..times.len())
        .filter(|&i| number(&times[i]) > a && number(&times[i]) < b)
        .map(|i| (number(&uy[i]), number(&uw[i])))
        .collect()
}

#[test]
fn a_coast_of_a_norm_group_is_shot_and_certified_in_the_analytic_time() {
    let v = transcribe_json("problems/norm_coast.toml", &[]);
    assert!(certified(&v), "{}", v["certificate"]);
    let analytic = 2.0 + (0.5f64.powi(3) + 0.6f64.powi(3)) / 3.0;
    let t = number(&v["indirect"]["final_time"]);
    assert!(
        (t - analytic).abs() < 1e-10,
        "T = {t:.15} against {analytic:.15}"
    );
    // The direct solution is O(h²) above; the structure stage sees a coast between two
    // saturated arcs, and so does the polish.
    let direct = number(&v["direct"]["final_time"]);
    assert!(direct > t && direct - t < 1e-3, "direct T = {direct}");
    for u in ["uy", "uw"] {
        let expected = ["saturated", "coast", "saturated"];
        assert_eq!(kinds(&v, "structure", u), expected, "{u}");
        assert_eq!(kinds(&v, "indirect", u), expected, "{u}");
        // The junctions are square-root points of the shooting map: met to about sqrt(ε).
        let s = switches(&v, u);
        assert!((s[0] - 0.5).abs() < 1e-7, "{u}: {s:?}");
        assert!((s[1] - (analytic - 0.6)).abs() < 1e-7, "{u}: {s:?}");
    }
    // On the coast the rate is 0; on the arcs around it, straight to and from the origin.
    for (uy, uw) in controls_inside(&v, 0.51, analytic - 0.61) {
        assert!(uy.hypot(uw) < 1e-9, "({uy}, {uw}) on the coast");
    }
    for (uy, uw) in controls_inside(&v, 0.0, 0.49) {
        assert!(
            (uy + 0.6).abs() < 1e-6 && (uw + 0.8).abs() < 1e-6,
            "({uy}, {uw})"
        );
    }
    // Kelley's matrix L = -2 λx I with λx = 1.
    let kelley = check_value(&v, "group_kelley");
    assert!(
        (kelley + 2.0).abs() < 1e-6,
        "largest eigenvalue of L: {kelley}"
    );
    assert!(check_value(&v, "group_singular_ball") <= 0.0);
}

#[test]
fn a_singular_arc_of_a_norm_group_holds_the_offset_against_the_wind() {
    let v = transcribe_json("problems/norm_singular.toml", &[]);
    assert!(certified(&v), "{}", v["certificate"]);
    let analytic = 2.0 + 0.341 / 4.5;
    let t = number(&v["indirect"]["final_time"]);
    assert!(
        (t - analytic).abs() < 1e-9,
        "T = {t:.15} against {analytic:.15}"
    );
    for u in ["uy", "uw"] {
        let expected = ["saturated", "singular", "saturated"];
        assert_eq!(kinds(&v, "structure", u), expected, "{u}");
        assert_eq!(kinds(&v, "indirect", u), expected, "{u}");
        let s = switches(&v, u);
        assert!((s[0] - 1.0 / 3.0).abs() < 1e-8, "{u}: {s:?}");
        assert!((s[1] - (analytic - 0.4)).abs() < 1e-8, "{u}: {s:?}");
    }
    // The singular law B u = -A: u = -(0.3, 0.4), inside the ball (|u| = 0.5).
    let inside = controls_inside(&v, 0.34, analytic - 0.41);
    assert!(inside.len() > 100, "{} samples", inside.len());
    for (uy, uw) in inside {
        assert!(
            (uy + 0.3).abs() < 1e-7 && (uw + 0.4).abs() < 1e-7,
            "({uy}, {uw})"
        );
    }
    assert!((check_value(&v, "group_kelley") + 2.0).abs() < 1e-6);
}

#[test]
fn analyze_prints_the_singular_law_of_a_norm_group() {
    let out = rigid_tmin(&["analyze", "problems/norm_singular.toml", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let group = &v["norm_groups"][0];
    let s = &group["singular"];
    assert_eq!(s["order"], 1, "{group}");
    assert_eq!(s["derivatives"]["uy"][1], "2*y*lambda_x", "{s}");
    assert_eq!(s["A"][0], "0.6*lambda_x", "{s}");
    assert_eq!(s["B"][0][0], "2*lambda_x", "{s}");
    assert_eq!(s["B"][0][1], "0", "{s}");
    assert_eq!(s["L"][1][1], "-2*lambda_x", "{s}");
    let out = rigid_tmin(&["analyze", "problems/norm_coast.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("### Singular arcs of rate"), "{text}");
    assert!(text.contains("A = (0, 0)"), "{text}");
    assert!(text.contains("singular law: B (uy, uw) = -A"), "{text}");
}

#[test]
fn a_coast_or_saturated_arc_in_a_reference_structure_needs_a_norm_group() {
    let text = std::fs::read_to_string("problems/double_integrator.toml").unwrap();
    let text = text.replace(
        "switching_times = { u = [\"1 + sqrt(6)/2\"] }",
        "switching_times = { u = [\"1 + sqrt(6)/2\"] }\nstructure = { u = [\"saturated\", \"coast\"] }",
    );
    let path = scratch("norm-reference").join("boxed.toml");
    std::fs::write(&path, &text).unwrap();
    let out = rigid_tmin(&["analyze", path.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let row = text
        .lines()
        .position(|l| l.starts_with("structure ="))
        .unwrap()
        + 1;
    assert!(err.contains(&format!("boxed.toml:{row}:")), "{err}");
    assert!(err.contains("an arc of a norm-bounded group"), "{err}");
}

#[test]
fn a_coast_of_a_three_component_group_is_the_planar_coast() {
    // A third offset v that starts and ends at 0: the same T, v ≡ 0, one coast of the group.
    let text = std::fs::read_to_string("problems/norm_coast.toml").unwrap();
    let text = text
        .replace("x = \"1 - y^2 - w^2\"", "x = \"1 - y^2 - w^2 - v^2\"")
        .replace("w = \"uw\"\n", "w = \"uw\"\nv = \"uv\"\n")
        .replace("norm = [\"uy\", \"uw\"]", "norm = [\"uy\", \"uw\", \"uv\"]")
        .replace("w = 0.4\n", "w = 0.4\nv = 0.0\n")
        .replace("w = 0.0\n", "w = 0.0\nv = 0.0\n");
    let text = &text[..text.find("[reference]").unwrap()];
    let path = scratch("norm-coast-3").join("coast3.toml");
    std::fs::write(&path, text).unwrap();
    let v = transcribe_json(path.to_str().unwrap(), &[]);
    assert!(certified(&v), "{}", v["certificate"]);
    let analytic = 2.0 + (0.5f64.powi(3) + 0.6f64.powi(3)) / 3.0;
    let t = number(&v["indirect"]["final_time"]);
    assert!((t - analytic).abs() < 1e-10, "T = {t:.15}");
    for u in ["uy", "uw", "uv"] {
        assert_eq!(
            kinds(&v, "indirect", u),
            ["saturated", "coast", "saturated"],
            "{u}"
        );
    }
    let uv = v["indirect_trajectory"]["controls"]["uv"]
        .as_array()
        .unwrap();
    assert!(uv.iter().all(|u| number(u).abs() < 1e-7), "uv ≡ 0");
}
