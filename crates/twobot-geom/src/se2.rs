//! Planar rigid transforms `(x, y, θ)`.

use std::f64::consts::PI;

use nalgebra::{Isometry2, Translation2, UnitComplex};

use crate::{GeomError, Mat2, Mat2x3, Mat3, Vec2, Vec3, check_finite};

/// Wraps an angle to `[-π, π)` (radians).
///
/// ```
/// # use twobot_geom::wrap_angle;
/// assert!((wrap_angle(3.0 * std::f64::consts::PI) + std::f64::consts::PI).abs() < 1e-12);
/// assert_eq!(wrap_angle(0.5), 0.5);
/// ```
pub fn wrap_angle(a: f64) -> f64 {
    if (-PI..PI).contains(&a) {
        return a;
    }
    let two_pi = 2.0 * PI;
    let w = a - two_pi * ((a + PI) / two_pi).floor();
    // Guard the rounding edge where the subtraction lands exactly on +π.
    if w >= PI { w - two_pi } else { w }
}

/// A pose in the plane: position `(x, y)` in metres and heading `θ` in radians, counter-clockwise
/// from +x. As a transform it maps the robot's frame to the world frame (eq. 2):
/// `p_world = R(θ) p_local + (x, y)`.
///
/// Operations keep `θ` wrapped to `[-π, π)`. Every operation has a `*_with_jacobians` variant
/// returning the Jacobians with respect to `(x, y, θ)` of each argument.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading θ, rad, counter-clockwise from +x.
    pub theta: f64,
}

impl Default for Se2 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se2 {
    /// The identity transform (the origin, heading +x).
    pub const fn identity() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        }
    }

    /// A pose; `theta` is wrapped to `[-π, π)`. Does not validate finiteness: see
    /// [`Se2::try_new`] for user data.
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self {
            x,
            y,
            theta: wrap_angle(theta),
        }
    }

    /// A pose from user data: every component must be finite.
    pub fn try_new(x: f64, y: f64, theta: f64) -> Result<Self, GeomError> {
        Ok(Self::new(
            check_finite("x", x)?,
            check_finite("y", y)?,
            check_finite("theta", theta)?,
        ))
    }

    /// The position `(x, y)`.
    pub fn translation(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// `(x, y, θ)` as a vector.
    pub fn to_vector(&self) -> Vec3 {
        Vec3::new(self.x, self.y, self.theta)
    }

    /// Rotation matrix `R(θ)` of eq. 1.
    pub fn rotation(&self) -> Mat2 {
        let (s, c) = self.theta.sin_cos();
        Mat2::new(c, -s, s, c)
    }

    /// The homogeneous 3×3 matrix of eq. 2.
    pub fn to_matrix(&self) -> Mat3 {
        let (s, c) = self.theta.sin_cos();
        Mat3::new(c, -s, self.x, s, c, self.y, 0.0, 0.0, 1.0)
    }

    /// The pose of a homogeneous matrix. Rejects matrices whose bottom row is not `[0 0 1]` or
    /// whose upper-left block is not a rotation (tolerance `1e-9`).
    pub fn from_matrix(m: &Mat3) -> Result<Self, GeomError> {
        if m.iter().any(|v| !v.is_finite()) {
            return Err(GeomError::NotRigid("non-finite entry"));
        }
        let tol = 1e-9;
        if m[(2, 0)].abs() > tol || m[(2, 1)].abs() > tol || (m[(2, 2)] - 1.0).abs() > tol {
            return Err(GeomError::NotRigid("bottom row is not [0 0 1]"));
        }
        let r = m.fixed_view::<2, 2>(0, 0).into_owned();
        if (r.transpose() * r - Mat2::identity()).amax() > tol
            || (r.determinant() - 1.0).abs() > tol
        {
            return Err(GeomError::NotRigid(
                "upper-left 2×2 block is not a rotation",
            ));
        }
        Ok(Self::new(m[(0, 2)], m[(1, 2)], m[(1, 0)].atan2(m[(0, 0)])))
    }

    /// Composition `self ∘ other` (eq. 3 / eq. 25: `A_0^n = A_0^{n-1} A_{n-1}^n`).
    pub fn compose(&self, other: &Se2) -> Se2 {
        let (s, c) = self.theta.sin_cos();
        Se2::new(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.theta + other.theta,
        )
    }

    /// [`Se2::compose`] with the Jacobians with respect to `self` and to `other`.
    pub fn compose_with_jacobians(&self, other: &Se2) -> (Se2, Mat3, Mat3) {
        let (s, c) = self.theta.sin_cos();
        let j_self = Mat3::new(
            1.0,
            0.0,
            -s * other.x - c * other.y,
            0.0,
            1.0,
            c * other.x - s * other.y,
            0.0,
            0.0,
            1.0,
        );
        let j_other = Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        (self.compose(other), j_self, j_other)
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Se2 {
        let (s, c) = self.theta.sin_cos();
        Se2::new(
            -c * self.x - s * self.y,
            s * self.x - c * self.y,
            -self.theta,
        )
    }

    /// [`Se2::inverse`] with its Jacobian.
    pub fn inverse_with_jacobian(&self) -> (Se2, Mat3) {
        let (s, c) = self.theta.sin_cos();
        let j = Mat3::new(
            -c,
            -s,
            s * self.x - c * self.y,
            s,
            -c,
            c * self.x + s * self.y,
            0.0,
            0.0,
            -1.0,
        );
        (self.inverse(), j)
    }

    /// `self⁻¹ ∘ other`: the pose of `other` seen from `self`.
    pub fn between(&self, other: &Se2) -> Se2 {
        let (s, c) = self.theta.sin_cos();
        let dx = other.x - self.x;
        let dy = other.y - self.y;
        Se2::new(c * dx + s * dy, -s * dx + c * dy, other.theta - self.theta)
    }

    /// [`Se2::between`] with the Jacobians with respect to `self` and to `other`.
    pub fn between_with_jacobians(&self, other: &Se2) -> (Se2, Mat3, Mat3) {
        let b = self.between(other);
        let (s, c) = self.theta.sin_cos();
        let j_self = Mat3::new(-c, -s, b.y, s, -c, -b.x, 0.0, 0.0, -1.0);
        let j_other = Mat3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0);
        (b, j_self, j_other)
    }

    /// Maps a point of this pose's frame to the world frame.
    pub fn act(&self, p: &Vec2) -> Vec2 {
        let (s, c) = self.theta.sin_cos();
        Vec2::new(self.x + c * p.x - s * p.y, self.y + s * p.x + c * p.y)
    }

    /// [`Se2::act`] with the Jacobians with respect to the pose (2×3) and to the point (2×2).
    pub fn act_with_jacobians(&self, p: &Vec2) -> (Vec2, Mat2x3, Mat2) {
        let (s, c) = self.theta.sin_cos();
        let j_pose = Mat2x3::new(1.0, 0.0, -s * p.x - c * p.y, 0.0, 1.0, c * p.x - s * p.y);
        (self.act(p), j_pose, Mat2::new(c, -s, s, c))
    }

    /// The exponential map of se(2): the pose reached by moving with constant body velocity
    /// `ξ = (v_x, v_y, ω)` for unit time, `(V(ω) v, ω)` with
    /// `V(ω) = [sin ω / ω, −(1 − cos ω)/ω; (1 − cos ω)/ω, sin ω / ω]`.
    pub fn exp(xi: &Vec3) -> Se2 {
        let w = xi.z;
        let (s, c) = w.sin_cos();
        let (a, b) = if w.abs() < 1e-6 {
            (1.0 - w * w / 6.0, 0.5 * w - w * w * w / 24.0)
        } else {
            (s / w, (1.0 - c) / w)
        };
        Se2::new(a * xi.x - b * xi.y, b * xi.x + a * xi.y, w)
    }

    /// The logarithm, the inverse of [`Se2::exp`]: `(V(θ)⁻¹ t, θ)` with
    /// `V⁻¹ = [A, B; −B, A]`, `A = (θ/2) cot(θ/2)`, `B = θ/2` (regular up to |θ| = π).
    pub fn log(&self) -> Vec3 {
        self.log_with_jacobian().0
    }

    /// [`Se2::log`] with its Jacobian with respect to `(x, y, θ)`.
    pub fn log_with_jacobian(&self) -> (Vec3, Mat3) {
        let t = self.theta;
        let h = 0.5 * t;
        // A(θ) = h cot h and its derivative in θ; series below 1e-4 rad.
        let (a, da) = if t.abs() < 1e-4 {
            (1.0 - t * t / 12.0, -t / 6.0)
        } else {
            let (sh, ch) = h.sin_cos();
            (h * ch / sh, 0.5 * ch / sh - 0.5 * h / (sh * sh))
        };
        let b = h;
        let (x, y) = (self.x, self.y);
        let v = Vec3::new(a * x + b * y, -b * x + a * y, t);
        let j = Mat3::new(
            a,
            b,
            da * x + 0.5 * y,
            -b,
            a,
            -0.5 * x + da * y,
            0.0,
            0.0,
            1.0,
        );
        (v, j)
    }

    /// The difference `self − other` with the heading difference wrapped: the error of an
    /// estimate `self` against a truth `other`.
    pub fn error_from(&self, truth: &Se2) -> Vec3 {
        Vec3::new(
            self.x - truth.x,
            self.y - truth.y,
            wrap_angle(self.theta - truth.theta),
        )
    }
}

impl From<Isometry2<f64>> for Se2 {
    fn from(iso: Isometry2<f64>) -> Self {
        Se2::new(iso.translation.x, iso.translation.y, iso.rotation.angle())
    }
}

impl From<Se2> for Isometry2<f64> {
    fn from(p: Se2) -> Self {
        Isometry2::from_parts(Translation2::new(p.x, p.y), UnitComplex::new(p.theta))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range_and_identity_inside() {
        for k in -20..=20 {
            let a = 0.3 + f64::from(k) * PI;
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
        assert_eq!(wrap_angle(PI), -PI);
        assert_eq!(wrap_angle(-PI), -PI);
    }

    #[test]
    fn matrix_round_trip_and_eq2_layout() {
        let p = Se2::new(1.5, -2.0, 0.7);
        let m = p.to_matrix();
        // Eq. 2: [[cos, -sin, Dx], [sin, cos, Dy], [0, 0, 1]].
        assert_eq!(m[(0, 2)], 1.5);
        assert_eq!(m[(1, 2)], -2.0);
        assert!((m[(0, 1)] + 0.7f64.sin()).abs() < 1e-15);
        let q = Se2::from_matrix(&m).unwrap();
        assert!((q.to_vector() - p.to_vector()).amax() < 1e-12);
        let mut bad = m;
        bad[(0, 0)] = 2.0;
        assert!(Se2::from_matrix(&bad).is_err());
        bad = m;
        bad[(2, 0)] = 1.0;
        assert!(Se2::from_matrix(&bad).is_err());
    }

    #[test]
    fn compose_matches_matrix_product_and_isometry() {
        let a = Se2::new(1.0, 2.0, 0.4);
        let b = Se2::new(-3.0, 0.5, 2.9);
        let ab = Se2::from_matrix(&(a.to_matrix() * b.to_matrix())).unwrap();
        assert!(ab.error_from(&a.compose(&b)).amax() < 1e-12);
        let iso: Isometry2<f64> = a.into();
        let ab_iso = Se2::from(iso * Isometry2::from(b));
        assert!(ab_iso.error_from(&a.compose(&b)).amax() < 1e-12);
    }

    #[test]
    fn between_is_inverse_compose() {
        let a = Se2::new(1.0, 2.0, 0.4);
        let b = Se2::new(-3.0, 0.5, 2.9);
        assert!(a.between(&b).error_from(&a.inverse().compose(&b)).amax() < 1e-12);
    }
}
