//! The crate's error type.

/// What went wrong reading or evaluating trajectories.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// A line of a TUM file could not be read.
    #[error("line {line}: {field}: {reason}")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// The field (column name).
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// An argument or a trajectory is unusable.
    #[error("{what}: {reason}")]
    Invalid {
        /// What was given.
        what: &'static str,
        /// Why it cannot be used.
        reason: String,
    },
}

impl EvalError {
    pub(crate) fn invalid(what: &'static str, reason: impl Into<String>) -> Self {
        Self::Invalid {
            what,
            reason: reason.into(),
        }
    }
}
