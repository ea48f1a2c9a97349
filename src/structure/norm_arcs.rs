//! Arc classification of a norm-bounded group of controls (docs/numerics.md §16).

use super::arcs::{Arc, ArcKind, ArcSettings};
use crate::fit::median;

/// Classifies a norm-bounded group into arcs covering `[0, T]` from the interval averages of
/// its controls relative to its bound, `ū_{g,k+½} / F` (`averages`), and their norms: runs within `bound_tolerance` of 1 are
/// saturated arcs, the runs between them arcs inside the ball, where `ν_g ≡ 0`: a coast when
/// the median of the run's norms is within `bound_tolerance` of 0, a singular arc otherwise.
/// The median, not each interval, decides because the discrete control leaves and rejoins the
/// sphere over a few intervals at a junction (a short ramp of small norms that is neither).
/// A run shorter than `transition_fraction` of the horizon or than `singular_min_intervals`
/// intervals between two saturated runs is where ν_g passes through 0 and the direction turns
/// over (the interval average of two opposite directions is short): a junction of two
/// saturated arcs at its middle. `node_times` are `t_0 … t_N`.
pub fn classify_norm(
    node_times: &[f64],
    averages: &[Vec<f64>],
    settings: &ArcSettings,
) -> Vec<Arc> {
    let relative_norms: Vec<f64> = (averages.iter())
        .map(|u| u.iter().map(|v| v * v).sum::<f64>().sqrt())
        .collect();
    let relative_norms = &relative_norms[..];
    let kinds: Vec<ArcKind> = relative_norms
        .iter()
        .map(|&r| match r >= 1.0 - settings.bound_tolerance {
            true => ArcKind::Saturated,
            false => ArcKind::Singular,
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
                constraint: None,
            });
            i += 2;
            continue;
        }
        let kind = match kind {
            ArcKind::Singular
                if median(&relative_norms[first..end]) <= settings.bound_tolerance =>
            {
                ArcKind::Coast
            }
            other => other,
        };
        arcs.push(Arc {
            kind,
            bound: None,
            start: node_times[first],
            end: node_times[end],
            intervals: (first, end - 1),
            constraint: None,
        });
        i += 1;
    }
    let window = settings.transition_fraction * horizon;
    place_ball_junctions(&mut arcs, node_times, averages, window);
    arcs
}

/// Moves each junction of a saturated arc with an arc inside the ball to where the discrete
/// control is halfway from the saturated value `u_a` next to the junction to the inside arc's
/// (componentwise median) value `u_b`: `φ = (u − u_b)·(u_a − u_b)/‖u_a − u_b‖²` crosses 1/2.
/// The discrete control ramps between the two over a few intervals (the cost is nearly flat near
/// a singular arc and the ringing penalty prefers a ramp to a jump), and the junction of the
/// extremal lies near the ramp's middle, not where the norm leaves 1: at N = 400 on
/// `problems/norm_coast.toml` the norm leaves 1 at 0.4914 and φ crosses 1/2 at 0.5000 (the
/// junction is 0.5); on `problems/norm_singular.toml` the control passes through 0 on its way
/// from (0.6, 0.8) to −(0.3, 0.4), which the norm alone misplaces by 4e-3.
fn place_ball_junctions(arcs: &mut [Arc], node_times: &[f64], averages: &[Vec<f64>], window: f64) {
    let mid = |k: usize| 0.5 * (node_times[k] + node_times[k + 1]);
    for j in 1..arcs.len() {
        let (inside, saturated) = match (arcs[j - 1].kind, arcs[j].kind) {
            (ArcKind::Saturated, ArcKind::Coast | ArcKind::Singular) => {
                (j, arcs[j - 1].intervals.1)
            }
            (ArcKind::Coast | ArcKind::Singular, ArcKind::Saturated) => {
                (j - 1, arcs[j].intervals.0)
            }
            _ => continue,
        };
        let (a, b) = arcs[inside].intervals;
        let u_b: Vec<f64> = (0..averages[a].len())
            .map(|c| median(&(a..=b).map(|k| averages[k][c]).collect::<Vec<_>>()))
            .collect();
        let u_a = &averages[saturated];
        let gap: Vec<f64> = u_a.iter().zip(&u_b).map(|(x, y)| x - y).collect();
        let length = gap.iter().map(|g| g * g).sum::<f64>();
        if length <= 0.0 {
            continue;
        }
        let phi = |k: usize| {
            (averages[k].iter().zip(&u_b).zip(&gap))
                .map(|((u, ub), g)| (u - ub) * g)
                .sum::<f64>()
                / length
        };
        // The crossing nearest to the junction within `window` of it (a share of the horizon,
        // not a number of intervals: a junction-refined mesh resolves the ramp finely).
        let junction = arcs[j].start;
        let near = |k: usize| (mid(k) - junction).abs() <= window;
        let crossing = (0..averages.len().saturating_sub(1))
            .filter(|&k| near(k) || near(k + 1))
            .filter_map(|k| {
                let (p0, p1) = (phi(k), phi(k + 1));
                let crosses = (p0 - 0.5) * (p1 - 0.5) <= 0.0 && p0 != p1;
                crosses.then(|| mid(k) + (0.5 - p0) / (p1 - p0) * (mid(k + 1) - mid(k)))
            })
            .min_by(|a, b| (a - junction).abs().total_cmp(&(b - junction).abs()));
        if let Some(t) = crossing.filter(|t| *t > arcs[j - 1].start && *t < arcs[j].end) {
            arcs[j - 1].end = t;
            arcs[j].start = t;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Controls along one axis with the given relative norms.
    fn along(norms: &[f64]) -> Vec<Vec<f64>> {
        norms.iter().map(|&r| vec![r, 0.0]).collect()
    }

    #[test]
    fn a_norm_group_has_saturated_coast_and_singular_runs_and_turns_over_between_saturated_ones() {
        let times: Vec<f64> = (0..=20).map(|k| k as f64 * 0.1).collect();
        // Saturated, one short interval where the direction turns over, saturated, a long coast.
        let mut norms = vec![1.0; 8];
        norms.push(0.3);
        norms.extend(vec![1.0; 5]);
        norms.extend(vec![0.0; 6]);
        let arcs = classify_norm(&times, &along(&norms), &ArcSettings::default());
        let kinds: Vec<ArcKind> = arcs.iter().map(|a| a.kind).collect();
        assert_eq!(
            kinds,
            vec![ArcKind::Saturated, ArcKind::Saturated, ArcKind::Coast]
        );
        assert!((arcs[0].end - 0.85).abs() < 1e-12 && (arcs[1].start - 0.85).abs() < 1e-12);
        assert!((arcs[2].start - 1.4).abs() < 1e-12 && (arcs[2].end - 2.0).abs() < 1e-12);
        // A long run inside the ball is a singular arc.
        let norms = [vec![1.0; 5], vec![0.5; 10], vec![1.0; 5]].concat();
        let kinds: Vec<ArcKind> = classify_norm(&times, &along(&norms), &ArcSettings::default())
            .iter()
            .map(|a| a.kind)
            .collect();
        assert_eq!(
            kinds,
            vec![ArcKind::Saturated, ArcKind::Singular, ArcKind::Saturated]
        );
        // A coast entered and left over a ramp of small norms is one coast.
        let norms = [
            vec![1.0; 5],
            vec![0.24, 0.02, 1e-4],
            vec![0.0; 7],
            vec![2e-3, 8e-3],
            vec![1.0; 3],
        ]
        .concat();
        let arcs = classify_norm(&times, &along(&norms), &ArcSettings::default());
        let kinds: Vec<ArcKind> = arcs.iter().map(|a| a.kind).collect();
        assert_eq!(
            kinds,
            vec![ArcKind::Saturated, ArcKind::Coast, ArcKind::Saturated]
        );
        assert!((arcs[1].start - 0.5).abs() < 1e-12 && (arcs[1].end - 1.7).abs() < 1e-12);
    }
}
