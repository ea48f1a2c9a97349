//! The tables of a sweep: `sweep.csv` (one row per point) and `sweep.md` (the table, the
//! structures, the located changes).

use crate::numbers::Shown;
use crate::report::markdown_cell;
use crate::structure::arc_sequence;
use crate::sweep::{structure_text, PointRecord, Structure, SweepResult, Verdict};
use std::fmt::Write as _;

/// A CSV field, quoted when it holds a separator, a quote or a line break.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

fn number(v: Option<f64>) -> String {
    v.map(|x| x.shown()).unwrap_or_default()
}

/// The arcs of control `k` of a point, or empty when the point has no structure.
fn arcs_of(p: &PointRecord, k: usize) -> (String, String) {
    match p.structure.get(k) {
        Some(c) => (
            c.arcs.join(" "),
            c.switching_times
                .iter()
                .map(|t| t.shown())
                .collect::<Vec<_>>()
                .join(" "),
        ),
        None => (String::new(), String::new()),
    }
}

/// `sweep.csv`: the varied values, T, the verdict, per control its arcs and switching times
/// (space-separated), the shooting residual, the checks, the iterations and the wall time.
pub fn csv(result: &SweepResult) -> String {
    let spec = &result.spec;
    let mut header: Vec<String> = spec.keys.clone();
    header.extend(["T", "verdict", "start"].map(String::from));
    for c in &spec.controls {
        header.push(format!("arcs {c}"));
        header.push(format!("switches {c}"));
    }
    header.extend(
        [
            "shooting_residual",
            "checks_passed",
            "checks",
            "shooting_iterations",
            "direct_T",
            "wall_time",
            "reason",
        ]
        .map(String::from),
    );
    let mut out = header
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for p in &result.points {
        let mut row: Vec<String> = p.values.iter().map(|v| v.shown()).collect();
        row.push(number(p.final_time));
        row.push(p.verdict.word().into());
        row.push(format!("{:?}", p.start).to_lowercase());
        for k in 0..spec.controls.len() {
            let (arcs, times) = arcs_of(p, k);
            row.push(arcs);
            row.push(times);
        }
        row.push(number(p.shooting_residual));
        row.push(p.checks.0.to_string());
        row.push(p.checks.1.to_string());
        row.push(p.shooting_iterations.to_string());
        row.push(number(p.direct_final_time));
        row.push(format!("{}", crate::numbers::Fixed(p.wall_time, 4)));
        row.push(p.reason.clone().unwrap_or_default());
        out.push_str(
            &row.iter()
                .map(|f| csv_field(f))
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
    }
    out
}

/// The distinct structures of the certified points, in order of first appearance.
pub fn distinct_structures(result: &SweepResult) -> Vec<&Structure> {
    let mut out: Vec<&Structure> = Vec::new();
    for p in result
        .points
        .iter()
        .filter(|p| p.verdict == Verdict::Certified)
    {
        if !out.iter().any(|s| crate::sweep::same_arcs(s, &p.structure)) {
            out.push(&p.structure);
        }
    }
    out
}

/// The label `S1`, `S2`, … of a point's structure among `distinct`.
pub fn structure_label(distinct: &[&Structure], s: &Structure) -> String {
    distinct
        .iter()
        .position(|d| crate::sweep::same_arcs(d, s))
        .map(|i| format!("S{}", i + 1))
        .unwrap_or_else(|| "—".into())
}

/// `sweep.md`.
pub fn markdown(result: &SweepResult) -> String {
    let spec = &result.spec;
    let s = &result.summary;
    let distinct = distinct_structures(result);
    let mut out = format!(
        "# Sweep of {} over {}\n\n{} points at N = {}: {} certified ({} by continuation, {} started by the direct stage, {} re-detected, {} from a portfolio of starts); {} structure change(s).\n\n",
        spec.problem,
        spec.keys.join(" × "),
        s.points,
        spec.intervals,
        s.certified,
        s.starts.0,
        s.starts.1,
        s.starts.2,
        s.portfolio,
        s.changes
    );
    out.push_str("## Structures\n\n");
    for (i, d) in distinct.iter().enumerate() {
        let count = result
            .points
            .iter()
            .filter(|p| p.verdict == Verdict::Certified && crate::sweep::same_arcs(d, &p.structure))
            .count();
        let _ = writeln!(
            out,
            "- **S{}** ({count} points): {}",
            i + 1,
            markdown_cell(&structure_text(d))
        );
    }
    changes(&mut out, result, &distinct);
    points(&mut out, result, &distinct);
    out
}

/// The located changes, with the arcs born and dying.
fn changes(out: &mut String, result: &SweepResult, distinct: &[&Structure]) {
    out.push_str("\n## Structure changes\n\n");
    if result.changes.is_empty() {
        out.push_str("None between neighbouring certified points.\n");
    }
    for c in &result.changes {
        let line = if c.line_values.is_empty() {
            String::new()
        } else {
            format!(" (at {})", format_values(&c.line_values))
        };
        let _ = writeln!(
            out,
            "- {} = {}{line}, bracket [{}, {}] after {} bisection steps{}{}: {}; {} → {}",
            c.key,
            crate::numbers::Fixed(c.located, 7),
            crate::numbers::Fixed(c.bracket.0, 7),
            crate::numbers::Fixed(c.bracket.1, 7),
            c.steps,
            match c.method {
                crate::sweep::Location::Bisection => "",
                crate::sweep::Location::ArcDuration => {
                    ", where the differing arcs' durations reach zero"
                }
            },
            c.note
                .as_ref()
                .map(|n| format!(" (not resolved: {n})"))
                .unwrap_or_default(),
            c.describe_arcs(),
            structure_label(distinct, &c.below),
            structure_label(distinct, &c.above)
        );
        if let (Some((lo, hi)), Some(dt)) = (c.overlap, c.overlap_time_difference) {
            let _ = writeln!(
                out,
                "  - not sharp: both structures are certified at {} between {lo_fixed} and {hi_fixed} (T differs by at most {dt:.1e}): they coincide there to the certificate's tolerances",
                c.key
            , lo_fixed = crate::numbers::Fixed(lo, 7), hi_fixed = crate::numbers::Fixed(hi, 7));
        }
    }
}

/// The table of points: values, T, structure, per control its arcs and switches, verdict.
fn points(out: &mut String, result: &SweepResult, distinct: &[&Structure]) {
    let spec = &result.spec;
    out.push_str("\n## Points\n\n");
    let mut header: Vec<String> = spec.keys.clone();
    header.extend(["T", "structure"].map(String::from));
    header.extend(spec.controls.iter().cloned());
    header.extend(["verdict", "start"].map(String::from));
    let _ = writeln!(out, "| {} |", header.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(header.len()));
    for p in &result.points {
        let mut row: Vec<String> = p.values.iter().map(|v| v.shown()).collect();
        row.push(time_cell(p));
        row.push(structure_label(distinct, &p.structure));
        for k in 0..spec.controls.len() {
            row.push(match p.structure.get(k) {
                Some(c) => {
                    let times: Vec<String> = c
                        .switching_times
                        .iter()
                        .map(|t| format!("{t_fixed}", t_fixed = crate::numbers::Fixed(*t, 6)))
                        .collect();
                    let mut cell = arc_sequence(c.arcs.iter().cloned());
                    if !times.is_empty() {
                        cell.push_str(&format!(" at {}", times.join(", ")));
                    }
                    cell
                }
                None => String::new(),
            });
        }
        let mut verdict = p.verdict.word().to_string();
        if let Some(r) = &p.reason {
            verdict.push_str(&format!(": {r}"));
        }
        row.push(verdict);
        row.push(format!("{:?}", p.start).to_lowercase());
        let cells: Vec<String> = row.iter().map(|c| markdown_cell(c)).collect();
        let _ = writeln!(out, "| {} |", cells.join(" | "));
    }
}

/// The T of a point's row, marked `(direct)` when it is the direct solution's because the
/// polish gave none (not polished, or not converged): a number the certificate never saw.
fn time_cell(p: &PointRecord) -> String {
    let Some(t) = p.final_time else {
        return String::new();
    };
    let unpolished = matches!(p.verdict, Verdict::PolishFailed | Verdict::StructureFailed)
        && p.direct_final_time == Some(t);
    let mark = if unpolished { " (direct)" } else { "" };
    format!("{}{mark}", crate::numbers::Fixed(t, 10))
}

fn format_values(v: &[f64]) -> String {
    v.iter().map(|x| x.shown()).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_with_separators_are_quoted() {
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(csv_field("plain"), "plain");
    }
}
