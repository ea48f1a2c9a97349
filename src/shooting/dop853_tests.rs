//! Tests of the DOP853 integrator: order, tolerance proportionality, dense output,
//! uncontrolled components, failures, evaluation counts.
use super::*;
use IntegrationError::{Field, Invalid, NonFinite, StepSizeTooSmall, TooManySteps};

/// The test problems; `Test(rhs, dimension, controlled, evaluations)` counts evaluations.
#[derive(Clone, Copy)]
enum Rhs {
    /// y' = y·cos t, y(0) = 1: y = exp(sin t).
    ExpSin,
    /// Harmonic oscillators (x, v)' = (v, −x), one per pair of components.
    Oscillators,
    /// y' = y², y(0) = 1: y = 1/(1 − t), blowing up at t = 1.
    Square,
    /// y' = 1, failing for t > 0.5.
    Failing,
}
struct Test(Rhs, usize, usize, usize);
impl VectorField for Test {
    fn dimension(&self) -> usize {
        self.1
    }
    fn controlled(&self) -> usize {
        self.2
    }
    type Error = &'static str;
    fn evaluate(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), &'static str> {
        self.3 += 1;
        match self.0 {
            Rhs::ExpSin => dy[0] = y[0] * t.cos(),
            Rhs::Square => dy[0] = y[0] * y[0],
            Rhs::Failing if t > 0.5 => return Err("out of range"),
            Rhs::Failing => dy[0] = 1.0,
            Rhs::Oscillators => dy.chunks_mut(2).zip(y.chunks(2)).for_each(|(d, y)| {
                (d[0], d[1]) = (y[1], -y[0]);
            }),
        }
        Ok(())
    }
}
fn scalar(rhs: Rhs) -> Test {
    Test(rhs, 1, 1, 0)
}
fn osc(copies: usize, controlled: usize) -> Test {
    Test(Rhs::Oscillators, 2 * copies, controlled, 0)
}
/// Default settings with one change.
fn with(edit: impl FnOnce(&mut Settings)) -> Settings {
    let mut settings = Settings::default();
    edit(&mut settings);
    settings
}
/// Integrates from t = 0.
fn run(f: &mut Test, y0: &[f64], t1: f64, s: &Settings, dense: bool) -> Solution {
    integrate(f, 0.0, y0, t1, s, dense).unwrap()
}

#[test]
fn fixed_steps_converge_with_order_eight() {
    let error = |n| {
        let solution = integrate_fixed(&mut scalar(Rhs::ExpSin), 0.0, &[1.0], 2.0, n);
        (solution.unwrap().y_end[0] - 2f64.sin().exp()).abs()
    };
    let errors = [5, 10, 20, 40].map(error);
    let ratios: Vec<f64> = errors
        .windows(2)
        .filter(|e| e[1] > 1e-14)
        .map(|e| e[0] / e[1])
        .collect();
    println!("fixed-step errors (5, 10, 20, 40 steps) {errors:?}, ratios {ratios:?}");
    assert!(ratios.len() >= 2 && ratios.iter().all(|&r| r >= 2f64.powf(7.5)));
}

#[test]
fn adaptive_error_follows_the_tolerance() {
    let mut steps = Vec::new();
    for rtol in [1e-10, 1e-13] {
        let solution = run(
            &mut osc(1, 2),
            &[1.0, 0.0],
            10.0,
            &with(|s| (s.rtol, s.atol) = (rtol, 1e-2 * rtol)),
            false,
        );
        let y = &solution.y_end;
        let error = (y[0] - 10f64.cos()).abs().max((y[1] + 10f64.sin()).abs());
        println!("rtol {rtol:e}: error {error:e}, {:?}", solution.statistics);
        assert!(error < 100.0 * rtol && solution.t_end == 10.0);
        steps.push(solution.statistics.steps);
    }
    assert!(steps[0] < steps[1]);
    let solution = run(
        &mut osc(1, 2),
        &[1.0, 0.0],
        10.0,
        &with(|s| s.max_step = Some(0.3)),
        true,
    );
    let times = solution.dense.unwrap().step_times();
    assert!(times.windows(2).all(|w| w[1] - w[0] <= 0.3 && w[1] > w[0]));
}

#[test]
fn dense_output_interpolates_to_high_accuracy() {
    let solution = run(
        &mut scalar(Rhs::ExpSin),
        &[1.0],
        10.0,
        &Settings::default(),
        true,
    );
    let dense = solution.dense.as_ref().unwrap();
    assert_eq!((dense.span(), dense.components()), ((0.0, 10.0), 1));
    let at = |t: f64| {
        let mut y = [0.0];
        dense.evaluate(t, &mut y);
        y[0]
    };
    let times = (1..=1000).map(|j| 10.0 * j as f64 / 1001.0);
    let worst = times
        .map(|t| (at(t) - t.sin().exp()).abs())
        .fold(0.0, f64::max);
    println!(
        "dense output: worst error {worst:e}, {:?}",
        solution.statistics
    );
    assert!(worst < 1e-10);
    // Exact ends, clamping, NaN, a short output slice.
    let y1 = solution.y_end[0];
    assert_eq!([at(10.0), at(11.0), at(0.0), at(-1.0)], [y1, y1, 1.0, 1.0]);
    assert!(at(f64::NAN).is_nan());
    dense.evaluate(1.0, &mut []);
    // Both sides of every interior boundary meet.
    let times = dense.step_times();
    assert_eq!(times.len(), solution.statistics.steps + 1);
    let jump = |b: f64| (at(b) - at(b * (1.0 - 1e-13))).abs();
    assert!(times[1..times.len() - 1].iter().all(|&b| jump(b) < 1e-11));
}

#[test]
fn uncontrolled_components_follow_the_same_steps() {
    let settings = with(|s| s.rtol = 1e-9);
    for dense in [false, true] {
        let alone = run(&mut osc(1, 2), &[1.0, 0.3], 7.0, &settings, dense);
        let both = run(&mut osc(2, 2), &[1.0, 0.3, 1.0, 0.3], 7.0, &settings, dense);
        assert_eq!(alone.statistics, both.statistics);
        assert_eq!([&alone.y_end[..], &both.y_end[2..]], [&both.y_end[..2]; 2]);
        // The same step times and interpolation coefficients, bitwise.
        assert_eq!(alone.dense, both.dense);
        // A different carried state does not change the steps either.
        let other = run(
            &mut osc(2, 2),
            &[1.0, 0.3, 5.0, -2.0],
            7.0,
            &settings,
            dense,
        );
        assert_eq!(other.statistics, alone.statistics);
        assert_eq!(other.y_end[..2], alone.y_end[..]);
    }
}

#[test]
fn failures_are_errors_not_panics() {
    let s = Settings::default();
    let try_run = |f: &mut Test, y0: &[f64], t1, s: &Settings| integrate(f, 0.0, y0, t1, s, false);
    match try_run(&mut scalar(Rhs::Failing), &[0.0], 1.0, &s) {
        Err(Field { t, error }) => assert!(t > 0.5 && error == "out of range"),
        other => panic!("unexpected {other:?}"),
    }
    let blow_up = try_run(&mut scalar(Rhs::Square), &[1.0], 2.0, &s);
    println!("y' = y²: {blow_up:?}");
    assert!(matches!(
        blow_up,
        Err(NonFinite { .. } | StepSizeTooSmall { .. })
    ));
    let few = try_run(
        &mut osc(1, 2),
        &[1.0, 0.0],
        1000.0,
        &with(|s| s.max_steps = 5),
    );
    assert!(matches!(few, Err(TooManySteps { steps: 5, .. })));
    let nan = try_run(&mut scalar(Rhs::ExpSin), &[f64::NAN], 1.0, &s);
    assert!(matches!(nan, Err(NonFinite { t: 0.0 })));
    assert_eq!(
        nan.unwrap_err().to_string(),
        "non-finite state or derivative at t = 0"
    );
    // Invalid input.
    let invalid = |r: Result<Solution, _>| matches!(r, Err(Invalid { .. }));
    let mut f = scalar(Rhs::ExpSin);
    assert!(invalid(integrate(&mut f, 1.0, &[1.0], 0.0, &s, false)));
    assert!(invalid(try_run(&mut f, &[1.0, 2.0], 1.0, &s)));
    assert!(invalid(try_run(&mut f, &[1.0], f64::NAN, &s)));
    assert!(invalid(try_run(&mut osc(1, 3), &[1.0, 0.0], 1.0, &s)));
    assert!(invalid(integrate_fixed(&mut f, 0.0, &[1.0], 1.0, 0)));
    let bad = [
        with(|s| (s.rtol, s.atol) = (0.0, 0.0)),
        with(|s| s.rtol = f64::NAN),
        with(|s| s.max_step = Some(f64::NAN)),
        with(|s| s.initial_step = Some(-1.0)),
    ];
    assert!(bad
        .iter()
        .all(|bad| invalid(try_run(&mut f, &[1.0], 1.0, bad))));
    // Degenerate but valid input.
    let empty = run(&mut osc(0, 0), &[], 5.0, &s, true);
    assert!(empty.y_end.is_empty() && empty.t_end == 5.0);
    let none = integrate(&mut f, 2.0, &[3.0], 2.0, &s, true).unwrap();
    assert_eq!(
        (&none.y_end[..], none.statistics),
        (&[3.0][..], Statistics::default())
    );
    let mut y = [0.0];
    none.dense.unwrap().evaluate(2.0, &mut y);
    assert_eq!(y[0], 3.0);
    // Nothing is evaluated beyond t1 (the failing field only fails for t > 0.5).
    assert!(try_run(&mut scalar(Rhs::Failing), &[0.0], 0.5, &s).is_ok());
    let short = integrate(&mut f, 1e6, &[1.0], 1e6 + 1e-9, &s, false).unwrap();
    assert!((short.y_end[0] - 1.0).abs() < 1e-9);
    let carried = run(&mut osc(1, 0), &[1.0, 0.0], 1.0, &s, false);
    assert!(carried.y_end.iter().all(|v| v.is_finite()));
}

#[test]
fn statistics_count_every_evaluation() {
    for (initial_step, dense) in [None, Some(3.0)]
        .into_iter()
        .flat_map(|h| [(h, false), (h, true)])
    {
        let mut field = osc(1, 2);
        let settings = with(|s| (s.rtol, s.initial_step) = (1e-10, initial_step));
        let s = run(&mut field, &[1.0, 0.0], 10.0, &settings, dense).statistics;
        println!("initial step {initial_step:?}, dense {dense}: {s:?}");
        let guess = usize::from(initial_step.is_none());
        let extra = if dense { 3 * s.steps } else { 0 };
        assert_eq!(
            s.evaluations,
            1 + guess + 12 * s.steps + 11 * s.rejected + extra
        );
        assert_eq!(s.evaluations, field.3);
        // A first step of 3 is too long and must be rejected.
        assert!(initial_step.is_none() || s.rejected > 0);
    }
    let mut field = osc(1, 2);
    let s = integrate_fixed(&mut field, 0.0, &[1.0, 0.0], 1.0, 7)
        .unwrap()
        .statistics;
    assert_eq!(
        (s.steps, s.rejected, s.evaluations, field.3),
        (7, 0, 85, 85)
    );
}

#[test]
fn a_reflected_dense_output_is_read_in_the_reversed_time() {
    // y' = y cos s from s = -2 to -0.5, read at t = -s: y(t) = y0 exp(sin(-t) - sin(-2)).
    let y0 = 1.5;
    let solution = integrate(
        &mut scalar(Rhs::ExpSin),
        -2.0,
        &[y0],
        -0.5,
        &Settings::default(),
        true,
    )
    .unwrap();
    let dense = solution.dense.unwrap().reflected();
    assert_eq!(dense.span(), (0.5, 2.0));
    let times = dense.step_times();
    assert!(
        times.windows(2).all(|w| w[0] < w[1]) && times[0] == 0.5 && times[times.len() - 1] == 2.0
    );
    let mut y = [0.0];
    for t in [0.5, 0.8, 1.3, 2.0] {
        dense.evaluate(t, &mut y);
        let exact = y0 * ((-t).sin() - (-2.0f64).sin()).exp();
        assert!(
            (y[0] - exact).abs() < 1e-10,
            "t = {t}: {} against {exact}",
            y[0]
        );
    }
    dense.evaluate(2.0, &mut y);
    assert_eq!(y[0], y0, "the integration's start is reproduced exactly");
}
