//! The portfolio of starts in the report: every start's outcome, the distinct extremals, and
//! how the best certified one compares with the others (JSON, summary lines, Markdown).

use crate::pipeline::arcs::structure_text;
use crate::portfolio::{PortfolioReason, PortfolioSummary, StartOutcome};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// One distinct extremal, as reported.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ExtremalReport {
    /// Rank, from 1 (certified first, then by T).
    pub rank: usize,
    /// Its polished T.
    pub final_time: f64,
    /// Whether every check of its certificate passed.
    pub certified: bool,
    /// Arcs per control, in one line (`u: bang(-1) bang(1); w: …`).
    pub arcs: String,
    /// How many starts reached it.
    pub reached_by: usize,
    /// Those starts (their labels).
    pub starts: Vec<String>,
    /// T minus the best certified T (null when there is no certified one).
    pub excess_over_best: Option<f64>,
    /// Whether this extremal is the run's result.
    pub result: bool,
}

/// One start, as reported.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StartReport {
    /// Its label (`as given`, `T guess x2`, `random (seed 3)`, …).
    pub start: String,
    /// The rank of the extremal it reached (null when it failed).
    pub extremal: Option<usize>,
    /// Why it failed (null when it reached an extremal).
    pub failure: Option<String>,
    /// T of its direct solution (null when the direct stage did not converge).
    pub direct_final_time: Option<f64>,
    /// Wall time of its pipeline in seconds (0 for a start as given solved before the
    /// portfolio and reused).
    #[serde(default)]
    pub wall_time_s: f64,
}

/// The `portfolio` object of the JSON.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PortfolioReport {
    /// Whether the portfolio ran without being asked for with `--starts` (see `reason`).
    pub automatic: bool,
    /// Why it ran: asked for, the start as given certified nothing, or the start as given
    /// was certified within the budget of the small default portfolio.
    #[serde(default = "asked")]
    pub reason: PortfolioReason,
    /// How many starts reached the result (0 when nothing is certified).
    #[serde(default)]
    pub result_reached_by: usize,
    /// Every start solved.
    pub starts: Vec<StartReport>,
    /// Starts not solved because they equal an earlier one.
    pub duplicates: Vec<String>,
    /// Wall time of the portfolio in seconds.
    pub wall_time_s: f64,
    /// The comparison of the best certified extremal with the next certified one.
    pub comparison: Option<String>,
}

fn asked() -> PortfolioReason {
    PortfolioReason::Asked
}

/// The report of a portfolio: its extremals and its starts.
pub fn reports(
    summary: &PortfolioSummary,
    reason: PortfolioReason,
) -> (Vec<ExtremalReport>, PortfolioReport) {
    let best = summary
        .extremals
        .first()
        .filter(|e| e.certified)
        .map(|e| e.final_time);
    let label = |i: usize| summary.profiles[i].label();
    let extremals = summary
        .extremals
        .iter()
        .enumerate()
        .map(|(r, e)| ExtremalReport {
            rank: r + 1,
            final_time: e.final_time,
            certified: e.certified,
            arcs: structure_text(&e.structure),
            reached_by: e.starts.len(),
            starts: e.starts.iter().map(|&i| label(i)).collect(),
            excess_over_best: best.map(|b| e.final_time - b),
            result: e.starts.contains(&summary.result_start),
        })
        .collect();
    let starts = summary
        .outcomes
        .iter()
        .enumerate()
        .map(|(i, o)| match o {
            StartOutcome::Extremal(e) => StartReport {
                start: label(i),
                extremal: Some(e + 1),
                failure: None,
                direct_final_time: summary.direct_final_times[i],
                wall_time_s: summary.wall_times[i],
            },
            StartOutcome::Failed(f) => StartReport {
                start: label(i),
                extremal: None,
                failure: Some(f.describe()),
                direct_final_time: summary.direct_final_times[i],
                wall_time_s: summary.wall_times[i],
            },
        })
        .collect();
    let report = PortfolioReport {
        automatic: reason != PortfolioReason::Asked,
        reason,
        result_reached_by: summary.best().map_or(0, |e| e.starts.len()),
        starts,
        duplicates: summary.duplicates.iter().map(|p| p.label()).collect(),
        wall_time_s: summary.wall_time,
        comparison: comparison(summary),
    };
    (extremals, report)
}

/// Which certified extremal is better and by how much; extremals of other arcs with the same
/// T (within the merge tolerance: images under a symmetry of the problem) are ties.
fn comparison(summary: &PortfolioSummary) -> Option<String> {
    let certified: Vec<f64> = summary
        .extremals
        .iter()
        .filter(|e| e.certified)
        .map(|e| e.final_time)
        .collect();
    let best = *certified.first()?;
    let tie = |t: f64| (t - best).abs() <= summary.merge_tolerance * best.abs().max(1.0);
    let ties = certified.iter().filter(|&&t| tie(t)).count();
    let tied = if ties > 1 {
        format!(", reached by {ties} certified extremals of different arcs (the same T within the merge tolerance: images under a symmetry of the problem)")
    } else {
        String::new()
    };
    Some(match certified.iter().find(|&&t| !tie(t)) {
        Some(&next) => {
            let gap = next - best;
            format!(
                "the best certified T = {best_fixed}{tied}, is shorter than the next certified one, T = {next_fixed}, by {gap:.3e} ({:.2} %)",
                100.0 * gap / next
            , best_fixed = crate::numbers::Fixed(best, 9), next_fixed = crate::numbers::Fixed(next, 9))
        }
        None => format!(
            "the best certified T = {best_fixed}{tied}; no other certified T among {} starts: the best found, not proven global",
            summary.outcomes.len()
        , best_fixed = crate::numbers::Fixed(best, 9)),
    })
}

/// The summary lines.
pub fn summary_lines(extremals: &[ExtremalReport], report: &PortfolioReport) -> String {
    let mut s = String::new();
    let failed = report.starts.iter().filter(|r| r.failure.is_some()).count();
    let why = match report.reason {
        PortfolioReason::Asked => String::new(),
        PortfolioReason::NothingCertified => {
            "the start as given gave no certified extremal, so a portfolio was tried: ".into()
        }
        PortfolioReason::WithinBudget {
            first_solve_s,
            budget_s,
        } => format!(
            "the start as given was certified in {first_solve_s:.2} s, under the {budget_s} s budget, so a small portfolio looked for a better extremal: "
        ),
    };
    let _ = writeln!(
        s,
        "portfolio: {why}{} starts, {} distinct extremal(s), {failed} failed start(s), {:.2} s",
        report.starts.len(),
        extremals.len(),
        report.wall_time_s
    );
    for e in extremals {
        let _ = writeln!(
            s,
            "  #{} T = {}  {}  {}  (reached by {}: {}){}",
            e.rank,
            crate::numbers::Fixed(e.final_time, 9),
            if e.certified {
                "certified"
            } else {
                "not certified"
            },
            e.arcs,
            e.reached_by,
            e.starts.join(", "),
            if e.result { "  <- result" } else { "" }
        );
    }
    for r in report.starts.iter().filter(|r| r.failure.is_some()) {
        let direct = r.direct_final_time.map_or(String::new(), |t| {
            format!(
                " (direct T = {t_fixed})",
                t_fixed = crate::numbers::Fixed(t, 9)
            )
        });
        let _ = writeln!(
            s,
            "  failed start {}{direct}: {}",
            r.start,
            r.failure.as_deref().unwrap_or("")
        );
    }
    if report.result_reached_by > 0 {
        let _ = writeln!(
            s,
            "  the result was reached by {} of {} starts",
            report.result_reached_by,
            report.starts.len()
        );
    }
    if let Some(c) = &report.comparison {
        let _ = writeln!(s, "  {c}");
    }
    s
}

/// The Markdown section appended to `structure.md`.
pub fn markdown(extremals: &[ExtremalReport], report: &PortfolioReport) -> String {
    let mut s = String::from("\n## Extremals found by the portfolio of starts\n\n");
    let _ = writeln!(s, "| rank | T | certificate | arcs | starts | T - best |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for e in extremals {
        let _ = writeln!(
            s,
            "| {}{} | {} | {} | {} | {} | {} |",
            e.rank,
            if e.result { " (result)" } else { "" },
            crate::numbers::Fixed(e.final_time, 12),
            if e.certified { "passed" } else { "failed" },
            e.arcs,
            e.starts.join(", "),
            e.excess_over_best
                .map_or("-".into(), |d| format!("{d:.3e}"))
        );
    }
    for r in report.starts.iter().filter(|r| r.failure.is_some()) {
        let _ = writeln!(
            s,
            "\nFailed start *{}*: {}.",
            r.start,
            r.failure.as_deref().unwrap_or("")
        );
    }
    if let Some(c) = &report.comparison {
        let _ = writeln!(s, "\n{c}.");
    }
    s
}
