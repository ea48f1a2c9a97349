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

/// A number with a fixed count of decimals where that form is bounded and shows at least a
/// couple of significant digits (`{:.N}` for magnitudes from max(1e-4, 10^(1-N)) to 1e15),
/// else in scientific notation with as many decimals (`{:.Ne}`): T = 2.5e-150 is not printed
/// as 0.000000000000, nor T = 1e150 as 151 digits.
#[derive(Clone, Copy, Debug)]
pub struct Fixed(pub f64, pub usize);

/// [`Fixed`] of a number or a reference to one (for `#[error]` attributes, whose fields are
/// references).
pub fn fixed(v: impl std::borrow::Borrow<f64>, decimals: usize) -> Fixed {
    Fixed(*v.borrow(), decimals)
}

/// A number or a reference to one, [`Shown`] (for `#[error]` attributes).
pub fn shown(v: impl std::borrow::Borrow<f64>) -> String {
    v.borrow().shown()
}

impl std::fmt::Display for Fixed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Fixed(v, n) = *self;
        let smallest = 1e-4f64.max(10f64.powi(1 - n.min(300) as i32));
        if v == 0.0 || !v.is_finite() || (smallest..1e15).contains(&v.abs()) {
            write!(f, "{v:.n$}")
        } else {
            write!(f, "{v:.n$e}")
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

    #[test]
    fn fixed_decimals_stay_bounded_and_significant() {
        use super::Fixed;
        assert_eq!(Fixed(3.9009407500123, 6).to_string(), "3.900941");
        assert_eq!(Fixed(2.5e-150, 12).to_string(), "2.500000000000e-150");
        assert_eq!(Fixed(1e150, 3).to_string(), "1.000e150");
        assert_eq!(Fixed(0.0, 4).to_string(), "0.0000");
        assert_eq!(Fixed(0.004, 3).to_string(), "4.000e-3");
        assert_eq!(Fixed(0.05, 3).to_string(), "0.050");
        assert_eq!(Fixed(f64::NAN, 3).to_string(), "NaN");
        assert!(Fixed(-9.99e14, 12).to_string().len() < 32);
    }
}
