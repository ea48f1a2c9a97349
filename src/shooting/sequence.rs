//! Phase sequences: the arcs of every shot control merged on one time axis, and the edits
//! of the structure repair (docs/numerics.md §7).
//!
//! A phase is a maximal interval on which no shot control changes its arc; its modes say how
//! each control is given there. The direct structure gives the first sequence; the repair
//! inserts a short bang arc before a singular arc that cannot start where the state is, and
//! removes arcs whose duration collapses.

use super::error::SetupError;
use super::flow::ControlMode;
use crate::structure::{ArcKind, ControlStructure};

/// Phases with their start times.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseSequence {
    /// Modes per phase, one per shot control.
    pub phases: Vec<Vec<ControlMode>>,
    /// Start time of each phase.
    pub starts: Vec<f64>,
    /// T.
    pub final_time: f64,
}

impl PhaseSequence {
    /// Durations of the phases.
    pub fn durations(&self) -> Vec<f64> {
        (0..self.phases.len())
            .map(|j| self.end(j) - self.starts[j])
            .collect()
    }

    /// End time of phase `j`.
    pub fn end(&self, j: usize) -> f64 {
        self.starts.get(j + 1).copied().unwrap_or(self.final_time)
    }

    /// Merges the arcs of `controls` (the shot controls, in order) into phases. Junctions
    /// closer than `merge` are taken as one. A boundary arc becomes the mode of the state
    /// constraint it names in `constraints` (the analysis' constraints as written).
    pub fn from_structure(
        controls: &[&ControlStructure],
        constraints: &[String],
        final_time: f64,
        merge: f64,
    ) -> Result<PhaseSequence, SetupError> {
        let mut times: Vec<f64> = controls
            .iter()
            .flat_map(|c| c.switching_times.iter().copied())
            .filter(|&t| t > merge && t < final_time - merge)
            .collect();
        times.sort_by(f64::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() <= merge);
        let mut starts = vec![0.0];
        starts.extend(&times);
        let mut phases = Vec::new();
        for j in 0..starts.len() {
            let end = starts.get(j + 1).copied().unwrap_or(final_time);
            let mid = 0.5 * (starts[j] + end);
            let mut modes = Vec::new();
            for c in controls {
                let arc = c
                    .arcs
                    .iter()
                    .find(|a| a.start <= mid && mid <= a.end)
                    .or(c.arcs.last())
                    .ok_or_else(|| SetupError::NoArcs(c.name.clone()))?;
                modes.push(match arc.kind {
                    ArcKind::Bang => ControlMode::Fixed(arc.bound.unwrap_or(0.0)),
                    ArcKind::Singular => ControlMode::Singular,
                    ArcKind::Interior => ControlMode::Interior,
                    ArcKind::Saturated => ControlMode::Saturated,
                    // A coast of a norm group is its singular arc with the law u_g = 0.
                    ArcKind::Coast => ControlMode::Singular,
                    ArcKind::Free => return Err(SetupError::FreeControl(c.name.clone())),
                    ArcKind::Boundary => {
                        let named = arc.constraint.clone().unwrap_or_default();
                        match constraints.iter().position(|n| *n == named) {
                            Some(index) => ControlMode::Boundary(index),
                            None => {
                                return Err(SetupError::BoundaryArc {
                                    control: c.name.clone(),
                                    constraint: named,
                                })
                            }
                        }
                    }
                });
            }
            phases.push(modes);
        }
        Ok(PhaseSequence {
            phases,
            starts,
            final_time,
        })
    }

    /// The sequence with control `k` at `bound` on `[0, duration]` before whatever it did
    /// there (the other controls keep their first modes).
    pub fn with_initial_bang(&self, k: usize, bound: f64, duration: f64) -> PhaseSequence {
        let mut first = self.phases[0].clone();
        first[k] = ControlMode::Fixed(bound);
        let mut phases = vec![first];
        phases.extend(self.phases.iter().cloned());
        let mut starts = vec![0.0];
        starts.extend(self.starts.iter().map(|&t| t.max(duration)));
        starts[1] = duration;
        PhaseSequence {
            phases,
            starts,
            final_time: self.final_time,
        }
    }

    /// The sequence without phase `j` (its time goes to its neighbours; neighbours that then
    /// have equal modes are merged).
    pub fn without_phase(&self, j: usize) -> PhaseSequence {
        let mut phases = self.phases.clone();
        let mut starts = self.starts.clone();
        if phases.len() <= 1 {
            return self.clone();
        }
        let mid = 0.5 * (self.starts[j] + self.end(j));
        phases.remove(j);
        starts.remove(j);
        if j == 0 {
            starts[0] = 0.0;
        } else if j < starts.len() {
            starts[j] = mid;
        }
        let mut merged_phases: Vec<Vec<ControlMode>> = Vec::new();
        let mut merged_starts = Vec::new();
        for (p, s) in phases.into_iter().zip(starts) {
            if merged_phases.last() == Some(&p) {
                continue;
            }
            merged_phases.push(p);
            merged_starts.push(s);
        }
        PhaseSequence {
            phases: merged_phases,
            starts: merged_starts,
            final_time: self.final_time,
        }
    }

    /// The sequence with control `k` in `mode` on `[a, b]` (the phases there are split at
    /// `a` and `b`; neighbours that end up with equal modes are merged).
    pub fn with_arc(&self, k: usize, mode: ControlMode, a: f64, b: f64) -> PhaseSequence {
        let mut edges: Vec<f64> = self.starts.clone();
        for t in [a, b] {
            if t > 0.0 && t < self.final_time {
                edges.push(t);
            }
        }
        edges.sort_by(f64::total_cmp);
        edges.dedup();
        let mut phases: Vec<Vec<ControlMode>> = Vec::new();
        let mut starts = Vec::new();
        for (i, &s) in edges.iter().enumerate() {
            let e = edges.get(i + 1).copied().unwrap_or(self.final_time);
            let mid = 0.5 * (s + e);
            let j = self.starts.partition_point(|&t| t <= mid).saturating_sub(1);
            let mut modes = self.phases[j].clone();
            if mid >= a && mid <= b {
                modes[k] = mode;
            }
            if phases.last() == Some(&modes) {
                continue;
            }
            phases.push(modes);
            starts.push(s);
        }
        PhaseSequence {
            phases,
            starts,
            final_time: self.final_time,
        }
    }

    /// Per shot control, its arcs `(mode, start, end)` with consecutive equal modes merged.
    pub fn control_arcs(&self, k: usize) -> Vec<(ControlMode, f64, f64)> {
        let mut arcs: Vec<(ControlMode, f64, f64)> = Vec::new();
        for (j, modes) in self.phases.iter().enumerate() {
            let (a, b) = (self.starts[j], self.end(j));
            match arcs.last_mut() {
                Some(last) if last.0 == modes[k] => last.2 = b,
                _ => arcs.push((modes[k], a, b)),
            }
        }
        arcs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::structure::Arc;

    fn arc(kind: ArcKind, bound: Option<f64>, start: f64, end: f64) -> Arc {
        Arc {
            kind,
            bound,
            start,
            end,
            intervals: (0, 0),
            constraint: None,
        }
    }

    #[test]
    fn merges_two_controls_and_edits_the_sequence() {
        let u1 = ControlStructure {
            name: "u1".into(),
            arcs: vec![
                arc(ArcKind::Bang, Some(-1.0), 0.0, 3.1),
                arc(ArcKind::Bang, Some(1.0), 3.1, 3.9),
            ],
            switching_times: vec![3.1],
        };
        let u2 = ControlStructure {
            name: "u2".into(),
            arcs: vec![
                arc(ArcKind::Singular, None, 0.0, 2.7),
                arc(ArcKind::Bang, Some(6.0), 2.7, 3.3),
                arc(ArcKind::Bang, Some(-6.0), 3.3, 3.9),
            ],
            switching_times: vec![2.7, 3.3],
        };
        let s = PhaseSequence::from_structure(&[&u1, &u2], &[], 3.9, 1e-9).expect("phases");
        assert_eq!(s.starts, vec![0.0, 2.7, 3.1, 3.3]);
        assert_eq!(
            s.phases[0],
            vec![ControlMode::Fixed(-1.0), ControlMode::Singular]
        );
        assert_eq!(
            s.phases[3],
            vec![ControlMode::Fixed(1.0), ControlMode::Fixed(-6.0)]
        );
        let d = s.durations();
        assert!((d.iter().sum::<f64>() - 3.9).abs() < 1e-12);
        let with = s.with_initial_bang(1, -6.0, 1e-3);
        assert_eq!(with.phases.len(), 5);
        assert_eq!(with.starts[..2], [0.0, 1e-3]);
        assert_eq!(with.phases[0][1], ControlMode::Fixed(-6.0));
        assert_eq!(with.control_arcs(1).len(), 4);
        let back = with.without_phase(0);
        assert_eq!(back.phases, s.phases);
        // Removing the middle bang(+6) arc of u2 merges nothing here (u1 still switches).
        let fewer = s.without_phase(1);
        assert_eq!(fewer.phases.len(), 3);
        // An arc of u1 = +1 inside its first arc splits phase 0 in three.
        let split = s.with_arc(0, ControlMode::Fixed(1.0), 1.0, 1.5);
        assert_eq!(split.starts, vec![0.0, 1.0, 1.5, 2.7, 3.1, 3.3]);
        assert_eq!(split.phases[1][0], ControlMode::Fixed(1.0));
        assert_eq!(split.control_arcs(0).len(), 4);
        // Over the end of the horizon: the last arc of u1 becomes -1 from 3.5 on.
        let tail = s.with_arc(0, ControlMode::Fixed(-1.0), 3.5, 3.9);
        assert_eq!(tail.starts.last(), Some(&3.5));
        assert_eq!(tail.control_arcs(0).len(), 3);
    }
}
