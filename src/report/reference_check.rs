//! The `[reference]` section of `certificate.md` and of the summary: the published numbers
//! against the polished extremal, the published structure shot as it stands, and the
//! published table entry by entry.

use super::markdown_cell;
use crate::problem::Problem;
use crate::shooting::reference::{DroppedCondition, ReferenceStructureCheck};
use crate::structure::ReferenceComparison;
use std::fmt::Write;

/// What the published structure itself implies: the solution that meets its final
/// conditions, H = 0 and its singular-arc conditions and leaves out one switching condition
/// (a published structure fixes its times by the boundary data and is checked against the
/// switching conditions last), the one that misses least; without such a solution, the
/// smallest miss of any kind (the values of different kinds are not in the same units).
pub fn closest(check: &ReferenceStructureCheck) -> Option<&DroppedCondition> {
    let usable = |d: &&DroppedCondition| d.converged && d.missed_by.is_finite();
    let smallest = |a: &&DroppedCondition, b: &&DroppedCondition| {
        a.missed_by.abs().total_cmp(&b.missed_by.abs())
    };
    check
        .dropped
        .iter()
        .filter(usable)
        .filter(|d| d.kind == "switch")
        .min_by(smallest)
        .or_else(|| check.dropped.iter().filter(usable).min_by(smallest))
}

/// Half a unit of the last printed decimal, when the file's table says how many were printed.
fn printed_precision(problem: &Problem) -> Option<f64> {
    let table = problem.reference.as_ref()?.table.as_ref()?;
    Some(0.5 * 10f64.powi(-(table.decimals as i32)))
}

/// Markdown.
pub fn to_markdown(
    problem: &Problem,
    comparison: Option<&ReferenceComparison>,
    check: Option<&ReferenceStructureCheck>,
    failure: Option<&str>,
) -> String {
    let mut s = String::new();
    let Some(reference) = problem.reference.as_ref() else {
        return s;
    };
    let _ = writeln!(
        s,
        "\n## The reference, checked\n\nSource: {}\n",
        reference.source
    );
    if let Some(c) = comparison {
        values_markdown(&mut s, c);
    }
    if let Some(why) = failure {
        let _ = writeln!(s, "\nThe published structure could not be shot: {why}.");
    }
    if let Some(check) = check {
        s.push_str(&structure_markdown(problem, check));
    }
    if let Some(c) = comparison {
        table_markdown(&mut s, c);
    }
    s
}

/// The published values (T, switching times) against the polished extremal's, with tolerances.
fn values_markdown(s: &mut String, c: &ReferenceComparison) {
    s.push_str("### Published values against the polished extremal\n\n");
    s.push_str("| quantity | published | polished | difference | tolerance | within |\n|---|---|---|---|---|---|\n");
    for v in &c.values {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            markdown_cell(&v.quantity),
            v.reference,
            super::finite_or(v.ours, "not found", |x| crate::numbers::fixed(x, 10)
                .to_string()),
            super::finite_or(v.difference, "—", |d| format!("{d:+.3e}")),
            v.tolerance,
            if v.tolerance == 0.0 {
                "— (no tolerance given)"
            } else if v.within {
                "yes"
            } else {
                "**no**"
            }
        );
    }
}

/// The published structure shot as it stands: its arcs, its size, and when it is no
/// extremal each condition left out in turn and the structure's own solution.
fn structure_markdown(problem: &Problem, check: &ReferenceStructureCheck) -> String {
    let mut s = String::new();
    s.push_str("\n### The published structure, shot as it stands\n\n");
    for (name, arcs) in &check.structure {
        let _ = writeln!(s, "- {name}: {}", arcs.join(" → "));
    }
    let _ = writeln!(
        s,
        "\nIts shooting problem has {} conditions in {} unknowns{}.",
        check.conditions,
        check.unknowns,
        if check.conditions > check.unknowns {
            " (overdetermined)"
        } else {
            ""
        }
    );
    if check.extremal {
        s.push_str("Every condition is met: the published structure is an extremal.\n");
    } else {
        let _ = writeln!(
            s,
            "**Not every condition can be met**: the least-squares residual is {:.3e}. Each condition left out in turn, the others solved exactly:\n",
            check.least_squares_residual
        );
        s.push_str("| condition left out | others met | its value then (λ0 = -1) | T | switching times |\n|---|---|---|---|---|\n");
        for d in &check.dropped {
            dropped_row(&mut s, d);
        }
        if let Some(best) = closest(check) {
            let _ = writeln!(
                s,
                "\nThe published structure's own solution (its conditions met except `{}`, which it misses by {:+.3e}): T = {}.",
                best.condition, best.missed_by, crate::numbers::Fixed(best.final_time, 10));
            numbers_against(problem, &mut s, best);
        }
    }
    s
}

/// One row of the left-out conditions: the value the left-out condition takes with the others
/// met, and that solution's T and switching times.
fn dropped_row(s: &mut String, d: &DroppedCondition) {
    let times: Vec<String> = d
        .switching_times
        .iter()
        .map(|(name, t)| {
            let list: Vec<String> = t
                .iter()
                .map(|v| format!("{v_fixed}", v_fixed = crate::numbers::Fixed(*v, 10)))
                .collect();
            format!("{name}: {}", list.join(", "))
        })
        .collect();
    if d.converged {
        let _ = writeln!(
            s,
            "| {} | yes | {:+.3e} | {} | {} |",
            markdown_cell(&d.condition),
            d.missed_by,
            crate::numbers::Fixed(d.final_time, 10),
            times.join("; ")
        );
    } else {
        let _ = writeln!(
            s,
            "| {} | no (the others have no solution near the published one) | — | — | — |",
            markdown_cell(&d.condition)
        );
    }
}

/// The published table (if any) entry by entry: per column the entries beyond their printed precision,
/// then the flagged entries, largest deviation first.
fn table_markdown(s: &mut String, comparison: &ReferenceComparison) {
    let Some(table) = comparison.table.as_ref() else {
        return;
    };
    let _ = writeln!(
        s,
        "\n### The published table against the polished extremal\n\n{} (costates rescaled: {}); an entry printed with {} decimals is flagged when it misses by more than half a unit of its last decimal (widened by the slope times the rounding of t).\n",
        table.source,
        table.normalization.as_deref().unwrap_or("λ0 = -1"),
        table.decimals
    );
    if let Some(why) = &table.normalization_failure {
        let _ = writeln!(
            s,
            "**The table's normalisation could not be applied** ({why}): the costates are compared unscaled.\n"
        );
    }
    s.push_str("| column | entries | flagged | largest deviation | largest unflagged |\n|---|---|---|---|---|\n");
    for c in &table.columns {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.3e} | {:.3e} |",
            c.column, c.entries, c.flagged, c.max_deviation, c.max_deviation_unflagged
        );
    }
    if !table.flagged.is_empty() {
        s.push_str("\nFlagged entries, largest deviation first:\n\n| t | column | printed | polished | deviation | allowed |\n|---|---|---|---|---|---|\n");
        let mut flagged = table.flagged.clone();
        flagged.sort_by(|a, b| b.deviation.abs().total_cmp(&a.deviation.abs()));
        for e in &flagged {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:+.2e} | {:.1e} |",
                e.t,
                e.column,
                e.printed,
                crate::numbers::Fixed(e.ours, 5),
                e.deviation,
                e.allowed
            );
        }
    }
}

/// The published T and switching times against the published structure's own solution.
fn numbers_against(problem: &Problem, s: &mut String, best: &DroppedCondition) {
    let Some(r) = problem.reference.as_ref() else {
        return;
    };
    let precision = printed_precision(problem);
    s.push_str("\n| quantity | published | the structure's own value | difference | beyond the printed precision |\n|---|---|---|---|---|\n");
    let mut row = |what: String, printed: f64, own: f64| {
        let d = printed - own;
        let beyond = precision.map_or("—".to_string(), |p| {
            if d.abs() > p {
                format!("**yes** (> {p:.0e})")
            } else {
                "no".into()
            }
        });
        let _ = writeln!(
            s,
            "| {what} | {printed} | {own_fixed} | {d:+.3e} | {beyond} |",
            own_fixed = crate::numbers::Fixed(own, 10)
        );
    };
    if let Some(t) = r.final_time {
        row("T".into(), t, best.final_time);
    }
    for (name, times) in &r.switching_times {
        if let Some(own) = best.switching_times.get(name) {
            for (k, (&p, &o)) in times.iter().zip(own).enumerate() {
                row(format!("switch {} of {name}", k + 1), p, o);
            }
        }
    }
}

/// One or two lines for the terminal summary.
pub fn summary(
    check: Option<&ReferenceStructureCheck>,
    comparison: Option<&ReferenceComparison>,
    failure: Option<&str>,
) -> String {
    let mut s = String::new();
    if let Some(why) = failure {
        let _ = writeln!(s, "  the published structure could not be shot: {why}");
    }
    if let Some(c) = comparison {
        comparison_summary(&mut s, c);
    }
    if let Some(check) = check {
        if check.extremal {
            s.push_str("  the published structure is an extremal (every condition met)\n");
        } else {
            let _ = write!(
                s,
                "  the published structure is not confirmed as an extremal: shooting it from this run's costates ({} conditions in {} unknowns) stopped at least-squares residual {:.2e} (a local method: from another extremal's basin this does not prove it is none)",
                check.conditions, check.unknowns, check.least_squares_residual
            );
            if let Some(best) = closest(check) {
                let _ = write!(
                    s,
                    "; with every other condition met, {} misses by {:+.3e} (T = {})",
                    best.condition,
                    best.missed_by,
                    crate::numbers::Fixed(best.final_time, 10)
                );
            }
            s.push('\n');
        }
    }
    s
}

/// The published values against the polished extremal in a line: those with nothing to
/// compare, the largest difference (no tolerance given) or how many are within it.
fn comparison_summary(s: &mut String, c: &ReferenceComparison) {
    let unmatched: Vec<&str> = c
        .values
        .iter()
        .filter(|v| !v.ours.is_finite())
        .map(|v| v.quantity.as_str())
        .collect();
    if !unmatched.is_empty() {
        let _ = writeln!(
            s,
            "  reference values with nothing to compare in the polished solution: {}",
            unmatched.join(", ")
        );
    }
    if c.values.iter().all(|v| v.tolerance == 0.0) {
        let compared: Vec<f64> = c
            .values
            .iter()
            .map(|v| v.difference)
            .filter(|d| d.is_finite())
            .collect();
        let largest = compared.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        if !compared.is_empty() {
            let _ = writeln!(
                s,
                "  reference vs polished (no tolerance given): largest |difference| {largest:.2e} over {} values",
                compared.len()
            );
        }
    } else {
        let outside = c.values.iter().filter(|v| !v.within).count();
        let _ = write!(
            s,
            "  reference vs polished: {} of {} values within ±{}",
            c.values.len() - outside,
            c.values.len(),
            c.values.first().map_or(0.0, |v| v.tolerance)
        );
        if let Some(t) = &c.table {
            let _ = write!(
                s,
                "; table: {} of {} entries beyond their printed precision",
                t.columns.iter().map(|c| c.flagged).sum::<usize>(),
                t.columns.iter().map(|c| c.entries).sum::<usize>()
            );
        }
        s.push('\n');
    }
}
