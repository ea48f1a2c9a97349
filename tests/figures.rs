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
