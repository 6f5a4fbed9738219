//! # twobot-mc
//!
//! Monte Carlo error analysis of two-robot cooperative localization (thesis sec. 4-5,
//! Appendix A-B): how accurately the relative orientation method localizes both robots, given
//! the sensors' noise, along any path and mover sequence.
//!
//! * [`Path`]: both robots' ground-truth pose sequences; [`PathSpec`] generates the thesis'
//!   families (straight, 'S', square × parallel, alternating, following; Fig. 5.2, 5.7).
//! * [`run`]: N samples × n steps by the exact method (chained perturbed transforms, sec. 4.1) and
//!   the first-order method (eq. 36-37) on the same draws, in parallel with rayon, bit-identical
//!   for a seed whatever the thread count, with streaming statistics (memory independent of N).
//! * [`ErrorStats`] / [`Ellipse`]: mean error, covariance, total σ (eq. 38), σ₁ ≥ σ₂ and β
//!   (eq. 39-41).
//! * [`analytic`]: the analytic covariance of Appendix A generalised to any mover sequence and
//!   full 3×3 covariances, and the thesis' closed forms eq. 42-45.
//!
//! The sensor model ([`MeasurementNoise`], re-exported from twobot-geom) is that of sec. 5.1:
//! independent zero-mean normal errors on `r` (σ = σ_d · r), `α_s` and `α_t` (σ = σ_α).
//!
//! ```
//! use twobot_mc::{Advance, McConfig, MeasurementNoise, PathSpec, run};
//!
//! let path = PathSpec::thesis_straight(Advance::Parallel).generate()?;
//! let noise = MeasurementNoise::new(0.02, 0.5f64.to_radians())?;
//! let result = run(&path, &noise, &McConfig::new(4_000, 7))?;
//! let last = result.steps.last().unwrap();
//! let mc = last.first_order.as_ref().unwrap().stats.sigma_total();
//! let analytic = last.analytic.sigma_total();
//! assert!((mc / analytic - 1.0).abs() < 0.05); // ≈ 6.97 m after 200 m (Table 5.2)
//! # Ok::<(), twobot_mc::McError>(())
//! ```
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
pub use twobot_geom::{MeasurementNoise, Robot, Se2};
