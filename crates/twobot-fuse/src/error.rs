//! Errors of the estimator.

use crate::PoseKey;

/// What can go wrong building or solving a measurement graph.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FuseError {
    /// A value that must be finite is not.
    #[error("{what} must be finite, got {value}")]
    NonFinite {
        /// Which value.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// A standard deviation or covariance that must be positive (definite) is not.
    #[error("{what} must be positive, got {value}")]
    NonPositive {
        /// Which value.
        what: &'static str,
        /// The value (for a covariance: its smallest eigenvalue).
        value: f64,
    },
    /// A factor names a pose that is not in the graph.
    #[error("unknown pose: robot {} #{}", .0.robot, .0.index)]
    UnknownPose(PoseKey),
    /// A pose is added twice.
    #[error("pose robot {} #{} is already in the graph", .0.robot, .0.index)]
    DuplicatePose(PoseKey),
    /// A measurement between a pose and itself.
    #[error("a measurement from robot {} #{} to itself", .0.robot, .0.index)]
    SelfMeasurement(PoseKey),
    /// No pose is known exactly, so the solution has no reference frame.
    #[error("the problem has no reference frame: give at least one robot's pose exactly")]
    NoReferenceFrame,
    /// The measurements leave a pose (partly) free.
    #[error("robot {} is not determined by the measurements at #{} (its pose there is free in {})", .pose.robot, .pose.index, .direction)]
    Undetermined {
        /// The first free pose (in the graph's order).
        pose: PoseKey,
        /// Which coordinate is free: `x`, `y`, `θ`.
        direction: &'static str,
    },
    /// The solve stopped before the step norm fell under the tolerance.
    #[error("no convergence after {iterations} iterations (last step norm {step_norm:.3e})")]
    NotConverged {
        /// Iterations run.
        iterations: usize,
        /// Norm of the last step.
        step_norm: f64,
    },
    /// An invalid option.
    #[error("{what}: {why}")]
    Invalid {
        /// Which option.
        what: &'static str,
        /// Why.
        why: String,
    },
    /// The sparse factorization failed for another reason.
    #[error("sparse linear algebra: {0}")]
    Linear(String),
}
