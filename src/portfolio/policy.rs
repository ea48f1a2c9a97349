//! When a run solves a portfolio of starts rather than the start as given alone
//! (docs/numerics.md §14).
//!
//! A local method certifies the extremal whose basin holds its start, which need not be the
//! best one (Betts's asymmetric body from its straight line: a certified T = 29.4189 against
//! the global 28.6304). Asked for a number of starts, the run solves that many. Otherwise it
//! solves the start as given and then
//!
//! * when that gives no certified extremal, a portfolio of [`PortfolioSettings::starts`]
//!   (not when the run failed for a reason of the problem itself, which no start changes:
//!   path constraints the polish does not shoot yet, state constraints that admit no motion);
//! * when it does and took less than [`PortfolioSettings::budget_s`], a small portfolio of
//!   [`PortfolioSettings::default_starts`] (the start as given among them, its solution
//!   reused): cheap problems are searched for a better extremal by default;
//! * else the start as given alone.

use super::{solve_portfolio_after, PortfolioSettings, PortfolioSummary};
use crate::direct::InvalidSetting;
use crate::pipeline::{Pipeline, PipelineObserver, Solution, Start};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Why a portfolio ran.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PortfolioReason {
    /// Asked for, with a number of starts.
    Asked,
    /// The start as given gave no certified extremal.
    NothingCertified,
    /// The start as given was certified within the budget: a small portfolio searched for a
    /// better extremal.
    WithinBudget {
        /// Wall time of the start as given's pipeline, in seconds.
        first_solve_s: f64,
        /// The budget, in seconds.
        budget_s: f64,
    },
}

/// Whether `asked` starts can be solved with the stages `settings` switch on: a portfolio
/// compares polished, certified extremals, so more than one start needs the structure and
/// polish stages.
pub fn check_asked_starts(
    asked: Option<usize>,
    settings: &crate::pipeline::PipelineSettings,
) -> Result<(), InvalidSetting> {
    match asked {
        Some(k) if k > 1 && !(settings.run_structure && settings.run_polish) => {
            Err(InvalidSetting {
                name: "starts".into(),
                value: k.to_string(),
                requirement:
                    "1 when the structure or polish stage is off (a portfolio compares polished, certified extremals)"
                        .into(),
            })
        }
        _ => Ok(()),
    }
}

/// The run's solution, and the portfolio when one ran: `asked` starts (`None`: the default
/// policy of the module documentation). The start as given is solved with `observer`;
/// `announce` receives one line before a portfolio that was not asked for.
pub fn solve_run(
    pipeline: &Pipeline,
    start: &Start,
    settings: &PortfolioSettings,
    asked: Option<usize>,
    observer: &mut dyn PipelineObserver,
    announce: &mut dyn FnMut(&str),
) -> Result<(Solution, Option<(PortfolioSummary, PortfolioReason)>), InvalidSetting> {
    settings.validate()?;
    check_asked_starts(asked, pipeline.settings())?;
    let run = |starts: usize, given: Option<Solution>, reason: PortfolioReason| {
        let sized = PortfolioSettings {
            starts,
            ..settings.clone()
        };
        solve_portfolio_after(pipeline, start, &sized, given).map(|p| {
            let (solution, summary) = p.into_result();
            (solution, Some((summary, reason)))
        })
    };
    match asked {
        Some(k) if k > 1 => return run(k, None, PortfolioReason::Asked),
        Some(_) => return Ok((pipeline.solve(start, observer), None)),
        None => {}
    }
    let started = Instant::now();
    let solution = pipeline.solve(start, observer);
    let first_solve_s = started.elapsed().as_secs_f64();
    let stages = pipeline.settings();
    if !(stages.run_structure && stages.run_polish) {
        return Ok((solution, None));
    }
    if no_start_changes(&solution) {
        return Ok((solution, None));
    }
    if solution.extremal().is_none() {
        announce(&format!(
            "the start as given gave no certified extremal; trying a portfolio of {} starts",
            settings.starts
        ));
        return run(
            settings.starts,
            Some(solution),
            PortfolioReason::NothingCertified,
        );
    }
    if first_solve_s < settings.budget_s && settings.default_starts > 1 {
        announce(&format!(
            "the start as given was certified in {first_solve_s:.2} s (under the {} s budget); solving {} more starts for a better extremal",
            settings.budget_s,
            settings.default_starts - 1
        ));
        let reason = PortfolioReason::WithinBudget {
            first_solve_s,
            budget_s: settings.budget_s,
        };
        return run(settings.default_starts, Some(solution), reason);
    }
    Ok((solution, None))
}

/// Whether the run failed for a reason of the problem itself, which no other start changes:
/// the polish refused a boundary arc it does not shoot, or its state
/// constraints are why the defects stayed open (the problem without them reaches the target).
/// A portfolio would repeat the failure.
fn no_start_changes(solution: &Solution) -> bool {
    use crate::shooting::{SetupError, ShootingError};
    let refused = matches!(
        solution.polish,
        Some(Err(crate::pipeline::StageError::Polish(
            ShootingError::Setup(SetupError::BoundaryArc { .. })
        )))
    );
    let infeasible = solution
        .direct
        .constraint_diagnosis
        .as_ref()
        .is_some_and(|d| !d.culprits().is_empty());
    refused || infeasible
}
