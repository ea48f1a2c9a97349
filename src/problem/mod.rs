//! Problem files: the TOML schema, its validation, and the validated [`Problem`].
//!
//! A problem is a minimum-time optimal control problem
//! `min T  s.t.  ẋ = f(x, u),  u_min ≤ u ≤ u_max,  x(0) = x⁰,  xᵢ(T) = xᵢᵀ (i fixed)`,
//! given either in the mechanics form of paper eq. (1) (`[mechanics]`: inverse metric `a^{ij}(q)`,
//! potential `Π(q)`, generalised forces `Q_k(q, p, u)`), whose states are the coordinates then the
//! momenta, or in a general form (`[dynamics]`: one right-hand side per state).
//! See `docs/problem-format.md` for every key.

mod boundary;
mod checks;
mod controls;
mod derivatives;
mod error;
pub mod inverse;
mod path;
mod reference;
mod schema;
mod toml_errors;
mod validate;
mod validate_sections;

pub use error::{ProblemError, SourceFile};
pub use reference::{parse_normalization, NormalizationError};
pub use schema::Scalar;

use crate::expr::{Context, ExprId, SymbolId};
use indexmap::IndexMap;

/// What a state is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateKind {
    /// A generalised coordinate qⁱ (mechanics form).
    Coordinate,
    /// A momentum pᵢ (mechanics form).
    Momentum,
    /// A state of the general form.
    General,
}

/// The costate name of a state: `lambda_<q>` for coordinates and general states, `nu_<p>` for
/// momenta (the paper's λ and ν).
pub fn costate_name(state: &str, kind: StateKind) -> String {
    match kind {
        StateKind::Momentum => format!("nu_{state}"),
        StateKind::Coordinate | StateKind::General => format!("lambda_{state}"),
    }
}

/// A state variable.
#[derive(Clone, Debug)]
pub struct State {
    /// Its name in the file.
    pub name: String,
    /// Its symbol in [`Problem::context`].
    pub symbol: SymbolId,
    /// Coordinate, momentum or general state.
    pub kind: StateKind,
}

/// A control with its box bounds `min ≤ u ≤ max`.
#[derive(Clone, Debug)]
pub struct Control {
    /// Its name in the file.
    pub name: String,
    /// Its symbol in [`Problem::context`].
    pub symbol: SymbolId,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
}

/// `name = { norm = ["ux", "uy"], max = F }` of `[controls]`: controls bounded together in
/// Euclidean norm, `‖(u_a, u_b, …)‖ ≤ F`. Each component is also a [`Control`] with the box
/// `[-F, F]` the norm implies.
#[derive(Clone, Debug, PartialEq)]
pub struct NormGroup {
    /// The group's name in the file.
    pub name: String,
    /// Indices of its components among the controls, in the file's order.
    pub controls: Vec<usize>,
    /// The bound F of the norm.
    pub max: f64,
}

/// Whether a bang arc at `bound` is at the upper of the bounds `(lo, hi)`: the one rule for
/// which side of its box a bang arc is on (the nearer bound; the upper one at the midpoint).
/// On a bang arc at the upper bound H is maximised by `u = max`, so its switching function is
/// positive there.
pub fn at_upper_bound(bound: f64, (lo, hi): (f64, f64)) -> bool {
    bound >= 0.5 * (lo + hi)
}

/// A named constant.
#[derive(Clone, Debug)]
pub struct Parameter {
    /// Its name in the file.
    pub name: String,
    /// Its symbol in [`Problem::context`] (expressions keep parameters symbolic).
    pub symbol: SymbolId,
    /// Its value.
    pub value: f64,
}

/// Optional bounds on one state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StateBound {
    /// Lower bound, if any.
    pub min: Option<f64>,
    /// Upper bound, if any.
    pub max: Option<f64>,
}

/// The mechanics form, paper eq. (1).
#[derive(Clone, Debug)]
pub struct Mechanics {
    /// `a^{ij}(q)`, symmetric, row-major (given, or the inverse of the given mass matrix).
    pub inverse_mass: Vec<Vec<ExprId>>,
    /// Which matrix the file gives.
    pub given: MassMatrix,
    /// `M_ij(q)` itself when the file gives `mass` (`None` for `inverse_mass`): the
    /// canonical equations take `∂a/∂q = -a (∂M/∂q) a` from it instead of differentiating
    /// the adjugate.
    pub mass: Option<Vec<Vec<ExprId>>>,
    /// `Π(q)`.
    pub potential: ExprId,
    /// `Q_k(q, p, u)`.
    pub forces: Vec<ExprId>,
}

/// Which matrix of the kinetic energy `½ q̇ᵀ M q̇ = ½ pᵀ a p` a mechanics file gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MassMatrix {
    /// `inverse_mass`: `a = M⁻¹` itself.
    Inverse,
    /// `mass`: `M`, inverted symbolically.
    Mass,
}

impl MassMatrix {
    /// The key of the file.
    pub fn key(self) -> &'static str {
        match self {
            MassMatrix::Inverse => "inverse_mass",
            MassMatrix::Mass => "mass",
        }
    }
}

/// How the dynamics are given.
#[derive(Clone, Debug)]
pub enum Form {
    /// `[mechanics]`: states are the coordinates, then the momenta.
    Mechanics(Mechanics),
    /// `[dynamics]`: `ẋᵢ = rhs[i]`.
    General {
        /// One right-hand side per state.
        rhs: Vec<ExprId>,
    },
}

/// A group of states with its own published minimum time.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSubsystem {
    /// State names.
    pub states: Vec<String>,
    /// Its own minimum time.
    pub final_time: f64,
}

/// Published or analytic results (`[reference]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Where the numbers come from.
    pub source: String,
    /// The minimum time.
    pub final_time: Option<f64>,
    /// Absolute precision of the published numbers, if stated.
    pub tolerance: Option<f64>,
    /// Switching times per control.
    pub switching_times: IndexMap<String, Vec<f64>>,
    /// The published arc structure per control (`[reference.structure]`), in time order;
    /// its junctions are the control's `switching_times`.
    pub structure: IndexMap<String, Vec<ReferenceArc>>,
    /// Minimum times of independent subsystems.
    pub subsystems: Vec<ReferenceSubsystem>,
    /// Free text.
    pub note: Option<String>,
    /// A published table of the trajectory (`[reference.table]`), if given.
    pub table: Option<ReferenceTable>,
}

/// One arc of a published structure.
#[derive(Clone, Debug, PartialEq)]
pub enum ReferenceArc {
    /// At this bound.
    Bang(f64),
    /// Singular.
    Singular,
    /// Regular interior.
    Interior,
    /// A component of a norm-bounded group at the group's bound.
    Saturated,
    /// A component of a norm-bounded group on a coast (the group's control 0).
    Coast,
    /// Not determined (a control of a non-critical subsystem).
    Free,
    /// A boundary arc of a state constraint: the one named (as written after `boundary(`),
    /// or any.
    Boundary(Option<String>),
}

impl ReferenceArc {
    /// The arc in words, as the file writes it: `bang(6)`, `singular`, `boundary(v - vmax)`.
    pub fn describe(&self) -> String {
        match self {
            ReferenceArc::Bang(b) => format!("bang({})", crate::expr::format_number(*b)),
            ReferenceArc::Singular => "singular".into(),
            ReferenceArc::Interior => "interior".into(),
            ReferenceArc::Saturated => "saturated".into(),
            ReferenceArc::Coast => "coast".into(),
            ReferenceArc::Free => "free".into(),
            ReferenceArc::Boundary(None) => "boundary".into(),
            ReferenceArc::Boundary(Some(c)) => format!("boundary({c})"),
        }
    }
}

/// How the costates of a published table are scaled: the costates of a minimum-time problem are
/// determined only up to a positive factor (H is homogeneous in `(lambda0, costates)`), so a
/// table fixes one costate at one instant, as in `lambda_q1(3.115) = -10`.
#[derive(Clone, Debug, PartialEq)]
pub struct Normalization {
    /// Index (into [`Problem::states`]) of the state whose costate is fixed.
    pub costate: usize,
    /// The costate's name as written, e.g. `lambda_q1` or `nu_p2`.
    pub name: String,
    /// The instant at which it is fixed, `≥ 0`.
    pub time: f64,
    /// Its value there, finite and non-zero.
    pub value: f64,
}

/// A published table of the optimal trajectory (`[reference.table]`): one row per instant, one
/// column per quantity. The first column is the time `t`; every other column is a state or a
/// costate (`lambda_<q>`, `nu_<p>`, see [`costate_name`]). The entries are as
/// printed, misprints included: this is the data that later stages compare with, not a truth.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceTable {
    /// Where the table comes from (free text), if stated.
    pub source: Option<String>,
    /// How its costates are scaled, if stated.
    pub normalize: Option<Normalization>,
    /// Number of decimals printed for every entry (0 to 15): the rounding of the printed
    /// numbers, half a unit of the last decimal (`0.5·10^-decimals`), which bounds how closely
    /// they can agree with a computed trajectory (their accuracy may be worse).
    pub decimals: u32,
    /// Column names: `t` first, then distinct state and costate names.
    pub columns: Vec<String>,
    /// The rows, each with one finite entry per column; `t` (entry 0) is `≥ 0` and increases
    /// strictly from row to row.
    pub rows: Vec<Vec<f64>>,
}

impl ReferenceTable {
    /// The entries of the column called `name`, one per row (`None` if there is no such column).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|row| row[k]).collect())
    }

    /// The instants of the rows (the column `t`).
    pub fn times(&self) -> Vec<f64> {
        self.rows.iter().map(|row| row[0]).collect()
    }
}

/// A validated problem.
#[derive(Clone, Debug)]
pub struct Problem {
    /// `name`, with control characters escaped (`\u{1b}`): it is printed as it is.
    pub name: String,
    /// `description` (may be empty).
    pub description: String,
    /// The file it was read from.
    pub path: String,
    /// Owns every expression of the problem.
    pub context: Context,
    /// Named constants, in file order.
    pub parameters: Vec<Parameter>,
    /// States, in order (mechanics form: coordinates then momenta).
    pub states: Vec<State>,
    /// Controls, in file order (the components of a norm group in their group's place).
    pub controls: Vec<Control>,
    /// The norm-bounded groups of `[controls]` (empty: every control is boxed on its own).
    pub norm_groups: Vec<NormGroup>,
    /// The dynamics as given.
    pub form: Form,
    /// Per state, optional bounds.
    pub state_bounds: Vec<StateBound>,
    /// `[path] constraints`: `g(x) ≤ 0` at every instant (empty: none).
    pub path_constraints: Vec<PathConstraint>,
    /// `x(0)`, every state.
    pub initial: Vec<f64>,
    /// `x(T)` where fixed; `None` for a free final state.
    pub final_state: Vec<Option<f64>>,
    /// `[final] constraints`: the target manifold `g(x(T)) = 0` (empty: the target is the
    /// fixed final states alone).
    pub terminal: Vec<TerminalConstraint>,
    /// `[guess] final_time`.
    pub guess_final_time: Option<f64>,
    /// `[guess] controls`: the constant value of each listed control in the straight-line
    /// guess (per control, `None` for the default).
    pub guess_controls: Vec<Option<f64>>,
    /// `[transcription] intervals`.
    pub intervals: Option<usize>,
    /// `[reference]`.
    pub reference: Option<Reference>,
    /// `[solver]`: settings of the pipeline for this problem, as written (the pipeline reads
    /// and checks them).
    pub solver: Option<SolverTable>,
}

/// One equation `g(x(T)) = 0` of `[final] constraints`, in the states and parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct TerminalConstraint {
    /// `g`.
    pub expr: ExprId,
    /// The equation as written (for a periodic final value, `g` as the tool prints it).
    pub text: String,
    /// Set when the constraint is a final value modulo a period, `[final] x = { value = v,
    /// modulo = P }`, written as `g = sin(π (x - v) / P)`, whose zeros are exactly
    /// `x = v + kP` and whose gradient `±π/P` never vanishes there.
    pub periodic: Option<PeriodicFinal>,
}

/// A pure state constraint `g(x) ≤ 0` of `[path] constraints`, in the states and parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct PathConstraint {
    /// `g`.
    pub expr: ExprId,
    /// The inequality's left-hand side as written.
    pub text: String,
}

/// A final value up to a whole number of periods.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodicFinal {
    /// The state.
    pub state: usize,
    /// Its final value v.
    pub value: f64,
    /// The period P.
    pub period: f64,
}

/// The `[solver]` table of a problem file, with where it starts.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverTable {
    /// The table.
    pub table: toml::Table,
    /// Line of the table in the file, from 1.
    pub line: usize,
    /// Column, from 1.
    pub column: usize,
}

impl Problem {
    /// Reads and validates a problem file.
    pub fn load(path: &str) -> Result<Problem, ProblemError> {
        let text = std::fs::read_to_string(path).map_err(|e| ProblemError {
            path: path.to_string(),
            location: None,
            message: format!("cannot read the problem file: {e}"),
        })?;
        Problem::from_source(SourceFile {
            path: path.to_string(),
            text,
        })
    }

    /// Validates a problem given as text (`path` is used in messages only).
    pub fn parse(path: &str, text: &str) -> Result<Problem, ProblemError> {
        Problem::from_source(SourceFile {
            path: path.to_string(),
            text: text.to_string(),
        })
    }

    fn from_source(source: SourceFile) -> Result<Problem, ProblemError> {
        validate::validate(&source)
    }

    /// Index of the state called `name`.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// Index of the control called `name`.
    pub fn control_index(&self, name: &str) -> Option<usize> {
        self.controls.iter().position(|c| c.name == name)
    }

    /// The value of a parameter symbol, if `s` is one.
    pub fn parameter_value(&self, s: SymbolId) -> Option<f64> {
        self.parameters
            .iter()
            .find(|p| p.symbol == s)
            .map(|p| p.value)
    }

    /// Number of degrees of freedom in mechanics form (`None` in general form).
    pub fn degrees_of_freedom(&self) -> Option<usize> {
        match &self.form {
            Form::Mechanics(m) => Some(m.forces.len()),
            Form::General { .. } => None,
        }
    }
}
