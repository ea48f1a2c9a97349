//! The verification certificate of a shot extremal (paper §2-§3; docs/numerics.md §7).
//!
//! On a dense grid of every phase (plus its end points) it evaluates what the maximum
//! principle requires of a time-optimal extremal with λ0 < 0: `H ≡ 0`; on every bang arc the
//! switching function has the sign of the bound (`u = u_max` needs `νᵏ > 0`) and no zero
//! inside; on a singular arc `νᵏ = ν̇ᵏ = 0`, the singular control within its bounds and
//! Kelley's `L ≤ 0` (eq. (10), for the manipulator eq. (17d)); on an interior arc
//! `∂²H/∂u² < 0` and the control inside its bounds; and the boundary and continuity residuals
//! of the shooting solution; on a target manifold `g(x(T)) = 0` and the transversality
//! condition `λ(T) ∈ span ∇g` over the free final states. Each check has a value, a
//! tolerance and a verdict.

#[path = "certificate_boundary.rs"]
mod certificate_boundary;
#[path = "certificate_manifold.rs"]
mod certificate_manifold;

use super::dop853::DenseOutput;
use crate::pmp::switching_scale;
#[path = "group_certificate.rs"]
mod group_certificate;

use super::flow::{ControlMode, Flow, FlowError, Function};
use super::sequence::PhaseSequence;
use crate::structure::{Check, CheckKind};

/// One line of the certificate: the check type of the structure stage.
pub type CertificateCheck = Check;

/// The grid samples of one phase: times and `z`.
pub struct PhaseSamples {
    /// Sample times.
    pub times: Vec<f64>,
    /// `z` at each.
    pub values: Vec<Vec<f64>>,
}

impl PhaseSamples {
    /// The one way phases are sampled: a phase's dense output at equally spaced points, as
    /// many as its share of `points` over the horizon `t_final` (at least `at_least`), both
    /// ends included.
    pub fn uniform(dense: &DenseOutput, points: usize, t_final: f64, at_least: usize) -> Self {
        let (a, b) = dense.span();
        let share = points as f64 * (b - a) / t_final.max(1e-300);
        let count = (share.ceil() as usize).max(at_least).max(1);
        let mut times = Vec::with_capacity(count + 1);
        let mut values = Vec::with_capacity(count + 1);
        for i in 0..=count {
            let t = a + (b - a) * i as f64 / count as f64;
            let mut z = vec![0.0; dense.components()];
            dense.evaluate(t, &mut z);
            times.push(t);
            values.push(z);
        }
        PhaseSamples { times, values }
    }
}

/// Tolerances of the certificate.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CertificateTolerances {
    /// max |H| (λ0 = -1).
    pub hamiltonian: f64,
    /// Wrong-sign |νᵏ| on a bang arc, relative to max |νᵏ|, away from its junctions.
    pub sign: f64,
    /// |νᵏ| and |ν̇ᵏ| on a singular arc, relative to max |νᵏ| over the horizon.
    pub singular: f64,
    /// Boundary and continuity residuals.
    pub boundary: f64,
    /// The tolerance of the residual checks (max |H|, ν and ν̇ on singular arcs, boundary and
    /// continuity) where the structure joins a singular arc of a norm-bounded group, when it
    /// is larger than theirs: the shooting meets those junctions only to about `sqrt(ε)`
    /// (see `NewtonSettings::junction_tolerance`).
    pub junction: f64,
}

impl CertificateTolerances {
    /// The tolerances for a structure with (`degenerate`) or without a junction of a norm
    /// group's singular arc.
    fn for_junctions(&self, degenerate: bool) -> CertificateTolerances {
        let mut t = self.clone();
        if degenerate {
            for v in [&mut t.hamiltonian, &mut t.singular, &mut t.boundary] {
                *v = v.max(self.junction);
            }
        }
        t
    }
}

impl Default for CertificateTolerances {
    fn default() -> CertificateTolerances {
        CertificateTolerances {
            hamiltonian: 1e-8,
            sign: 1e-8,
            singular: 1e-7,
            boundary: 1e-9,
            junction: 1e-5,
        }
    }
}

/// What [`visit`] calls per sample: the flow, the phase, `z`.
type SampleVisitor<'a> = dyn FnMut(&mut Flow, usize, &[f64]) -> Result<(), FlowError> + 'a;

/// Calls `f` on the samples `(phase, z)` in order, restarting the interior-arc controls from
/// `warm_starts` at each new phase (the continuation must start on the branch of the maximum).
fn visit(
    flow: &mut Flow,
    samples: &[(usize, Vec<f64>)],
    warm_starts: &[Vec<f64>],
    f: &mut SampleVisitor,
) -> Result<(), FlowError> {
    let mut current = usize::MAX;
    for (j, z) in samples {
        if *j != current {
            if let Some(u) = warm_starts.get(*j) {
                flow.set_warm_start(u);
            }
            current = *j;
        }
        f(flow, *j, z)?;
    }
    Ok(())
}

/// Builds the certificate. `(boundary, continuity)` are the largest final-condition residual
/// and the largest continuity residual of the converged shooting problem;
/// `warm_starts` are the interior-arc controls at the phase starts (continuation along the
/// grid starts there, so that Newton's method follows the branch of the maximum); `free`
/// are the shot states left free at T (for the checks of a target manifold).
pub fn certify(
    flow: &mut Flow,
    sequence: &PhaseSequence,
    samples: &[PhaseSamples],
    warm_starts: &[Vec<f64>],
    free: &[usize],
    (boundary, continuity): (f64, f64),
    tolerances: &CertificateTolerances,
) -> Result<Vec<CertificateCheck>, FlowError> {
    let degenerate = sequence.phases.iter().any(|m| flow.has_group_singular(m));
    let tolerances = &tolerances.for_junctions(degenerate);
    let (max_h, max_nu) = grid_maxima(flow, sequence, samples, warm_starts)?;
    let group_scale = group_scales(flow, &max_nu, tolerances.singular);
    let mut out = vec![
        Check::at_most(
            CheckKind::Hamiltonian,
            "max |H| on the grid (λ0 = -1)".into(),
            max_h,
            tolerances.hamiltonian,
        ),
        Check {
            undetermined: false,
            kind: CheckKind::Lambda0,
            check: "λ0 < 0 (λ0 = -1, the paper's normalisation)".into(),
            value: flow.lambda0,
            tolerance: 0.0,
            passed: flow.lambda0 < 0.0,
            note: String::new(),
        },
    ];
    for k in 0..flow.variables.m() {
        for (mode, start, end) in sequence.control_arcs(k) {
            let grid = (sequence, samples);
            let arc = arc_samples(flow, grid, k, (mode, start, end), max_nu[k], tolerances);
            let mut visitor = Visitor {
                flow: &mut *flow,
                sequence,
                warm_starts,
            };
            out.extend(visitor.arc_checks(&arc, mode, &group_scale, tolerances)?);
        }
    }
    let final_conditions = match flow.target.is_some() {
        true => "final conditions (x(T) targets, g(x(T)) = 0, λ(T) = Σ μ ∇g where x(T) is free): max residual",
        false => "final conditions (x(T) targets, λ(T) = 0 where x(T) is free): max residual",
    };
    out.push(Check::at_most(
        CheckKind::FinalConditions,
        final_conditions.into(),
        boundary,
        tolerances.boundary,
    ));
    out.extend(certificate_manifold::manifold_checks(
        flow,
        samples,
        free,
        tolerances.boundary,
    ));
    out.extend(certificate_boundary::state_constraint_checks(
        flow,
        sequence,
        samples,
        warm_starts,
        tolerances.boundary,
    )?);
    out.push(Check::at_most(
        CheckKind::Continuity,
        "continuity of (x, λ) at the shooting nodes: max residual".into(),
        continuity,
        tolerances.boundary,
    ));
    out.sort_by_key(|c| c.passed);
    Ok(out)
}

/// The grid samples of the arc `(mode, start, end)` of shot control `k`, with the scale of
/// its switching function (max |ν| over the horizon, or |λ0| over the half range where ν
/// vanishes throughout).
fn arc_samples(
    flow: &Flow,
    (sequence, samples): (&PhaseSequence, &[PhaseSamples]),
    k: usize,
    (mode, start, end): (ControlMode, f64, f64),
    max_nu: f64,
    tolerances: &CertificateTolerances,
) -> ArcSamples {
    let (lo, hi) = flow.bounds[k];
    let scale = switching_scale(max_nu, flow.lambda0, 0.5 * (hi - lo), tolerances.singular);
    ArcSamples {
        control: k,
        name: flow.control_names[k].clone(),
        bounds: flow.bounds[k],
        scale,
        scale_words: match scale == max_nu {
            true => "relative to max|ν|",
            false => "relative to |λ0|/half range: ν vanishes on the whole horizon",
        },
        span: format!(
            "[{start_fixed}, {end_fixed}]",
            start_fixed = crate::numbers::Fixed(start, 6),
            end_fixed = crate::numbers::Fixed(end, 6)
        ),
        inside: inside(sequence, samples, k, mode, (start, end), 1e-6),
        closed: inside(sequence, samples, k, mode, (start, end), -1e-12),
    }
}

/// The norm group of shot control `k`, if any.
fn flow_group(visitor: &Visitor, k: usize) -> Option<usize> {
    (visitor.flow.norm_groups.iter()).position(|(components, _)| components.contains(&k))
}

/// Per norm group, `sqrt(Σₖ max|νᵏ|²)` over its components: the scale of `‖ν_g‖` (or
/// `|λ0| / F` where that is negligible, [`crate::pmp::switching_scale`]).
fn group_scales(flow: &Flow, max_nu: &[f64], tolerance: f64) -> Vec<f64> {
    (flow.norm_groups.iter())
        .map(|(components, bound)| {
            let s: f64 = components.iter().map(|&k| max_nu[k] * max_nu[k]).sum();
            switching_scale(s.sqrt(), flow.lambda0, *bound, tolerance)
        })
        .collect()
}

/// `max |H|` and `max |νᵏ|` per control over the whole grid.
fn grid_maxima(
    flow: &mut Flow,
    sequence: &PhaseSequence,
    samples: &[PhaseSamples],
    warm_starts: &[Vec<f64>],
) -> Result<(f64, Vec<f64>), FlowError> {
    let m = flow.variables.m();
    let mut max_h = 0.0f64;
    let mut max_nu = vec![0.0f64; m];
    for (j, phase) in samples.iter().enumerate() {
        let modes = &sequence.phases[j];
        if let Some(u) = warm_starts.get(j) {
            flow.set_warm_start(u);
        }
        for z in &phase.values {
            let (h, _) = flow.function(Function::Hamiltonian, z, modes)?;
            max_h = max_h.max(h[0].abs());
            let (nu, _) = flow.function(Function::Switching, z, modes)?;
            for k in 0..m {
                max_nu[k] = max_nu[k].max(nu[k].abs());
            }
        }
    }
    Ok((max_h, max_nu))
}

/// The grid samples of one arc of control `k` farther than `margin` (relative to the horizon)
/// from its ends, with their phases: a positive margin keeps the samples strictly inside
/// (where ν must vanish at a switch), a negative one includes the arc's end points.
fn inside(
    sequence: &PhaseSequence,
    samples: &[PhaseSamples],
    k: usize,
    mode: ControlMode,
    (start, end): (f64, f64),
    margin: f64,
) -> Vec<(usize, Vec<f64>)> {
    let margin = margin * sequence.final_time;
    let mut inside = Vec::new();
    for (j, phase) in samples.iter().enumerate() {
        if sequence.phases[j][k] != mode || sequence.end(j) <= start || sequence.starts[j] >= end {
            continue;
        }
        for (t, z) in phase.times.iter().zip(&phase.values) {
            if *t > start + margin && *t < end - margin {
                inside.push((j, z.clone()));
            }
        }
    }
    inside
}

/// One arc of one control and its samples.
struct ArcSamples {
    control: usize,
    name: String,
    bounds: (f64, f64),
    /// `max |νᵏ|` over the horizon, or `|λ0|` over half the control's range where that is
    /// negligible ([`crate::pmp::switching_scale`]).
    scale: f64,
    /// What `scale` is, for the checks' words.
    scale_words: &'static str,
    span: String,
    inside: Vec<(usize, Vec<f64>)>,
    /// The samples including the arc's end points: a singular control is continuous on the
    /// closed arc and must be within its bounds up to its junctions.
    closed: Vec<(usize, Vec<f64>)>,
}

/// Evaluates functions of the flow along the samples of one arc.
struct Visitor<'a> {
    flow: &'a mut Flow,
    sequence: &'a PhaseSequence,
    warm_starts: &'a [Vec<f64>],
}

impl Visitor<'_> {
    /// The checks of one arc, by its mode.
    fn arc_checks(
        &mut self,
        arc: &ArcSamples,
        mode: ControlMode,
        group_scale: &[f64],
        tolerances: &CertificateTolerances,
    ) -> Result<Vec<Check>, FlowError> {
        Ok(match mode {
            ControlMode::Fixed(bound) => vec![self.bang(arc, bound, tolerances)?],
            ControlMode::Singular => match flow_group(self, arc.control) {
                Some(g) => self
                    .group_singular(arc, group_scale[g], tolerances.singular)?
                    .unwrap_or_default(),
                None => self.singular(arc, tolerances)?,
            },
            ControlMode::Interior => self.interior(arc)?,
            ControlMode::Saturated => self.saturated(arc, tolerances)?.into_iter().collect(),
            ControlMode::Boundary(c) => self.boundary(arc, c, tolerances.singular)?,
        })
    }

    fn visit(&mut self, arc: &ArcSamples, f: &mut SampleVisitor) -> Result<(), FlowError> {
        visit(self.flow, &arc.inside, self.warm_starts, f)
    }

    /// The same over the samples of the closed arc (its end points included).
    fn visit_closed(&mut self, arc: &ArcSamples, f: &mut SampleVisitor) -> Result<(), FlowError> {
        visit(self.flow, &arc.closed, self.warm_starts, f)
    }

    /// A saturated arc of a norm group (checked once, at its first component): the smallest
    /// `‖ν_g‖` on the arc (away from the junctions of its phases) relative to the largest there
    /// must exceed the sign
    /// tolerance, so that the direction `ν_g/‖ν_g‖` of the maximum is defined throughout.
    fn saturated(
        &mut self,
        arc: &ArcSamples,
        tolerances: &CertificateTolerances,
    ) -> Result<Option<Check>, FlowError> {
        let Some(g) = self
            .flow
            .norm_groups
            .iter()
            .position(|(components, _)| components.first() == Some(&arc.control))
        else {
            return Ok(None);
        };
        let components = self.flow.norm_groups[g].0.clone();
        let phases = &self.sequence.phases;
        let norm = |nu: &[f64]| {
            components
                .iter()
                .map(|&k| nu[k] * nu[k])
                .sum::<f64>()
                .sqrt()
        };
        // The samples at a junction inside the arc are left out: two saturated phases meet
        // where ν_g passes through 0 (the direction turns over there).
        let inside = &arc.inside;
        let kept: Vec<(usize, Vec<f64>)> = (0..inside.len())
            .filter(|&i| {
                let first = i > 0 && inside[i - 1].0 != inside[i].0;
                let last = i + 1 < inside.len() && inside[i + 1].0 != inside[i].0;
                !(first || last)
            })
            .map(|i| inside[i].clone())
            .collect();
        let (mut smallest, mut largest) = (f64::INFINITY, 0.0f64);
        visit(self.flow, &kept, self.warm_starts, &mut |flow, j, z| {
            let (nu, _) = flow.function(Function::Switching, z, &phases[j])?;
            let r = norm(&nu);
            smallest = smallest.min(r);
            largest = largest.max(r);
            Ok(())
        })?;
        let relative = smallest / largest.max(1e-300);
        Ok(Some(Check {
            undetermined: false,
            kind: CheckKind::SaturatedDirection {
                group: self.flow.norm_group_names[g].clone(),
            },
            check: format!(
                "ν of {} ≠ 0 on saturated {}: min ‖ν‖ / max ‖ν‖",
                self.flow.norm_group_names[g], arc.span
            ),
            value: relative,
            tolerance: tolerances.sign,
            passed: relative > tolerances.sign,
            note: String::new(),
        }))
    }

    /// A bang arc: the switching function has the sign of the bound.
    fn bang(
        &mut self,
        arc: &ArcSamples,
        bound: f64,
        tolerances: &CertificateTolerances,
    ) -> Result<Check, FlowError> {
        let (k, phases) = (arc.control, &self.sequence.phases);
        let upper = crate::problem::at_upper_bound(bound, arc.bounds);
        let sign = if upper { 1.0 } else { -1.0 };
        let (mut wrong, mut largest) = (0.0f64, 0.0f64);
        self.visit(arc, &mut |flow, j, z| {
            let (nu, _) = flow.function(Function::Switching, z, &phases[j])?;
            wrong = wrong.max(-sign * nu[k] / arc.scale);
            largest = largest.max(nu[k].abs() / arc.scale);
            Ok(())
        })?;
        let (name, span) = (&arc.name, &arc.span);
        let check = Check::at_most(
            CheckKind::BangSign {
                control: name.clone(),
            },
            format!(
                "sign of ν({name}) on bang({}) {span}: largest wrong-sign ν/max|ν|",
                crate::expr::format_number(bound)
            ),
            wrong.max(0.0),
            tolerances.sign,
        );
        // ν within the singular arcs' zero level on the whole arc: H does not depend on the
        // control there, the maximum condition holds with equality for every value, and the
        // sign of ν (noise) decides nothing.
        Ok(match largest <= tolerances.singular {
            true => Check {
                passed: true,
                undetermined: true,
                ..check
            }
            .noted(&format!(
                "undetermined: |ν|/max|ν| ≤ {} on the whole arc, every value of {name} maximises H there",
                crate::numbers::Shown::shown(&tolerances.singular)
            )),
            false => check,
        })
    }

    /// A singular arc: `νᵏ = ν̇ᵏ = 0`, the control within its bounds, Kelley's `L ≤ 0`.
    fn singular(
        &mut self,
        arc: &ArcSamples,
        tolerances: &CertificateTolerances,
    ) -> Result<Vec<Check>, FlowError> {
        let (k, phases, (lo, hi)) = (arc.control, &self.sequence.phases, arc.bounds);
        let (mut nu_max, mut dnu_max, mut kelley_max) = (0.0f64, 0.0f64, f64::MIN);
        let mut outside = 0.0f64;
        self.visit(arc, &mut |flow, j, z| {
            let modes = &phases[j];
            let (e, _) = flow.function(Function::Entry(k), z, modes)?;
            nu_max = nu_max.max(e[0].abs());
            if e.len() > 1 {
                dnu_max = dnu_max.max(e[1].abs());
            }
            let (l, _) = flow.function(Function::Kelley(k), z, modes)?;
            kelley_max = kelley_max.max(l[0]);
            Ok(())
        })?;
        self.visit_closed(arc, &mut |flow, j, z| {
            let u = flow.controls(z, &phases[j])?;
            outside = outside.max(lo - u[k]).max(u[k] - hi);
            Ok(())
        })?;
        let (name, span) = (&arc.name, &arc.span);
        let control = || name.clone();
        Ok(vec![
            Check::at_most(
                CheckKind::SingularSwitching { control: control() },
                format!("|ν({name})| on singular {span} ({})", arc.scale_words),
                nu_max / arc.scale,
                tolerances.singular,
            ),
            Check::at_most(
                CheckKind::SingularSwitchingRate { control: control() },
                format!("|dν({name})/dt| on singular {span} ({})", arc.scale_words),
                dnu_max / arc.scale,
                tolerances.singular,
            ),
            Check::at_most(
                CheckKind::SingularBounds { control: control() },
                format!("singular {name} within [{lo}, {hi}] on {span}: largest excess"),
                outside.max(0.0),
                0.0,
            ),
            Check::at_most(
                CheckKind::Kelley { control: control() },
                format!("Kelley's L ≤ 0 for {name} on {span}: max L"),
                kelley_max,
                0.0,
            ),
        ])
    }

    /// An interior arc: the control within its bounds and `∂²H/∂u² < 0`.
    fn interior(&mut self, arc: &ArcSamples) -> Result<Vec<Check>, FlowError> {
        let (k, phases, (lo, hi)) = (arc.control, &self.sequence.phases, arc.bounds);
        let mut outside = 0.0f64;
        let mut curvature = f64::MIN;
        self.visit(arc, &mut |flow, j, z| {
            let u = flow.controls(z, &phases[j])?;
            outside = outside.max(lo - u[k]).max(u[k] - hi);
            curvature = curvature.max(flow.switching_curvature(z, &u, k));
            Ok(())
        })?;
        let (name, span) = (&arc.name, &arc.span);
        Ok(vec![
            Check::at_most(
                CheckKind::InteriorBounds {
                    control: name.clone(),
                },
                format!("interior {name} within [{lo}, {hi}] on {span}: largest excess"),
                outside.max(0.0),
                0.0,
            ),
            Check {
                undetermined: false,
                kind: CheckKind::InteriorCurvature {
                    control: name.clone(),
                },
                check: format!("∂²H/∂{name}² < 0 on interior {span}: max"),
                value: curvature,
                tolerance: 0.0,
                passed: curvature < 0.0,
                note: String::new(),
            },
        ])
    }
}
