//! rigid-tmin: minimum-time controls of mechanical systems, found and verified.
//!
//! The pipeline follows A. Obradović, "Optimal control of a rigid body system in a complex
//! case" (1992): a mechanical system in canonical form (eq. 1) with bounded generalised forces
//! (eq. 2) is brought to a target state (eq. 3) in minimum time. This crate reads such a problem
//! ([`problem`]), expands it into explicit dynamics ([`model`]), derives the maximum-principle
//! system symbolically ([`pmp`]: eqs. 4, 5, 8-10), transcribes it by trapezoidal collocation
//! with free final time ([`transcription`]) and solves the discrete problem by sequential convex
//! programming on Clarabel ([`scp`], [`conic`]) to its certified optimum; [`report`] presents
//! the results and [`cli`] is the command line.

// Index loops over nodes k and states i mirror the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod benchmark;
pub mod cli;
pub mod conic;
pub mod expr;
pub mod model;
pub mod pmp;
pub mod problem;
pub mod report;
pub mod scp;
pub mod shooting;
pub mod sparse;
pub mod structure;
pub mod transcription;
