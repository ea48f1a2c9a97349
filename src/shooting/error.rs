//! Why a shooting problem could not be set up or solved.

use super::dop853::IntegrationError;

/// Why a shooting problem cannot be set up from an arc structure.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SetupError {
    /// A symbol of another subsystem appears in the shot subsystem's functions.
    #[error("`{0}` appears in the shot subsystem's functions but belongs to another subsystem")]
    ForeignSymbol(String),
    /// A control without arcs.
    #[error("{0} has no arcs")]
    NoArcs(String),
    /// A free control cannot be shot.
    #[error("{0} is free: it belongs to no critical subsystem and is not shot")]
    FreeControl(String),
    /// A published structure to shoot without a `[reference]` T.
    #[error("[reference] has no final_time")]
    NoReferenceTime,
    /// `[reference.structure]` does not give a shot control.
    #[error("[reference.structure] does not give {0}")]
    MissingReferenceArcs(String),
    /// The published arcs and switching times do not match in number.
    #[error("{control}: {arcs} arcs need {needed} switching times")]
    SwitchCount {
        /// The control.
        control: String,
        /// Its published arcs.
        arcs: usize,
        /// The switching times they need.
        needed: usize,
    },
    /// The gradient of a group of the shot functions grows past the derivation bound.
    #[error("the gradient of {role} grows past {limit} nodes (the expressions of a long product or a deep composition swell with every derivative): the indirect polish cannot compile it")]
    TooLarge {
        /// Which functions.
        role: TapeRole,
        /// The bound ([`crate::expr::DERIVED_SIZE_LIMIT`]).
        limit: usize,
    },
}

/// What a compiled group of shot functions is, for messages.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TapeRole {
    /// The canonical equations `(f, -∂H/∂x)`.
    CanonicalEquations,
    /// The switching functions.
    SwitchingFunctions,
    /// The Hamiltonian.
    Hamiltonian,
    /// The singular law of a control.
    SingularLaw(String),
    /// The entry conditions `d^j ν/dt^j` (j < 2q) of a control's singular arc.
    EntryConditions(String),
    /// Kelley's quantity of a control.
    Kelley(String),
    /// The terminal constraints of the target manifold and their normals `∂g/∂x`.
    TargetManifold,
}

impl std::fmt::Display for TapeRole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TapeRole::CanonicalEquations => write!(f, "the canonical equations"),
            TapeRole::SwitchingFunctions => write!(f, "the switching functions"),
            TapeRole::Hamiltonian => write!(f, "the Hamiltonian"),
            TapeRole::SingularLaw(c) => write!(f, "the singular law of {c}"),
            TapeRole::EntryConditions(c) => {
                write!(f, "the entry conditions of a singular arc of {c}")
            }
            TapeRole::Kelley(c) => write!(f, "Kelley's quantity of {c}"),
            TapeRole::TargetManifold => write!(f, "the terminal constraints"),
        }
    }
}

/// A failure of the polish (not a shooting problem that was solved without converging: that
/// is an [`super::IndirectSolution`] with `converged: false` and its
/// [`super::newton::LmStop`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShootingError {
    /// The integration of one phase stopped before its end (the integrator's own error).
    #[error("phase {phase} (from t = {start:.6}): {error}")]
    Integration {
        /// The phase, from 1.
        phase: usize,
        /// Its start time.
        start: f64,
        /// Why the integrator stopped.
        error: IntegrationError,
    },
    /// A phase duration that is negative or not finite.
    #[error("phase {phase} has duration {duration}")]
    InvalidDuration {
        /// The phase, from 1.
        phase: usize,
        /// Its duration.
        duration: f64,
    },
    /// The canonical system could not be evaluated.
    #[error(transparent)]
    Flow(#[from] super::flow::FlowError),
    /// The shooting problem could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The Levenberg–Marquardt system could not be solved.
    #[error("the shooting Jacobian is rank deficient")]
    RankDeficient,
}
