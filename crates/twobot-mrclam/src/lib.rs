#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod calibration;
mod correlation;
mod dat;
mod dataset;
mod error;
mod experiment;
mod figures;
mod fit;
mod graph;
mod inflation;
mod lag;
mod pairs;
mod range_model;
mod report;
mod world;
mod worlds;

pub use calibration::{
    Calibration, DRIFT_WINDOWS_S, DepthStats, OdometryStats, SensorStats, calibrate,
};
pub use correlation::{LAG_BINS_S, LagCorrelation, residual_correlation};
pub use dataset::{Dataset, Reading, RobotLog, Subject};
pub use error::MrclamError;
pub use experiment::{ConfigResult, Mode, RunOptions, Sources, SpeedEstimate, Timings, run};
pub use figures::figures;
pub use fit::{Fit, KindFit};
pub use graph::{
    BuildOptions, Built, COMMAND_LAG_S, Counts, MAX_NODES, MEASURED_BEARING_DEG,
    MEASURED_RANGE_FRACTION, SIGMA_INFLATION, Sensors, VELOCITY_SIGMA_SLIP_M, VELOCITY_SIGMA_V_M,
    VELOCITY_SIGMA_W_DEG, build,
};
pub use inflation::{FIT_TOLERANCE, InflationFit, MAX_FIT_RUNS, fit_inflation};
pub use lag::{LagEstimate, lag_from_residuals};
pub use pairs::{MutualPair, SingleStepStats, mutual_pairs, single_steps};
pub use range_model::{MAX_DEPTH_BEARING_RAD, RangeCorrection};
pub use report::{Report, SingleStepRow, markdown, single_step_table};
pub use world::model_world;
pub use worlds::{
    MAX_WORLDS, WorldSpread, Worlds, check_worlds, spread, world_options, worlds, worlds_markdown,
};
