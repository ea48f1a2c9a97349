//! Decimation of a series in pixel space, so that a figure's size follows its pixels and not
//! the number of nodes of the solution it draws.
//!
//! A polyline with many points per pixel column draws, in that column, a vertical stroke from
//! the lowest to the highest point it visits, joined to the neighbouring columns at its first
//! and last point. Keeping, of every run of consecutive points in one column, the first, the
//! lowest, the highest and the last (in the order they occur) draws the same pixels: the
//! extremes of a bang arc, the jump at a switching time and a spike of one node all stay
//! visible, and a curve monotone in x keeps at most four points per column whatever its
//! length. Markers are drawn where they are at least a pixel from the last one kept
//! (Chebyshev distance): a marker closer than that lands on the one drawn before it. A `None`
//! (a point that cannot be drawn) breaks the line and is kept.

/// Width of a pixel column in the SVG's user units (one unit is one pixel).
const COLUMN: f64 = 1.0;

/// The points of a polyline in pixel coordinates, reduced to at most four per run of
/// consecutive points in one pixel column: first, lowest, highest, last, in their order.
pub fn decimate_line(points: &[Option<(f64, f64)>]) -> Vec<Option<(f64, f64)>> {
    let mut out = Vec::new();
    let mut run: Vec<(f64, f64)> = Vec::new();
    let mut column = None;
    for p in points {
        match *p {
            Some((x, y)) => {
                let c = (x / COLUMN).floor();
                if column != Some(c) {
                    flush_run(&mut run, &mut out);
                    column = Some(c);
                }
                run.push((x, y));
            }
            None => {
                flush_run(&mut run, &mut out);
                column = None;
                out.push(None);
            }
        }
    }
    flush_run(&mut run, &mut out);
    out
}

/// Appends the first, lowest, highest and last point of `run` (each once, in the order they
/// occur) to `out` and empties `run`.
fn flush_run(run: &mut Vec<(f64, f64)>, out: &mut Vec<Option<(f64, f64)>>) {
    if run.is_empty() {
        return;
    }
    let (mut low, mut high) = (0, 0);
    for (k, p) in run.iter().enumerate() {
        if p.1 < run[low].1 {
            low = k;
        }
        if p.1 > run[high].1 {
            high = k;
        }
    }
    let mut kept = [0, low, high, run.len() - 1];
    kept.sort_unstable();
    let mut last = None;
    for k in kept {
        if last != Some(k) {
            out.push(Some(run[k]));
            last = Some(k);
        }
    }
    run.clear();
}

/// The markers worth drawing: each at least a pixel (Chebyshev distance) from the last one
/// kept; the first and last drawable points always.
pub fn decimate_markers(points: &[Option<(f64, f64)>]) -> Vec<(f64, f64)> {
    let drawable: Vec<(f64, f64)> = points.iter().flatten().copied().collect();
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (k, &(x, y)) in drawable.iter().enumerate() {
        let far = match out.last() {
            None => true,
            Some(&(a, b)) => (x - a).abs().max((y - b).abs()) >= COLUMN,
        };
        if far || (k + 1 == drawable.len() && out.last() != Some(&(x, y))) {
            out.push((x, y));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A million nodes of a bang-bang control over 700 pixels, with a one-node spike.
    fn dense() -> Vec<Option<(f64, f64)>> {
        let n = 1_000_000;
        (0..n)
            .map(|k| {
                let x = 50.0 + 700.0 * k as f64 / (n - 1) as f64;
                let y = match k {
                    500_123 => -40.0,
                    k if k < 300_000 => 100.0,
                    _ => 300.0 + (k as f64 * 1e-3).sin(),
                };
                Some((x, y))
            })
            .collect()
    }

    #[test]
    fn a_line_keeps_at_most_four_points_per_column_and_its_extremes() {
        let points = dense();
        let kept = decimate_line(&points);
        assert!(kept.len() <= 4 * 701, "{} points kept", kept.len());
        let ys: Vec<f64> = kept.iter().flatten().map(|p| p.1).collect();
        // The spike, the switch and both ends survive.
        assert!(ys.contains(&-40.0));
        assert!(ys.contains(&100.0) && ys.iter().any(|&y| y > 300.9));
        assert_eq!(kept.first(), points.first());
        assert_eq!(kept.last(), points.last());
        // The extremes of the whole series are those of the kept points.
        let max = |v: &mut dyn Iterator<Item = f64>| v.fold(f64::MIN, f64::max);
        let all = max(&mut points.iter().flatten().map(|p| p.1));
        assert_eq!(max(&mut ys.iter().copied()), all);
    }

    #[test]
    fn breaks_are_kept_and_short_lines_unchanged() {
        let points = vec![Some((1.5, 2.0)), None, Some((3.2, 1.0)), Some((9.0, 4.0))];
        assert_eq!(decimate_line(&points), points);
        assert!(decimate_line(&[]).is_empty());
    }

    #[test]
    fn markers_closer_than_a_pixel_are_dropped() {
        let kept = decimate_markers(&dense());
        // 700 pixels across, a jump of 200 and a spike of 340 and back, the sine's pixel.
        assert!(kept.len() < 2_000, "{} markers kept", kept.len());
        assert!(kept.iter().any(|p| p.1 == -40.0));
        assert_eq!(kept.last().unwrap().0, 750.0);
        let sparse = vec![Some((0.0, 0.0)), Some((5.0, 0.0)), None, Some((5.0, 9.0))];
        assert_eq!(decimate_markers(&sparse).len(), 3);
    }
}
