//! Explicit Runge–Kutta integration with Dormand & Prince's DOP853 method.
//!
//! DOP853 is the 12-stage, 8th-order explicit Runge–Kutta method of Dormand & Prince with the
//! "8(5,3)" error estimate: a 5th-order and a 3rd-order embedded estimate are combined into one
//! error norm that behaves like an 8th-order estimate but stays robust for large steps (Hairer,
//! Nørsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., §II.10). The last stage
//! is evaluated at the new point, so it is reused as the first stage of the next step (FSAL).
//!
//! The dense output is the method's 7th-order continuous extension: three extra stages per
//! accepted step give a degree-7 polynomial in `θ = (t − t_n)/h` that matches `y` and `y'` at
//! both ends of the step.
//!
//! Only forward integration (`t1 ≥ t0`) is supported. Components beyond
//! [`VectorField::controlled`] (for instance variational equations) go through exactly the same
//! stages but take no part in the step-size control, so the controlled part of a solution is
//! bitwise independent of what is carried alongside it.

use std::fmt;

use super::dop853_tableau::{A, C, D, E3, E5};

/// A vector field y' = F(t, y). The first `controlled()` components enter the error estimate and
/// the step-size control; the rest (e.g. variational equations integrated alongside) are carried
/// along with the same steps without controlling them.
pub trait VectorField {
    /// The number of components of `y`.
    fn dimension(&self) -> usize;
    /// The number of leading components that control the step size (at most `dimension()`).
    fn controlled(&self) -> usize {
        self.dimension()
    }
    /// Why the field cannot be evaluated at a point: the field's own typed error, handed back
    /// unchanged in [`IntegrationError::Field`].
    type Error: fmt::Display + fmt::Debug + Clone + PartialEq;
    /// Writes F(t, y) into `dy`. An Err aborts the integration.
    fn evaluate(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error>;
}

/// Tolerances and limits of the adaptive integration [`integrate`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// Relative tolerance (≥ 0).
    pub rtol: f64,
    /// Absolute tolerance (≥ 0; `rtol` and `atol` must not both be zero), in units of
    /// `scale`.
    pub atol: f64,
    /// The typical magnitude of each controlled component: component i's absolute tolerance
    /// is `atol · scale[i]` (1 where `scale` is shorter), so the error control follows the
    /// problem's units. Set from the problem by the polish, not read from settings files.
    #[serde(skip)]
    pub scale: Vec<f64>,
    /// Maximum number of step attempts, accepted plus rejected.
    pub max_steps: usize,
    /// First trial step; `None` selects one automatically (Hairer's guess, one extra evaluation).
    pub initial_step: Option<f64>,
    /// Upper bound on the step size; `None` means the length of the interval.
    pub max_step: Option<f64>,
}

impl Settings {
    /// The absolute tolerance of component i.
    fn absolute(&self, i: usize) -> f64 {
        self.atol * self.scale.get(i).copied().unwrap_or(1.0)
    }
}

impl Default for Settings {
    /// `rtol` 1e-12, `atol` 1e-14, at most 100 000 steps, automatic initial step, no step bound.
    fn default() -> Self {
        Settings {
            rtol: 1e-12,
            atol: 1e-14,
            scale: Vec::new(),
            max_steps: 100_000,
            initial_step: None,
            max_step: None,
        }
    }
}

/// Work done by one integration.
///
/// When t1 > t0, [`integrate`] makes `1 + g + 12·steps + 11·rejected + 3·d·steps` evaluations,
/// where `g` is 1 if the initial step is guessed automatically (else 0) and `d` is 1 with dense
/// output (else 0): the first stage of a step is the last of the previous one, and a rejected
/// step stops before its last stage. [`integrate_fixed`] makes `1 + 12·steps`. With t1 == t0
/// nothing is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Statistics {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts.
    pub rejected: usize,
    /// Evaluations of the vector field.
    pub evaluations: usize,
}

/// What is wrong with the input of an integration (found before any step).
#[derive(Clone, Debug, PartialEq)]
pub enum InvalidInput {
    /// `y0` does not have the field's dimension.
    Dimension {
        /// The components of `y0`.
        given: usize,
        /// The field's dimension.
        field: usize,
    },
    /// More controlled components than components.
    Controlled {
        /// `controlled()`.
        controlled: usize,
        /// `dimension()`.
        dimension: usize,
    },
    /// An interval that is not finite or runs backward.
    Interval {
        /// Start.
        t0: f64,
        /// End.
        t1: f64,
    },
    /// Tolerances, scales or step bounds out of their ranges.
    Settings(String),
    /// A fixed-step integration of no step over a non-empty interval.
    NoSteps,
}

impl fmt::Display for InvalidInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Dimension { given, field } => {
                write!(f, "y0 has {given} components, the field {field}")
            }
            Self::Controlled {
                controlled,
                dimension,
            } => write!(
                f,
                "controlled() = {controlled} exceeds dimension() = {dimension}"
            ),
            Self::Interval { t0, t1 } => write!(
                f,
                "invalid interval [{t0}, {t1}] (backward integration is not supported)"
            ),
            Self::Settings(settings) => write!(f, "invalid settings {settings}"),
            Self::NoSteps => f.write_str("integrate_fixed needs at least one step"),
        }
    }
}

/// Why an integration stopped before reaching its end point; `E` is the field's error.
#[derive(Clone, Debug, PartialEq)]
pub enum IntegrationError<E> {
    /// The step-size controller asked for a step below 1e-14·|t| (other than a final step
    /// that ends exactly on t1, which may be as short as the remaining interval).
    StepSizeTooSmall {
        /// Where the integration stopped.
        t: f64,
        /// The step that was too small.
        step: f64,
    },
    /// [`Settings::max_steps`] step attempts did not reach the end point.
    TooManySteps {
        /// Where the integration stopped.
        t: f64,
        /// The number of step attempts made.
        steps: usize,
    },
    /// A state or a derivative became infinite or NaN.
    NonFinite {
        /// The time at which the non-finite value occurred.
        t: f64,
    },
    /// The vector field reported an error.
    Field {
        /// The time of the failing evaluation.
        t: f64,
        /// The field's error.
        error: E,
    },
    /// The input was invalid; nothing was integrated.
    Invalid {
        /// The start time.
        t: f64,
        /// What is wrong.
        input: InvalidInput,
    },
}

impl<E: fmt::Display> fmt::Display for IntegrationError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::StepSizeTooSmall { t, step } => write!(
                f,
                "step {step:e} too small at t = {}",
                crate::numbers::shown(t)
            ),
            Self::TooManySteps { t, steps } => write!(f, "{steps} steps reached only t = {t}"),
            Self::NonFinite { t } => write!(f, "non-finite state or derivative at t = {t}"),
            Self::Field { t, error } => write!(f, "vector field failed at t = {t}: {error}"),
            Self::Invalid { t, input } => write!(f, "cannot integrate from t = {t}: {input}"),
        }
    }
}

impl<E: fmt::Display + fmt::Debug> std::error::Error for IntegrationError<E> {}

/// The result of one integration from t0 to t1.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// The end time (exactly `t1`).
    pub t_end: f64,
    /// The state at `t_end`, all components.
    pub y_end: Vec<f64>,
    /// Work done.
    pub statistics: Statistics,
    /// Dense output over [t0, t1] when requested: 7th-order continuous extension of every step,
    /// for the controlled components (see [`DenseOutput::components`]).
    pub dense: Option<DenseOutput>,
}

/// The continuous extension of an integration: per accepted step its start time, its length and
/// eight coefficient vectors of the degree-7 interpolation polynomial.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseOutput {
    /// Number of components stored.
    components: usize,
    /// Step boundaries t0 < t_1 < … < t1 (just `[t0]` when there was no step).
    times: Vec<f64>,
    /// The step sizes used in the stages (the boundary differences may differ in the last bit).
    steps: Vec<f64>,
    /// Per step, `8·components` values: `y` at the step start, then the coefficients `r1..r7`.
    coefficients: Vec<f64>,
    /// The state at t1, so that the end of the span is reproduced exactly.
    y_end: Vec<f64>,
    /// Whether the integration ran in `s = -t` (a phase integrated backwards from its end):
    /// then the output is read at `s = -t` and the span is `[-s1, -s0]`.
    reflected: bool,
}

impl DenseOutput {
    fn empty(components: usize, t0: f64) -> Self {
        let (times, steps, coefficients, y_end) = (vec![t0], vec![], vec![], vec![]);
        DenseOutput {
            components,
            times,
            steps,
            coefficients,
            y_end,
            reflected: false,
        }
    }

    /// The same output read in the time `t = -s` of an integration that ran in `s` (the
    /// field integrated was the negated one): the span becomes `[-s1, -s0]`.
    pub fn reflected(mut self) -> Self {
        self.reflected = !self.reflected;
        self
    }

    /// The interval [t0, t1] covered.
    pub fn span(&self) -> (f64, f64) {
        let (a, b) = (self.times[0], self.times[self.times.len() - 1]);
        match self.reflected {
            true => (-b, -a),
            false => (a, b),
        }
    }

    /// The span in the integration's own variable.
    fn own_span(&self) -> (f64, f64) {
        (self.times[0], self.times[self.times.len() - 1])
    }

    /// The number of components interpolated (the controlled components of the field).
    pub fn components(&self) -> usize {
        self.components
    }

    /// y(t) for t in span (clamped to the span; times at step boundaries take either side
    /// consistently: a boundary belongs to the step starting there, so every accepted state is
    /// reproduced exactly, and t1 gives the final state exactly). Writes the first
    /// `min(out.len(), components())` values; a NaN `t` gives NaN.
    pub fn evaluate(&self, t: f64, out: &mut [f64]) {
        let m = self.components;
        let len = m.min(out.len());
        let out = &mut out[..len];
        if t.is_nan() {
            return out.fill(f64::NAN);
        }
        let t = if self.reflected { -t } else { t };
        if t >= self.own_span().1 || self.steps.is_empty() {
            return out.copy_from_slice(&self.y_end[..out.len()]);
        }
        // The step starting at the last boundary ≤ t (t < t1, so there is one).
        let after = self.times.partition_point(|&b| b <= t);
        let k = after.clamp(1, self.steps.len()) - 1;
        let s = (t.max(self.times[0]) - self.times[k]) / self.steps[k];
        let s1 = 1.0 - s;
        let r = &self.coefficients[8 * m * k..8 * m * (k + 1)];
        for (i, o) in out.iter_mut().enumerate() {
            let c = |j: usize| r[j * m + i];
            let inner = c(5) + s1 * (c(6) + s * c(7));
            let inner = c(2) + s * (c(3) + s1 * (c(4) + s * inner));
            *o = c(0) + s * (c(1) + s1 * inner);
        }
    }

    /// The accepted step boundaries t0 < t_1 < ... < t1.
    pub fn step_times(&self) -> Vec<f64> {
        match self.reflected {
            true => self.times.iter().rev().map(|t| -t).collect(),
            false => self.times.clone(),
        }
    }
}

/// Safety factor and bounds of the step-size ratio per step.
const SAFETY: f64 = 0.9;
const MIN_FACTOR: f64 = 1.0 / 3.0;
const MAX_FACTOR: f64 = 6.0;
/// Steps below this multiple of |t| resolve time too coarsely to be meaningful.
const MIN_RELATIVE_STEP: f64 = 1e-14;
/// The initial step where the norms of the state and its rate give no guess, as a fraction
/// of the integration's span `t1 - t0` (Hairer's 1e-6, made relative to the time scale).
const FALLBACK_STEP: f64 = 1e-6;

type Outcome<T, E> = Result<T, IntegrationError<E>>;

/// Component `i` of Σ_j w_j·k_j over stage rows `k` of length `n`. Every component is summed
/// in the same order, so carried components see exactly the arithmetic of controlled ones.
fn combine(k: &[f64], n: usize, weights: &[(usize, f64)], i: usize) -> f64 {
    weights.iter().map(|&(j, w)| w * k[j * n + i]).sum()
}

/// Stage storage and work counters; `k` holds the 16 stage derivatives row by row.
struct Stepper<'f, F: VectorField> {
    field: &'f mut F,
    n: usize,
    k: Vec<f64>,
    y_stage: Vec<f64>,
    y_new: Vec<f64>,
    statistics: Statistics,
}

impl<'f, F: VectorField> Stepper<'f, F> {
    /// Checks the input and, unless t1 == t0, evaluates the first stage at (t0, y0).
    fn new(field: &'f mut F, t0: f64, y0: &[f64], t1: f64) -> Outcome<Self, F::Error> {
        let (n, nc) = (field.dimension(), field.controlled());
        let input = if y0.len() != n {
            InvalidInput::Dimension {
                given: y0.len(),
                field: n,
            }
        } else if nc > n {
            InvalidInput::Controlled {
                controlled: nc,
                dimension: n,
            }
        } else if !((t1 - t0).is_finite() && t1 >= t0) {
            InvalidInput::Interval { t0, t1 }
        } else if t1 == t0 && y0.iter().any(|v| !v.is_finite()) {
            return Err(IntegrationError::NonFinite { t: t0 });
        } else {
            let (k, y_stage, y_new) = (vec![0.0; 16 * n], y0.to_vec(), vec![0.0; n]);
            let statistics = Statistics::default();
            let mut stepper = Stepper {
                field,
                n,
                k,
                y_stage,
                y_new,
                statistics,
            };
            if t1 > t0 {
                stepper.evaluate(t0, 0)?;
            }
            return Ok(stepper);
        };
        Err(IntegrationError::Invalid { t: t0, input })
    }

    /// Evaluates the field at (t, `y_stage`) into stage row `row`, checking for non-finite values.
    fn evaluate(&mut self, t: f64, row: usize) -> Outcome<(), F::Error> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&self.y_stage) {
            return Err(IntegrationError::NonFinite { t });
        }
        self.statistics.evaluations += 1;
        let dy = &mut self.k[row * self.n..(row + 1) * self.n];
        let failed = |error| IntegrationError::Field { t, error };
        self.field.evaluate(t, &self.y_stage, dy).map_err(failed)?;
        finite(dy)
            .then_some(())
            .ok_or(IntegrationError::NonFinite { t })
    }

    /// Evaluates stage `s` of a step of size h from (t, y).
    fn stage(&mut self, s: usize, t: f64, y: &[f64], h: f64) -> Outcome<(), F::Error> {
        for (i, (z, y)) in self.y_stage.iter_mut().zip(y).enumerate() {
            *z = y + h * combine(&self.k, self.n, A[s], i);
        }
        self.evaluate(t + C[s] * h, s)
    }

    /// Stages 1..=11 and the 8th-order solution in `y_new` (stage 0 must hold F(t, y)).
    fn trial(&mut self, t: f64, y: &[f64], h: f64) -> Outcome<(), F::Error> {
        for s in 1..12 {
            self.stage(s, t, y, h)?;
        }
        for (i, (z, y)) in self.y_new.iter_mut().zip(y).enumerate() {
            *z = y + h * combine(&self.k, self.n, A[12], i);
        }
        Ok(())
    }

    /// The combined 8(5,3) error norm of the trial step over the first `nc` components, scaled
    /// by atol + rtol·max(|y|, |y_new|): h·‖e5‖² / sqrt(nc·(‖e5‖² + 0.01·‖e3‖²)). For small
    /// steps the 3rd-order term dominates the root and the quotient is O(h⁸) like the method's
    /// error; for large steps it falls back to the plain 5th-order estimate.
    fn error_norm(&self, y: &[f64], h: f64, nc: usize, settings: &Settings) -> f64 {
        let (mut e5, mut e3) = (0.0, 0.0);
        for (i, (y, y_new)) in y.iter().zip(&self.y_new).take(nc).enumerate() {
            let a = combine(&self.k, self.n, E5, i);
            let b = combine(&self.k, self.n, E3, i);
            if a != 0.0 || b != 0.0 {
                // (skipping exact zeros keeps a zero scale, atol = 0 and y = 0, harmless)
                let scale = settings.absolute(i) + settings.rtol * y.abs().max(y_new.abs());
                e5 += (a / scale).powi(2);
                e3 += (b / scale).powi(2);
            }
        }
        match e5 {
            0.0 => 0.0,
            _ => h * e5 / ((e5 + 0.01 * e3) * nc as f64).sqrt(),
        }
    }

    /// Accepts the trial step (t, y) → (t_new, `y_new`) of size h: evaluates F(t_new, y_new)
    /// into stage 12, appends the continuous extension to `dense` if given, moves stage 12 to
    /// stage 0 for the next step (FSAL) and swaps `y_new` into `y`.
    fn accept(
        &mut self,
        t: f64,
        h: f64,
        t_new: f64,
        y: &mut Vec<f64>,
        dense: Option<&mut DenseOutput>,
    ) -> Outcome<(), F::Error> {
        let n = self.n;
        self.y_stage.copy_from_slice(&self.y_new);
        self.evaluate(t_new, 12)?;
        if let Some(dense) = dense {
            for s in 13..16 {
                self.stage(s, t, y, h)?;
            }
            let (m, start) = (dense.components, dense.coefficients.len());
            dense.coefficients.resize(start + 8 * m, 0.0);
            let r = &mut dense.coefficients[start..];
            for i in 0..m {
                // r1..r3 make the polynomial match y and y' at both ends; r4..r7 come from D.
                let (dy, f_old, f_new) = (self.y_new[i] - y[i], self.k[i], self.k[12 * n + i]);
                r[i] = y[i];
                r[m + i] = dy;
                r[2 * m + i] = h * f_old - dy;
                r[3 * m + i] = 2.0 * dy - h * (f_new + f_old);
                for (row, weights) in D.iter().enumerate() {
                    r[(4 + row) * m + i] = h * combine(&self.k, n, weights, i);
                }
            }
            dense.steps.push(h);
            dense.times.push(t_new);
        }
        self.k.copy_within(12 * n..13 * n, 0);
        self.statistics.steps += 1;
        std::mem::swap(y, &mut self.y_new);
        Ok(())
    }

    /// Hairer's initial step guess: an explicit Euler step of size h0 ~ 0.01‖y‖/‖y'‖ probes the
    /// second derivative, and h is chosen so that h⁸·max(‖y'‖, ‖y''‖) ≈ 0.01 (one evaluation).
    /// The probe stays within h_max, so the field is never evaluated beyond t0 + h_max ≤ t1.
    ///
    /// Where the norms say nothing (a state or rate at rounding level) Hairer's code falls
    /// back on the absolute steps 1e-6 and `max(1e-6, 10⁻³ h0)`, which presume a time of
    /// order 1: at t = 10¹⁰⁰ a step of 1e-6 does not move t at all. Here the fallbacks are
    /// those fractions of `span = t1 - t0`, the time scale of the integration, so the guess
    /// (and every step after it) scales with the unit of time.
    fn initial_step(
        &mut self,
        t: f64,
        y: &[f64],
        s: &Settings,
        (h_max, span): (f64, f64),
    ) -> Outcome<f64, F::Error> {
        let (n, nc) = (self.n, self.field.controlled());
        let rms = |v: &dyn Fn(usize) -> f64| {
            let sum: f64 = (0..nc)
                .map(|i| (v(i) / (s.absolute(i) + s.rtol * y[i].abs())).powi(2))
                .sum();
            (sum / nc.max(1) as f64).sqrt()
        };
        let (d0, d1) = (rms(&|i| y[i]), rms(&|i| self.k[i]));
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            FALLBACK_STEP * span
        } else {
            0.01 * d0 / d1
        }
        .min(h_max);
        for (i, (z, y)) in self.y_stage.iter_mut().zip(y).enumerate() {
            *z = y + h0 * self.k[i];
        }
        self.evaluate(t + h0, 1)?; // stage row 1 is free until the first step
        let d12 = d1.max(rms(&|i| self.k[n + i] - self.k[i]) / h0);
        let h1 = if d12 <= 1e-15 {
            (h0 * 1e-3).max(FALLBACK_STEP * span)
        } else {
            (0.01 / d12).powf(1.0 / 8.0)
        };
        Ok((100.0 * h0).min(h1))
    }
}

/// Adaptive integration from t0 to t1 ≥ t0. `t1 == t0` returns y0 with zero steps and no
/// evaluation; `t1 < t0` (backward integration) is rejected with [`IntegrationError::Invalid`], as
/// are invalid settings and a `y0` whose length differs from the field's dimension. The last step
/// is shortened (or stretched by at most 1 %) to land exactly on t1.
///
/// With `dense`, [`Solution::dense`] holds the continuous extension over [t0, t1] (three more
/// evaluations per accepted step). The controller multiplies the step by 0.9·err^(−1/8),
/// bounded to [1/3, 6], and does not let it grow right after a rejection.
pub fn integrate<F: VectorField>(
    field: &mut F,
    t0: f64,
    y0: &[f64],
    t1: f64,
    settings: &Settings,
    dense: bool,
) -> Result<Solution, IntegrationError<F::Error>> {
    let s = settings;
    let tolerance = |x: f64| (0.0..f64::INFINITY).contains(&x);
    let positive = |h: Option<f64>| h.is_none_or(|h| h > 0.0);
    let valid = tolerance(s.rtol)
        && tolerance(s.atol)
        && s.rtol + s.atol > 0.0
        && s.scale.iter().all(|&c| c.is_finite() && c > 0.0);
    if !(valid && positive(s.initial_step) && positive(s.max_step)) {
        let input = InvalidInput::Settings(format!("{s:?}"));
        return Err(IntegrationError::Invalid { t: t0, input });
    }
    let mut stepper = Stepper::new(field, t0, y0, t1)?;
    let nc = stepper.field.controlled();
    let mut output = DenseOutput::empty(nc, t0);
    let (mut t, mut y) = (t0, y0.to_vec());
    let h_max = s.max_step.unwrap_or(f64::INFINITY).min(t1 - t0);
    let mut h = match s.initial_step {
        Some(h) => h,
        None if t1 > t0 => stepper.initial_step(t0, y0, s, (h_max, t1 - t0))?,
        None => 0.0,
    }
    .min(h_max);
    let (mut attempts, mut just_rejected) = (0, false);
    while t < t1 {
        if attempts >= s.max_steps {
            return Err(IntegrationError::TooManySteps { t, steps: attempts });
        }
        // Stretch the step by up to 1 % to reach t1 rather than leave a sliver, or halve the
        // rest when stretching would break max_step.
        let remaining = t1 - t;
        let last = remaining <= (1.01 * h).min(h_max);
        let h_try = match (last, remaining <= 1.01 * h) {
            (true, _) => remaining,
            (false, true) => 0.5 * remaining,
            (false, false) => h,
        };
        // A final step may be arbitrarily short (an arc of almost zero length is legitimate);
        // any other step this short means the controller has given up. (h is never NaN.)
        if !last && (h_try <= MIN_RELATIVE_STEP * t.abs() || t + h_try == t) {
            return Err(IntegrationError::StepSizeTooSmall { t, step: h_try });
        }
        attempts += 1;
        stepper.trial(t, &y, h_try)?;
        let err = stepper.error_norm(&y, h_try, nc, s);
        let factor = match err {
            0.0 => MAX_FACTOR,
            _ => (SAFETY * err.powf(-1.0 / 8.0)).clamp(MIN_FACTOR, MAX_FACTOR),
        };
        if err <= 1.0 {
            let t_new = if last { t1 } else { t + h_try };
            stepper.accept(t, h_try, t_new, &mut y, dense.then_some(&mut output))?;
            t = t_new;
            let growth = if just_rejected {
                factor.min(1.0)
            } else {
                factor
            };
            h = (h_try * growth).min(h_max);
            just_rejected = false;
        } else {
            // A NaN norm (overflowing error terms) is a rejection with the smallest factor.
            stepper.statistics.rejected += 1;
            h = h_try * if err.is_nan() { MIN_FACTOR } else { factor };
            just_rejected = true;
        }
    }
    output.y_end = y[..nc].to_vec();
    let dense = dense.then_some(output);
    let statistics = stepper.statistics;
    Ok(Solution {
        t_end: t1,
        y_end: y,
        statistics,
        dense,
    })
}

/// Fixed-step integration with `steps` equal steps of the 8th-order method (no error control);
/// for order-of-accuracy tests and reproducible Jacobians.
///
/// `steps` must be positive unless t1 == t0; the input is checked as in [`integrate`]. No dense
/// output is produced.
pub fn integrate_fixed<F: VectorField>(
    field: &mut F,
    t0: f64,
    y0: &[f64],
    t1: f64,
    steps: usize,
) -> Result<Solution, IntegrationError<F::Error>> {
    let mut stepper = Stepper::new(field, t0, y0, t1)?;
    if steps == 0 && t1 > t0 {
        let input = InvalidInput::NoSteps;
        return Err(IntegrationError::Invalid { t: t0, input });
    }
    let h = (t1 - t0) / steps.max(1) as f64;
    let mut y = y0.to_vec();
    for step in 0..if t1 > t0 { steps } else { 0 } {
        // Times from t0 rather than by accumulation, and the end exactly at t1.
        let (t, t_new) = (t0 + step as f64 * h, t0 + (step + 1) as f64 * h);
        stepper.trial(t, &y, h)?;
        let t_new = if step + 1 == steps { t1 } else { t_new };
        stepper.accept(t, h, t_new, &mut y, None)?;
    }
    let statistics = stepper.statistics;
    Ok(Solution {
        t_end: t1,
        y_end: y,
        statistics,
        dense: None,
    })
}

#[cfg(test)]
#[path = "dop853_tests.rs"]
mod tests;
