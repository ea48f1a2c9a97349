//! Arc classification of a norm-bounded group of controls (docs/numerics.md §16).

use super::arcs::{Arc, ArcKind, ArcSettings};

/// Classifies a norm-bounded group into arcs covering `[0, T]` from the interval averages of
/// its norm, `‖ū_{g,k+½}‖ / F` (`relative_norms`): runs within `bound_tolerance` of 1 are
/// saturated arcs, runs within it of 0 coasts, the others singular arcs (`ν_g ≡ 0`), their
/// junctions the nodes between the runs. A run shorter than `transition_fraction` of the
/// horizon or than `singular_min_intervals` intervals between two saturated runs is where ν_g
/// passes through 0 and the direction turns over (the interval average of two opposite
/// directions is short): a junction of two saturated arcs at its middle. `node_times` are
/// `t_0 … t_N`.
pub fn classify_norm(
    node_times: &[f64],
    relative_norms: &[f64],
    settings: &ArcSettings,
) -> Vec<Arc> {
    let kinds: Vec<ArcKind> = relative_norms
        .iter()
        .map(|&r| match r {
            r if r >= 1.0 - settings.bound_tolerance => ArcKind::Saturated,
            r if r <= settings.bound_tolerance => ArcKind::Coast,
            _ => ArcKind::Singular,
        })
        .collect();
    let horizon = node_times.last().copied().unwrap_or(0.0) - node_times[0];
    // Runs of equal kind: (kind, first interval, one past the last).
    let mut runs: Vec<(ArcKind, usize, usize)> = Vec::new();
    for (k, &kind) in kinds.iter().enumerate() {
        match runs.last_mut() {
            Some(run) if run.0 == kind => run.2 = k + 1,
            _ => runs.push((kind, k, k + 1)),
        }
    }
    let mut arcs: Vec<Arc> = Vec::new();
    let mut i = 0;
    while i < runs.len() {
        let (kind, first, end) = runs[i];
        let flip = kind != ArcKind::Saturated
            && i > 0
            && i + 1 < runs.len()
            && runs[i - 1].0 == ArcKind::Saturated
            && runs[i + 1].0 == ArcKind::Saturated
            && (end - first < settings.singular_min_intervals
                || node_times[end] - node_times[first] < settings.transition_fraction * horizon);
        if flip {
            // The direction turns over where ν_g passes through 0: a junction of two saturated
            // arcs in the middle of the short run.
            let junction = 0.5 * (node_times[first] + node_times[end]);
            if let Some(previous) = arcs.last_mut() {
                previous.end = junction;
            }
            let (_, _, next_end) = runs[i + 1];
            arcs.push(Arc {
                kind: ArcKind::Saturated,
                bound: None,
                start: junction,
                end: node_times[next_end],
                intervals: (first, next_end - 1),
            });
            i += 2;
            continue;
        }
        arcs.push(Arc {
            kind,
            bound: None,
            start: node_times[first],
            end: node_times[end],
            intervals: (first, end - 1),
        });
        i += 1;
    }
    arcs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_norm_group_has_saturated_coast_and_singular_runs_and_turns_over_between_saturated_ones() {
        let times: Vec<f64> = (0..=20).map(|k| k as f64 * 0.1).collect();
        // Saturated, one short interval where the direction turns over, saturated, a long coast.
        let mut norms = vec![1.0; 8];
        norms.push(0.3);
        norms.extend(vec![1.0; 5]);
        norms.extend(vec![0.0; 6]);
        let arcs = classify_norm(&times, &norms, &ArcSettings::default());
        let kinds: Vec<ArcKind> = arcs.iter().map(|a| a.kind).collect();
        assert_eq!(
            kinds,
            vec![ArcKind::Saturated, ArcKind::Saturated, ArcKind::Coast]
        );
        assert!((arcs[0].end - 0.85).abs() < 1e-12 && (arcs[1].start - 0.85).abs() < 1e-12);
        assert!((arcs[2].start - 1.4).abs() < 1e-12 && (arcs[2].end - 2.0).abs() < 1e-12);
        // A long run inside the ball is a singular arc.
        let norms = [vec![1.0; 5], vec![0.5; 10], vec![1.0; 5]].concat();
        let kinds: Vec<ArcKind> = classify_norm(&times, &norms, &ArcSettings::default())
            .iter()
            .map(|a| a.kind)
            .collect();
        assert_eq!(
            kinds,
            vec![ArcKind::Saturated, ArcKind::Singular, ArcKind::Saturated]
        );
    }
}
