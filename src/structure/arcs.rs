//! Arc classification of one control and its switching times (docs/numerics.md §5).
//!
//! The classification works on the intervals of the mesh, never on single nodes: the
//! trapezoid rule sees a control only through the interval average `ū_{k+½} = (u_k +
//! u_{k+1})/2` (node 0 and node N converge at first order only), and the switching function
//! `νᵏ` is evaluated at the midpoints too. An interval is at a bound when `ū` is within
//! `bound_tolerance · (u_max - u_min)` of it; runs of such intervals are bang arcs. Runs of
//! intervals inside the bounds that last at least `singular_min_intervals` of the mesh's
//! largest intervals are singular arcs
//! when the control enters H affinely, regular `interior` arcs otherwise; shorter ones are
//! the transition of a bang-bang switch.
//!
//! Switching times: between two bang arcs, the impulse-equivalent time (the step between the
//! two bounds with the same control integral over the transition as the discrete control;
//! the trapezoid dynamics see nothing else of it), else the zero of νᵏ by linear
//! interpolation between midpoints. At a junction of a singular arc of order 1 with a bang arc, νᵏ and ν̇ᵏ vanish
//! and νᵏ ≈ a (t - t_e)² on the bang side, so `sqrt|νᵏ|` is fitted by a straight line over
//! the bang side's first midpoints and `t_e` is where it vanishes. Where a fit is not
//! possible the junction is the node between the two runs.

use crate::fit::line_fit;
use crate::pmp::ControlEntry;
use serde::{Deserialize, Serialize};

/// What a control does on an arc.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ArcKind {
    /// At a bound.
    Bang,
    /// On a singular arc (νᵏ ≡ 0, control from the singular law).
    Singular,
    /// Inside the bounds on a regular arc (∂H/∂u = 0 with ∂²H/∂u² ≠ 0).
    Interior,
    /// Not unique: the control of a non-critical independent subsystem.
    Free,
    /// A component of a norm-bounded group on an arc where the group's norm is at its bound
    /// (`u_g = F ν_g / ‖ν_g‖`).
    Saturated,
    /// A component of a norm-bounded group on an arc where the group's norm is 0.
    Coast,
    /// On a boundary arc of a state constraint (`g ≡ 0`, control from its boundary law,
    /// docs/numerics.md §18).
    Boundary,
}

impl ArcKind {
    /// The lower-case name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            ArcKind::Bang => "bang",
            ArcKind::Singular => "singular",
            ArcKind::Interior => "interior",
            ArcKind::Free => "free",
            ArcKind::Saturated => "saturated",
            ArcKind::Coast => "coast",
            ArcKind::Boundary => "boundary",
        }
    }
}

/// One arc of one control.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Arc {
    /// Its kind.
    pub kind: ArcKind,
    /// The bound on a bang arc, otherwise `None`.
    pub bound: Option<f64>,
    /// Start time.
    pub start: f64,
    /// End time.
    pub end: f64,
    /// First and last mesh interval of the arc (internal bookkeeping for the checks).
    #[serde(skip)]
    pub intervals: (usize, usize),
    /// On a boundary arc, the state constraint it rides (as written: `v - vmax <= 0`, a
    /// bound as `q1 <= 2.6`); `None` otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub constraint: Option<String>,
}

/// An arc in words: `bang(6)`, `singular`, `interior`, `free` (the bound printed as the
/// tool prints numbers). The one formatter of arcs in summaries, tables and reports.
pub fn arc_label(kind: &str, bound: Option<f64>) -> String {
    match bound {
        Some(b) => format!("{kind}({})", crate::expr::format_number(b)),
        None => kind.to_string(),
    }
}

/// Arcs in time order, joined by arrows.
pub fn arc_sequence<I: IntoIterator<Item = String>>(labels: I) -> String {
    labels.into_iter().collect::<Vec<_>>().join(" → ")
}

/// Thresholds of the classification.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArcSettings {
    /// An interval is at a bound when `ū` is within this fraction of the control's range of it.
    pub bound_tolerance: f64,
    /// The shortest run of interior intervals that counts as a singular or interior arc, in
    /// units of the mesh's largest interval.
    pub singular_min_intervals: usize,
    /// An inside run between arcs at opposite bounds shorter than this fraction of the
    /// horizon is a bang-bang transition, not an arc.
    pub transition_fraction: f64,
    /// Interval averages fitted at a junction: on the bang side for the quadratic approach of
    /// νᵏ, on the singular side for the singular control's level.
    pub junction_fit_points: usize,
    /// Intervals of each arc next to a transition that the impulse-equivalent junction time
    /// counts in its window (and keeps out of the singular level's fit).
    pub junction_guard_intervals: usize,
}

impl Default for ArcSettings {
    fn default() -> ArcSettings {
        ArcSettings {
            bound_tolerance: 1e-3,
            singular_min_intervals: 3,
            transition_fraction: 0.02,
            junction_fit_points: 6,
            junction_guard_intervals: 2,
        }
    }
}

/// One control along the mesh, per interval.
#[derive(Clone, Debug)]
pub struct ControlSeries {
    /// Node times `t_0 … t_N`.
    pub node_times: Vec<f64>,
    /// Midpoint times.
    pub midpoint_times: Vec<f64>,
    /// `ū_{k+½}`.
    pub averages: Vec<f64>,
    /// `νᵏ` at the midpoints.
    pub switching: Vec<f64>,
    /// Bounds.
    pub lower: f64,
    /// See `lower`.
    pub upper: f64,
    /// How the control enters H.
    pub entry: ControlEntry,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Label {
    Upper,
    Lower,
    Inside,
}

/// Classifies one control into arcs covering `[0, T]`.
pub fn classify(series: &ControlSeries, settings: &ArcSettings) -> Vec<Arc> {
    let n = series.averages.len();
    if n == 0 {
        return Vec::new();
    }
    let range = series.upper - series.lower;
    let tol = settings.bound_tolerance * range;
    let labels: Vec<Label> = series
        .averages
        .iter()
        .map(|&u| {
            if u >= series.upper - tol {
                Label::Upper
            } else if u <= series.lower + tol {
                Label::Lower
            } else {
                Label::Inside
            }
        })
        .collect();
    // Runs of equal labels.
    let mut runs: Vec<(Label, usize, usize)> = Vec::new();
    for (k, &l) in labels.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.0 == l => r.2 = k,
            _ => runs.push((l, k, k)),
        }
    }
    // Short inside runs are transitions: they belong to no arc. A short inside run at either
    // end of the horizon is absorbed by its neighbour.
    // The length is measured in time against the largest interval, so that a mesh refined
    // around a junction does not turn the transition of a bang-bang switch into an arc.
    let nodes = &series.node_times;
    let h_max = nodes.windows(2).fold(0.0f64, |m, w| m.max(w[1] - w[0]));
    let long = |r: &(Label, usize, usize)| {
        nodes[r.2 + 1] - nodes[r.1] >= settings.singular_min_intervals as f64 * h_max * (1.0 - 1e-9)
    };
    // An inside run between arcs at the two opposite bounds that lasts less than
    // `transition_fraction` of the horizon is the transition of a bang-bang switch however
    // many intervals it spans: the ringing penalty spreads a jump over a fixed stretch of
    // time, which on a fine mesh is many intervals.
    let horizon = nodes[n] - nodes[0];
    let transition = |i: usize| {
        let r = &runs[i];
        let before = i.checked_sub(1).map(|j| runs[j].0);
        let after = runs.get(i + 1).map(|x| x.0);
        let opposite = matches!(
            (before, after),
            (Some(Label::Upper), Some(Label::Lower)) | (Some(Label::Lower), Some(Label::Upper))
        );
        opposite && nodes[r.2 + 1] - nodes[r.1] < settings.transition_fraction * horizon
    };
    let mut arcs: Vec<(Label, usize, usize)> = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        if r.0 == Label::Inside && (!long(r) || transition(i)) {
            continue;
        }
        match arcs.last_mut() {
            Some(a) if a.0 == r.0 => a.2 = r.2,
            _ => arcs.push(*r),
        }
    }
    if arcs.is_empty() {
        // Nothing but a short inside run: the whole horizon is one inside arc.
        arcs.push((Label::Inside, 0, n - 1));
    }
    arcs[0].1 = 0;
    let last = arcs.len() - 1;
    arcs[last].2 = n - 1;
    let inside_kind = match series.entry {
        ControlEntry::Affine => ArcKind::Singular,
        ControlEntry::Nonlinear => ArcKind::Interior,
    };
    let t_final = *series.node_times.last().expect("nodes");
    let mut out: Vec<Arc> = arcs
        .iter()
        .map(|&(label, first, last)| Arc {
            kind: if label == Label::Inside {
                inside_kind
            } else {
                ArcKind::Bang
            },
            bound: match label {
                Label::Upper => Some(series.upper),
                Label::Lower => Some(series.lower),
                Label::Inside => None,
            },
            start: 0.0,
            end: t_final,
            intervals: (first, last),
            constraint: None,
        })
        .collect();
    for i in 1..out.len() {
        let t = junction_time(series, &out[i - 1], &out[i], settings);
        out[i - 1].end = t;
        out[i].start = t;
    }
    out
}

/// The time of the junction between consecutive arcs `a` and `b`.
fn junction_time(series: &ControlSeries, a: &Arc, b: &Arc, settings: &ArcSettings) -> f64 {
    let (a_last, b_first) = (a.intervals.1, b.intervals.0);
    // Without a better estimate: the middle of the transition, between the two runs.
    let fallback = 0.5 * (series.node_times[a_last + 1] + series.node_times[b_first]);
    let window = |t: f64| {
        let h = series
            .node_times
            .windows(2)
            .fold(0.0f64, |m, w| m.max(w[1] - w[0]));
        t >= series.node_times[a_last] - 2.0 * h && t <= series.node_times[b_first + 1] + 2.0 * h
    };
    let estimate = match (a.kind, b.kind) {
        (ArcKind::Bang, ArcKind::Bang) => impulse_equivalent(series, a, b, settings)
            .or_else(|| sign_change(series, a_last, b_first)),
        // The impulse-equivalent time needs the singular level, fitted from averages that
        // wander by O(1e-2) on the nearly flat singular direction: on manipulator3 it scatters
        // by ±2.5e-3 over N = 50 … 800 where the quadratic approach stays within 2.1e-3.
        (ArcKind::Singular, ArcKind::Bang) => {
            let points: Vec<usize> = (b_first..series.averages.len())
                .take(settings.junction_fit_points)
                .collect();
            quadratic_approach(series, &points)
        }
        (ArcKind::Bang, ArcKind::Singular) => {
            let points: Vec<usize> = (0..=a_last)
                .rev()
                .take(settings.junction_fit_points)
                .collect();
            quadratic_approach(series, &points)
        }
        _ => None,
    };
    match estimate {
        Some(t) if window(t) => t,
        _ => fallback,
    }
}

/// The level of arc `arc` near its end at `toward_end` (`true`: its last intervals, else its
/// first): the bound on a bang arc; on a singular arc a straight line fitted to the interval
/// averages that lie at least `guard` intervals away from the junction.
fn arc_level(
    series: &ControlSeries,
    arc: &Arc,
    toward_end: bool,
    guard: usize,
    points: usize,
) -> Option<(f64, f64)> {
    if let Some(bound) = arc.bound {
        return Some((bound, 0.0));
    }
    let (first, last) = arc.intervals;
    let indices: Vec<usize> = if toward_end {
        (first..=last).rev().skip(guard).take(points).collect()
    } else {
        (first..=last).skip(guard).take(points).collect()
    };
    if indices.len() < 2 {
        return None;
    }
    let xs: Vec<f64> = indices.iter().map(|&k| series.midpoint_times[k]).collect();
    let ys: Vec<f64> = indices.iter().map(|&k| series.averages[k]).collect();
    // All at one time: the level alone.
    Some(line_fit(&xs, &ys).unwrap_or((ys.iter().sum::<f64>() / ys.len() as f64, 0.0)))
}

/// The impulse-equivalent junction time: the step from arc `a`'s level to arc `b`'s that has
/// the same control integral `∫u dt = Σ h ū` over a window around the transition as the
/// discrete control. The trapezoid dynamics see the control only through that integral, so
/// the estimate does not carry the half-interval bias of locating the transition by its
/// labels or by the zero of νᵏ evaluated from smeared costates. On a singular arc the level
/// is the straight line `α + βt` fitted to the arc's averages outside the window; then
/// `F(t_e) = ∫_{t_i}^{t_e} (α + βt) dt + ∫_{t_e}^{t_j} u_b dt - Σ h ū = 0` is solved by
/// Newton's method (`F' = u_a(t_e) - u_b(t_e)`).
fn impulse_equivalent(
    series: &ControlSeries,
    a: &Arc,
    b: &Arc,
    settings: &ArcSettings,
) -> Option<f64> {
    let guard = settings.junction_guard_intervals;
    let fit = settings.junction_fit_points;
    let (a_first, a_last) = a.intervals;
    let (b_first, b_last) = b.intervals;
    // The window: the transition plus `guard` intervals of each arc (the whole arc if shorter).
    let lo = a_last.saturating_sub(guard).max(a_first);
    let hi = (b_first + guard).min(b_last);
    let (ua, sa) = arc_level(series, a, true, guard + 1, fit)?;
    let (ub, sb) = arc_level(series, b, false, guard + 1, fit)?;
    let nodes = &series.node_times;
    let (t_i, t_j) = (nodes[lo], nodes[hi + 1]);
    let integral: f64 = (lo..=hi)
        .map(|k| (nodes[k + 1] - nodes[k]) * series.averages[k])
        .sum();
    let line = |c: f64, s: f64, t0: f64, t1: f64| c * (t1 - t0) + 0.5 * s * (t1 * t1 - t0 * t0);
    let residual = |t: f64| line(ua, sa, t_i, t) + line(ub, sb, t, t_j) - integral;
    let mut t = 0.5 * (nodes[a_last + 1] + nodes[b_first]);
    for _ in 0..20 {
        let slope = (ua + sa * t) - (ub + sb * t);
        if slope.abs() < 1e-12 * (1.0 + ua.abs() + ub.abs()) {
            return None;
        }
        let step = residual(t) / slope;
        t -= step;
        if step.abs() <= 1e-14 * (1.0 + t.abs()) {
            break;
        }
    }
    (t.is_finite() && t >= t_i && t <= t_j).then_some(t)
}

/// The zero of νᵏ between the last midpoint of one bang arc and the first of the next.
fn sign_change(series: &ControlSeries, a_last: usize, b_first: usize) -> Option<f64> {
    let (t, s) = (&series.midpoint_times, &series.switching);
    let lo = a_last.saturating_sub(1);
    let hi = (b_first + 1).min(s.len() - 1);
    for k in lo..hi {
        if s[k] == 0.0 {
            return Some(t[k]);
        }
        if s[k] * s[k + 1] < 0.0 {
            return Some(t[k] + (t[k + 1] - t[k]) * s[k] / (s[k] - s[k + 1]));
        }
    }
    None
}

/// Fits `sqrt|νᵏ| = c (t - t_e)` by least squares over the midpoints `points` (a straight
/// line `α + β t`) and returns `t_e = -α/β`.
fn quadratic_approach(series: &ControlSeries, points: &[usize]) -> Option<f64> {
    if points.len() < 3 {
        return None;
    }
    let xs: Vec<f64> = points.iter().map(|&k| series.midpoint_times[k]).collect();
    let ys: Vec<f64> = points
        .iter()
        .map(|&k| series.switching[k].abs().sqrt())
        .collect();
    let (alpha, beta) = line_fit(&xs, &ys).filter(|&(_, b)| b != 0.0)?;
    let t = -alpha / beta;
    t.is_finite().then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(averages: Vec<f64>, switching: Vec<f64>, entry: ControlEntry) -> ControlSeries {
        let n = averages.len();
        let node_times: Vec<f64> = (0..=n).map(|k| k as f64 / n as f64).collect();
        ControlSeries {
            midpoint_times: node_times.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect(),
            node_times,
            averages,
            switching,
            lower: -1.0,
            upper: 1.0,
            entry,
        }
    }

    #[test]
    fn bang_bang_switch_from_the_control_integral_and_the_zero_of_the_switching_function() {
        // ν = 0.28 - t: upper until 0.28, lower after; the jump sits inside interval 5 of 20
        // ([0.25, 0.3]), whose average 0.2 = (0.03 - 0.02)/0.05 carries the same time.
        let n = 20;
        let t: Vec<f64> = (0..n).map(|k| (k as f64 + 0.5) / n as f64).collect();
        let averages = t
            .iter()
            .enumerate()
            .map(|(k, _)| match k {
                0..=4 => 1.0,
                5 => 0.2,
                _ => -1.0,
            })
            .collect();
        let s = series(
            averages,
            t.iter().map(|t| 0.28 - t).collect(),
            ControlEntry::Affine,
        );
        let arcs = classify(&s, &ArcSettings::default());
        assert_eq!(arcs.len(), 2);
        assert_eq!((arcs[0].kind, arcs[0].bound), (ArcKind::Bang, Some(1.0)));
        assert_eq!((arcs[1].kind, arcs[1].bound), (ArcKind::Bang, Some(-1.0)));
        assert!((arcs[0].end - 0.28).abs() < 1e-12, "{}", arcs[0].end);
        assert_eq!(
            sign_change(&s, 4, 6).map(|t| (t - 0.28).abs() < 1e-12),
            Some(true)
        );
        assert_eq!((arcs[0].start, arcs[1].end), (0.0, 1.0));
    }

    #[test]
    fn singular_then_bang_junction_from_the_quadratic_approach() {
        // Singular (u = 0.1, ν = 0) on [0, 0.42], then upper with ν = 2 (t - 0.42)².
        let n = 50;
        let t: Vec<f64> = (0..n).map(|k| (k as f64 + 0.5) / n as f64).collect();
        let averages = t
            .iter()
            .map(|&t| if t < 0.42 { 0.1 } else { 1.0 })
            .collect();
        let switching = t
            .iter()
            .map(|&t| {
                if t < 0.42 {
                    0.0
                } else {
                    2.0 * (t - 0.42) * (t - 0.42)
                }
            })
            .collect();
        let s = series(averages, switching, ControlEntry::Affine);
        let arcs = classify(&s, &ArcSettings::default());
        assert_eq!(arcs.len(), 2);
        assert_eq!(arcs[0].kind, ArcKind::Singular);
        assert_eq!(arcs[1].bound, Some(1.0));
        assert!((arcs[0].end - 0.42).abs() < 1e-9, "{}", arcs[0].end);
    }

    #[test]
    fn nonlinear_control_inside_its_bounds_is_interior_not_singular() {
        let n = 30;
        let averages = (0..n).map(|k| -0.5 + k as f64 / n as f64).collect();
        let s = series(averages, vec![0.0; n], ControlEntry::Nonlinear);
        let arcs = classify(&s, &ArcSettings::default());
        assert_eq!(arcs.len(), 1);
        assert_eq!(arcs[0].kind, ArcKind::Interior);
        assert_eq!((arcs[0].start, arcs[0].end), (0.0, 1.0));
    }

    #[test]
    fn a_switch_smeared_over_many_intervals_of_a_fine_mesh_is_a_transition() {
        // 1000 intervals; the jump from +1 to -1 takes 8 of them (0.8 % of the horizon).
        let mut averages = vec![1.0; 500];
        averages.extend((0..8).map(|k| 0.8 - 0.2 * k as f64));
        averages.extend(vec![-1.0; 492]);
        let switching: Vec<f64> = (0..1000).map(|k| 504.0 - k as f64).collect();
        let s = series(averages, switching, ControlEntry::Affine);
        let arcs = classify(&s, &ArcSettings::default());
        assert_eq!(arcs.len(), 2, "{arcs:?}");
        assert!((arcs[0].end - 0.504).abs() < 2e-3, "{}", arcs[0].end);
        // A long inside run between opposite bounds is still an arc.
        let mut averages = vec![1.0; 400];
        averages.extend(vec![0.0; 200]);
        averages.extend(vec![-1.0; 400]);
        let s = series(averages, vec![0.0; 1000], ControlEntry::Affine);
        assert_eq!(classify(&s, &ArcSettings::default()).len(), 3);
    }

    #[test]
    fn a_short_excursion_inside_the_bounds_is_a_transition() {
        let mut averages = vec![1.0; 10];
        averages.extend(vec![0.0; 2]);
        averages.extend(vec![-1.0; 10]);
        let switching: Vec<f64> = (0..22).map(|k| 11.0 - k as f64).collect();
        let s = series(averages, switching, ControlEntry::Affine);
        let arcs = classify(&s, &ArcSettings::default());
        assert_eq!(arcs.len(), 2, "{arcs:?}");
    }
}
