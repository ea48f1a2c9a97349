//! The conditions of the maximum principle that a direct solution can test: H ≡ 0, λ0 < 0,
//! the sign of νᵏ on bang arcs (u maximises H), νᵏ ≈ 0 and Kelley's `L ≤ 0` (eq. (10)) on
//! singular arcs. Each check is a value, a
//! tolerance and a verdict; failed checks are listed first.
//!
//! The interval next to each end of an arc is left out: a junction falls inside it, and the
//! direct solution resolves it only to O(h).

use super::{ArcKind, ControlStructure, StructureAnalysis, StructureSettings};
use crate::direct::DirectSolution;
use crate::problem::Problem;
use serde::{Deserialize, Serialize};

/// Which condition of the maximum principle a check verifies. One list for the structure
/// stage (on the direct solution) and the certificate (on the polished extremal).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CheckKind {
    /// `max |H|` (H ≡ 0 along a minimum-time extremal).
    Hamiltonian,
    /// `|∫H dt|`, the discrete stationarity in T.
    HamiltonianIntegral,
    /// `λ0 < 0`: a normal extremal.
    Lambda0,
    /// The switching function has the sign of the bound on every bang arc of `control`.
    BangSign {
        /// The control.
        control: String,
    },
    /// `νᵏ = 0` on a singular arc of `control`.
    SingularSwitching {
        /// The control.
        control: String,
    },
    /// `ν̇ᵏ = 0` on a singular arc of `control`.
    SingularSwitchingRate {
        /// The control.
        control: String,
    },
    /// The singular control of `control` within its bounds.
    SingularBounds {
        /// The control.
        control: String,
    },
    /// Kelley's `L ≤ 0` (eq. 10) on a singular arc of `control`.
    Kelley {
        /// The control.
        control: String,
    },
    /// The interior control of `control` within its bounds.
    InteriorBounds {
        /// The control.
        control: String,
    },
    /// `∂²H/∂u² < 0` on an interior arc of `control`.
    InteriorCurvature {
        /// The control.
        control: String,
    },
    /// The final conditions (targets, and λ(T) = 0 where x(T) is free).
    FinalConditions,
    /// Continuity of (x, λ) at the shooting nodes.
    Continuity,
    /// `ν_g ≠ 0` on a saturated arc of a norm-bounded group (its direction is defined).
    SaturatedDirection {
        /// The group, as its components.
        group: String,
    },
    /// `ν_g = 0` on a singular arc (or coast) of a norm-bounded group.
    GroupSingularSwitching {
        /// The group, as its components.
        group: String,
    },
    /// `ν̇_g = 0` on a singular arc of a norm-bounded group.
    GroupSingularSwitchingRate {
        /// The group.
        group: String,
    },
    /// The singular control of a group inside its ball `‖u_g‖ ≤ F`.
    GroupSingularBall {
        /// The group.
        group: String,
    },
    /// The generalised Legendre–Clebsch condition: the symmetric part of `(−1)^q B` ≤ 0.
    GroupKelley {
        /// The group.
        group: String,
    },
    /// `g(x(T)) = 0`: the final state lies on the target manifold.
    TargetManifold,
    /// `λ(T)` in the span of the constraints' normals over the free final states.
    ManifoldTransversality,
    /// `g ≤ 0` of a state constraint along the whole extremal.
    StateConstraint {
        /// The constraint as written.
        constraint: String,
    },
    /// `g = 0` and `νᵏ = 0` along a boundary arc of the constraint.
    BoundaryArc {
        /// The constraint as written.
        constraint: String,
    },
    /// The multiplier `μ ≥ 0` along a boundary arc of the constraint.
    BoundaryMultiplier {
        /// The constraint as written.
        constraint: String,
    },
    /// The boundary law of `control` within its bounds.
    BoundaryBounds {
        /// The control.
        control: String,
    },
}

/// One verified condition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// Which condition.
    #[serde(flatten)]
    pub kind: CheckKind,
    /// What is checked, in words.
    pub check: String,
    /// The measured value.
    pub value: f64,
    /// The tolerance it is compared with.
    pub tolerance: f64,
    /// The verdict.
    pub passed: bool,
    /// The condition holds, but only trivially: what it measures vanishes (a switching
    /// function that is zero on a whole bang arc: H does not depend on the control there, so
    /// every admissible value maximises it and the bound is not determined by it).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub undetermined: bool,
    /// How to read the value (empty where the words say it all).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

impl Check {
    /// A check that passes when `value ≤ tolerance`.
    pub fn at_most(kind: CheckKind, check: String, value: f64, tolerance: f64) -> Check {
        Check {
            undetermined: false,
            kind,
            check,
            value,
            tolerance,
            passed: value <= tolerance,
            note: String::new(),
        }
    }

    /// The same with a note.
    pub fn noted(mut self, note: &str) -> Check {
        self.note = note.to_string();
        self
    }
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

/// Every check of the direct solution's reading, failed first: H = 0 and its integral,
/// λ0 < 0, and per control the sign of ν on bang arcs, ν = 0 and Kelley's L ≤ 0 on singular
/// arcs.
pub(super) fn run(
    problem: &Problem,
    solution: &DirectSolution,
    a: &StructureAnalysis,
    settings: &StructureSettings,
) -> Vec<Check> {
    let mut checks = hamiltonian_checks(solution, a, settings);
    for (j, control) in a.controls.iter().enumerate() {
        let c = &problem.controls[j];
        let sigma = &a.midpoint_switching[j];
        let largest = sigma.iter().fold(0.0f64, |m, s| m.max(s.abs()));
        // The half range of a component of a norm group is its group's bound.
        let half_range = match problem.norm_groups.iter().find(|g| g.controls.contains(&j)) {
            Some(g) => g.max,
            None => 0.5 * (c.max - c.min),
        };
        let lambda0 = a.costates.lambda0;
        let size =
            crate::pmp::switching_scale(largest, lambda0, half_range, settings.switching_tolerance);
        let normalised: Vec<f64> = sigma.iter().map(|s| s / size).collect();
        checks.extend(bang_sign_check(
            control,
            (c.min, c.max),
            &normalised,
            settings,
        ));
        checks.extend(singular_checks(a, j, &normalised, settings));
    }
    // Failed first, otherwise in the order above.
    checks.sort_by_key(|c| c.passed);
    checks
}

/// `max |H| / |λ0|`, `|∫H dt| / (|λ0| T)` (both zero along a minimum-time extremal) and λ0 < 0.
fn hamiltonian_checks(
    solution: &DirectSolution,
    a: &StructureAnalysis,
    settings: &StructureSettings,
) -> Vec<Check> {
    let lambda0 = a.costates.lambda0;
    let scale = lambda0.abs().max(f64::MIN_POSITIVE);
    let t_final = solution.trajectory.final_time;
    let integral = (a.hamiltonian_integral / (scale * t_final)).abs();
    vec![
        Check::at_most(
            CheckKind::Hamiltonian,
            "max |H| / |λ0|".into(),
            a.max_abs_hamiltonian / scale,
            settings.hamiltonian_tolerance,
        )
        .noted("H = 0 along a minimum-time extremal; the direct estimate is O(h²) accurate"),
        Check::at_most(
            CheckKind::HamiltonianIntegral,
            "|∫H dt| / (|λ0| T)".into(),
            integral,
            settings.hamiltonian_integral_tolerance,
        )
        .noted("the discrete stationarity in T; nonzero means the costates were misread"),
        Check {
            undetermined: false,
            kind: CheckKind::Lambda0,
            check: "λ0 < 0".into(),
            value: lambda0,
            tolerance: 0.0,
            passed: lambda0 < 0.0,
            note: "normal extremal; -1 by the default normalisation".into(),
        },
    ]
}

/// On the bang arcs of `control`: the largest wrong-sign `|ν|/max|ν|` (`u = u_max` needs
/// `ν > 0`) at the inner midpoints, from the `normalised` switching function; `None` without
/// bang arcs.
fn bang_sign_check(
    control: &ControlStructure,
    bounds: (f64, f64),
    normalised: &[f64],
    settings: &StructureSettings,
) -> Option<Check> {
    let name = &control.name;
    let bangs: Vec<_> = (control.arcs.iter())
        .filter(|arc| arc.kind == ArcKind::Bang)
        .collect();
    if bangs.is_empty() {
        return None;
    }
    let mut worst = 0.0f64;
    for arc in &bangs {
        let upper = arc
            .bound
            .is_some_and(|b| crate::problem::at_upper_bound(b, bounds));
        let side = if upper { 1.0 } else { -1.0 };
        for k in inner(arc.intervals) {
            worst = worst.max(-side * normalised[k]);
        }
    }
    Some(
        Check::at_most(
            CheckKind::BangSign {
                control: name.clone(),
            },
            format!("sign of ν({name}) matches {name} on bang arcs"),
            worst,
            settings.switching_tolerance,
        )
        .noted("largest wrong-sign |ν|/max|ν| inside a bang arc (u = u_max needs ν > 0)"),
    )
}

/// On the singular arcs of control `j`: the largest `|ν|/max|ν|` (zero on the arc) and
/// Kelley's `L/|λ0| ≤ 0` (eq. 10) at the inner midpoints; empty without singular arcs.
fn singular_checks(
    a: &StructureAnalysis,
    j: usize,
    normalised: &[f64],
    settings: &StructureSettings,
) -> Vec<Check> {
    let control = &a.controls[j];
    let name = &control.name;
    let scale = a.costates.lambda0.abs().max(f64::MIN_POSITIVE);
    let singular: Vec<_> = (control.arcs.iter())
        .filter(|arc| arc.kind == ArcKind::Singular)
        .collect();
    if singular.is_empty() {
        return Vec::new();
    }
    let mut nu = 0.0f64;
    let mut kelley = f64::NEG_INFINITY;
    for arc in &singular {
        for k in inner(arc.intervals) {
            nu = nu.max(normalised[k].abs());
            kelley = kelley.max(a.midpoint_kelley[j][k] / scale);
        }
    }
    let switching = Check::at_most(
        CheckKind::SingularSwitching {
            control: name.clone(),
        },
        format!("|ν({name})| on singular arcs"),
        nu,
        settings.switching_tolerance,
    )
    .noted("largest |ν|/max|ν| inside a singular arc");
    let defined = !(kelley.is_nan() || kelley == f64::NEG_INFINITY);
    let kelley_check = Check {
        undetermined: false,
        kind: CheckKind::Kelley {
            control: name.clone(),
        },
        check: format!("Kelley's L ≤ 0 on singular arcs of {name} (eq. 10)"),
        value: if defined { kelley } else { f64::NAN },
        tolerance: 0.0,
        passed: defined && kelley <= 0.0,
        note: if defined {
            "largest L/|λ0| inside a singular arc".into()
        } else {
            "no singular arc of finite order in the analysis: L is not defined".into()
        },
    };
    vec![switching, kelley_check]
}
