#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod align;
mod error;
mod evaluate;
mod nees;
mod rpe;
mod stats;
mod trajectory;
pub mod tum;

pub use align::align_se2;
pub use error::EvalError;
pub use evaluate::{Alignment, Evaluation, Options, PoseError, RobotReport, Summary, evaluate};
pub use nees::{NeesStats, Verdict, chi2_bounds, nees, nees_heading, nees_position};
pub use rpe::{Rpe, rpe};
pub use stats::ErrorStats;
pub use trajectory::{Sample, Trajectory};

/// Re-exported: the matrix types in this crate's signatures.
pub use nalgebra;
