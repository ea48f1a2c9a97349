//! Why a shooting problem could not be set up or solved.

use super::dop853::IntegrationError;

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
    /// The Levenberg–Marquardt system could not be solved.
    #[error("the shooting Jacobian is rank deficient")]
    RankDeficient,
    /// The canonical system or a function of it could not be evaluated or compiled, or the
    /// arc structure cannot be shot (the message says which).
    #[error("{0}")]
    Evaluation(String),
}

impl From<String> for ShootingError {
    fn from(message: String) -> ShootingError {
        ShootingError::Evaluation(message)
    }
}

impl From<&str> for ShootingError {
    fn from(message: &str) -> ShootingError {
        ShootingError::Evaluation(message.to_string())
    }
}
