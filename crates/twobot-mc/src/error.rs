use thiserror::Error;
use twobot_geom::GeomError;

/// Errors of the Monte Carlo layer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum McError {
    /// Invalid geometry or sensor values.
    #[error(transparent)]
    Geom(#[from] GeomError),
    /// A path step whose measurement cannot be formed (e.g. the mover stops on the stationary
    /// robot).
    #[error("step {step}: {source}")]
    Step {
        /// 1-based step number.
        step: usize,
        /// What is wrong.
        source: GeomError,
    },
    /// A path without steps.
    #[error("the path has no steps")]
    EmptyPath,
    /// Fewer than two Monte Carlo samples (a sample covariance needs N ≥ 2).
    #[error("need at least 2 Monte Carlo samples, got {0}")]
    TooFewSamples(usize),
    /// Neither method was requested.
    #[error("no method selected: enable the exact method, the first-order method or both")]
    NoMethod,
    /// An invalid path or run parameter.
    #[error("invalid {field}: {reason}")]
    InvalidSpec {
        /// Which parameter.
        field: &'static str,
        /// Why.
        reason: String,
    },
}
