//! # twobot-follow
//!
//! Closed-loop path following in polar coordinates about the stationary robot (Shalev thesis
//! sec. 7.2): the moving robot measures only its range and bearings to the stationary one, and a
//! feedback law on the polar state `(α, r, φ)` (eq. 62) keeps it on a desired path `r_d = f(α)`.
//!
//! * [`polar`]: the polar frame and its conversions (the crate's only angle-convention change).
//! * [`DesiredPath`]: `f, f′, f″`; [`StraightLine`] (eq. 79-82) and [`PolyPath`], a least-squares
//!   polynomial (faer QR) fitted to any trajectory, e.g. a planner's (eq. 87-93).
//! * [`Controller`]: eq. 76 with `u = −k1 e_r − k2 e_φ` (eq. 70), a guard for the singularity of
//!   eq. 77-78 and saturation handled by lowering v at constant curvature; [`Gains`] by pole
//!   placement (eq. 83-86) or LQR on eq. 75.
//! * [`simulate`]: a Cartesian unicycle integrated by RK4 at a fixed control rate, with the
//!   thesis' metrics (cross-track error, settling distance, overshoot).
//!
//! ```
//! use twobot_follow::{Controller, Gains, PolarFrame, Se2, SimConfig, StraightLine, simulate};
//!
//! // Table 7.8: stationary robot at the origin, start at (−15, 0), target at r_e = 21.2 m,
//! // α_e = 45°, v = 1 m/s, gains of eq. 86.
//! let frame = PolarFrame::new(0.0, 0.0, -15.0, 0.0);
//! let line = StraightLine::new(15.0, 21.2, 45f64.to_radians())?;
//! let ctl = Controller { gains: Gains::thesis(line.length()), v: 1.0, w_max: f64::INFINITY,
//!                        min_denominator: 1e-3 };
//! let (xe, ye) = frame.point(45f64.to_radians(), 21.2);
//! let start = Se2 { x: -15.0, y: 0.0, theta: (ye - 0.0).atan2(xe + 15.0) }; // along the path
//! let cfg = SimConfig { rate_per_m: 1e3, ..SimConfig::default() };
//! let run = simulate(&frame, &start, &line, &ctl, &cfg)?;
//! assert!(run.summary.reached && run.summary.max_cross_track_m < 1e-4 * line.length());
//! # Ok::<(), twobot_follow::FollowError>(())
//! ```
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
