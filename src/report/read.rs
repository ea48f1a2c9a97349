//! Reading back the tool's own JSON: [`read_solution`] reads a saved `solution.json` and
//! checks its consistency before `plot` or `--guess` uses it ([`check_solution`]); the JSON
//! reader that takes `null` as NaN is [`crate::json`].

pub use crate::json::{from_json, from_value, nan_series, ReadError};

#[path = "read_solution.rs"]
mod solution;
pub use solution::{check_solution, read_solution, Inconsistency, SolutionFileError, SolutionUse};
