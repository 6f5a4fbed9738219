//! Error statistics of a pose distribution: total σ (eq. 38), error ellipse (eq. 39-41).

use twobot_geom::{Mat3, Vec3};

/// The error ellipse of a 2×2 position covariance (eq. 39-41): `sigma_1 ≥ sigma_2` are the square
/// roots of the eigenvalues, `beta` (rad, in `(-π/2, π/2]`) the angle of the major axis from +x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    /// Standard deviation along the major axis, m.
    pub sigma_1: f64,
    /// Standard deviation along the minor axis, m.
    pub sigma_2: f64,
    /// Major-axis direction, rad from +x.
    pub beta: f64,
}

impl Ellipse {
    /// The ellipse of the `(x, y)` block of a covariance.
    pub fn from_covariance(cov: &Mat3) -> Self {
        let (a, b, c) = (cov[(0, 0)], cov[(1, 1)], 0.5 * (cov[(0, 1)] + cov[(1, 0)]));
        let mean = 0.5 * (a + b);
        let rad = (0.25 * (a - b) * (a - b) + c * c).sqrt();
        let l1 = (mean + rad).max(0.0);
        let l2 = (mean - rad).max(0.0);
        let mut beta = 0.5 * (2.0 * c).atan2(a - b);
        if beta <= -std::f64::consts::FRAC_PI_2 {
            beta += std::f64::consts::PI;
        }
        Self {
            sigma_1: l1.sqrt(),
            sigma_2: l2.sqrt(),
            beta,
        }
    }

    /// Points of the `k`-σ ellipse around `centre`, for plotting (`n` points, closed).
    pub fn outline(&self, centre: (f64, f64), k: f64, n: usize) -> Vec<(f64, f64)> {
        let (sb, cb) = self.beta.sin_cos();
        (0..=n)
            .map(|i| {
                let t = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                let (u, v) = (k * self.sigma_1 * t.cos(), k * self.sigma_2 * t.sin());
                (centre.0 + cb * u - sb * v, centre.1 + sb * u + cb * v)
            })
            .collect()
    }
}

/// Summary of a distribution of pose errors `(x, y, θ)` about the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorStats {
    /// Mean error (centroid − truth), `(m, m, rad)`.
    pub mean_error: Vec3,
    /// Covariance of `(x, y, θ)` (sample covariance with `N − 1` for Monte Carlo, analytic
    /// otherwise).
    pub covariance: Mat3,
}

impl ErrorStats {
    /// From a covariance alone (zero mean), e.g. an analytic one.
    pub fn from_covariance(covariance: Mat3) -> Self {
        Self {
            mean_error: Vec3::zeros(),
            covariance,
        }
    }

    /// σ_x, m.
    pub fn sigma_x(&self) -> f64 {
        self.covariance[(0, 0)].max(0.0).sqrt()
    }

    /// σ_y, m.
    pub fn sigma_y(&self) -> f64 {
        self.covariance[(1, 1)].max(0.0).sqrt()
    }

    /// σ_θ, rad.
    pub fn sigma_theta(&self) -> f64 {
        self.covariance[(2, 2)].max(0.0).sqrt()
    }

    /// Total σ = √(σ_x² + σ_y²) (eq. 38), m.
    pub fn sigma_total(&self) -> f64 {
        (self.covariance[(0, 0)] + self.covariance[(1, 1)])
            .max(0.0)
            .sqrt()
    }

    /// The error ellipse (eq. 39-41).
    pub fn ellipse(&self) -> Ellipse {
        Ellipse::from_covariance(&self.covariance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_of_rotated_diagonal() {
        // Independent construction: R diag(9, 1) Rᵀ with R a 30° rotation.
        let b = 30f64.to_radians();
        let (s, c) = b.sin_cos();
        let cxx = 9.0 * c * c + s * s;
        let cyy = 9.0 * s * s + c * c;
        let cxy = 8.0 * s * c;
        let cov = Mat3::new(cxx, cxy, 0.0, cxy, cyy, 0.0, 0.0, 0.0, 0.0);
        let e = Ellipse::from_covariance(&cov);
        assert!((e.sigma_1 - 3.0).abs() < 1e-12 && (e.sigma_2 - 1.0).abs() < 1e-12);
        assert!((e.beta - b).abs() < 1e-12);
        // Major axis along y: β = π/2, not −π/2.
        let e = Ellipse::from_covariance(&Mat3::from_diagonal(&Vec3::new(1.0, 4.0, 0.0)));
        assert!((e.beta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let st = ErrorStats::from_covariance(cov);
        assert!((st.sigma_total() - 10f64.sqrt()).abs() < 1e-12);
    }
}
