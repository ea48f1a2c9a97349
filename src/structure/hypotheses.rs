//! Readings of the structure other than the classification's, where the direct solution is
//! ambiguous (docs/numerics.md §5b).
//!
//! The classification reads each control from interval averages, and a few intervals can
//! mean two things:
//!
//! * **a run inside the ball of a norm group** between two saturated arcs: a singular
//!   arc or coast (`ν_g ≡ 0`), or a fast turn of a saturated control, `u = F ν_g/‖ν_g‖`, where
//!   `‖ν_g‖` dips but does not vanish and the direction turns quickly (the interval average of
//!   a turning unit vector is shorter than 1). The fast turn is the more plausible reading
//!   when the group cannot be singular at all (its singular analysis found no law, as for a
//!   double integrator, where `ν ≡ 0` forces `H = λ0 ≠ 0`) or when the direct costates keep
//!   `‖ν_g‖` above `switching_tolerance` of its maximum on the run (then a run of any length
//!   is a candidate; without that evidence only one shorter than `fast_turn_fraction` of the
//!   horizon);
//! * **a very short arc** of a control, shorter than `short_arc_intervals` of the mesh's
//!   largest intervals: an arc, or a feature of the mesh (a switch smeared over two
//!   intervals). Read without it, its neighbours meet in its middle (or merge when they are
//!   the same arc).
//!
//! [`hypotheses`] lists the readings in order of plausibility: the fast turns that the
//! evidence favours, the reading as classified, then the other alternatives (each feature
//! alone and all of a kind together). The polish tries them in that order and the
//! certificate decides (`pipeline::polish`).

use super::arcs::{Arc, ArcKind};
use super::{ControlStructure, StructureAnalysis, StructureSettings};
use crate::direct::{at_least_one, positive, InvalidSetting};
use crate::numbers::Shown;
use crate::pmp::PontryaginSystem;
use crate::problem::Problem;
use serde::{Deserialize, Serialize};

/// Thresholds of the alternative readings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HypothesisSettings {
    /// A run inside the ball of a norm group between two saturated arcs, no longer than this
    /// fraction of the horizon, may be a fast turn (a longer one only where the evidence
    /// favours the turn: the group cannot be singular, or `‖ν_g‖` stays clear of 0 on it).
    pub fast_turn_fraction: f64,
    /// An arc shorter than this many of the mesh's largest intervals may be a feature of the
    /// mesh.
    pub short_arc_intervals: f64,
    /// Readings polished at most, the classification's included.
    pub max_readings: usize,
    /// When no reading is certified and a shooting did not converge or the structure has a
    /// feature near the mesh's resolution, the direct stage is solved on 2N and its readings
    /// are polished too.
    pub refine_on_failure: bool,
}

impl Default for HypothesisSettings {
    fn default() -> HypothesisSettings {
        HypothesisSettings {
            fast_turn_fraction: 0.1,
            short_arc_intervals: 2.0,
            max_readings: 6,
            refine_on_failure: true,
        }
    }
}

impl HypothesisSettings {
    /// Checks the settings; the error names the field.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        positive(
            "structure.hypotheses.fast_turn_fraction",
            self.fast_turn_fraction,
        )?;
        if self.fast_turn_fraction > 1.0 {
            return Err(InvalidSetting {
                name: "structure.hypotheses.fast_turn_fraction".into(),
                value: self.fast_turn_fraction.shown(),
                requirement: "at most 1 (a fraction of the horizon)".into(),
            });
        }
        let short = self.short_arc_intervals;
        positive("structure.hypotheses.short_arc_intervals", short)?;
        if short > 1e3 {
            return Err(InvalidSetting {
                name: "structure.hypotheses.short_arc_intervals".into(),
                value: short.shown(),
                requirement: "at most 1000 intervals".into(),
            });
        }
        at_least_one("structure.hypotheses.max_readings", self.max_readings)?;
        if self.max_readings > 64 {
            return Err(InvalidSetting {
                name: "structure.hypotheses.max_readings".into(),
                value: self.max_readings.shown(),
                requirement: "at most 64".into(),
            });
        }
        Ok(())
    }
}

/// What a reading changes in the classification.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Reading {
    /// The arcs as classified.
    AsClassified,
    /// Runs inside the ball of norm groups read as fast turns of a saturated control.
    FastTurns {
        /// The groups' names and the runs `[start, end]`.
        runs: Vec<(String, f64, f64)>,
    },
    /// Short arcs left out as features of the mesh.
    WithoutShortArcs {
        /// The controls' names, the arcs' labels and `[start, end]`.
        arcs: Vec<(String, String, f64, f64)>,
    },
}

impl Reading {
    /// In words.
    pub fn describe(&self) -> String {
        let span = |a: f64, b: f64| {
            format!(
                "[{a_fixed}, {b_fixed}]",
                a_fixed = crate::numbers::Fixed(a, 6),
                b_fixed = crate::numbers::Fixed(b, 6)
            )
        };
        match self {
            Reading::AsClassified => "the arcs as classified".into(),
            Reading::FastTurns { runs } => {
                let list: Vec<String> = (runs.iter())
                    .map(|(g, a, b)| format!("{g} on {}", span(*a, *b)))
                    .collect();
                format!(
                    "fast turn of the saturated control, not an arc inside the ball: {}",
                    list.join(", ")
                )
            }
            Reading::WithoutShortArcs { arcs } => {
                let list: Vec<String> = (arcs.iter())
                    .map(|(c, label, a, b)| format!("{label} of {c} on {}", span(*a, *b)))
                    .collect();
                format!("without the short arc(s) {}", list.join(", "))
            }
        }
    }
}

/// One reading: what it changes and the arcs of every control under it.
#[derive(Clone, Debug)]
pub struct Hypothesis {
    /// What it changes.
    pub reading: Reading,
    /// Every control's arcs.
    pub controls: Vec<ControlStructure>,
}

/// A candidate change: the controls it rewrites (index, new arcs) and what it is.
struct Change {
    arcs: Vec<(usize, Vec<Arc>)>,
    fast_turn: Option<(String, f64, f64)>,
    short_arc: Option<(String, String, f64, f64)>,
    /// Whether the evidence favours it over the classification.
    favoured: bool,
}

/// The readings of `analysis` in order of plausibility, the classification's among them, at
/// most `settings.hypotheses.max_readings`.
pub fn hypotheses(
    problem: &Problem,
    system: &PontryaginSystem,
    analysis: &StructureAnalysis,
    settings: &StructureSettings,
) -> Vec<Hypothesis> {
    let h = &settings.hypotheses;
    let turns = fast_turns(problem, system, analysis, settings);
    let shorts = short_arcs(problem, analysis, h);
    let mut out = Vec::new();
    let (favoured, other): (Vec<&Change>, Vec<&Change>) = turns.iter().partition(|c| c.favoured);
    push_combined(&mut out, analysis, &favoured);
    for c in favoured.iter().filter(|_| favoured.len() > 1) {
        push_combined(&mut out, analysis, &[c]);
    }
    out.push(Hypothesis {
        reading: Reading::AsClassified,
        controls: analysis.controls.clone(),
    });
    let others: Vec<&Change> = other.into_iter().chain(&shorts).collect();
    let (turn_others, short_others): (Vec<&Change>, Vec<&Change>) =
        others.into_iter().partition(|c| c.fast_turn.is_some());
    for group in [turn_others, short_others] {
        push_combined(&mut out, analysis, &group);
        for c in group.iter().filter(|_| group.len() > 1) {
            push_combined(&mut out, analysis, &[c]);
        }
    }
    out.truncate(h.max_readings);
    out
}

/// The reading with every change of `changes` applied (nothing when there is none; changes
/// to the same control are applied in order of their start).
fn push_combined(out: &mut Vec<Hypothesis>, analysis: &StructureAnalysis, changes: &[&Change]) {
    if changes.is_empty() {
        return;
    }
    let mut controls = analysis.controls.clone();
    for change in changes {
        for (j, arcs) in &change.arcs {
            controls[*j].arcs = merge_rewrite(&controls[*j].arcs, arcs);
            controls[*j].switching_times =
                controls[*j].arcs.iter().skip(1).map(|a| a.start).collect();
        }
    }
    let reading = match changes[0].fast_turn.is_some() {
        true => Reading::FastTurns {
            runs: changes.iter().filter_map(|c| c.fast_turn.clone()).collect(),
        },
        false => Reading::WithoutShortArcs {
            arcs: changes.iter().filter_map(|c| c.short_arc.clone()).collect(),
        },
    };
    out.push(Hypothesis { reading, controls });
}

/// `current` with the span of `rewritten` replaced by it (`rewritten` is a change computed on
/// the classified arcs; earlier changes elsewhere in `current` stay).
fn merge_rewrite(current: &[Arc], rewritten: &[Arc]) -> Vec<Arc> {
    let (Some(first), Some(last)) = (rewritten.first(), rewritten.last()) else {
        return current.to_vec();
    };
    let mut out: Vec<Arc> = current
        .iter()
        .filter(|a| a.end <= first.start)
        .cloned()
        .collect();
    out.extend(rewritten.iter().cloned());
    out.extend(current.iter().filter(|a| a.start >= last.end).cloned());
    out
}

/// Runs inside the ball of each norm group between two saturated arcs, short enough to be
/// fast turns: each rewritten as one saturated arc over the three.
fn fast_turns(
    problem: &Problem,
    system: &PontryaginSystem,
    analysis: &StructureAnalysis,
    settings: &StructureSettings,
) -> Vec<Change> {
    let horizon = analysis.costates.node_times.last().copied().unwrap_or(0.0);
    let mut out = Vec::new();
    for (g, group) in problem.norm_groups.iter().enumerate() {
        let Some(&lead) = group.controls.first() else {
            continue;
        };
        let arcs = &analysis.controls[lead].arcs;
        let can_be_singular = system
            .group_singular
            .get(g)
            .is_some_and(|a| a.arc().is_some());
        for i in 1..arcs.len().saturating_sub(1) {
            let (before, run, after) = (&arcs[i - 1], &arcs[i], &arcs[i + 1]);
            let inside = matches!(run.kind, ArcKind::Singular | ArcKind::Coast);
            let between = before.kind == ArcKind::Saturated && after.kind == ArcKind::Saturated;
            if !(inside && between) {
                continue;
            }
            // Evidence for a turn: the group cannot be singular, or the direct costates keep
            // ‖ν_g‖ clear of 0 on the run; a short run is a candidate whatever the evidence.
            let dip = group_dip(analysis, &group.controls, run.intervals);
            let favoured = !can_be_singular || dip > settings.switching_tolerance;
            let short = run.end - run.start <= settings.hypotheses.fast_turn_fraction * horizon;
            if !(favoured || short) {
                continue;
            }
            let merged = Arc {
                kind: ArcKind::Saturated,
                bound: None,
                start: before.start,
                end: after.end,
                intervals: (before.intervals.0, after.intervals.1),
                constraint: None,
            };
            out.push(Change {
                arcs: group
                    .controls
                    .iter()
                    .map(|&j| (j, vec![merged.clone()]))
                    .collect(),
                fast_turn: Some((group.name.clone(), run.start, run.end)),
                short_arc: None,
                favoured,
            });
        }
    }
    out
}

/// The smallest `‖ν_g‖` over the midpoints of `intervals` relative to its largest over the
/// horizon, from the direct costates.
fn group_dip(analysis: &StructureAnalysis, components: &[usize], intervals: (usize, usize)) -> f64 {
    let norm = |k: usize| {
        (components.iter())
            .map(|&j| analysis.midpoint_switching[j][k].powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let count = analysis.midpoint_switching.first().map_or(0, Vec::len);
    let largest = (0..count).map(norm).fold(0.0f64, f64::max);
    let smallest = (intervals.0..=intervals.1.min(count.saturating_sub(1)))
        .map(norm)
        .fold(f64::INFINITY, f64::min);
    match largest > 0.0 {
        true => smallest / largest,
        false => 0.0,
    }
}

/// Arcs of controls outside norm groups shorter than `short_arc_intervals` of the mesh's
/// largest intervals, each left out: its neighbours meet in its middle, or merge into one arc
/// when they are the same.
fn short_arcs(
    problem: &Problem,
    analysis: &StructureAnalysis,
    h: &HypothesisSettings,
) -> Vec<Change> {
    let times = &analysis.costates.node_times;
    let widest = times.windows(2).map(|w| w[1] - w[0]).fold(0.0f64, f64::max);
    let mut out = Vec::new();
    for (j, control) in analysis.controls.iter().enumerate() {
        if problem.norm_groups.iter().any(|g| g.controls.contains(&j)) {
            continue;
        }
        let arcs = &control.arcs;
        for i in 0..arcs.len() {
            let arc = &arcs[i];
            if arcs.len() < 2 || arc.end - arc.start >= h.short_arc_intervals * widest {
                continue;
            }
            out.push(Change {
                arcs: vec![(j, without(arcs, i))],
                fast_turn: None,
                short_arc: Some((
                    control.name.clone(),
                    super::arc_label(arc.kind.name(), arc.bound),
                    arc.start,
                    arc.end,
                )),
                favoured: false,
            });
        }
    }
    out
}

/// The arcs around `arcs[i]` with it left out (the whole arc list when it is the only one).
fn without(arcs: &[Arc], i: usize) -> Vec<Arc> {
    let (lo, hi) = (i.saturating_sub(1), (i + 1).min(arcs.len() - 1));
    let removed = &arcs[i];
    let mut span: Vec<Arc> = arcs[lo..=hi].to_vec();
    let at = i - lo;
    span.remove(at);
    match (at, span.len()) {
        (_, 0) => return arcs.to_vec(),
        (0, _) => span[0].start = removed.start,
        (k, _) if k == span.len() => span[k - 1].end = removed.end,
        (k, _) => {
            let (a, b) = (&span[k - 1], &span[k]);
            if a.kind == b.kind && a.bound == b.bound {
                let merged = Arc {
                    end: b.end,
                    intervals: (a.intervals.0, b.intervals.1),
                    ..a.clone()
                };
                span.splice(k - 1..=k, [merged]);
            } else {
                let middle = 0.5 * (removed.start + removed.end);
                span[k - 1].end = middle;
                span[k].start = middle;
            }
        }
    }
    span
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arc(kind: ArcKind, bound: Option<f64>, start: f64, end: f64) -> Arc {
        Arc {
            kind,
            bound,
            start,
            end,
            intervals: (0, 0),
            constraint: None,
        }
    }

    #[test]
    fn a_short_arc_left_out_joins_or_splits_its_neighbours() {
        let up = |a, b| arc(ArcKind::Bang, Some(1.0), a, b);
        let down = |a, b| arc(ArcKind::Bang, Some(-1.0), a, b);
        // Between two arcs at the same bound: one arc.
        let arcs = [up(0.0, 1.0), down(1.0, 1.05), up(1.05, 2.0)];
        let out = without(&arcs, 1);
        assert_eq!(out.len(), 1);
        assert_eq!((out[0].start, out[0].end), (0.0, 2.0));
        // Between different arcs: they meet in its middle.
        let arcs = [
            up(0.0, 1.0),
            arc(ArcKind::Singular, None, 1.0, 1.1),
            down(1.1, 2.0),
        ];
        let out = without(&arcs, 1);
        assert_eq!(out.len(), 2);
        assert!((out[0].end - 1.05).abs() < 1e-15 && (out[1].start - 1.05).abs() < 1e-15);
        // The first arc: the next one starts at 0.
        let out = without(&arcs[..2], 0);
        assert_eq!((out[0].start, out[0].end), (0.0, 1.1));
        // The last: the one before ends at T.
        let out = without(&arcs[1..], 1);
        assert_eq!((out[0].start, out[0].end), (1.0, 2.0));
    }

    #[test]
    fn a_rewrite_replaces_only_its_span() {
        let s = |a, b| arc(ArcKind::Saturated, None, a, b);
        let current = [
            s(0.0, 1.0),
            arc(ArcKind::Singular, None, 1.0, 1.1),
            s(1.1, 2.0),
            arc(ArcKind::Coast, None, 2.0, 3.0),
        ];
        let out = merge_rewrite(&current, &[s(0.0, 2.0)]);
        let spans: Vec<(f64, f64)> = out.iter().map(|a| (a.start, a.end)).collect();
        assert_eq!(spans, vec![(0.0, 2.0), (2.0, 3.0)]);
    }

    #[test]
    fn settings_out_of_range_are_named() {
        assert!(HypothesisSettings::default().validate().is_ok());
        let bad = HypothesisSettings {
            max_readings: 0,
            ..Default::default()
        };
        assert_eq!(
            bad.validate().unwrap_err().name,
            "structure.hypotheses.max_readings"
        );
        let bad = HypothesisSettings {
            fast_turn_fraction: 2.0,
            ..Default::default()
        };
        assert_eq!(
            bad.validate().unwrap_err().name,
            "structure.hypotheses.fast_turn_fraction"
        );
    }
}
