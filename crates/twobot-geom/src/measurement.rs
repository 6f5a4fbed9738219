//! The step measurement `(r, α_s, α_t)` and its noise model.

use std::f64::consts::PI;

use crate::{GeomError, Mat3, Se2, Vec3, check_finite, wrap_angle};

/// One step's measurement (sec. 3.4): range `r` (m) between the robots, bearing `alpha_s` (rad)
/// of the mover seen from the stationary robot in the stationary robot's frame, and bearing
/// `alpha_t` (rad) of the stationary robot seen from the mover in the mover's frame. Bearings
/// are counter-clockwise from each robot's heading.
///
/// Constructed only through [`StepMeasurement::new`] or [`StepMeasurement::from_poses`], so `r`
/// is always positive and finite and both bearings finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepMeasurement {
    r: f64,
    alpha_s: f64,
    alpha_t: f64,
}

impl StepMeasurement {
    /// A measurement from user data: `r > 0`, everything finite. Bearings are kept as given.
    pub fn new(r: f64, alpha_s: f64, alpha_t: f64) -> Result<Self, GeomError> {
        check_finite("r", r)?;
        if r <= 0.0 {
            return Err(GeomError::NonPositiveRange(r));
        }
        Ok(Self {
            r,
            alpha_s: check_finite("alpha_s", alpha_s)?,
            alpha_t: check_finite("alpha_t", alpha_t)?,
        })
    }

    /// Range, m.
    pub fn r(&self) -> f64 {
        self.r
    }

    /// Bearing of the mover from the stationary robot, rad.
    pub fn alpha_s(&self) -> f64 {
        self.alpha_s
    }

    /// Bearing of the stationary robot from the mover, rad.
    pub fn alpha_t(&self) -> f64 {
        self.alpha_t
    }

    /// `(r, α_s, α_t)` as a vector.
    pub fn to_vector(&self) -> Vec3 {
        Vec3::new(self.r, self.alpha_s, self.alpha_t)
    }

    /// Relative heading of the mover's frame in the stationary robot's frame,
    /// `ψ = α_s + π − α_t` (eq. 31), wrapped to `[-π, π)`.
    pub fn psi(&self) -> f64 {
        wrap_angle(self.alpha_s + PI - self.alpha_t)
    }

    /// The mover's pose in the stationary robot's frame: the transform `A_{n-1}^n` of eq. 24,
    /// `(r cos α_s, r sin α_s, ψ)`.
    pub fn relative_transform(&self) -> Se2 {
        let (s, c) = self.alpha_s.sin_cos();
        Se2::new(self.r * c, self.r * s, self.alpha_s + PI - self.alpha_t)
    }

    /// [`StepMeasurement::relative_transform`] with its Jacobian with respect to
    /// `(r, α_s, α_t)` (the single-step case of eq. 35).
    pub fn relative_transform_with_jacobian(&self) -> (Se2, Mat3) {
        let (s, c) = self.alpha_s.sin_cos();
        let j = Mat3::new(c, -self.r * s, 0.0, s, self.r * c, 0.0, 0.0, 1.0, -1.0);
        (self.relative_transform(), j)
    }

    /// The measurement that two true poses produce (what the thesis' `path_to_steps`, Appendix
    /// B3, computes): `r = |p_m − p_s|`, `α_s = atan2(Δy, Δx) − θ_s`, `α_t = atan2(Δy, Δx) + π − θ_m`,
    /// both bearings wrapped to `[-π, π)`.
    pub fn from_poses(stationary: &Se2, mover: &Se2) -> Result<Self, GeomError> {
        let dx = mover.x - stationary.x;
        let dy = mover.y - stationary.y;
        let r = dx.hypot(dy);
        check_finite("range between poses", r)?;
        if r == 0.0 {
            return Err(GeomError::CoincidentPositions {
                x: mover.x,
                y: mover.y,
            });
        }
        let angle = dy.atan2(dx);
        Self::new(
            r,
            wrap_angle(angle - stationary.theta),
            wrap_angle(angle + PI - mover.theta),
        )
    }

    /// [`StepMeasurement::from_poses`] with the Jacobians of `(r, α_s, α_t)` with respect to the
    /// stationary and the moving pose.
    pub fn from_poses_with_jacobians(
        stationary: &Se2,
        mover: &Se2,
    ) -> Result<(Self, Mat3, Mat3), GeomError> {
        let m = Self::from_poses(stationary, mover)?;
        let dx = mover.x - stationary.x;
        let dy = mover.y - stationary.y;
        let r2 = dx * dx + dy * dy;
        let r = m.r;
        // d r / d p_m = (dx, dy)/r ; d angle / d p_m = (-dy, dx)/r².
        let (gr_x, gr_y) = (dx / r, dy / r);
        let (ga_x, ga_y) = (-dy / r2, dx / r2);
        let j_mover = Mat3::new(gr_x, gr_y, 0.0, ga_x, ga_y, 0.0, ga_x, ga_y, -1.0);
        let j_stat = Mat3::new(-gr_x, -gr_y, 0.0, -ga_x, -ga_y, -1.0, -ga_x, -ga_y, 0.0);
        Ok((m, j_stat, j_mover))
    }
}

/// The sensor noise model of sec. 5.1: independent zero-mean normal errors, the range error's
/// standard deviation proportional to the range (`σ_d · r`, `sigma_d` a fraction, e.g. `0.01` for
/// 1 %), both bearing errors with standard deviation `sigma_alpha` (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementNoise {
    sigma_d: f64,
    sigma_alpha: f64,
}

impl MeasurementNoise {
    /// A noise model from user data: both values finite and non-negative.
    pub fn new(sigma_d: f64, sigma_alpha: f64) -> Result<Self, GeomError> {
        for (what, v) in [("sigma_d", sigma_d), ("sigma_alpha", sigma_alpha)] {
            check_finite(what, v)?;
            if v < 0.0 {
                return Err(GeomError::Negative { what, value: v });
            }
        }
        Ok(Self {
            sigma_d,
            sigma_alpha,
        })
    }

    /// The thesis experiment's repeatability (sec. 6.3): σ_d = 1 %, σ_α = 0.3°.
    pub fn thesis_experiment() -> Self {
        Self {
            sigma_d: 0.01,
            sigma_alpha: 0.3f64.to_radians(),
        }
    }

    /// Range error as a fraction of the range.
    pub fn sigma_d(&self) -> f64 {
        self.sigma_d
    }

    /// Bearing error standard deviation, rad.
    pub fn sigma_alpha(&self) -> f64 {
        self.sigma_alpha
    }

    /// The measurement covariance `R = diag((σ_d r)², σ_α², σ_α²)` (eq. 102).
    pub fn covariance(&self, m: &StepMeasurement) -> Mat3 {
        let sr = self.sigma_d * m.r;
        let sa2 = self.sigma_alpha * self.sigma_alpha;
        Mat3::from_diagonal(&Vec3::new(sr * sr, sa2, sa2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            StepMeasurement::new(0.0, 0.0, 0.0),
            Err(GeomError::NonPositiveRange(_))
        ));
        assert!(StepMeasurement::new(-1.0, 0.0, 0.0).is_err());
        assert!(StepMeasurement::new(f64::NAN, 0.0, 0.0).is_err());
        assert!(StepMeasurement::new(1.0, f64::INFINITY, 0.0).is_err());
        assert!(MeasurementNoise::new(-0.1, 0.0).is_err());
        assert!(MeasurementNoise::new(0.1, f64::NAN).is_err());
        let p = Se2::new(1.0, 1.0, 0.0);
        assert!(matches!(
            StepMeasurement::from_poses(&p, &p),
            Err(GeomError::CoincidentPositions { .. })
        ));
    }

    #[test]
    fn thesis_first_step_eq23() {
        // Eq. 23: x = r cos α11, y = r sin α11, θ = α11 + 180° − α12.
        let m = StepMeasurement::new(10.0, 0.3, 2.0).unwrap();
        let t = m.relative_transform();
        assert!((t.x - 10.0 * 0.3f64.cos()).abs() < 1e-12);
        assert!((t.y - 10.0 * 0.3f64.sin()).abs() < 1e-12);
        assert!((wrap_angle(t.theta - (0.3 + PI - 2.0))).abs() < 1e-12);
    }
}
