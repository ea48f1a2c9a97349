//! Scaling of the unknowns from the problem data, so that the discrete problem the solvers
//! see does not depend on the units the file is written in.
//!
//! Every unknown is mapped to O(1): `x = x_off + x_scale · x̂`, `u = u_off + u_scale · û`,
//! `T = T_ref · T̂`; defect row i is divided by the scale of state i and the objective is
//! `T̂`. The scales are built only from quantities that change with the units exactly as the
//! unknowns do:
//!
//! * control j: offset the middle of its box, scale half its width;
//! * time: the guess of T;
//! * state i: offset `x⁰ᵢ`, scale the largest of `|xᵢᵀ - x⁰ᵢ|`, `|x⁰ᵢ|`, half the width of
//!   its bounds (both finite), and `|xⱼᵀ - x⁰ⱼ| / (T_ref max|∂fⱼ/∂xᵢ|)` over the states j whose
//!   rate depends on it (the largest sensitivity along the straight line from the initial to
//!   the final state, controls at the middle of their box): the size xᵢ must reach to move xⱼ
//!   over its travel in the guessed time, cut to `T_ref · maxᵤ |fᵢ(x, u)|` (how far the
//!   controls can drive xᵢ at all) when a sensitivity at rounding level would make it huge.
//!   When the boundary data and bounds give nothing (a momentum from rest to rest), also
//!   `½ T_ref · maxᵤ |fᵢ(x, u)|` over the corners of the control box at the initial and the
//!   final state: how far the controls can drive it (the peak of a bang-bang rest-to-rest
//!   motion).
//!
//! Changing the unit of a state, a control or of time by any factor multiplies the matching
//! scale by the same factor, so the scaled problem — and with it every iterate, tolerance and
//! iteration count — is the same up to rounding. Where none of the data gives a positive
//! finite magnitude the scale falls back to 1 and the source says so.

use super::Scaling;
use crate::model::Model;
use crate::problem::Problem;
use serde::Serialize;

/// Where a scale came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ScaleSource {
    /// The boundary values (initial and final state).
    BoundaryData,
    /// The bounds of the variable.
    Bounds,
    /// The travel of the states it drives: `|Δxⱼ| / (T |∂fⱼ/∂xᵢ|)`.
    Kinematics,
    /// Half the largest rate `|f|` at the boundary states times the guess of T.
    Dynamics,
    /// The guess of the final time.
    TimeGuess,
    /// Nothing gave a positive finite magnitude: unit scale.
    Unit,
}

/// The largest number of control-box corners searched for the state scales (2^10).
const MAX_CORNER_CONTROLS: usize = 10;

/// `max_u |fᵢ(x, u)|` over the corners of the control box (the first 10 controls vary, the
/// others sit at the middle of their box), per state; non-finite values are skipped.
fn corner_rates(problem: &Problem, model: &Model, x: &[f64]) -> Vec<f64> {
    let (n, m) = (model.n_states(), model.n_controls());
    let mut ws = model.workspace();
    let mut f = vec![0.0; n];
    let mut rate = vec![0.0f64; n];
    let varied = m.min(MAX_CORNER_CONTROLS);
    for corner in 0..1usize << varied {
        let u: Vec<f64> = problem
            .controls
            .iter()
            .enumerate()
            .map(|(j, c)| match j < varied {
                true if corner >> j & 1 == 1 => c.max,
                true => c.min,
                false => 0.5 * (c.min + c.max),
            })
            .collect();
        model.evaluate_rhs(x, &u, &mut ws, &mut f);
        for (r, v) in rate.iter_mut().zip(&f) {
            if v.is_finite() {
                *r = r.max(v.abs());
            }
        }
    }
    rate
}

/// `|∂fⱼ/∂xᵢ|` for every pair of distinct states whose rate depends on the other, at the
/// point `x` with the controls at the middle of their box, as `(i, j, value)`.
fn rate_sensitivities(problem: &Problem, model: &Model, x: &[f64]) -> Vec<(usize, usize, f64)> {
    let n = model.n_states();
    let mut ws = model.workspace();
    let mut f = vec![0.0; n];
    let mut jx = vec![0.0; model.jacobian_states.entries.len()];
    let mut ju = vec![0.0; model.jacobian_controls.entries.len()];
    let u: Vec<f64> = problem
        .controls
        .iter()
        .map(|c| 0.5 * (c.min + c.max))
        .collect();
    model.evaluate(x, &u, &mut ws, &mut f, &mut jx, &mut ju);
    let js = &model.jacobian_states;
    js.rows
        .iter()
        .zip(&js.cols)
        .zip(&jx)
        .filter(|((j, i), d)| i != j && d.is_finite())
        .map(|((&j, &i), d)| (i, j, d.abs()))
        .collect()
}

/// Points at which the dynamics are sampled for the scales: the straight line from the
/// initial state to `end` at `SAMPLES` equal steps (both ends included).
const SAMPLES: usize = 8;

fn straight_line_points(problem: &Problem, end: &[f64]) -> Vec<Vec<f64>> {
    (0..=SAMPLES)
        .map(|k| {
            let s = k as f64 / SAMPLES as f64;
            problem
                .initial
                .iter()
                .zip(end)
                .map(|(a, b)| a + s * (b - a))
                .collect()
        })
        .collect()
}

/// For every state i, the values `|Δxⱼ| / |∂fⱼ/∂xᵢ|` over the other states j whose rate
/// depends on it (`Δ` from the initial state to `end`), with the largest sensitivity along
/// the straight line between them: divided by T, the size xᵢ must reach to move xⱼ over its
/// travel in the guessed time (a momentum that starts and ends at rest is sized by the
/// distance its coordinate travels). The largest, because a sensitivity that vanishes at a
/// point (`∂ẏ/∂θ = cos θ` at θ = π/2, which is 6e-17 in floating point) says nothing about
/// the size of xᵢ.
fn driven_travel(problem: &Problem, model: &Model, end: &[f64]) -> Vec<Vec<f64>> {
    let n = model.n_states();
    let mut largest: Vec<((usize, usize), f64)> = Vec::new();
    for point in &straight_line_points(problem, end) {
        for (i, j, d) in rate_sensitivities(problem, model, point) {
            match largest.iter_mut().find(|(pair, _)| *pair == (i, j)) {
                Some((_, v)) => *v = v.max(d),
                None => largest.push(((i, j), d)),
            }
        }
    }
    let mut out = vec![Vec::new(); n];
    for ((i, j), d) in largest {
        if d > 0.0 {
            out[i].push((end[j] - problem.initial[j]).abs() / d);
        }
    }
    out
}

/// The largest rate `maxᵤ |fᵢ|` of every state reached at the boundary states (`ends`) and
/// along the straight line between them (`line`).
struct Reach {
    ends: Vec<f64>,
    line: Vec<f64>,
}

impl Reach {
    fn of(problem: &Problem, model: &Model, end: &[f64]) -> Reach {
        let n = model.n_states();
        let mut reach = Reach {
            ends: vec![0.0; n],
            line: vec![0.0; n],
        };
        let points = straight_line_points(problem, end);
        for (k, point) in points.iter().enumerate() {
            let at_end = k == 0 || k + 1 == points.len();
            for (i, v) in corner_rates(problem, model, point).into_iter().enumerate() {
                reach.line[i] = reach.line[i].max(v);
                if at_end {
                    reach.ends[i] = reach.ends[i].max(v);
                }
            }
        }
        reach
    }
}

/// What the problem data say about the size of state `i`: the largest of its boundary
/// travel, its initial magnitude, its half bound width and the kinematic travels in `drive`
/// (per unit time); the controls' reach at the boundary states in the guessed time only when
/// the rest says nothing.
fn state_magnitude(
    problem: &Problem,
    i: usize,
    end: &[f64],
    reach: &Reach,
    drive: &[f64],
    time_scale: f64,
) -> (f64, ScaleSource) {
    let x0 = problem.initial[i];
    let b = problem.state_bounds[i];
    let mut candidates = vec![
        ((end[i] - x0).abs(), ScaleSource::BoundaryData),
        (x0.abs(), ScaleSource::BoundaryData),
        (
            match (b.min, b.max) {
                (Some(lo), Some(hi)) => 0.5 * (hi - lo),
                _ => 0.0,
            },
            ScaleSource::Bounds,
        ),
    ];
    // A state the boundary data and bounds say nothing about (a momentum from rest to rest)
    // is sized by how far the controls can drive it in the guessed time.
    if !candidates.iter().any(|(v, _)| v.is_finite() && *v > 0.0) {
        candidates.push((0.5 * time_scale * reach.ends[i], ScaleSource::Dynamics));
    }
    // A kinematic size beyond what the controls can drive the state to in the guessed time
    // anywhere along the straight line comes from a rate that barely depends on it (a
    // sensitivity at rounding level): it is cut to that reach.
    let line = reach.line[i];
    let reachable = match line.is_finite() && line > 0.0 {
        true => time_scale * line,
        false => f64::INFINITY,
    };
    candidates.extend(
        drive
            .iter()
            .map(|&d| ((d / time_scale).min(reachable), ScaleSource::Kinematics)),
    );
    let (s, source) = candidates
        .into_iter()
        .filter(|(v, _)| v.is_finite() && *v > 0.0)
        .fold((0.0, ScaleSource::Unit), |best, c| {
            if c.0 > best.0 {
                c
            } else {
                best
            }
        });
    (if source == ScaleSource::Unit { 1.0 } else { s }, source)
}

impl Scaling {
    /// Scales from the boundary data, the bounds, the dynamics at the boundary states and the
    /// guess `final_time` of T (see the module documentation).
    pub fn from_problem(problem: &Problem, model: &Model, final_time: f64) -> Scaling {
        let n = problem.states.len();
        let (time_scale, time_source) = if final_time.is_finite() && final_time > 0.0 {
            (final_time, ScaleSource::TimeGuess)
        } else {
            (1.0, ScaleSource::Unit)
        };
        let end = model.target_point(problem);
        let reach = Reach::of(problem, model, &end);
        let drive = driven_travel(problem, model, &end);
        let (state_scale, state_source): (Vec<f64>, Vec<ScaleSource>) = (0..n)
            .map(|i| state_magnitude(problem, i, &end, &reach, &drive[i], time_scale))
            .unzip();
        let (control_scale, control_source): (Vec<f64>, Vec<ScaleSource>) = problem
            .controls
            .iter()
            .map(|c| {
                let half = 0.5 * (c.max - c.min);
                if half.is_finite() && half > 0.0 {
                    (half, ScaleSource::Bounds)
                } else {
                    (1.0, ScaleSource::Unit)
                }
            })
            .unzip();
        Scaling {
            state_scale,
            state_offset: problem.initial.clone(),
            control_scale,
            control_offset: problem
                .controls
                .iter()
                .map(|c| 0.5 * (c.max + c.min))
                .collect(),
            time_scale,
            state_source,
            control_source,
            time_source,
        }
    }

    /// Unit scales and zero offsets (no scaling at all), for tests and comparisons.
    pub fn unit(states: usize, controls: usize, time_scale: f64) -> Scaling {
        Scaling {
            state_scale: vec![1.0; states],
            state_offset: vec![0.0; states],
            control_scale: vec![1.0; controls],
            control_offset: vec![0.0; controls],
            time_scale,
            state_source: vec![ScaleSource::Unit; states],
            control_source: vec![ScaleSource::Unit; controls],
            time_source: ScaleSource::TimeGuess,
        }
    }

    /// The names of the variables whose scale fell back to 1 because the data gave no
    /// magnitude (`"T"` for the time).
    pub fn unit_fallbacks(&self, problem: &Problem) -> Vec<String> {
        let mut out: Vec<String> = problem
            .states
            .iter()
            .zip(&self.state_source)
            .filter(|(_, s)| **s == ScaleSource::Unit)
            .map(|(st, _)| st.name.clone())
            .collect();
        out.extend(
            problem
                .controls
                .iter()
                .zip(&self.control_source)
                .filter(|(_, s)| **s == ScaleSource::Unit)
                .map(|(c, _)| c.name.clone()),
        );
        if self.time_source == ScaleSource::Unit {
            out.push("T".into());
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotor(inertia: f64, torque: f64) -> Problem {
        let text = format!(
            r#"
name = "rotor"
[parameters]
I = {inertia:e}
C = {torque:e}
[mechanics]
coordinates = ["q"]
momenta = ["p"]
inverse_mass = [["1/I"]]
forces = ["u"]
[controls]
u = {{ min = "-C", max = "C" }}
[initial]
q = 0.0
p = 0.0
[final]
q = 1.5
p = 0.0
"#
        );
        Problem::parse("rotor.toml", &text).unwrap()
    }

    #[test]
    fn scales_follow_the_units() {
        let a = rotor(2.0, 1.0);
        let b = rotor(2e4, 1e4);
        let (ma, mb) = (Model::new(&a), Model::new(&b));
        let (sa, sb) = (
            Scaling::from_problem(&a, &ma, 3.0),
            Scaling::from_problem(&b, &mb, 3.0),
        );
        // The angle is sized by its travel, the momentum by half of torque × time (above
        // the travel of the angle it drives, 1.5 / (3 · 1/2) = 1).
        assert_eq!(sa.state_scale[0], 1.5);
        assert_eq!(sa.state_source[1], ScaleSource::Dynamics);
        assert_eq!(sa.state_scale[1], 1.5);
        assert!((sb.state_scale[1] / sa.state_scale[1] - 1e4).abs() < 1e-12);
        assert!((sb.control_scale[0] / sa.control_scale[0] - 1e4).abs() < 1e-12);
        assert!(sa.unit_fallbacks(&a).is_empty());
    }

    fn car(heading: (&str, &str)) -> Problem {
        let text = format!(
            r#"
name = "car"
[dynamics]
x = "cos(th)"
y = "sin(th)"
th = "u"
[controls]
u = {{ min = -1, max = 1 }}
[initial]
x = 0.0
y = 0.0
th = {}
[final]
x = 4.0
y = -4.0
th = {}
"#,
            heading.0, heading.1
        );
        Problem::parse("car.toml", &text).unwrap()
    }

    #[test]
    fn a_sensitivity_at_rounding_level_does_not_size_a_state() {
        // ∂ẏ/∂θ = cos θ is 6e-17 at θ = π/2: the heading is sized by its travel, π/2, and the
        // kinematic 4 / (7 cos θ) of the initial state, not by 4 / (7 · 6e-17) = 1e16.
        let p = car(("0.0", "\"pi/2\""));
        let s = Scaling::from_problem(&p, &Model::new(&p), 7.0);
        assert_eq!(s.state_scale[2], std::f64::consts::FRAC_PI_2);
        // With the heading at π/2 at both ends every sensitivity of ẏ to θ is at rounding
        // level: the kinematic size is cut to the reach of the control in the guessed time.
        let p = car(("\"pi/2\"", "\"pi/2\""));
        let s = Scaling::from_problem(&p, &Model::new(&p), 7.0);
        assert_eq!(s.state_scale[2], 7.0);
        assert_eq!(s.state_source[2], ScaleSource::Kinematics);
    }

    #[test]
    fn no_magnitude_falls_back_to_unit_scale_and_says_so() {
        // States that neither move nor change at the boundary: x' = x·u from x = 0, y' = u
        // with u = 0 (z only makes the target differ from the start, which validation needs).
        let text = r#"
name = "still"
[dynamics]
x = "x*u"
y = "u"
z = "u"
[controls]
u = { min = 0, max = 0 }
[initial]
x = 0.0
y = 0.0
z = 0.0
[final]
y = 0.0
z = 1.0
"#;
        let p = Problem::parse("still.toml", text).unwrap();
        let s = Scaling::from_problem(&p, &Model::new(&p), f64::NAN);
        assert_eq!(s.state_scale[..2], [1.0, 1.0]);
        let fallbacks = s.unit_fallbacks(&p);
        assert_eq!(fallbacks[..3], ["x", "y", "u"]);
    }
}
