//! Axes of the SVG figures: ranges from the data (decades on log axes), "nice" ticks
//! (1, 2, 5 × 10ᵏ), compact tick labels, and coordinates that never print as NaN or inf.

use super::Scale;
use std::fmt;

/// Linear data are clamped to this magnitude so spans stay finite.
pub(super) const BIG: f64 = 1e300;

/// A coordinate printed with at most two decimals, never `NaN`, `inf` or `-0`.
pub(super) struct N(pub(super) f64);

impl fmt::Display for N {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0.clamp(-1e7, 1e7);
        let v = if v.is_nan() { 0.0 } else { v };
        let s = format!("{v:.2}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        f.write_str(if s == "-0" || s.is_empty() { "0" } else { s })
    }
}

/// A value in axis space (itself, or its log10), or `None` if it cannot be plotted.
pub(super) fn transform(scale: Scale, v: f64) -> Option<f64> {
    if !v.is_finite() {
        return None;
    }
    match scale {
        Scale::Linear => Some(v.clamp(-BIG, BIG)),
        Scale::Log10 => (v > 0.0).then(|| v.log10()),
    }
}

/// A computed axis: range and ticks in axis space.
#[derive(Debug, Clone)]
pub(super) struct Axis {
    pub(super) scale: Scale,
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) major: Vec<(f64, String)>,
    pub(super) minor: Vec<f64>,
}

impl Axis {
    /// Fraction 0..1 along the axis of an axis-space value.
    pub(super) fn pos(&self, t: f64) -> f64 {
        ((t - self.lo) / (self.hi - self.lo)).clamp(-1.0, 2.0)
    }
    /// Fraction along the axis of a data value, or `None` if it cannot be plotted.
    pub(super) fn frac(&self, v: f64) -> Option<f64> {
        transform(self.scale, v).map(|t| self.pos(t))
    }
}

/// A 1, 2, 5 × 10^k step giving about `target` intervals over `span` (> 0).
pub(super) fn nice_step(span: f64, target: f64) -> f64 {
    let mag = 10f64.powi((span / target).log10().floor() as i32);
    let off = |m: &f64| (span / (m * mag) - target).abs();
    let best = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .min_by(|a, b| off(a).total_cmp(&off(b)));
    best.unwrap_or(1.0) * mag
}

/// Trims trailing zeros (and a bare `.`) from a decimal string.
pub(super) fn trim_decimal(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// A compact tick label for `v` on a linear axis with tick spacing `step`.
pub(super) fn fmt_tick(v: f64, step: f64) -> String {
    let a = v.abs();
    if a.is_nan() || a < step * 1e-6 {
        return "0".to_string();
    }
    let step_exp = step.log10().floor();
    let s = if !(1e-3..1e5).contains(&a) {
        let digits = (a.log10().floor() - step_exp).clamp(0.0, 15.0) as usize;
        let s = format!("{v:.digits$e}");
        match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim_decimal(m)),
            None => s,
        }
    } else {
        let dec = (-step_exp).clamp(0.0, 15.0) as usize;
        trim_decimal(&format!("{v:.dec$}")).to_string()
    };
    if s == "-0" {
        "0".to_string()
    } else {
        s
    }
}

/// The label of the decade 10^k: none unless `stride` divides `k`; plain for
/// 0.001..=10000 (as [`fmt_tick`]), else `1e{k}`.
pub(super) fn fmt_decade(k: i64, stride: i64) -> String {
    match k {
        _ if k.rem_euclid(stride) != 0 => String::new(),
        -3 => "0.001".into(),
        -2 => "0.01".into(),
        -1 => "0.1".into(),
        0..=4 => 10i64.pow(k as u32).to_string(),
        _ => format!("1e{k}"),
    }
}

/// An axis covering the axis-space `values` (possibly none), with about
/// `target` tick intervals (log axes label at most `target + 2` decades).
pub(super) fn build_axis(scale: Scale, values: &[f64], target: f64) -> Axis {
    let mut lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let mut hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (mut major, mut minor) = (Vec::new(), Vec::new());
    match scale {
        Scale::Linear => {
            if lo > hi {
                (lo, hi) = (0.0, 1.0);
            }
            let mag = lo.abs().max(hi.abs());
            if hi - lo <= 1e-12 * mag || hi - lo < 1e-290 {
                let c = 0.5 * (lo + hi);
                let d = if c.abs() < 1e-200 { 1.0 } else { 0.1 * c.abs() };
                (lo, hi) = (c - d, c + d);
            }
            let m = 0.05 * (hi - lo);
            (lo, hi) = (lo - m, hi + m);
            let ticks = |t: f64| {
                let step = nice_step(hi - lo, t);
                (step, (lo / step).ceil(), (hi / step).floor())
            };
            let (mut step, mut k0, mut k1) = ticks(target);
            if k1 - k0 < 1.0 {
                (step, k0, k1) = ticks(2.5 * target); // at least two labelled ticks
            }
            if k1 >= k0 && k1 - k0 <= 50.0 {
                for i in 0..=(k1 - k0) as usize {
                    let v = (k0 + i as f64) * step;
                    major.push((v, fmt_tick(v, step)));
                }
            }
        }
        Scale::Log10 => {
            if lo > hi {
                (lo, hi) = (0.0, 1.0);
            } else {
                (lo, hi) = (lo.floor(), hi.ceil());
                if hi <= lo {
                    (lo, hi) = (lo - 1.0, hi + 1.0);
                }
            }
            let (k0, k1) = (lo as i64, hi as i64);
            let stride = ((k1 - k0) as f64 / (target + 2.0)).ceil().max(1.0) as i64;
            for k in k0..=k1 {
                major.push((k as f64, fmt_decade(k, stride)));
                if k1 - k0 <= 6 && k < k1 {
                    minor.extend((2..=9).map(|m| k as f64 + f64::from(m).log10()));
                }
            }
        }
    }
    Axis {
        scale,
        lo,
        hi,
        major,
        minor,
    }
}
