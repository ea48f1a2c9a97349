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
    /// The structure has a boundary arc the polish cannot shoot: only arcs of order 1 whose
    /// law fixes this control are shot (docs/numerics.md §18).
    #[error("{control} has a boundary arc of {constraint}, which the indirect polish does not shoot (it shoots boundary arcs of order 1 whose law fixes the control on the arc)")]
    BoundaryArc {
        /// The control.
        control: String,
        /// The constraint.
        constraint: String,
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
    /// The top derivatives `d^{2q}ν_g/dt^{2q}` of a norm group's singular arc.
    GroupSingularLaw(String),
    /// Kelley's matrix of a norm group.
    GroupKelley(String),
    /// The terminal constraints of the target manifold and their normals `∂g/∂x`.
    TargetManifold,
    /// The law, field, entry conditions and multiplier of a boundary arc of a constraint.
    BoundaryArc(String),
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
            TapeRole::GroupSingularLaw(g) => write!(f, "the singular law of the norm group {g}"),
            TapeRole::GroupKelley(g) => write!(f, "Kelley's matrix of the norm group {g}"),
            TapeRole::TargetManifold => write!(f, "the terminal constraints"),
            TapeRole::BoundaryArc(c) => write!(f, "the boundary arc of {c}"),
        }
    }
}

/// A failure of the polish (not a shooting problem that was solved without converging: that
/// is an [`super::IndirectSolution`] with `converged: false` and its
/// [`super::newton::LmStop`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShootingError {
    /// A setting out of its range (checked before anything is shot).
    #[error("invalid shooting settings: {0}")]
    Settings(crate::direct::InvalidSetting),
    /// The integration of one phase stopped before its end (the integrator's own error).
    #[error("phase {phase} (from t = {}): {error}", crate::numbers::fixed(.start, 6))]
    Integration {
        /// The phase, from 1.
        phase: usize,
        /// Its start time.
        start: f64,
        /// Why the integrator stopped.
        error: IntegrationError<FlowError>,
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

/// Why the canonical system cannot be evaluated at a point.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FlowError {
    /// `∂²H/∂u²` is singular on an interior arc: the control is not determined there.
    #[error("∂²H/∂u² is singular on an interior arc")]
    SingularCurvature,
    /// Newton's method on `∂H/∂u = 0` found no root near the previous value.
    #[error("∂H/∂u = 0 has no root near the previous value of {controls} (interior arc)")]
    NoInteriorRoot {
        /// The interior controls.
        controls: String,
    },
    /// The structure has a singular arc of a control without a singular law.
    #[error("the structure has a singular arc of {control}, but the analysis finds no singular arc of finite order for it (a mesh too coarse to resolve its switches, or an active state bound, which the indirect polish does not handle)")]
    NoSingularLaw {
        /// The control.
        control: String,
    },
    /// The singular law's tapes (with their gradients) grow past the derivation bound.
    #[error("the structure has a singular arc of {control}, but the gradient of its singular law grows past {limit} nodes (a long product or a deep composition in the dynamics): the indirect polish cannot shoot it")]
    SingularLawTooLarge {
        /// The control.
        control: String,
        /// The bound ([`crate::expr::DERIVED_SIZE_LIMIT`]).
        limit: usize,
    },
    /// The singular law is not finite (its coefficient B vanishes).
    #[error("the singular law of {control} is not finite (its coefficient B vanishes)")]
    SingularLawNotFinite {
        /// The control.
        control: String,
    },
    /// A boundary arc of a state constraint whose boundary arcs cannot be shot (not of
    /// order 1 with a law for one shot control).
    #[error("state constraint {constraint} has no boundary arc the polish can shoot (order 1, with a boundary law for one control)")]
    NoBoundaryArc {
        /// Its index in the analysis.
        constraint: usize,
    },
    /// A function of a singular arc asked of a control that has none.
    #[error("{control} has no singular arc")]
    NoSingularArc {
        /// The control.
        control: String,
    },
    /// The canonical system is not finite at the point.
    #[error("the canonical system is not finite")]
    NotFinite,
    /// On a saturated arc of a norm group its switching functions all vanish: the direction
    /// `ν_g/‖ν_g‖` of the control is not defined (a singular arc or a coast, not a saturated one).
    #[error("the switching functions of the norm group {group} vanish together on a saturated arc: the control's direction is not defined there")]
    SaturatedDirectionUndefined {
        /// The group.
        group: String,
    },
    /// A singular arc of a norm-bounded group (`ν_g ≡ 0`) without a law the polish can use.
    #[error("the structure has a singular arc of the norm group {group} (ν ≡ 0), which cannot be shot: {reason}")]
    NormGroupSingular {
        /// The group.
        group: String,
        /// The outcome of the group's singular analysis.
        reason: String,
    },
    /// The components of a group are given different kinds of arc on one phase.
    #[error("the components of the norm group {group} are given different kinds of arc on one phase (a group is saturated or singular as a whole)")]
    GroupModesDiffer {
        /// The group.
        group: String,
    },
    /// The matrix `B` of a group's singular law `B u_g = −A` is not invertible at a point.
    #[error("the coefficient matrix B of the singular law of the norm group {group} is not invertible on the arc")]
    GroupCoefficientSingular {
        /// The group.
        group: String,
    },
}
