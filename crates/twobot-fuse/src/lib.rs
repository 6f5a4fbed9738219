#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod error;
mod factor;
mod graph;
mod init;
mod robust;
mod smoother;
mod sparse;
mod steps;

pub use error::FuseError;
pub use factor::{Factor, Observation, ObservationNoise};
pub use graph::{Graph, PoseKey};
pub use robust::Kernel;
pub use smoother::{Marginals, Residual, Solution, SolveOptions, chi2_quantile, solve, solve_from};
pub use steps::StepGraph;

/// Re-exported: the matrix types in this crate's signatures.
pub use nalgebra;
