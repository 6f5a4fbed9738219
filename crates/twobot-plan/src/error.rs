//! The planner's errors.

use crate::Constraint;

/// Errors of the planner.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A scenario or tunnel file could not be read as TOML of the expected shape.
    #[error("scenario: {message}")]
    Parse {
        /// The TOML parser's message (it names the line, column and key).
        message: String,
    },
    /// An ill-posed problem: a value non-finite, out of range or inconsistent with another.
    #[error("scenario: {field} {reason}")]
    Invalid {
        /// The file key or option at fault (`visibility.eps`, `ellipse 3`, `intervals`).
        field: String,
        /// What is wrong with it, with the value.
        reason: String,
    },
    /// The problem is well posed but has no solution the planner can find.
    #[error("infeasible: {0}")]
    Infeasible(Infeasibility),
    /// A request larger than the planner serves (memory or time a real use never needs).
    #[error("{what} = {requested} exceeds the limit of {limit} ({why})")]
    Limit {
        /// What was asked for (an option or a derived size).
        what: &'static str,
        /// The amount asked for.
        requested: u64,
        /// The largest amount served.
        limit: u64,
        /// Why the limit is there.
        why: &'static str,
    },
}

/// Why a step has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Infeasibility {
    /// The start or the target position violates a constraint.
    #[error("the {endpoint} ({}, {}) violates {constraint} (by {by_m:.3} m)", position[0], position[1])]
    Endpoint {
        /// `"start"` or `"target"`.
        endpoint: &'static str,
        /// Its position, m.
        position: [f64; 2],
        /// The constraint it violates.
        constraint: Constraint,
        /// By how much, m.
        by_m: f64,
    },
    /// The start heading is outside the heading bounds.
    #[error("the start heading {heading_rad} rad is outside bounds.theta_deg {bounds_rad:?} rad")]
    StartHeading {
        /// The start heading, rad.
        heading_rad: f64,
        /// The bounds, rad.
        bounds_rad: [f64; 2],
    },
    /// No grid path from the start to the target keeps the clearances inside the ring.
    #[error("no path from the start to the target keeps the clearances inside the visibility ring")]
    NoPath,
    /// No candidate trajectory came out of the solver.
    #[error("no candidate trajectory")]
    NoCandidate,
}
