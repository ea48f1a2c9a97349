//! The polished extremal as a source of the values `[reference]` names: T, the switching
//! times, the subsystem times and the states and costates of a published table (with the
//! table's costate normalisation), read from the dense output of the shooting.

use super::IndirectSolution;
use crate::problem::{costate_name, Problem};
use crate::structure::{subsystem_time, ReferenceSource, SubsystemTime};

/// The polished extremal as a [`ReferenceSource`]. Columns of states outside the shot
/// subsystem are absent; costates are rescaled by the table's normalisation.
pub struct IndirectSource<'a> {
    problem: &'a Problem,
    solution: &'a IndirectSolution,
    subsystems: &'a [SubsystemTime],
    factor: f64,
    failure: Option<String>,
}

impl<'a> IndirectSource<'a> {
    /// With the table's normalisation applied when the file has one (a factor that is not
    /// positive, or a costate outside the shot subsystem, leaves λ0 = -1).
    pub fn new(
        problem: &'a Problem,
        solution: &'a IndirectSolution,
        subsystems: &'a [SubsystemTime],
    ) -> IndirectSource<'a> {
        let mut source = IndirectSource {
            problem,
            solution,
            subsystems,
            factor: 1.0,
            failure: None,
        };
        let normalize = problem
            .reference
            .as_ref()
            .and_then(|r| r.table.as_ref())
            .and_then(|t| t.normalize.as_ref());
        if let Some(n) = normalize {
            let name = &n.name;
            let t_final = solution.final_time;
            match source.raw(name, n.time) {
                _ if n.time > t_final => {
                    source.failure = Some(format!(
                        "{name}({}) is outside [0, {t_final_fixed}]",
                        n.time,
                        t_final_fixed = crate::numbers::Fixed(t_final, 6)
                    ));
                }
                Some((v, _)) => {
                    let factor = n.value / v;
                    if factor.is_finite() && factor > 0.0 {
                        source.factor = factor;
                    } else {
                        source.failure =
                            Some(format!(
                            "{name}({}) = {v_fixed} cannot be rescaled to {} by a positive factor",
                            n.time, n.value
                        , v_fixed = crate::numbers::Fixed(v, 6)));
                    }
                }
                None => {
                    source.failure = Some(format!(
                        "{name} is not a costate of the shot subsystem (its values are not determined)"
                    ));
                }
            }
        }
        source
    }

    /// The factor applied to (λ0, λ).
    pub fn factor(&self) -> f64 {
        self.factor
    }

    /// Column value (costates unscaled) and its index in z.
    fn raw(&self, name: &str, t: f64) -> Option<(f64, usize)> {
        let shot = &self.solution.shot;
        let n = shot.n();
        let c = shot
            .states
            .iter()
            .position(|&i| self.problem.states[i].name == name)
            .or_else(|| {
                shot.states
                    .iter()
                    .position(|&i| {
                        let s = &self.problem.states[i];
                        costate_name(&s.name, s.kind) == name
                    })
                    .map(|c| c + n)
            })?;
        Some((self.solution.state_costate_at(t)[c], c))
    }
}

impl ReferenceSource for IndirectSource<'_> {
    fn normalization_failure(&self) -> Option<String> {
        self.failure.clone()
    }

    fn final_time(&self) -> f64 {
        self.solution.final_time
    }

    fn switching_times(&self, control: &str) -> Vec<f64> {
        self.solution
            .shot
            .controls
            .iter()
            .position(|&k| self.problem.controls[k].name == control)
            .map(|local| self.solution.switching_times(local))
            .unwrap_or_default()
    }

    fn subsystem_time(&self, states: &[String]) -> Option<f64> {
        let shot: Vec<&str> = self
            .solution
            .shot
            .states
            .iter()
            .map(|&i| self.problem.states[i].name.as_str())
            .collect();
        let mut a: Vec<&str> = states.iter().map(String::as_str).collect();
        let mut b = shot.clone();
        a.sort_unstable();
        b.sort_unstable();
        if a == b {
            return Some(self.solution.final_time);
        }
        subsystem_time(self.problem, self.subsystems, states)
    }

    fn column(&self, name: &str, t: f64) -> Option<(f64, f64, f64)> {
        let (v, c) = self.raw(name, t)?;
        let scale = if c >= self.solution.shot.n() {
            self.factor
        } else {
            1.0
        };
        // The slope only widens the tolerance for the rounding of t: a central difference of
        // the dense output is plenty.
        let h = 1e-6 * self.solution.final_time;
        let (a, _) = self.raw(name, (t - h).max(0.0))?;
        let (b, _) = self.raw(name, (t + h).min(self.solution.final_time))?;
        let slope = (b - a) / (2.0 * h);
        Some((scale * v, scale * slope, 1e-9 * (1.0 + (scale * v).abs())))
    }
}
