//! The figures: `transcribe --out` writes states.svg, costates.svg, controls.svg,
//! switching.svg and hamiltonian.svg; each parses as XML, has one `<path class="series">` per
//! plotted series (direct markers and indirect lines), and renders to a non-blank PNG; and
//! `plot solution.json` redraws the same files.

use std::path::{Path, PathBuf};
use std::process::Command;

fn rigid_tmin(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rigid-tmin-fig-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Parses the SVG, counts its series paths, renders it and counts the non-white pixels.
fn examine(path: &Path) -> (usize, usize) {
    let text = std::fs::read_to_string(path).expect("figure written");
    let doc = roxmltree::Document::parse(&text)
        .unwrap_or_else(|e| panic!("{} is not XML: {e}", path.display()));
    let series = doc
        .descendants()
        .filter(|n| n.has_tag_name("path") && n.attribute("class") == Some("series"))
        .count();
    let tree = resvg::usvg::Tree::from_str(&text, &resvg::usvg::Options::default())
        .unwrap_or_else(|e| panic!("{} does not render: {e}", path.display()));
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).expect("pixmap");
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    let ink = pixmap
        .pixels()
        .iter()
        .filter(|p| p.red() < 200 || p.green() < 200 || p.blue() < 200)
        .count();
    (series, ink)
}

fn check(problem: &str, expected: &[(&str, usize)]) {
    let dir = temp(problem);
    let out = dir.to_string_lossy().into_owned();
    rigid_tmin(&[
        "transcribe",
        &format!("problems/{problem}.toml"),
        "--intervals",
        "100",
        "--no-refine",
        "--quiet",
        "--out",
        &out,
    ]);
    for &(name, series) in expected {
        let (found, ink) = examine(&dir.join(name));
        assert_eq!(found, series, "{problem} {name}: series paths");
        assert!(ink > 5000, "{problem} {name}: only {ink} drawn pixels");
    }
    // `plot` redraws the same figures from solution.json alone.
    let again = temp(&format!("{problem}-plot"));
    rigid_tmin(&[
        "plot",
        &dir.join("solution.json").to_string_lossy(),
        "--out",
        &again.to_string_lossy(),
    ]);
    for &(name, _) in expected {
        let a = std::fs::read_to_string(dir.join(name)).unwrap();
        let b = std::fs::read_to_string(again.join(name)).unwrap();
        assert_eq!(a, b, "{name} redrawn differently");
    }
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&again).ok();
}

#[test]
fn manipulator3_figures_show_direct_and_indirect_series() {
    // Six states: direct markers for all, indirect lines for the shot {q1, q2, p1, p2}; the
    // same for their costates; three controls (u3 free: direct only), likewise ν; H twice.
    check(
        "manipulator3",
        &[
            ("states.svg", 10),
            ("costates.svg", 10),
            ("controls.svg", 5),
            ("switching.svg", 5),
            ("hamiltonian.svg", 2),
        ],
    );
}

#[test]
fn double_integrator_figures_show_direct_and_indirect_series() {
    check(
        "double_integrator",
        &[
            ("states.svg", 4),
            ("costates.svg", 4),
            ("controls.svg", 2),
            ("switching.svg", 2),
            ("hamiltonian.svg", 2),
        ],
    );
}

#[test]
fn plot_rejects_a_file_that_is_not_a_solution() {
    let dir = temp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{\"problem\": 3}").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args([
            "plot",
            &bad.to_string_lossy(),
            "--out",
            &dir.to_string_lossy(),
        ])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("not a solution written by rigid-tmin transcribe"),
        "{err}"
    );
    assert!(!dir.join("states.svg").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// The elements of `svg` (parsed) that are bands of boundary arcs, and the texts of its
/// dashed-line labels and legend.
fn boundary_marks(svg: &str) -> (usize, Vec<String>) {
    let doc = roxmltree::Document::parse(svg).expect("XML");
    let bands = doc
        .descendants()
        .filter(|n| n.attribute("class") == Some("band") && n.attribute("fill") == Some("#ff7f0e"))
        .count();
    let texts = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(str::to_string))
        .collect();
    (bands, texts)
}

/// `transcribe --out` of `text` (a problem whose boundary arc is shot and certified), its
/// figures.
fn figures_of(name: &str, text: &str) -> (String, String) {
    let dir = temp(name);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("problem.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let status = Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(["transcribe", &file.to_string_lossy(), "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert_eq!(status.status.code(), Some(0), "certified");
    let read = |f: &str| std::fs::read_to_string(out.join(f)).expect("figure written");
    let figures = (read("states.svg"), read("controls.svg"));
    let json = read("solution.json");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        json.contains("\"state_bounds\""),
        text.contains("[state_bounds]")
    );
    figures
}

#[test]
fn a_speed_limit_is_drawn_as_a_dashed_line_and_its_boundary_arc_shaded() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/constrained/di_speed_limit.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    // As a bound of v: its limit is a line of the state panel, its arc shaded on both figures.
    let bounded = text.replace(
        "[path]\nconstraints = [\"v - vmax\"]\n",
        "[state_bounds]\nv = { max = 1.0 }\n",
    );
    let (states, controls) = figures_of("di-bound", &bounded);
    let (bands, texts) = boundary_marks(&states);
    assert_eq!(bands, 1, "one boundary arc on the one state panel");
    assert!(texts.iter().any(|t| t == "v max"), "{texts:?}");
    assert!(texts.iter().any(|t| t == "boundary: v <= 1"), "{texts:?}");
    let (bands, texts) = boundary_marks(&controls);
    assert_eq!(bands, 1);
    assert!(texts.iter().any(|t| t == "boundary: v <= 1"), "{texts:?}");
    // As a path constraint: no line to draw on a state panel, the arc still shaded.
    let (states, _) = figures_of("di-path", &text);
    let (bands, texts) = boundary_marks(&states);
    assert_eq!(bands, 1);
    assert!(!texts.iter().any(|t| t.contains(" max")), "{texts:?}");
    assert!(
        texts.iter().any(|t| t == "boundary: v - vmax <= 0"),
        "{texts:?}"
    );
}

/// The obstacle of `point_obstacle.toml`, touched at its top at t = 2√1.3 = 2.2804 (analytic):
/// a vertical line at the touch on the state panels, named by the constraint.
#[test]
fn a_touch_point_is_marked_on_the_state_panels() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/problems/constrained/point_obstacle.toml"
    );
    let dir = temp("touch");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    Command::new(env!("CARGO_BIN_EXE_rigid-tmin"))
        .args(["transcribe", path, "--starts", "1", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    let states = std::fs::read_to_string(out.join("states.svg")).expect("figure written");
    let _ = std::fs::remove_dir_all(&dir);
    let doc = roxmltree::Document::parse(&states).expect("SVG");
    let labels: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .filter(|t| t.starts_with("touch: "))
        .collect();
    assert!(
        labels.contains(&"touch: r^2 - (x - cx)^2 - (y - cy)^2 <= 0"),
        "{labels:?}"
    );
}
