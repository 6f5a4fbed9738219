//! The crate's error type: every problem names the file and, for a bad row, its line and field.

use std::path::PathBuf;

/// What went wrong reading a dataset or building its graph.
#[derive(Debug, thiserror::Error)]
pub enum MrclamError {
    /// A file the dataset needs is not there (or cannot be read).
    #[error("{path}: cannot read: {reason}")]
    Missing {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A row of a file is truncated or not numeric.
    #[error("{path}:{line}: field '{field}': {reason}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The column.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// The folder has no robot files.
    #[error(
        "{dir}: no robot files: expected Robot1_Odometry.dat, Robot1_Measurement.dat and Robot1_Groundtruth.dat (and the same for robots 2, 3, …), with Barcodes.dat and Landmark_Groundtruth.dat"
    )]
    NoRobots {
        /// The folder.
        dir: PathBuf,
    },
    /// A request the data cannot serve (an empty window, an unknown robot).
    #[error("{what}: {reason}")]
    Invalid {
        /// What was asked.
        what: &'static str,
        /// Why it cannot be served.
        reason: String,
    },
    /// The fusion failed.
    #[error(transparent)]
    Fuse(#[from] twobot_fuse::FuseError),
}

impl MrclamError {
    pub(crate) fn invalid(what: &'static str, reason: impl Into<String>) -> Self {
        Self::Invalid {
            what,
            reason: reason.into(),
        }
    }
}
