//! The refinement check (docs/numerics.md §5): the structure found on N intervals against the
//! one found on 2N, warm-started from the first. A structure of the true optimum keeps its
//! arcs and its switching times move by O(h) or less; chattering (Fuller's phenomenon) shows
//! as switches that multiply when the mesh is refined.

use super::{ArcKind, ControlStructure, StructureAnalysis};
use serde::{Deserialize, Serialize};

/// What the refinement check calls stable, moving or chattering.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RefinementSettings {
    /// A switching time that moves by more than this many coarse intervals `h = T/N` between
    /// N and 2N is still moving (the optimum's junctions move by O(h) or less).
    pub switch_shift: f64,
    /// T that changes by more than this fraction between N and 2N is still moving (a
    /// structure without switches compares equal on any mesh, so T must settle too).
    pub time_change: f64,
    /// A control that gains at least this many switches on 2N is suspected of chattering
    /// (Fuller's phenomenon); fewer new switches only change the structure.
    pub chattering_switches: usize,
}

impl Default for RefinementSettings {
    fn default() -> RefinementSettings {
        RefinementSettings {
            switch_shift: 1.0,
            time_change: 1e-2,
            chattering_switches: 2,
        }
    }
}

/// The verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RefinementVerdict {
    /// Same arcs; every switching time moved by at most one coarse interval (by default:
    /// [`RefinementSettings::switch_shift`]).
    Stable,
    /// Same arcs, but some switching time moved by more than one coarse interval, or T by
    /// more than 1 % ([`RefinementSettings::time_change`]).
    Moving,
    /// The arcs differ, with at most one switch more per control.
    Changed,
    /// Some control gained two or more switches
    /// ([`RefinementSettings::chattering_switches`]).
    ChatteringSuspected,
}

impl RefinementVerdict {
    /// In words.
    pub fn describe(self) -> &'static str {
        match self {
            RefinementVerdict::Stable => "stable",
            RefinementVerdict::Moving => "same arcs, switching times or T still moving",
            RefinementVerdict::Changed => "structure changed under refinement",
            RefinementVerdict::ChatteringSuspected => "chattering suspected",
        }
    }
}

/// The comparison of the two meshes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RefinementCheck {
    /// N and 2N.
    pub intervals: (usize, usize),
    /// The verdict.
    pub verdict: RefinementVerdict,
    /// T on both meshes.
    pub final_times: (f64, f64),
    /// Per control: its switching times on 2N and their shift from N (when the arcs match).
    pub controls: Vec<RefinedControl>,
}

/// One control under refinement.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RefinedControl {
    /// Name.
    pub name: String,
    /// Arc kinds (and bounds) agree.
    pub same_arcs: bool,
    /// Switches on N and on 2N.
    pub switches: (usize, usize),
    /// Switching times on 2N.
    pub fine_switching_times: Vec<f64>,
    /// `t(2N) - t(N)` per switch when the arcs agree.
    pub shifts: Vec<f64>,
}

/// Compares the structure on N (`coarse`, T and N given) with the one on 2N.
pub fn compare_refinement(
    (coarse, coarse_n, coarse_time): (&StructureAnalysis, usize, f64),
    (fine, fine_n, fine_time): (&StructureAnalysis, usize, f64),
    settings: &RefinementSettings,
) -> RefinementCheck {
    let h = coarse_time / coarse_n as f64;
    let (mut verdict, controls) = compare_controls(&coarse.controls, &fine.controls, h, settings);
    // A structure without switches compares equal on any mesh: T itself must settle too.
    if (fine_time - coarse_time).abs() > settings.time_change * coarse_time.abs() {
        verdict = verdict.max_by_severity(RefinementVerdict::Moving);
    }
    RefinementCheck {
        intervals: (coarse_n, fine_n),
        verdict,
        final_times: (coarse_time, fine_time),
        controls,
    }
}

/// The verdict over all controls (the most severe one) and the per-control comparison; `h` is
/// the coarse mesh's interval. Free controls take no part in the verdict.
pub fn compare_controls(
    coarse: &[ControlStructure],
    fine: &[ControlStructure],
    h: f64,
    settings: &RefinementSettings,
) -> (RefinementVerdict, Vec<RefinedControl>) {
    let mut verdict = RefinementVerdict::Stable;
    let mut controls = Vec::new();
    for (c, f) in coarse.iter().zip(fine) {
        let key = |a: &super::Arc| (a.kind, a.bound.map(f64::to_bits));
        let same_arcs = c.arcs.len() == f.arcs.len()
            && c.arcs.iter().zip(&f.arcs).all(|(a, b)| key(a) == key(b));
        let free = c.arcs.iter().all(|a| a.kind == ArcKind::Free);
        let switches = (c.switching_times.len(), f.switching_times.len());
        let shifts: Vec<f64> = if same_arcs {
            c.switching_times
                .iter()
                .zip(&f.switching_times)
                .map(|(a, b)| b - a)
                .collect()
        } else {
            Vec::new()
        };
        if !free {
            let this = if !same_arcs {
                if switches.1 >= switches.0 + settings.chattering_switches {
                    RefinementVerdict::ChatteringSuspected
                } else {
                    RefinementVerdict::Changed
                }
            } else if shifts.iter().any(|s| s.abs() > settings.switch_shift * h) {
                RefinementVerdict::Moving
            } else {
                RefinementVerdict::Stable
            };
            verdict = verdict.max_by_severity(this);
        }
        controls.push(RefinedControl {
            name: c.name.clone(),
            same_arcs,
            switches,
            fine_switching_times: f.switching_times.clone(),
            shifts,
        });
    }
    (verdict, controls)
}

impl RefinementVerdict {
    fn severity(self) -> u8 {
        match self {
            RefinementVerdict::Stable => 0,
            RefinementVerdict::Moving => 1,
            RefinementVerdict::Changed => 2,
            RefinementVerdict::ChatteringSuspected => 3,
        }
    }

    fn max_by_severity(self, other: RefinementVerdict) -> RefinementVerdict {
        if other.severity() > self.severity() {
            other
        } else {
            self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::structure::Arc;

    /// Bang arcs alternating between ±1 with the given switching times on [0, 1].
    fn bang_bang(name: &str, switches: &[f64]) -> ControlStructure {
        let mut edges = vec![0.0];
        edges.extend_from_slice(switches);
        edges.push(1.0);
        let arcs = edges
            .windows(2)
            .enumerate()
            .map(|(k, w)| Arc {
                kind: ArcKind::Bang,
                bound: Some(if k % 2 == 0 { 1.0 } else { -1.0 }),
                start: w[0],
                end: w[1],
                intervals: (0, 0),
                constraint: None,
            })
            .collect();
        ControlStructure {
            name: name.into(),
            arcs,
            switching_times: switches.to_vec(),
        }
    }

    #[test]
    fn switches_that_move_by_less_than_an_interval_are_stable() {
        let coarse = [bang_bang("u", &[0.5])];
        let fine = [bang_bang("u", &[0.5004])];
        let (verdict, controls) =
            compare_controls(&coarse, &fine, 0.01, &RefinementSettings::default());
        assert_eq!(verdict, RefinementVerdict::Stable);
        assert!((controls[0].shifts[0] - 4e-4).abs() < 1e-12);
        let fine = [bang_bang("u", &[0.52])];
        assert_eq!(
            compare_controls(&coarse, &fine, 0.01, &RefinementSettings::default()).0,
            RefinementVerdict::Moving
        );
    }

    #[test]
    fn switches_that_multiply_near_a_junction_flag_chattering() {
        // Fuller-like: on 2N the arcs near t = 0.8 split into shorter and shorter ones.
        let coarse = [bang_bang("u", &[0.5, 0.8])];
        let fine = [bang_bang("u", &[0.5, 0.8, 0.9, 0.95, 0.975])];
        let (verdict, controls) =
            compare_controls(&coarse, &fine, 0.01, &RefinementSettings::default());
        assert_eq!(verdict, RefinementVerdict::ChatteringSuspected);
        assert_eq!(controls[0].switches, (2, 5));
        assert!(controls[0].shifts.is_empty());
        let one_more = [bang_bang("u", &[0.5, 0.8, 0.9])];
        assert_eq!(
            compare_controls(&coarse, &one_more, 0.01, &RefinementSettings::default()).0,
            RefinementVerdict::Changed
        );
    }

    #[test]
    fn the_thresholds_of_the_verdict_are_its_settings() {
        let coarse = [bang_bang("u", &[0.5, 0.8])];
        // A shift of 4e-4 is stable at one interval of 0.01, moving at a hundredth of one.
        let shifted = [bang_bang("u", &[0.5004, 0.8])];
        let strict = RefinementSettings {
            switch_shift: 0.01,
            ..Default::default()
        };
        assert_eq!(
            compare_controls(&coarse, &shifted, 0.01, &strict).0,
            RefinementVerdict::Moving
        );
        // Three new switches: chattering by default, a changed structure when four are asked.
        let fine = [bang_bang("u", &[0.5, 0.8, 0.9, 0.95, 0.975])];
        let patient = RefinementSettings {
            chattering_switches: 4,
            ..Default::default()
        };
        assert_eq!(
            compare_controls(&coarse, &fine, 0.01, &patient).0,
            RefinementVerdict::Changed
        );
    }

    #[test]
    fn a_free_control_takes_no_part_in_the_verdict() {
        let free = |switches: &[f64]| {
            let mut c = bang_bang("w", switches);
            for a in &mut c.arcs {
                a.kind = ArcKind::Free;
                a.bound = None;
            }
            c
        };
        let coarse = [bang_bang("u", &[0.5]), free(&[])];
        let fine = [bang_bang("u", &[0.5]), free(&[0.1, 0.2, 0.3])];
        assert_eq!(
            compare_controls(&coarse, &fine, 0.01, &RefinementSettings::default()).0,
            RefinementVerdict::Stable
        );
    }
}
