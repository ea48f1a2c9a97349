//! What the reports say about hostile input (issue 26, items 4 and 5): a failed sweep point has
//! no final time and a structure change across it is still located; numbers stay in a bounded
//! form at extreme scales; a norm group's label is checked as a name of its own kind; values
//! out of range or written as `nan` are called what they are.

#[path = "support/cli.rs"]
mod cli;
use cli::{rigid_tmin, scratch, write_file as write};

/// The double integrator with a drift `2(1 - p²)` and a start `(p, 1 - p²)`: at p = ±1 it is
/// the rest-to-rest problem from x = ±1 (T = 2, bang-bang, first arc of opposite signs); at
/// p = 0 the drift 2 exceeds the control bound 1 and the velocity can never return to 0.
const FLIP: &str = "name = \"flip\"\n[parameters]\np = 1.0\n\
    [dynamics]\nx = \"v\"\nv = \"u + 2*(1 - p^2)\"\n[controls]\nu = { min = -1, max = 1 }\n\
    [initial]\nx = \"p\"\nv = \"1 - p^2\"\n[final]\nx = 0.0\nv = 0.0\n";

#[test]
fn a_failed_sweep_point_has_no_final_time_and_a_change_across_it_is_located() {
    let dir = scratch("reports-flip");
    let problem = write(&dir, "flip.toml", FLIP);
    let out_dir = dir.join("sweep");
    let out = rigid_tmin(&[
        "sweep",
        &problem,
        "--vary",
        "parameters.p=-1:1:3",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "a failed point: {stderr}");
    let csv = std::fs::read_to_string(out_dir.join("sweep.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    let t = rows[0].iter().position(|c| *c == "T").expect("a T column");
    // Before: the failed point showed its last iterate as T.
    assert_eq!(rows.len(), 4, "{csv}");
    // T = 2 at p = ±1 (analytic: rest to rest over a distance 1 with |u| ≤ 1).
    for row in [1, 3] {
        let value: f64 = rows[row][t].parse().unwrap();
        assert!((value - 2.0).abs() < 1e-9, "{csv}");
    }
    assert_eq!(rows[2][t], "", "the failed point p = 0 has no T: {csv}");
    // Before: the change between p = -1 and p = 1 was left out, its bracket holding a failed
    // point.
    let md = std::fs::read_to_string(out_dir.join("sweep.md")).unwrap();
    assert!(md.contains("1 structure change(s)"), "{md}");
    assert!(md.contains("bracket [-1"), "{md}");
}

/// The longest run of digits in `text`.
fn longest_digit_run(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

/// The double integrator rest to rest from x = 1 with |u| ≤ `bound`: T = 2/√bound.
fn scaled(bound: &str) -> String {
    format!(
        "name = \"scaled\"\n[dynamics]\nx = \"v\"\nv = \"u\"\n\
         [controls]\nu = {{ min = -{bound}, max = {bound} }}\n\
         [initial]\nx = 1.0\nv = 0.0\n[final]\nx = 0.0\nv = 0.0\n"
    )
}

#[test]
fn numbers_stay_bounded_at_extreme_scales() {
    let dir = scratch("reports-bounded");
    // T = 2e100 and T = 2e-150: before, printed with 100 digits before the point and as
    // 0.000000000000.
    for (bound, exponent) in [("1e-200", "e100"), ("1e300", "e-150")] {
        let problem = write(&dir, "scaled.toml", &scaled(bound));
        let out = rigid_tmin(&["transcribe", &problem, "--no-polish", "--starts", "1"]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{bound}: {stdout}");
        let line = stdout
            .lines()
            .find(|l| l.contains("final time T"))
            .unwrap_or_else(|| panic!("{bound}: {stdout}"));
        assert!(line.contains(exponent), "{bound}: {line}");
        assert!(longest_digit_run(&stdout) <= 20, "{bound}: {stdout}");
    }
}

#[test]
fn a_norm_groups_label_is_a_name_of_its_own() {
    let dir = scratch("reports-labels");
    let text = |label: &str| {
        format!(
            "name = \"labels\"\n[dynamics]\nx = \"vx\"\ny = \"vy\"\nvx = \"ux\"\nvy = \"uy\"\n\
             [controls]\n{label} = {{ norm = [\"ux\", \"uy\"], max = 1 }}\n\
             [initial]\nx = 1.0\ny = 0.0\nvx = 0.0\nvy = 0.0\n\
             [final]\nx = 0.0\ny = 0.0\nvx = 0.0\nvy = 0.0\n"
        )
    };
    // Before: `t`, a state and the group's own component were accepted as labels.
    for (label, needle) in [
        ("t", "`t` is reserved"),
        ("x", "name `x` is used twice"),
        ("ux", "`ux` is a norm group, not a new control"),
        ("\"a b\"", "not a valid name for a norm group"),
    ] {
        let problem = write(&dir, "labels.toml", &text(label));
        let out = rigid_tmin(&["transcribe", &problem, "--quiet"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{label}: {stderr}");
        assert!(stderr.contains("labels.toml:8:"), "{label}: {stderr}");
        assert!(stderr.contains(needle), "{label}: {stderr}");
    }
}

#[test]
fn a_written_nan_and_an_integer_out_of_range_are_called_what_they_are() {
    let dir = scratch("reports-words");
    // Before: "it evaluates to NaN: overflow".
    let problem = write(&dir, "nan.toml", &scaled("1").replace("x = 1.0", "x = nan"));
    let out = rigid_tmin(&["transcribe", &problem]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("nan.toml:8:5"), "{stderr}");
    assert!(stderr.contains("written as `NaN`"), "{stderr}");
    assert!(!stderr.contains("overflow"), "{stderr}");
    // Before: "invalid type: integer `99999999999999999999` as i128".
    let settings = write(
        &dir,
        "s.toml",
        "[direct]\nmax_iterations = 99999999999999999999\n",
    );
    let out = rigid_tmin(&[
        "transcribe",
        "problems/double_integrator.toml",
        "--settings",
        &settings,
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("s.toml:2:18: direct.max_iterations"),
        "{stderr}"
    );
    assert!(stderr.contains("out of range"), "{stderr}");
    assert!(!stderr.contains("i128"), "{stderr}");
}
