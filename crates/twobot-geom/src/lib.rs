//! # twobot-geom
//!
//! Geometry of two-robot cooperative self-localization (Shalev, *A Novel Simple Two-Robot Precise
//! Self-Localization Method*, M.Sc. thesis, Ben-Gurion University; IEEE Access).
//!
//! Two robots advance in alternating steps: one stands still, the other drives. At the end of a
//! step the stationary robot measures the range `r` and the bearing `α_s` to the mover, and the
//! mover measures the bearing `α_t` back to the stationary robot. This crate provides:
//!
//! * [`Se2`]: planar poses with composition, inverse, action on points, the homogeneous matrix of
//!   eq. 2 and `nalgebra::Isometry2` conversions; every operation has a `*_with_jacobians`
//!   twin (manif style) and one tester checks them all against finite differences.
//! * [`StepMeasurement`]: `(r, α_s, α_t)`, its relative transform `A_{n-1}^n` (eq. 24, with
//!   `ψ = α_s + π − α_t`, eq. 31) and the inverse problem (two poses → the measurement).
//! * [`localize`] / [`localize_with_covariance`]: chained localization (eq. 25) for **any** mover
//!   sequence, with first-order covariance propagation `Σ_new = J_s Σ_s J_sᵀ + J_m R J_mᵀ`
//!   (eq. 35-37 generalised); [`closed_form_alternating`] is eq. 30-31.
//! * [`two_point`]: the two-point baseline of sec. 3.3 (eq. 19-21).
//!
//! Conventions: metres and radians everywhere; angles counter-clockwise from +x (sec. 3-5);
//! headings are wrapped to `[-π, π)` by [`wrap_angle`]. Jacobians are with respect to the
//! coordinates `(x, y, θ)` themselves (not a Lie-algebra tangent), which is what eq. 35 uses.
//!
//! ```
//! use std::f64::consts::PI;
//! use twobot_geom::{MeasurementNoise, PoseEstimate, Robot, Se2, Step, StepMeasurement};
//!
//! // Robot 1 at the origin sees robot 2 at 10 m, 30° left; robot 2 sees robot 1 dead behind.
//! let m = StepMeasurement::new(10.0, 30f64.to_radians(), PI).unwrap();
//! let step = Step::new(Robot::Two, m);
//! let poses = twobot_geom::localize([Se2::identity(), Se2::identity()], &[step]);
//! assert!((poses[0].x - 8.660).abs() < 1e-3 && (poses[0].y - 5.0).abs() < 1e-12);
//! assert!((poses[0].theta - 30f64.to_radians()).abs() < 1e-12);
//!
//! // First-order covariance with σ_d = 1 % of range and σ_α = 0.3°.
//! let noise = MeasurementNoise::new(0.01, 0.3f64.to_radians()).unwrap();
//! let start = [PoseEstimate::exact(Se2::identity()); 2];
//! let est = twobot_geom::localize_with_covariance(start, &[step], &noise);
//! let sigma_theta = est[0].covariance[(2, 2)].sqrt();
//! assert!((sigma_theta - 2f64.sqrt() * 0.3f64.to_radians()).abs() < 1e-12); // eq. 42, n = 1
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod chain;
mod error;
mod measurement;
mod se2;
pub mod two_point;

pub use chain::{
    PoseEstimate, Robot, Step, closed_form_alternating, localize, localize_with_covariance, locate,
    locate_with_jacobians, propagate_covariance,
};
pub use error::GeomError;
pub use measurement::{MeasurementNoise, StepMeasurement};
pub use se2::{Se2, wrap_angle};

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
