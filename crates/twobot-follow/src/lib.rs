#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod control;
mod path;
pub mod polar;
mod sim;

pub use control::{Command, Controller, Errors, Gains, errors};
pub use path::{DesiredPath, PolyPath, StraightLine};
pub use polar::{PolarFrame, PolarState};
pub use sim::{
    MAX_SPEED_M_S, MAX_TICKS, Sample, SeededNoise, SimConfig, SimResult, Summary, lyapunov_matrix,
    simulate,
};
pub use twobot_geom::Se2;

/// Errors of the path-following layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FollowError {
    /// A value that must be finite is not.
    #[error("{0} must be finite")]
    NonFinite(&'static str),
    /// The start (or a path point) is on the stationary robot: no polar frame.
    #[error("the position coincides with the stationary robot (r = 0): no polar frame is defined")]
    OnStationaryRobot,
    /// The target is the start.
    #[error("the target equals the start: nothing to follow")]
    TargetIsStart,
    /// Any other invalid input, explained.
    #[error("{0}")]
    Invalid(String),
    /// A request beyond what the simulation serves ([`MAX_SPEED_M_S`],
    /// [`MAX_TICKS`]).
    #[error("{what} = {requested:e} exceeds the limit of {limit:e} ({why})")]
    Limit {
        /// What was asked for.
        what: &'static str,
        /// The amount asked for.
        requested: f64,
        /// The largest amount served.
        limit: f64,
        /// Why the limit is there.
        why: &'static str,
    },
}
