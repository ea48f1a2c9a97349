//! The conditions of the maximum principle that a direct solution can test: H ≡ 0, λ0 < 0,
//! the sign of νᵏ on bang arcs (u maximises H), νᵏ ≈ 0 and Kelley's `L ≤ 0` (eq. (10)) on
//! singular arcs. Each check is a value, a
//! tolerance and a verdict; failed checks are listed first.
//!
//! The interval next to each end of an arc is left out: a junction falls inside it, and the
//! direct solution resolves it only to O(h).

use super::{ArcKind, StructureAnalysis, StructureSettings};
use crate::problem::Problem;
use crate::scp::DirectSolution;
use serde::Serialize;

/// One verified condition.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// What is checked.
    pub check: String,
    /// The measured value.
    pub value: f64,
    /// The tolerance it is compared with.
    pub tolerance: f64,
    /// The verdict.
    pub passed: bool,
    /// How to read the value.
    pub note: String,
}

/// Midpoint indices strictly inside an arc's intervals (one interval dropped at each end).
fn inner(intervals: (usize, usize)) -> std::ops::Range<usize> {
    let (a, b) = intervals;
    if b >= a + 2 {
        a + 1..b
    } else {
        a..b + 1
    }
}

pub(super) fn run(
    problem: &Problem,
    solution: &DirectSolution,
    a: &StructureAnalysis,
    settings: &StructureSettings,
) -> Vec<Check> {
    let mut checks = Vec::new();
    let lambda0 = a.costates.lambda0;
    let scale = lambda0.abs().max(f64::MIN_POSITIVE);
    checks.push(Check {
        check: "max |H| / |λ0|".into(),
        value: a.max_abs_hamiltonian / scale,
        tolerance: settings.hamiltonian_tolerance,
        passed: a.max_abs_hamiltonian / scale <= settings.hamiltonian_tolerance,
        note: "H = 0 along a minimum-time extremal; the direct estimate is O(h²) accurate".into(),
    });
    let t_final = solution.trajectory.final_time;
    let integral = (a.hamiltonian_integral / (scale * t_final)).abs();
    checks.push(Check {
        check: "|∫H dt| / (|λ0| T)".into(),
        value: integral,
        tolerance: 1e-8,
        passed: integral <= 1e-8,
        note: "the discrete stationarity in T; nonzero means the costates were misread".into(),
    });
    checks.push(Check {
        check: "λ0 < 0".into(),
        value: lambda0,
        tolerance: 0.0,
        passed: lambda0 < 0.0,
        note: "normal extremal; -1 by the default normalisation".into(),
    });
    for (j, control) in a.controls.iter().enumerate() {
        let name = &control.name;
        let c = &problem.controls[j];
        let sigma = &a.midpoint_switching[j];
        let largest = sigma.iter().fold(0.0f64, |m, s| m.max(s.abs()));
        let normalised = |k: usize| {
            if largest > 0.0 {
                sigma[k] / largest
            } else {
                0.0
            }
        };
        let bangs: Vec<_> = control
            .arcs
            .iter()
            .filter(|arc| arc.kind == ArcKind::Bang)
            .collect();
        if !bangs.is_empty() {
            let mut worst = 0.0f64;
            for arc in &bangs {
                let side = if arc.bound == Some(c.max) { 1.0 } else { -1.0 };
                for k in inner(arc.intervals) {
                    worst = worst.max(-side * normalised(k));
                }
            }
            checks.push(Check {
                check: format!("sign of ν({name}) matches {name} on bang arcs"),
                value: worst,
                tolerance: settings.switching_tolerance,
                passed: worst <= settings.switching_tolerance,
                note: "largest wrong-sign |ν|/max|ν| inside a bang arc (u = u_max needs ν > 0)"
                    .into(),
            });
        }
        let singular: Vec<_> = control
            .arcs
            .iter()
            .filter(|arc| arc.kind == ArcKind::Singular)
            .collect();
        if singular.is_empty() {
            continue;
        }
        let mut nu = 0.0f64;
        let mut kelley = f64::NEG_INFINITY;
        for arc in &singular {
            for k in inner(arc.intervals) {
                nu = nu.max(normalised(k).abs());
                kelley = kelley.max(a.midpoint_kelley[j][k] / scale);
            }
        }
        checks.push(Check {
            check: format!("|ν({name})| on singular arcs"),
            value: nu,
            tolerance: settings.switching_tolerance,
            passed: nu <= settings.switching_tolerance,
            note: "largest |ν|/max|ν| inside a singular arc".into(),
        });
        if kelley.is_nan() || kelley == f64::NEG_INFINITY {
            checks.push(Check {
                check: format!("Kelley's L ≤ 0 on singular arcs of {name} (eq. 10)"),
                value: f64::NAN,
                tolerance: 0.0,
                passed: false,
                note: "no singular arc of finite order in the analysis: L is not defined".into(),
            });
            continue;
        }
        checks.push(Check {
            check: format!("Kelley's L ≤ 0 on singular arcs of {name} (eq. 10)"),
            value: kelley,
            tolerance: 0.0,
            passed: kelley <= 0.0,
            note: "largest L/|λ0| inside a singular arc".into(),
        });
    }
    // Failed first, otherwise in the order above.
    checks.sort_by_key(|c| c.passed);
    checks
}
