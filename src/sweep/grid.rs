//! The grid of a sweep: which numbers of the problem file vary (keys), over which values, and
//! how the points are cut into continuation chunks.
//!
//! A key names one number of the file: `parameters.NAME`, `initial.NAME`, `final.NAME` (a
//! fixed final value), `controls.NAME.min` / `controls.NAME.max` or `state_bounds.NAME.min` /
//! `state_bounds.NAME.max` (a bound of a state, which the file need not give: a state bound is
//! optional on either side, so the value is added where the file has none). Values are `START:STOP:COUNT`
//! (COUNT equally spaced values, both ends included) or a list `a,b,c`. With several keys the
//! grid is their Cartesian product, the last key varying fastest; continuation runs along the
//! last key, so every *line* (the other keys fixed) is one continuation path, cut into chunks
//! of a fixed length that do not depend on how many threads or shards run them.

use super::SweepError;

/// The most points a sweep may have (a bound on the work and the output of one command).
pub const MAX_POINTS: usize = 100_000;

/// One number of the problem file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SweepKey {
    /// `parameters.NAME`.
    Parameter(String),
    /// `initial.NAME`: the initial value of a state.
    Initial(String),
    /// `final.NAME`: the fixed final value of a state.
    Final(String),
    /// `controls.NAME.min` (`upper` false) or `controls.NAME.max`.
    ControlBound {
        /// The control.
        control: String,
        /// `max` rather than `min`.
        upper: bool,
    },
    /// `state_bounds.NAME.min` (`upper` false) or `state_bounds.NAME.max`.
    StateBound {
        /// The state.
        state: String,
        /// `max` rather than `min`.
        upper: bool,
    },
}

/// What a key may be, for the message of one that is none of them.
const KEY_FORMS: &str = "expected parameters.NAME, initial.NAME, final.NAME, controls.NAME.min|max or state_bounds.NAME.min|max";

impl SweepKey {
    /// Reads `parameters.NAME`, `initial.NAME`, `final.NAME`, `controls.NAME.min|max`,
    /// `state_bounds.NAME.min|max`.
    pub fn parse(text: &str) -> Result<SweepKey, SweepError> {
        let bad = |reason: &str| SweepError::Key {
            key: text.to_string(),
            reason: reason.to_string(),
        };
        let parts: Vec<&str> = text.split('.').collect();
        if parts.iter().any(|p| p.trim().is_empty()) {
            return Err(bad(KEY_FORMS));
        }
        match parts.as_slice() {
            ["parameters", name] => Ok(SweepKey::Parameter(name.to_string())),
            ["initial", name] => Ok(SweepKey::Initial(name.to_string())),
            ["final", name] => Ok(SweepKey::Final(name.to_string())),
            ["controls", name, "min"] => Ok(SweepKey::ControlBound {
                control: name.to_string(),
                upper: false,
            }),
            ["controls", name, "max"] => Ok(SweepKey::ControlBound {
                control: name.to_string(),
                upper: true,
            }),
            ["controls", _, other] => Err(bad(&format!(
                "a control has the bounds min and max, not `{other}`"
            ))),
            ["state_bounds", name, side @ ("min" | "max")] => Ok(SweepKey::StateBound {
                state: name.to_string(),
                upper: *side == "max",
            }),
            ["state_bounds", _, other] => Err(bad(&format!(
                "a state has the bounds min and max, not `{other}`"
            ))),
            _ => Err(bad(KEY_FORMS)),
        }
    }

    /// The table path of the number in the file.
    fn path(&self) -> Vec<&str> {
        match self {
            SweepKey::Parameter(n) => vec!["parameters", n],
            SweepKey::Initial(n) => vec!["initial", n],
            SweepKey::Final(n) => vec!["final", n],
            SweepKey::ControlBound { control, upper } => {
                vec!["controls", control, if *upper { "max" } else { "min" }]
            }
            SweepKey::StateBound { state, upper } => {
                vec!["state_bounds", state, if *upper { "max" } else { "min" }]
            }
        }
    }

    /// Checks that the file has this number (a number or, for a bound or parameter, an
    /// expression that the value replaces). A state bound the file does not give is added by
    /// [`SweepKey::set`]; its state is checked by [`SweepKey::check_state`].
    pub fn check(&self, table: &toml::Table) -> Result<(), SweepError> {
        let path = self.path();
        let optional = matches!(self, SweepKey::StateBound { .. });
        let mut node = table;
        for (depth, part) in path.iter().enumerate() {
            let last = depth + 1 == path.len();
            let found = node.get(*part);
            if found.is_none() && optional {
                return Ok(());
            }
            let missing = || SweepError::Key {
                key: self.to_string(),
                reason: if depth == 0 {
                    format!("the file has no [{part}] table")
                } else {
                    format!("[{}] has no `{part}`", path[..depth].join("."))
                },
            };
            match found {
                None => return Err(missing()),
                Some(toml::Value::Table(t)) if !last => node = t,
                Some(toml::Value::Float(_) | toml::Value::Integer(_)) if last => return Ok(()),
                Some(toml::Value::String(_))
                    if last && !matches!(self, SweepKey::Initial(_) | SweepKey::Final(_)) =>
                {
                    return Ok(())
                }
                Some(_) => {
                    return Err(SweepError::Key {
                        key: self.to_string(),
                        reason: format!("`{}` is not a number", path[..=depth].join(".")),
                    })
                }
            }
        }
        Ok(())
    }

    /// That a state bound names a state of the problem (`states`, in file order): the file
    /// need not bound it, but a bound of no state cannot be added. Other keys pass.
    pub fn check_state(&self, states: &[&str]) -> Result<(), SweepError> {
        match self {
            SweepKey::StateBound { state, .. } if !states.contains(&state.as_str()) => {
                Err(SweepError::Key {
                    key: self.to_string(),
                    reason: format!("unknown state `{state}`; states: {}", states.join(" ")),
                })
            }
            _ => Ok(()),
        }
    }

    /// Sets the number in `table` (which [`SweepKey::check`] accepted), adding the tables of a
    /// state bound the file does not give.
    pub fn set(&self, table: &mut toml::Table, value: f64) {
        let path = self.path();
        let mut node = table;
        for part in &path[..path.len() - 1] {
            let entry = node
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            match entry {
                toml::Value::Table(t) => node = t,
                _ => return,
            }
        }
        node.insert(path[path.len() - 1].to_string(), toml::Value::Float(value));
    }
}

impl std::fmt::Display for SweepKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.path().join("."))
    }
}

/// One varied key with its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The key.
    pub key: SweepKey,
    /// Its values, in sweep order.
    pub values: Vec<f64>,
}

impl Axis {
    /// Reads `KEY=START:STOP:COUNT` or `KEY=a,b,c`.
    pub fn parse(spec: &str) -> Result<Axis, SweepError> {
        let (key, values) = spec.split_once('=').ok_or_else(|| SweepError::Key {
            key: spec.to_string(),
            reason: "expected KEY=START:STOP:COUNT or KEY=a,b,c".into(),
        })?;
        let key = SweepKey::parse(key.trim())?;
        let bad = |reason: String| SweepError::Values {
            key: key.to_string(),
            reason,
        };
        let number = |t: &str| -> Result<f64, SweepError> {
            match t.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(bad(format!("`{}` is not a finite number", t.trim()))),
            }
        };
        let values = if values.contains(':') {
            let parts: Vec<&str> = values.split(':').collect();
            let [start, stop, count] = parts.as_slice() else {
                return Err(bad("a range is START:STOP:COUNT".into()));
            };
            let (start, stop) = (number(start)?, number(stop)?);
            let count: usize = count
                .trim()
                .parse()
                .map_err(|_| bad(format!("COUNT `{}` is not a whole number", count.trim())))?;
            range(start, stop, count).map_err(|e| bad(e.to_string()))?
        } else {
            values
                .split(',')
                .map(number)
                .collect::<Result<Vec<f64>, SweepError>>()?
        };
        if values.is_empty() {
            return Err(bad("no values".into()));
        }
        for (i, a) in values.iter().enumerate() {
            if values[..i].contains(a) {
                return Err(bad(format!("the value {a} is listed twice")));
            }
        }
        Ok(Axis { key, values })
    }
}

/// Why `START:STOP:COUNT` gives no range.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum RangeError {
    /// No values.
    #[error("COUNT 0: an empty range")]
    Empty,
    /// One value cannot be both ends.
    #[error("COUNT 1 cannot reach STOP from a different START")]
    OneValue,
    /// Several values on no interval.
    #[error("START equals STOP: an empty range")]
    NoInterval,
    /// More values than a sweep may have.
    #[error("COUNT {0} exceeds {MAX_POINTS} points")]
    TooMany(usize),
}

/// `count` equally spaced values from `start` to `stop`, both included.
fn range(start: f64, stop: f64, count: usize) -> Result<Vec<f64>, RangeError> {
    match count {
        0 => Err(RangeError::Empty),
        1 if start == stop => Ok(vec![start]),
        1 => Err(RangeError::OneValue),
        _ if start == stop => Err(RangeError::NoInterval),
        _ if count > MAX_POINTS => Err(RangeError::TooMany(count)),
        _ => Ok((0..count)
            .map(|i| {
                if i + 1 == count {
                    stop
                } else {
                    start + (stop - start) * i as f64 / (count - 1) as f64
                }
            })
            .collect()),
    }
}

/// A run of neighbouring points of one line, solved by continuation from its first point, and
/// the first point of the next chunk of the line (to locate a structure change between them).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Chunk {
    /// Point indices, in continuation order.
    pub points: Vec<usize>,
    /// The next chunk's first point on the same line, if any.
    pub next: Option<usize>,
    /// The previous chunk's last point on the same line, if any (a start for points at the
    /// beginning of this chunk that fail on their own).
    pub previous: Option<usize>,
}

/// The Cartesian product of the axes, the last axis fastest.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// The axes, in the order given.
    pub axes: Vec<Axis>,
}

impl Grid {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// Whether the grid has no point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of every key at point `index`.
    pub fn values(&self, index: usize) -> Vec<f64> {
        let mut rest = index;
        let mut out = vec![0.0; self.axes.len()];
        for (a, axis) in self.axes.iter().enumerate().rev() {
            let n = axis.values.len();
            out[a] = axis.values[rest % n];
            rest /= n;
        }
        out
    }

    /// The chunks of at most `length` points: every line cut in order.
    pub fn chunks(&self, length: usize) -> Vec<Chunk> {
        let line = self.axes.last().map_or(1, |a| a.values.len());
        let length = length.max(1);
        let mut chunks = Vec::new();
        for first in (0..self.len()).step_by(line) {
            let mut start = first;
            while start < first + line {
                // Saturating: a chunk length read from a shard file may be any number.
                let end = start.saturating_add(length).min(first + line);
                chunks.push(Chunk {
                    points: (start..end).collect(),
                    next: (end < first + line).then_some(end),
                    previous: (start > first).then(|| start - 1),
                });
                start = end;
            }
        }
        chunks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_values_are_read_and_bad_ones_named() {
        let a = Axis::parse("final.q2=0:1:5").unwrap();
        assert_eq!(a.key, SweepKey::Final("q2".into()));
        assert_eq!(a.values, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        let b = Axis::parse("controls.u2.max=1,2.5,4").unwrap();
        assert_eq!(b.values, vec![1.0, 2.5, 4.0]);
        assert_eq!(b.key.to_string(), "controls.u2.max");
        for bad in [
            "final.q2=0:1:0",
            "final.q2=1:1:5",
            "final.q2=0:1",
            "final.q2=a,b",
            "final.q2=0:nan:3",
            "final.q2=1,1",
            "controls.u2.mid=1",
            "speed.x=1",
            "final.=1",
            "final.q2",
        ] {
            let e = Axis::parse(bad).unwrap_err().to_string();
            assert!(
                e.contains("final.q2")
                    || e.contains("controls.u2")
                    || e.contains(bad.split('=').next().unwrap()),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn keys_are_checked_against_the_file_and_set() {
        let mut t: toml::Table = toml::from_str(
            "[parameters]\nc = \"2*3\"\n[controls]\nu = { min = -1, max = 1 }\n[final]\nx = 1.0\n",
        )
        .unwrap();
        for key in ["parameters.c", "controls.u.max", "final.x"] {
            SweepKey::parse(key).unwrap().check(&t).unwrap();
        }
        for key in ["parameters.d", "controls.w.min", "initial.x", "final.y"] {
            assert!(SweepKey::parse(key).unwrap().check(&t).is_err(), "{key}");
        }
        SweepKey::parse("controls.u.max").unwrap().set(&mut t, 3.0);
        assert_eq!(t["controls"]["u"]["max"].as_float(), Some(3.0));
    }

    #[test]
    fn a_state_bound_is_read_checked_and_added_where_the_file_has_none() {
        let key = SweepKey::parse("state_bounds.v.max").unwrap();
        assert_eq!(
            key,
            SweepKey::StateBound {
                state: "v".into(),
                upper: true
            }
        );
        assert_eq!(key.to_string(), "state_bounds.v.max");
        let e = SweepKey::parse("state_bounds.v.mid")
            .unwrap_err()
            .to_string();
        assert!(e.contains("min and max, not `mid`"), "{e}");
        // No [state_bounds] at all: accepted, and the table is added.
        let mut t: toml::Table = toml::from_str("[final]\nx = 1.0\n").unwrap();
        key.check(&t).unwrap();
        key.check_state(&["x", "v"]).unwrap();
        let e = SweepKey::parse("state_bounds.w.min")
            .unwrap()
            .check_state(&["x", "v"])
            .unwrap_err()
            .to_string();
        assert_eq!(e, "state_bounds.w.min: unknown state `w`; states: x v");
        key.set(&mut t, 1.5);
        assert_eq!(t["state_bounds"]["v"]["max"].as_float(), Some(1.5));
        // The other side of a bound the file gives is added next to it; a value that is no
        // number is refused.
        let mut t: toml::Table = toml::from_str("[state_bounds]\nv = { max = 2 }\n").unwrap();
        let min = SweepKey::parse("state_bounds.v.min").unwrap();
        min.check(&t).unwrap();
        min.set(&mut t, -1.0);
        assert_eq!(t["state_bounds"]["v"]["min"].as_float(), Some(-1.0));
        assert_eq!(t["state_bounds"]["v"]["max"].as_integer(), Some(2));
        let t: toml::Table = toml::from_str("[state_bounds]\nv = { max = true }\n").unwrap();
        assert!(key
            .check(&t)
            .unwrap_err()
            .to_string()
            .contains("is not a number"));
    }

    #[test]
    fn grid_points_and_chunks_follow_the_last_axis() {
        let grid = Grid {
            axes: vec![
                Axis::parse("final.a=1,2").unwrap(),
                Axis::parse("final.b=0:4:5").unwrap(),
            ],
        };
        assert_eq!(grid.len(), 10);
        assert_eq!(grid.values(7), vec![2.0, 2.0]);
        let chunks = grid.chunks(2);
        assert_eq!(chunks.len(), 6);
        assert_eq!(
            chunks[0],
            Chunk {
                points: vec![0, 1],
                next: Some(2),
                previous: None
            }
        );
        assert_eq!(
            chunks[2],
            Chunk {
                points: vec![4],
                next: None,
                previous: Some(3)
            }
        );
        assert_eq!(chunks[3].points, vec![5, 6]);
        // Any length (a shard file's `chunk` may be any number): one chunk per line.
        let whole_lines = grid.chunks(usize::MAX);
        assert_eq!(whole_lines.len(), 2);
        assert_eq!(whole_lines[1].points, vec![5, 6, 7, 8, 9]);
    }
}
