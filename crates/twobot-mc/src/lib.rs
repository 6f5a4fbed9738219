#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod analytic;
mod engine;
mod error;
mod path;
mod stats;

pub use engine::{
    CHUNK, Histogram2d, HistogramSpec, McConfig, McResult, MethodDifference, MethodResult, Methods,
    StepResult, run, run_with_progress,
};
pub use error::McError;
pub use path::{Advance, Path, PathSpec, PathStep, Shape, TeamPath};
pub use stats::{Ellipse, ErrorStats};
pub use twobot_geom::{Mat3, MeasurementNoise, Robot, Se2, nalgebra};
