//! A saved solution is checked before it is used: `plot solution.json` and `transcribe
//! --guess solution.json` refuse a file whose parts do not agree (a series shorter than `t`,
//! `t` reversed or negative, T <= 0, one node, a value that is not finite, a missing field)
//! with exit 2 and one line naming the file and the field; `plot` never leaves a directory
//! mixing two runs; and every figure is well-formed XML whatever the names in the solution.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

#[path = "support/cli.rs"]
mod cli;
use cli::{rigid_tmin, scratch};

const PROBLEM: &str = "problems/double_integrator.toml";

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `transcribe PROBLEM --out dir` with `extra` arguments; the solution.json it wrote.
fn solved(dir: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["transcribe", PROBLEM, "--quiet"];
    args.extend_from_slice(extra);
    args.extend(["--out", dir.to_str().unwrap()]);
    let out = rigid_tmin(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    serde_json::from_str(&std::fs::read_to_string(dir.join("solution.json")).unwrap()).unwrap()
}

fn write(path: &Path, v: &Value) {
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

/// The files of a directory with their contents (absent: empty).
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return BTreeMap::new();
    };
    entries
        .map(|e| e.unwrap().path())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap_or_default())
        })
        .collect()
}

/// Asserts exit 2 with one line of error that names `file` and says `says`, in words (no
/// panic, no Debug dump of a Rust value).
fn refused(out: &Output, file: &Path, says: &str) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(
        err.contains(file.to_str().unwrap()),
        "names the file: {err}"
    );
    assert!(err.contains(says), "expected {says:?} in {err}");
    for dump in ["panicked", "Error {", "Some(", "{ field", "\\\""] {
        assert!(!err.contains(dump), "{dump:?} in {err}");
    }
}

fn series_mut<'a>(v: &'a mut Value, path: &[&str]) -> &'a mut Vec<Value> {
    let mut at = v;
    for key in path {
        at = &mut at[*key];
    }
    at.as_array_mut().expect("a series")
}

type Edit = fn(&mut Value);

/// The malformed solutions, each with what both readers must say about it.
fn malformed() -> Vec<(&'static str, Edit, &'static str)> {
    vec![
        (
            "short_state",
            |v| {
                series_mut(v, &["trajectory", "states", "x"]).pop();
            },
            "`trajectory.states.x` has 100 values where `trajectory.t` has 101",
        ),
        (
            "reversed_t",
            |v| series_mut(v, &["trajectory", "t"]).reverse(),
            "`trajectory.t` is not increasing (t[1] = ",
        ),
        (
            "negative_t",
            |v| series_mut(v, &["trajectory", "t"])[0] = Value::from(-0.5),
            "`trajectory.t` starts at -0.5, not at 0",
        ),
        (
            "zero_final_time",
            |v| v["direct"]["final_time"] = Value::from(0.0),
            "`direct.final_time` is 0: a final time must be a positive finite number",
        ),
        (
            "negative_final_time",
            |v| v["direct"]["final_time"] = Value::from(-3.0),
            "`direct.final_time` is -3: a final time must be a positive finite number",
        ),
        (
            "one_node",
            |v| {
                let tr = &mut v["trajectory"];
                tr["t"] = Value::from(vec![0.0]);
                for group in ["states", "controls"] {
                    for s in tr[group].as_object_mut().unwrap().values_mut() {
                        s.as_array_mut().unwrap().truncate(1);
                    }
                }
            },
            "`trajectory.t` has 1 node(s): a solution has at least 2",
        ),
        (
            "nan_state",
            |v| series_mut(v, &["trajectory", "states", "v"])[5] = Value::Null,
            "not finite at node 5 (null in the file)",
        ),
        (
            "missing_t",
            |v| {
                v["trajectory"].as_object_mut().unwrap().remove("t");
            },
            "`trajectory.t` is missing",
        ),
    ]
}

#[test]
fn plot_and_guess_refuse_an_inconsistent_solution_naming_the_field() {
    let dir = scratch("saved-malformed");
    let good = solved(&dir.join("run"), &[]);
    for (name, edit, says) in malformed() {
        let mut v = good.clone();
        edit(&mut v);
        let file = dir.join(format!("{name}.json"));
        write(&file, &v);
        let figures = dir.join(format!("{name}-figures"));
        let out = rigid_tmin(&[
            "plot",
            file.to_str().unwrap(),
            "--out",
            figures.to_str().unwrap(),
        ]);
        refused(&out, &file, says);
        assert!(contents(&figures).is_empty(), "{name}: nothing drawn");
        let out = rigid_tmin(&[
            "transcribe",
            PROBLEM,
            "--quiet",
            "--guess",
            file.to_str().unwrap(),
        ]);
        refused(&out, &file, says);
        assert!(stderr(&out).contains("cannot use it as a guess"), "{name}");
        if name == "nan_state" {
            assert!(stderr(&out).contains("`trajectory.states.v`"));
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plot_refuses_inconsistent_series_of_the_figures() {
    let dir = scratch("saved-figures");
    let good = solved(&dir.join("run"), &[]);
    let cases: [(&str, Edit, &str); 4] = [
        (
            "short_costate",
            |v| {
                series_mut(v, &["costates", "lambda_v"]).pop();
            },
            "`costates.lambda_v` has ",
        ),
        (
            "reversed_costate_t",
            |v| series_mut(v, &["costates", "t"]).reverse(),
            "`costates.t` is not increasing",
        ),
        (
            "short_extremal",
            |v| {
                series_mut(v, &["indirect_trajectory", "hamiltonian"]).pop();
            },
            "`indirect_trajectory.hamiltonian` has ",
        ),
        (
            "late_extremal",
            |v| v["indirect"]["final_time"] = Value::from(4.0),
            "`indirect_trajectory.t` ends at ",
        ),
    ];
    for (name, edit, says) in cases {
        let mut v = good.clone();
        edit(&mut v);
        let file = dir.join(format!("{name}.json"));
        write(&file, &v);
        let figures = dir.join(format!("{name}-figures"));
        let out = rigid_tmin(&[
            "plot",
            file.to_str().unwrap(),
            "--out",
            figures.to_str().unwrap(),
        ]);
        refused(&out, &file, says);
        // The guess takes only the direct trajectory, which is whole.
        let out = rigid_tmin(&[
            "transcribe",
            PROBLEM,
            "--quiet",
            "--guess",
            file.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{name}: {}", stderr(&out));
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plot_never_leaves_a_directory_mixing_two_runs() {
    let dir = scratch("saved-two-runs");
    let (a, b, figures) = (dir.join("a"), dir.join("b"), dir.join("figures"));
    solved(&a, &[]);
    solved(&b, &["--no-structure"]);
    let plot = |solution: &Path, out: &Path| {
        rigid_tmin(&[
            "plot",
            solution.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
    };
    // Another run's directory is refused and left as it was.
    let before = contents(&a);
    assert_eq!(before.len(), 11, "{:?}", before.keys());
    let out = plot(&b.join("solution.json"), &a);
    refused(&out, &a, "holds solution.json of another run");
    assert_eq!(contents(&a), before);
    // The solution's own directory takes its figures again, and so does a copy of it.
    let out = plot(&a.join("solution.json"), &a);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        contents(&a).keys().collect::<Vec<_>>(),
        before.keys().collect::<Vec<_>>()
    );
    let copy = dir.join("copy.json");
    std::fs::copy(a.join("solution.json"), &copy).unwrap();
    assert!(plot(&copy, &a).status.success());
    // A directory of figures holds exactly the figures of the last solution drawn there.
    let drawn = |out: &Output| -> Vec<String> {
        assert!(out.status.success(), "{}", stderr(out));
        let mut names: Vec<String> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| {
                Path::new(l)
                    .file_name()
                    .unwrap()
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        names.sort();
        names
    };
    let full = drawn(&plot(&a.join("solution.json"), &figures));
    assert_eq!(full.len(), 5);
    let bare = drawn(&plot(&b.join("solution.json"), &figures));
    assert!(bare.len() < 5 && !bare.contains(&"costates.svg".to_string()));
    assert_eq!(contents(&figures).into_keys().collect::<Vec<_>>(), bare);
    std::fs::remove_dir_all(&dir).ok();
}

/// Well-formed XML: parses, and no text holds a raw `<`, `&` or a control character.
fn assert_well_formed(path: &PathBuf) {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text)
        .unwrap_or_else(|e| panic!("{} is not XML: {e}", path.display()));
    assert!(doc.root_element().has_tag_name("svg"));
    let bad = text
        .chars()
        .find(|c| c.is_control() && !matches!(c, '\t' | '\n' | '\r'));
    assert_eq!(bad, None, "{}: a control character", path.display());
    for node in doc.descendants().filter(|n| n.is_text()) {
        let raw = &text[node.range()];
        assert!(
            !raw.contains('<') && raw.split('&').skip(1).all(|s| s.contains(';')),
            "{}: raw markup in {raw:?}",
            path.display()
        );
    }
}

#[test]
fn figures_are_well_formed_whatever_the_names() {
    let dir = scratch("saved-names");
    let name = "a<b & \"c\"\u{1}";
    // A problem file with that name.
    let toml = std::fs::read_to_string(PROBLEM).unwrap().replace(
        "name = \"double_integrator\"",
        "name = \"a<b & \\\"c\\\"\\u0001\"",
    );
    assert!(toml.contains("\\u0001"));
    let problem = dir.join("named.toml");
    std::fs::write(&problem, toml).unwrap();
    let run = dir.join("run");
    let out = rigid_tmin(&[
        "transcribe",
        problem.to_str().unwrap(),
        "--quiet",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    // A solution.json edited by hand: the name, and a control renamed, as they are.
    let mut v: Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("solution.json")).unwrap()).unwrap();
    v["problem"] = Value::from(name);
    let controls = v["trajectory"]["controls"].as_object_mut().unwrap();
    let u = controls.remove("u").unwrap();
    controls.insert("u<'&\u{7}>".into(), u);
    let file = dir.join("named.json");
    write(&file, &v);
    let figures = dir.join("figures");
    let out = rigid_tmin(&[
        "plot",
        file.to_str().unwrap(),
        "--out",
        figures.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    for out in [&run, &figures] {
        let svgs: Vec<PathBuf> = std::fs::read_dir(out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "svg"))
            .collect();
        assert_eq!(svgs.len(), 5, "{}", out.display());
        for svg in &svgs {
            assert_well_formed(svg);
        }
    }
    let states = std::fs::read_to_string(figures.join("states.svg")).unwrap();
    assert!(
        states.contains("a&lt;b &amp; &quot;c&quot;\u{FFFD}"),
        "{states}"
    );
    let controls = std::fs::read_to_string(figures.join("controls.svg")).unwrap();
    assert!(controls.contains("u&lt;&apos;&amp;\u{FFFD}&gt;"));
    std::fs::remove_dir_all(&dir).ok();
}
