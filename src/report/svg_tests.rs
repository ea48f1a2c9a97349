//! Tests of the SVG plotting layer (included from `svg.rs`).

use super::*;

/// Basic well-formedness checks shared by the tests.
fn assert_valid(svg: &str) {
    assert_eq!(svg.matches("<svg").count(), 1, "one <svg> element");
    assert!(svg.trim_end().ends_with("</svg>"), "ends with </svg>");
    assert!(svg.contains(r#"xmlns="http://www.w3.org/2000/svg""#));
    assert!(svg.contains(r#"fill="white""#), "white background");
    let lower = svg.to_lowercase();
    assert!(!lower.contains("nan"), "no NaN in output");
    assert!(!lower.contains("inf"), "no inf in output");
    assert_eq!(
        svg.matches("<g").count(),
        svg.matches("</g>").count(),
        "balanced <g>"
    );
    assert_eq!(
        svg.matches("<text").count(),
        svg.matches("</text>").count(),
        "balanced <text>"
    );
    assert_eq!(
        svg.matches('<').count(),
        svg.matches('>').count(),
        "balanced angle brackets"
    );
}

fn series_count(svg: &str) -> usize {
    svg.split("<path")
        .skip(1)
        .filter(|s| {
            s.split('>')
                .next()
                .unwrap_or("")
                .contains(r#"class="series""#)
        })
        .count()
}

fn series_d<'a>(svg: &'a str, name: &str) -> &'a str {
    let tag = format!(r#"class="series" data-name="{name}" d=""#);
    let start = svg.find(&tag).expect("series present") + tag.len();
    let rest = &svg[start..];
    &rest[..rest.find('"').unwrap()]
}

fn sample_solution() -> Figure {
    let t: Vec<f64> = (0..=100).map(|i| f64::from(i) * 0.03).collect();
    let mut wavy: Vec<(f64, f64)> = t.iter().map(|&t| (t, (2.0 * t).sin())).collect();
    wavy[50].1 = f64::NAN;
    let states = Panel {
        title: Some("States".into()),
        series: vec![
            Series::new(
                "x1",
                t.iter().map(|&t| (t, t * t - 1.0)).collect(),
                Style::Line,
                palette(0),
            ),
            Series::new(
                "x2",
                t.iter().map(|&t| (t, 2.0 * t - 3.0)).collect(),
                Style::Dashed,
                palette(1),
            ),
            Series::new("wavy", wavy, Style::Line, palette(2)),
        ],
        vertical_lines: vec![(1.2, "t1".into()), (2.1, String::new())],
        horizontal_lines: vec![(0.0, String::new())],
        ..Panel::new("t", "state")
    };
    let control = Panel {
        title: Some("Control".into()),
        series: vec![
            Series::new(
                "grid",
                t.iter()
                    .step_by(10)
                    .map(|&t| (t, if t < 1.2 { 1.0 } else { -1.0 }))
                    .collect(),
                Style::Markers,
                palette(3),
            ),
            Series::new(
                "u",
                t.iter()
                    .map(|&t| {
                        (
                            t,
                            if t < 1.2 {
                                1.0
                            } else if t < 2.1 {
                                0.3
                            } else {
                                -1.0
                            },
                        )
                    })
                    .collect(),
                Style::LineAndMarkers,
                palette(4),
            ),
        ],
        bands: vec![
            Band::new(0.0, 1.2, "bang", "#d62728"),
            Band::new(1.2, 2.1, "singular", "#2ca02c"),
            Band::new(2.1, 3.0, "bang", "#d62728"),
        ],
        horizontal_lines: vec![(1.0, "u max".into()), (-1.0, "u min".into())],
        vertical_lines: vec![(1.2, String::new()), (2.1, String::new())],
        ..Panel::new("t", "u")
    };
    Figure {
        title: "Minimum-time solution".into(),
        width: 800.0,
        height: 500.0,
        panels: vec![states, control],
    }
}

#[test]
fn two_panels_five_series_one_path_each() {
    let svg = sample_solution().to_svg();
    assert_valid(&svg);
    assert_eq!(series_count(&svg), 5);
    for name in ["x1", "x2", "wavy", "grid", "u"] {
        assert!(
            svg.contains(&format!(r#"data-name="{name}""#)),
            "{name} present"
        );
    }
    // The NaN breaks the wavy line into two subpaths; markers are circle subpaths.
    assert_eq!(series_d(&svg, "wavy").matches('M').count(), 2);
    assert_eq!(series_d(&svg, "x1").matches('M').count(), 1);
    assert_eq!(series_d(&svg, "grid").matches('a').count(), 2 * 11);
    assert_eq!(series_d(&svg, "u").matches('M').count(), 1 + 101);
    assert!(svg.contains(">Minimum-time solution</text>"));
    assert!(svg.contains(">States</text>") && svg.contains(">Control</text>"));
    // Legend: every series once, each band label once.
    assert_eq!(svg.matches(">singular</text>").count(), 1);
    assert_eq!(svg.matches(">bang</text>").count(), 1);
    assert_eq!(svg.matches(r#"class="legend""#).count(), 2);
}

#[test]
fn log_log_decade_ticks_and_nonpositive_points_skipped() {
    let ns = [25.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1600.0];
    let err: Vec<(f64, f64)> = ns
        .iter()
        .enumerate()
        .map(|(i, &n)| (n, 1e-2 * 10f64.powi(-(i as i32) * 10 / 6)))
        .collect();
    let mut bad = err.clone();
    bad[2].1 = 0.0;
    bad[4].1 = -1e-5;
    bad.push((0.0, 1e-3));
    bad.push((-5.0, 1e-3));
    let time: Vec<(f64, f64)> = ns.iter().map(|&n| (n, 1e-4 * n)).collect();
    let panel = |y: &str, series| Panel {
        x_scale: Scale::Log10,
        y_scale: Scale::Log10,
        series,
        ..Panel::new("N", y)
    };
    let fig = Figure {
        title: "Convergence".into(),
        width: 700.0,
        height: 600.0,
        panels: vec![
            panel(
                "error",
                vec![
                    Series::new("err", err.clone(), Style::LineAndMarkers, palette(0)),
                    Series::new("err with zeros", bad, Style::Markers, palette(1)),
                    Series::new(
                        "floor",
                        vec![(25.0, 1e-12), (1600.0, 1e-12)],
                        Style::Dashed,
                        palette(2),
                    ),
                ],
            ),
            panel(
                "wall time [s]",
                vec![Series::new("time", time, Style::LineAndMarkers, palette(3))],
            ),
        ],
    };
    let svg = fig.to_svg();
    assert_valid(&svg);
    assert_eq!(series_count(&svg), 4);
    for label in ["10", "100", "1000", "10000"] {
        assert!(
            svg.contains(&format!(">{label}</text>")),
            "x decade {label}"
        );
    }
    // 1e-12 ..= 1e-2 is 10 decades: labelled every second decade.
    for label in ["1e-12", "1e-10", "1e-8", "1e-6", "1e-4", "0.01"] {
        assert!(
            svg.contains(&format!(">{label}</text>")),
            "y decade {label}"
        );
    }
    // Non-positive points are skipped: 7 + 2 points, 2 of them non-positive in y, 2 in x.
    assert_eq!(series_d(&svg, "err with zeros").matches('M').count(), 5);
}

/// A one-panel figure of `series` and `bands`.
fn one(series: Vec<Series>, bands: Vec<Band>) -> Figure {
    Figure {
        panels: vec![Panel {
            series,
            bands,
            ..Panel::new("x", "y")
        }],
        ..Figure::new("degenerate")
    }
}

/// A one-panel figure of the single series `name`.
fn single(name: &str, points: Vec<(f64, f64)>, style: Style) -> Figure {
    one(vec![Series::new(name, points, style, "")], vec![])
}

/// Figures with nothing, or nothing sensible, to draw: no panels, an empty panel, empty,
/// constant, single-point, non-finite, huge and tiny series, bands alone, a broken size.
fn degenerate_figures() -> Vec<Figure> {
    let (nan, inf) = (f64::NAN, f64::INFINITY);
    vec![
        Figure::new("no panels"),
        Figure {
            panels: vec![Panel::default()],
            ..Figure::default()
        },
        single("empty", vec![], Style::Line),
        single(
            "const",
            vec![(0.0, 2.0), (1.0, 2.0), (2.0, 2.0)],
            Style::Line,
        ),
        single("zeros", vec![(0.0, 0.0), (1.0, 0.0)], Style::LineAndMarkers),
        single("single", vec![(3.0, -7.0)], Style::Markers),
        single("single line", vec![(3.0, -7.0)], Style::Line),
        single(
            "all non-finite",
            vec![(nan, 1.0), (1.0, inf), (-inf, 0.0)],
            Style::Line,
        ),
        one(vec![], vec![Band::new(0.0, 1.0, "free", "#9467bd")]),
        one(vec![], vec![Band::new(nan, 1.0, "broken", "#9467bd")]),
        single(
            "huge",
            vec![(-1e308, 1e308), (1e308, -1e308), (f64::MAX, f64::MIN)],
            Style::Line,
        ),
        single(
            "tiny",
            vec![(0.0, 1e-310), (1e-300, 2e-310)],
            Style::LineAndMarkers,
        ),
        Figure {
            width: nan,
            height: -3.0,
            ..one(vec![], vec![])
        },
        Figure {
            width: 10.0,
            height: 10.0,
            ..sample_solution()
        },
    ]
}

#[test]
fn degenerate_inputs_give_valid_finite_svg() {
    for fig in &degenerate_figures() {
        let svg = fig.to_svg();
        assert_valid(&svg);
        let expected: usize = fig.panels.iter().map(|p| p.series.len()).sum();
        assert_eq!(series_count(&svg), expected);
    }
}

#[test]
fn log_axes_with_nothing_plottable_give_valid_svg() {
    // Log axes with nothing plottable, a single point, and a constant decade.
    for pts in [
        vec![],
        vec![(1.0, 1e-3)],
        vec![(5.0, 3e-7), (5.0, 3e-7)],
        vec![(-1.0, -1.0), (0.0, 0.0)],
    ] {
        let fig = Figure {
            panels: vec![Panel {
                x_scale: Scale::Log10,
                y_scale: Scale::Log10,
                series: vec![Series::new("s", pts, Style::Markers, "")],
                horizontal_lines: vec![(0.0, "zero".into())],
                bands: vec![Band::new(-1.0, 2.0, "neg", "#000")],
                ..Panel::new("x", "y")
            }],
            ..Figure::default()
        };
        let svg = fig.to_svg();
        assert_valid(&svg);
        assert_eq!(series_count(&svg), 1);
    }
}

#[test]
fn an_empty_series_keeps_its_legend_entry_and_nothing_has_no_legend() {
    let figures = degenerate_figures();
    // An empty series keeps its legend entry and an empty path.
    let svg = figures[2].to_svg();
    assert!(svg.contains(r#"data-name="empty" d="""#));
    assert!(svg.contains(">empty</text>"));
    // No legend when there is nothing to list.
    assert!(!figures[1].to_svg().contains(r#"class="legend""#));
}

#[test]
fn text_is_escaped() {
    let name = r#"a<b & "c""#;
    let fig = Figure {
        title: "T's <title>".into(),
        panels: vec![Panel {
            series: vec![Series::new(
                name,
                vec![(0.0, 1.0), (1.0, 2.0)],
                Style::Line,
                "#1f77b4",
            )],
            bands: vec![Band::new(0.0, 0.5, "x>y", "red")],
            ..Panel::new("t & s", "<y>")
        }],
        ..Figure::default()
    };
    let svg = fig.to_svg();
    assert_valid(&svg);
    assert!(svg.contains("a&lt;b &amp; &quot;c&quot;"));
    assert!(!svg.contains(name));
    assert!(svg.contains("T&apos;s &lt;title&gt;"));
    assert!(
        svg.contains(">t &amp; s</text>")
            && svg.contains(">&lt;y&gt;</text>")
            && svg.contains(">x&gt;y</text>")
    );
    assert_eq!(escape(r#"&<>"'"#), "&amp;&lt;&gt;&quot;&apos;");
}

#[test]
fn control_characters_are_replaced_and_every_figure_parses_as_xml() {
    assert_eq!(
        escape("a\u{1}b\tc\nd\re\u{7f}\u{FFFF}"),
        "a\u{FFFD}b\tc\nd\u{FFFD}e\u{FFFD}\u{FFFD}"
    );
    let name = "a<b & \"c\"\u{1}";
    let fig = Figure {
        title: name.into(),
        panels: vec![Panel {
            title: Some(format!("{name} panel")),
            series: vec![Series::new(name, vec![(0.0, 1.0)], Style::Line, "")],
            bands: vec![Band::new(0.0, 0.5, name, "red")],
            horizontal_lines: vec![(0.5, name.into())],
            vertical_lines: vec![(0.2, name.into())],
            ..Panel::new(name, name)
        }],
        ..Figure::default()
    };
    let svg = fig.to_svg();
    assert_valid(&svg);
    let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("not XML: {e}"));
    let texts: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .collect();
    // The title, both axis labels, the panel title, both line labels, two legend rows.
    let shown = "a<b & \"c\"\u{FFFD}";
    assert_eq!(
        texts.iter().filter(|t| t.contains(shown)).count(),
        8,
        "{texts:?}"
    );
    let path = doc
        .descendants()
        .find(|n| n.attribute("class") == Some("series"))
        .expect("the series");
    assert_eq!(path.attribute("data-name"), Some(shown));
}

#[test]
fn bands_and_reference_lines_are_not_series() {
    let svg = sample_solution().to_svg();
    // Three band rectangles with their fills, translucent.
    assert_eq!(svg.matches(r#"class="band""#).count(), 3);
    assert!(svg.contains(r##"fill="#d62728" fill-opacity="0.15""##));
    assert!(svg.contains(r##"fill="#2ca02c" fill-opacity="0.15""##));
    // Dashed reference lines are <line>s, never class="series".
    let dashed: Vec<&str> = svg
        .lines()
        .filter(|l| l.starts_with("<line") && l.contains("stroke-dasharray"))
        .collect();
    assert_eq!(
        dashed.len(),
        3 + 4,
        "3 horizontal + 4 vertical dashed lines"
    );
    assert!(svg
        .lines()
        .filter(|l| l.contains(r#"class="series""#))
        .all(|l| l.starts_with("<path")));
    assert!(svg.contains(">u max</text>") && svg.contains(">t1</text>"));
    assert_eq!(series_count(&svg), 5);
}

#[test]
fn tick_labels_are_nice_and_compact() {
    assert_eq!(fmt_tick(0.5, 0.5), "0.5");
    assert_eq!(fmt_tick(1000.0, 200.0), "1000");
    assert_eq!(fmt_tick(1e-6, 1e-6), "1e-6");
    assert_eq!(fmt_tick(3.0000000000000004e-7, 1e-7), "3e-7");
    assert_eq!(fmt_tick(1.5e6, 5e5), "1.5e6");
    assert_eq!(fmt_tick(-1e-17, 0.2), "0");
    assert_eq!(fmt_tick(0.30000000000000004, 0.1), "0.3");
    assert_eq!(fmt_tick(-0.0, 1.0), "0");
    assert_eq!(fmt_decade(-6, 1), "1e-6");
    assert_eq!(fmt_decade(3, 1), "1000");
    assert_eq!(fmt_decade(3, 2), "");
    assert_eq!(fmt_decade(4, 1), "10000");
    assert_eq!(fmt_decade(5, 1), "1e5");
    assert_eq!(fmt_decade(-3, 1), "0.001");
    assert_eq!(fmt_decade(-4, 1), "1e-4");
    assert_eq!(N(-0.001).to_string(), "0");
    assert_eq!(N(12.5).to_string(), "12.5");
    assert_eq!(N(f64::NAN).to_string(), "0");
    for (lo, hi) in [
        (0.0, 1.0),
        (-3.0, 7.0),
        (1e-9, 3e-9),
        (100.0, 100.5),
        (-1e6, 1e6),
    ] {
        let axis = build_axis(Scale::Linear, &[lo, hi], 6.0);
        let n = axis.major.len();
        assert!((4..=9).contains(&n), "{lo}..{hi}: {n} ticks");
        assert!(axis.lo < lo && axis.hi > hi, "margin");
        let labels: Vec<_> = axis.major.iter().map(|(_, l)| l.clone()).collect();
        assert!(
            labels.iter().all(|l| l != "-0" && l.len() <= 8),
            "{labels:?}"
        );
    }
    for target in [2.0, 3.0] {
        let axis = build_axis(Scale::Linear, &[-7.0], target);
        assert!(axis.major.len() >= 2, "{:?}", axis.major);
    }
    let log = build_axis(Scale::Log10, &[25f64.log10(), 1600f64.log10()], 6.0);
    assert_eq!((log.lo, log.hi), (1.0, 4.0));
    assert_eq!(log.major.len(), 4);
    assert!(!log.minor.is_empty());
}

#[test]
fn panels_with_the_same_x_label_share_the_x_range() {
    let fig = Figure {
        panels: vec![
            Panel {
                series: vec![Series::new(
                    "a",
                    vec![(0.0, 1.0), (1.0, 2.0)],
                    Style::Line,
                    "",
                )],
                ..Panel::new("t", "a")
            },
            Panel {
                series: vec![Series::new(
                    "b",
                    vec![(0.0, 1.0), (4.0, 2.0)],
                    Style::Line,
                    "",
                )],
                ..Panel::new("t", "b")
            },
        ],
        ..Figure::default()
    };
    let svg = fig.to_svg();
    let end_x = |name: &str| -> f64 {
        let d = series_d(&svg, name);
        d.rsplit('L')
            .next()
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    // "a" ends at t = 1 of a shared 0..4 axis, well left of where "b" ends.
    assert!(end_x("a") < end_x("b") - 300.0);
    assert_eq!(palette(0), palette(10));
    assert_ne!(palette(0), palette(1));
}
