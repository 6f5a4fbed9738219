#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod chain;
mod error;
mod measurement;
mod se2;
pub mod two_point;

pub use chain::{
    PoseEstimate, Robot, Step, closed_form_alternating, localize, localize_with_covariance,
    localize_with_step_noise, locate, locate_with_jacobians, propagate_covariance,
};
pub use error::GeomError;
pub use measurement::{MeasurementNoise, StepMeasurement};
pub use se2::{Se2, wrap_angle};

/// The linear algebra of every signature here (its version is this crate's).
pub use nalgebra;

/// 3×3 matrix of `f64` (covariances and Jacobians of `(x, y, θ)`).
pub type Mat3 = nalgebra::Matrix3<f64>;
/// 2×3 matrix of `f64` (Jacobian of a point with respect to a pose).
pub type Mat2x3 = nalgebra::Matrix2x3<f64>;
/// 2×2 matrix of `f64`.
pub type Mat2 = nalgebra::Matrix2<f64>;
/// 2-vector of `f64` (a point in the plane, metres).
pub type Vec2 = nalgebra::Vector2<f64>;
/// 3-vector of `f64` (`(x, y, θ)` or `(r, α_s, α_t)`).
pub type Vec3 = nalgebra::Vector3<f64>;

/// Returns `Err(GeomError::NonFinite)` when `value` is NaN or infinite.
pub(crate) fn check_finite(what: &'static str, value: f64) -> Result<f64, GeomError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(GeomError::NonFinite { what, value })
    }
}
