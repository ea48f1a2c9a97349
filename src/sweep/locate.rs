//! Locating a structure change between two neighbouring points by bisection on the last key.
//!
//! Below the change structure A is extremal, above it B. At the bracket's midpoint the
//! continuation from A's side is tried first, then from B's: the side whose structure is
//! certified there moves to the midpoint. When neither continuation is accepted the whole
//! pipeline decides; a third structure there ends the bisection with a note (the bracket
//! holds more than one change). Each step halves the bracket, so a change is located to the
//! tolerance `τ` in `log2(h / τ)` steps from a grid spacing `h`.

use super::point::{solve_continued, solve_direct_point, Branch, Solved};
use super::record::{
    arc_changes, same_arcs, ArcChange, ArcEvent, Location, PointStart, Structure, StructureChange,
    Verdict,
};
use super::Sweep;
use crate::shooting::ExtremalStart;

/// Why one bisection step could not decide on which side of a structure change a value lies:
/// the bisection stops there and its change is reported with this as its note.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Undecided {
    /// The bracket is as narrow as floating-point numbers allow.
    #[error("the bracket reached the spacing of floating-point numbers")]
    FloatSpacing,
    /// The problem at the trial value is invalid.
    #[error("the problem is invalid there: {0}")]
    InvalidPoint(super::SweepError),
    /// The pipeline certified a structure of neither side.
    #[error("a third structure at {at}: {structure}")]
    ThirdStructure {
        /// The trial point.
        at: String,
        /// Its structure in words.
        structure: String,
    },
    /// Neither continuation nor the whole pipeline gave a certified extremal.
    #[error("at {at} neither structure continues and the pipeline is not certified ({reason})")]
    NeitherCertified {
        /// The trial point.
        at: String,
        /// Why the pipeline's point failed.
        reason: String,
    },
}

/// What one bisection step decided: the side whose structure holds at the trial value, its
/// new branch (none when decided by elimination), and, when both structures were certified
/// there, the difference of their T.
struct Decision {
    side: usize,
    branch: Option<Branch>,
    both: Option<f64>,
}

/// One side of the bracket: the key's value and the certified branch there.
struct Side {
    value: f64,
    branch: Branch,
    structure: Structure,
}

impl Sweep {
    /// The change between two neighbours of a line, located; `None` when they have the same
    /// structure or either is not certified (nothing to locate from).
    pub(super) fn change_between(&self, a: &Solved, b: &Solved) -> Option<StructureChange> {
        let (ba, bb) = (a.branch.as_ref()?, b.branch.as_ref()?);
        if same_arcs(&a.record.structure, &b.record.structure) {
            return None;
        }
        let last = self.grid.axes.len() - 1;
        let line_values: Vec<f64> = a.record.values[..last].to_vec();
        let mut sa = Side {
            value: a.record.values[last],
            branch: ba.clone(),
            structure: a.record.structure.clone(),
        };
        let mut sb = Side {
            value: b.record.values[last],
            branch: bb.clone(),
            structure: b.record.structure.clone(),
        };
        let tolerance = self.settings.bisection_tolerance;
        let (mut steps, mut note) = (0, None);
        let mut overlap: Option<(f64, f64, f64)> = None;
        while (sb.value - sa.value).abs() > tolerance && steps < self.settings.bisection_steps {
            steps += 1;
            match self.bisection_step(&line_values, [&sa, &sb]) {
                Ok((value, decision)) => {
                    if let Some(dt) = decision.both {
                        let (lo, hi, d) = overlap.unwrap_or((value, value, 0.0));
                        overlap = Some((lo.min(value), hi.max(value), d.max(dt)));
                    }
                    let s = if decision.side == 0 { &mut sa } else { &mut sb };
                    s.value = value;
                    if let Some(branch) = decision.branch {
                        s.branch = branch;
                    }
                }
                Err(why) => {
                    note = Some(why.to_string());
                    break;
                }
            }
        }
        if note.is_none() && (sb.value - sa.value).abs() > tolerance {
            note = Some(format!("stopped after {steps} bisection steps"));
        }
        let (below, above) = if sa.value <= sb.value {
            (&sa, &sb)
        } else {
            (&sb, &sa)
        };
        let arcs = arc_changes(&below.structure, &above.structure);
        let mut located = 0.5 * (sa.value + sb.value);
        let mut method = Location::Bisection;
        if note.is_some() {
            if let Some(z) = self.duration_root(below, above, &arcs) {
                located = z;
                method = Location::ArcDuration;
                note = None;
            }
        }
        Some(StructureChange {
            between: (a.record.index, b.record.index),
            key: self.spec.keys[last].clone(),
            line_values,
            located,
            method,
            bracket: (below.value, above.value),
            resolved: note.is_none(),
            note,
            overlap: overlap.map(|(lo, hi, _)| (lo, hi)),
            overlap_time_difference: overlap.map(|(_, _, d)| d),
            arcs,
            below: below.structure.clone(),
            above: above.structure.clone(),
            steps,
        })
    }

    /// Where the arcs that differ reach zero length, when the bisection cannot close the
    /// bracket because neither structure can be shot near the change (their differing arcs
    /// are then shorter than the shooting resolves): the durations of the arcs that die
    /// (below) and are born (above) are smooth in the key and vanish at the change, so their
    /// linear interpolation across the bracket and the secants through each side's last two
    /// extremals each estimate it. Accepted when at least two estimates agree to the
    /// tolerance inside the bracket.
    fn duration_root(&self, below: &Side, above: &Side, arcs: &[ArcChange]) -> Option<f64> {
        let duration = |start: &ExtremalStart, event: ArcEvent| -> Option<f64> {
            let mut total = None;
            for a in arcs.iter().filter(|a| a.event == event) {
                let k = self.spec.controls.iter().position(|c| *c == a.control)?;
                let j = start.shot.controls.iter().position(|&c| c == k)?;
                let (_, t0, t1) = *start.sequence.control_arcs(j).get(a.position)?;
                total = Some(total.unwrap_or(0.0) + (t1 - t0));
            }
            total
        };
        let mut estimates = Vec::new();
        let sides = [(below, ArcEvent::Dies), (above, ArcEvent::Born)];
        let now: Vec<Option<f64>> = sides
            .iter()
            .map(|(s, e)| duration(&s.branch.start, *e))
            .collect();
        if let (Some(d0), Some(d1)) = (now[0], now[1]) {
            let (v0, v1) = (below.value, above.value);
            estimates.push(v0 + (v1 - v0) * d0 / (d0 + d1));
        }
        for ((side, event), d1) in sides.iter().zip(&now) {
            let (Some(d1), Some((v0, prev))) = (d1, side.branch.previous.as_ref()) else {
                continue;
            };
            if let Some(d0) = duration(prev, *event) {
                if d1 != &d0 {
                    estimates.push(side.branch.value - d1 * (side.branch.value - v0) / (d1 - d0));
                }
            }
        }
        let (lo, hi) = (below.value, above.value);
        let inside: Vec<f64> = estimates
            .into_iter()
            .filter(|z| z.is_finite() && *z >= lo && *z <= hi)
            .collect();
        let spread = inside.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - inside.iter().copied().fold(f64::INFINITY, f64::min);
        (inside.len() >= 2 && spread <= self.settings.bisection_tolerance).then(|| inside[0])
    }

    /// One step: the side whose structure holds at the bracket's midpoint, with that value and
    /// its new branch. Exactly at a change the arc that differs has no length and neither
    /// structure can be shot there, so when the midpoint decides nothing the quarter points
    /// are tried (the bracket then shrinks to a quarter or three quarters).
    fn bisection_step(
        &self,
        line: &[f64],
        sides: [&Side; 2],
    ) -> Result<(f64, Decision), Undecided> {
        let mut why = Undecided::FloatSpacing;
        for fraction in [0.5, 0.25, 0.75] {
            let value = sides[0].value + fraction * (sides[1].value - sides[0].value);
            if value == sides[0].value || value == sides[1].value {
                return Err(Undecided::FloatSpacing);
            }
            let mut values = line.to_vec();
            values.push(value);
            match self.side_at(&values, sides) {
                Ok(decision) => return Ok((value, decision)),
                Err(e) => why = e,
            }
        }
        Err(why)
    }

    /// Which side's structure holds at `values`: its index (0 or 1) and the new branch, or
    /// why neither could be decided. When neither continues, the whole pipeline decides: a
    /// certified extremal of either structure puts the point on that side; a polished extremal
    /// of one side's structure whose certificate fails (the structure does not hold there)
    /// puts it on the other side by elimination, without a new branch.
    fn side_at(&self, values: &[f64], sides: [&Side; 2]) -> Result<Decision, Undecided> {
        let problem = self.problem_at(values).map_err(Undecided::InvalidPoint)?;
        let (s, n) = (&self.settings.pipeline, self.settings.intervals);
        // Both continuations: where both structures are certified they coincide to the
        // certificate's tolerances, and the change is not sharp there.
        let continued: Vec<Option<(Branch, f64)>> = sides
            .iter()
            .map(|side| {
                let solved =
                    solve_continued(&problem, &self.settings, (usize::MAX, values), &side.branch)?;
                Some((solved.branch?, solved.record.final_time?))
            })
            .collect();
        if let [Some((a, ta)), Some((_, tb))] = continued.as_slice() {
            return Ok(Decision {
                side: 0,
                branch: Some(a.clone()),
                both: Some((ta - tb).abs()),
            });
        }
        if let Some((k, Some((branch, _)))) =
            continued.into_iter().enumerate().find(|(_, c)| c.is_some())
        {
            return Ok(Decision {
                side: k,
                branch: Some(branch),
                both: None,
            });
        }
        let solved = solve_direct_point(&problem, s, n, (usize::MAX, values), PointStart::Direct);
        let at = self.assignment(values);
        let side_of = |structure: &Structure| {
            sides
                .iter()
                .position(|side| same_arcs(structure, &side.structure))
        };
        match (solved.branch, side_of(&solved.record.structure)) {
            (Some(branch), Some(k)) => Ok(Decision {
                side: k,
                branch: Some(branch),
                both: None,
            }),
            (None, Some(k)) if solved.record.verdict == Verdict::CertificateFailed => {
                Ok(Decision {
                    side: 1 - k,
                    branch: None,
                    both: None,
                })
            }
            (Some(_), None) => Err(Undecided::ThirdStructure {
                at,
                structure: super::structure_text(&solved.record.structure),
            }),
            (None, _) => Err(Undecided::NeitherCertified {
                at,
                reason: solved.record.reason.unwrap_or_default(),
            }),
        }
    }
}
