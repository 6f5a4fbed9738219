#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod calibrate;
mod error;
mod factor;
mod filter;
mod graph;
mod init;
mod ldlt;
mod log;
mod montecarlo;
pub mod odometry;
mod robust;
mod smoother;
mod sparse;
mod steps;
mod timeline;

pub use calibrate::{SpeedOptions, SpeedScales};
pub use error::FuseError;
pub use factor::{Factor, Observation, ObservationNoise};
pub use filter::{Filter, FilterEstimate, FilterOptions, FilterStats};
pub use graph::{Graph, PoseKey};
pub use log::{
    LoggedLandmark, LoggedObservation, LoggedOdometry, LoggedStep, Smoothed, StepLog, Team,
    TeamSensors,
};
pub use montecarlo::{McOptions, McStat, monte_carlo, monte_carlo_with_progress};
pub use robust::Kernel;
pub use smoother::{Marginals, Residual, Solution, SolveOptions, chi2_quantile, solve, solve_from};
pub use steps::{StepGraph, StepSink};
pub use timeline::{TimeLog, TimedLandmark, TimedObservation};

/// Re-exported: the matrix types in this crate's signatures.
pub use nalgebra;
