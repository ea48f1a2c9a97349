//! The least-squares straight line: `y ≈ a + b x` minimising `Σ (yᵢ - a - b xᵢ)²`, by
//! `b = Σ (xᵢ - x̄)(yᵢ - ȳ) / Σ (xᵢ - x̄)²` and `a = ȳ - b x̄`. The one fit of the crate (the
//! level and slope of a control at a junction, the quadratic approach of a switching
//! function, convergence orders and time exponents); and the median of a list (benchmark
//! times, the level of a control on an arc).

/// `(a, b)` of the line through the pairs `(xs[i], ys[i])`; `None` with fewer than two pairs
/// or no spread in `x`.
pub fn line_fit(xs: &[f64], ys: &[f64]) -> Option<(f64, f64)> {
    let m = xs.len().min(ys.len());
    if m < 2 {
        return None;
    }
    let (xs, ys) = (&xs[..m], &ys[..m]);
    let count = m as f64;
    let mx = xs.iter().sum::<f64>() / count;
    let my = ys.iter().sum::<f64>() / count;
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| {
        let b = sxy / sxx;
        (my - b * mx, b)
    })
}

/// Median of a non-empty list (NaN for an empty one).
pub fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_line_is_recovered_and_degenerate_data_refused() {
        let xs = [0.0, 1.0, 2.0, 4.0];
        let ys: Vec<f64> = xs.iter().map(|x| 3.0 - 0.5 * x).collect();
        let (a, b) = line_fit(&xs, &ys).unwrap();
        assert!((a - 3.0).abs() < 1e-15 && (b + 0.5).abs() < 1e-15);
        assert_eq!(line_fit(&[1.0], &[2.0]), None);
        assert_eq!(line_fit(&[1.0, 1.0], &[2.0, 3.0]), None);
    }
}
