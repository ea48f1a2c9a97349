//! Numbers in messages and reports, in a bounded form: plain decimal notation for magnitudes
//! from 1e-5 to 1e15 (at most 17 significant digits), scientific notation outside, so that a
//! value of 1e300 or 2.5e-150 is never printed as hundreds of digits or as 0.

/// A number shown in a bounded form.
pub trait Shown {
    /// The bounded text of the number.
    fn shown(&self) -> String;
}

impl Shown for f64 {
    fn shown(&self) -> String {
        let v = *self;
        if v == 0.0 || !v.is_finite() || (1e-5..1e15).contains(&v.abs()) {
            format!("{v}")
        } else {
            format!("{v:e}")
        }
    }
}

impl Shown for usize {
    fn shown(&self) -> String {
        self.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::Shown;

    #[test]
    fn extreme_magnitudes_are_scientific_and_short() {
        assert_eq!(1e300.shown(), "1e300");
        assert_eq!(2.5e-150.shown(), "2.5e-150");
        assert_eq!(0.5.shown(), "0.5");
        assert_eq!(f64::NAN.shown(), "NaN");
        assert_eq!(7usize.shown(), "7");
        assert!((-1.0 / 3.0 * 1e20).shown().len() < 25);
    }
}
