//! A saved `solution.json` read back for `plot` and `transcribe --guess`, and checked before
//! either uses it: a hand-edited or truncated file must be refused naming the file and the
//! field, not drawn into figures that mean nothing or taken as a start that is not one.
//!
//! What the writer produces, and so what is checked ([`check_solution`]): every node series
//! (`t` and the values per name of `trajectory`, `costates`, `switching_functions`,
//! `indirect_trajectory`) has at least two nodes; its times are finite, start at 0 and end at
//! their final time (`direct.final_time`, `structure.mesh.final_time`, `indirect.final_time`:
//! each positive and finite) within rounding, and increase (strictly on a mesh; the polished
//! extremal's grid repeats each phase boundary, so there they only may not decrease); every
//! series of values is as long as its `t`; the states and controls are finite. Costates,
//! switching functions and H may hold `null`: the structure stage writes one where its
//! estimate is not finite, and the figures leave a gap there.

use super::{from_json, ReadError};
use crate::report::direct::SolutionReport;
use indexmap::IndexMap;
use std::path::{Path, PathBuf};

/// What a saved solution is read for, which decides what of it must be consistent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolutionUse {
    /// A start for another solve: the direct trajectory and its final time (the values of
    /// the problem's states and controls are checked finite where they are taken,
    /// [`SolutionReport::to_trajectory`]).
    Guess,
    /// The figures of `plot`: every series they draw.
    Figures,
}

/// Why a saved solution cannot be used, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum SolutionFileError {
    /// The file cannot be read.
    #[error("{}: cannot read it: {source}", file.display())]
    Unreadable {
        /// The file.
        file: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The file is not JSON of a solution (a missing field, a value of the wrong type).
    #[error("{}{}: not a solution written by rigid-tmin transcribe: {}", file.display(), place(error), unplaced(error))]
    NotASolution {
        /// The file.
        file: PathBuf,
        /// serde's complaint, with its field and place.
        error: ReadError,
    },
    /// The file is a solution whose parts do not agree.
    #[error("{}: {problem}", file.display())]
    Inconsistent {
        /// The file.
        file: PathBuf,
        /// What does not agree.
        problem: Inconsistency,
    },
}

fn place(e: &ReadError) -> String {
    e.place.map_or(String::new(), |(l, c)| format!(":{l}:{c}"))
}

fn unplaced(e: &ReadError) -> String {
    ReadError {
        place: None,
        ..e.clone()
    }
    .to_string()
}

/// A part of a saved solution that does not agree with the others, named by its field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Inconsistency {
    /// A final time that is not a positive finite number.
    #[error("`{field}` is {}: a final time must be a positive finite number", shown(*value))]
    FinalTime {
        /// `direct.final_time`, `structure.mesh.final_time` or `indirect.final_time`.
        field: String,
        /// Its value (NaN for `null`).
        value: f64,
    },
    /// Fewer than two nodes.
    #[error("`{field}` has {nodes} node(s): a solution has at least 2 (t = 0 and t = T)")]
    TooFewNodes {
        /// The times.
        field: String,
        /// How many there are.
        nodes: usize,
    },
    /// A value that is not finite.
    #[error("`{field}` is not finite at node {node} (null in the file)")]
    NonFinite {
        /// The series.
        field: String,
        /// The first such node.
        node: usize,
    },
    /// Times that go back (or, on a mesh, repeat).
    #[error("`{field}` is not increasing (t[{node}] = {} after t[{}] = {})", crate::numbers::shown(.value), node - 1, crate::numbers::shown(.previous))]
    NotIncreasing {
        /// The times.
        field: String,
        /// The first node not after its predecessor (at least 1).
        node: usize,
        /// Its time.
        value: f64,
        /// The time of the node before.
        previous: f64,
    },
    /// Times that do not start at 0.
    #[error("`{field}` starts at {}, not at 0", crate::numbers::shown(.value))]
    Start {
        /// The times.
        field: String,
        /// The first time.
        value: f64,
    },
    /// Times that do not end at their final time.
    #[error("`{field}` ends at {}, not at the final time `{final_field}` = {}", crate::numbers::shown(.value), crate::numbers::shown(.final_time))]
    End {
        /// The times.
        field: String,
        /// The last time.
        value: f64,
        /// The final time's field.
        final_field: String,
        /// The final time.
        final_time: f64,
    },
    /// A series of values of another length than its times.
    #[error("`{field}` has {found} values where `{times}` has {nodes}")]
    Length {
        /// The series.
        field: String,
        /// Its length.
        found: usize,
        /// Its times.
        times: String,
        /// Their number.
        nodes: usize,
    },
}

/// A number as the file has it: NaN was `null`.
fn shown(v: f64) -> String {
    if v.is_nan() {
        "null".into()
    } else {
        v.to_string()
    }
}

/// Relative tolerance of the first and last time against 0 and T: the writer's times are
/// `s·T` with `s` from exactly 0 to exactly 1, and JSON keeps every digit, so this only
/// leaves room for a file rewritten with 15 or 16 significant digits.
const ROUNDING: f64 = 1e-12;

/// Reads `file` as a saved solution and checks it for `purpose` ([`check_solution`]).
pub fn read_solution(
    file: &Path,
    purpose: SolutionUse,
) -> Result<SolutionReport, SolutionFileError> {
    let text = std::fs::read_to_string(file).map_err(|source| SolutionFileError::Unreadable {
        file: file.to_path_buf(),
        source,
    })?;
    let report: SolutionReport =
        from_json(&text).map_err(|error| SolutionFileError::NotASolution {
            file: file.to_path_buf(),
            error,
        })?;
    check_solution(&report, purpose).map_err(|problem| SolutionFileError::Inconsistent {
        file: file.to_path_buf(),
        problem,
    })?;
    Ok(report)
}

/// Checks that the parts of `report` that `purpose` uses agree (module docs): the first
/// disagreement found, in the order trajectory, costates, switching functions, extremal.
pub fn check_solution(report: &SolutionReport, purpose: SolutionUse) -> Result<(), Inconsistency> {
    let figures = purpose == SolutionUse::Figures;
    let direct_end = positive("direct.final_time", report.direct.final_time)?;
    let tr = &report.trajectory;
    let times = Times::new("trajectory.t", &tr.t, true, Some(direct_end));
    times.check()?;
    times.series("trajectory.states", &tr.states, figures)?;
    times.series("trajectory.controls", &tr.controls, figures)?;
    if !figures {
        return Ok(());
    }
    let mesh_end = report
        .structure
        .as_ref()
        .map(|s| positive("structure.mesh.final_time", s.mesh.final_time))
        .transpose()?;
    for (name, series) in [
        ("costates", &report.costates),
        ("switching_functions", &report.switching_functions),
    ] {
        if let Some(s) = series {
            let times = Times::new(&format!("{name}.t"), &s.t, true, mesh_end.clone());
            times.check()?;
            times.series(name, &s.series, false)?;
        }
    }
    if let Some(x) = &report.indirect_trajectory {
        let end = report
            .indirect
            .as_ref()
            .map(|i| positive("indirect.final_time", i.final_time))
            .transpose()?;
        let times = Times::new("indirect_trajectory.t", &x.t, false, end);
        times.check()?;
        times.series("indirect_trajectory.states", &x.states, true)?;
        times.series("indirect_trajectory.controls", &x.controls, true)?;
        times.series("indirect_trajectory.costates", &x.costates, false)?;
        let sf = &x.switching_functions;
        times.series("indirect_trajectory.switching_functions", sf, false)?;
        times.values("indirect_trajectory.hamiltonian", &x.hamiltonian, false)?;
    }
    Ok(())
}

/// A final time's field and value, checked positive and finite.
fn positive(field: &str, value: f64) -> Result<(String, f64), Inconsistency> {
    if value.is_finite() && value > 0.0 {
        Ok((field.to_string(), value))
    } else {
        Err(Inconsistency::FinalTime {
            field: field.to_string(),
            value,
        })
    }
}

/// The node times of one group of series, and the final time they end at (when the file
/// has it).
struct Times<'a> {
    field: String,
    t: &'a [f64],
    strict: bool,
    end: Option<(String, f64)>,
}

impl<'a> Times<'a> {
    fn new(field: &str, t: &'a [f64], strict: bool, end: Option<(String, f64)>) -> Times<'a> {
        Times {
            field: field.to_string(),
            t,
            strict,
            end,
        }
    }

    /// At least two nodes, finite, increasing, from 0 to the final time.
    fn check(&self) -> Result<(), Inconsistency> {
        let (t, field) = (self.t, &self.field);
        if t.len() < 2 {
            return Err(Inconsistency::TooFewNodes {
                field: field.clone(),
                nodes: t.len(),
            });
        }
        finite(field, t)?;
        let back = |k: &usize| {
            let (a, b) = (t[*k - 1], t[*k]);
            b < a || (self.strict && b == a)
        };
        if let Some(node) = (1..t.len()).find(back) {
            return Err(Inconsistency::NotIncreasing {
                field: field.clone(),
                node,
                value: t[node],
                previous: t[node - 1],
            });
        }
        let (first, last) = (t[0], t[t.len() - 1]);
        let scale = self.end.as_ref().map_or(last.abs(), |(_, end)| *end);
        if first.abs() > ROUNDING * scale {
            return Err(Inconsistency::Start {
                field: field.clone(),
                value: first,
            });
        }
        match &self.end {
            Some((final_field, end)) if (last - end).abs() > ROUNDING * end => {
                Err(Inconsistency::End {
                    field: field.clone(),
                    value: last,
                    final_field: final_field.clone(),
                    final_time: *end,
                })
            }
            _ => Ok(()),
        }
    }

    /// Every series of `group` as long as the times, and finite where `finite_values`.
    fn series(
        &self,
        group: &str,
        series: &IndexMap<String, Vec<f64>>,
        finite_values: bool,
    ) -> Result<(), Inconsistency> {
        for (name, values) in series {
            self.values(&format!("{group}.{name}"), values, finite_values)?;
        }
        Ok(())
    }

    /// One series as long as the times, and finite where `finite_values`.
    fn values(
        &self,
        field: &str,
        values: &[f64],
        finite_values: bool,
    ) -> Result<(), Inconsistency> {
        if values.len() != self.t.len() {
            return Err(Inconsistency::Length {
                field: field.to_string(),
                found: values.len(),
                times: self.field.clone(),
                nodes: self.t.len(),
            });
        }
        if finite_values {
            finite(field, values)?;
        }
        Ok(())
    }
}

/// Every value finite.
fn finite(field: &str, values: &[f64]) -> Result<(), Inconsistency> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(node) => Err(Inconsistency::NonFinite {
            field: field.to_string(),
            node,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
#[path = "read_solution_tests.rs"]
mod tests;
