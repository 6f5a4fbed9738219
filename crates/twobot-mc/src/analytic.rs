//! Analytic (first-order) covariance of every step's pose: Appendix A (eq. 97-107) generalised
//! to any mover sequence and to full 3×3 covariances, and the thesis' closed forms eq. 42-45.

use twobot_geom::{
    Mat3, MeasurementNoise, PoseEstimate, StepMeasurement, localize_with_covariance,
};

use crate::Path;

/// First-order covariance of the mover's pose after each step, by propagating
/// `Σ_new = J_s Σ_s J_sᵀ + J_m R J_mᵀ` along the path (both initial poses exact). This is what the
/// first-order Monte Carlo method converges to as N → ∞.
pub fn covariances(path: &Path, noise: &MeasurementNoise) -> Vec<Mat3> {
    let init = path.initial().map(PoseEstimate::exact);
    localize_with_covariance(init, path.measurements(), noise)
        .into_iter()
        .map(|e| e.covariance)
        .collect()
}

/// The covariance is linear in the two variances: `Σ_k = σ_d² A_k + σ_α² B_k`. Returns
/// `(A_k, B_k)` per step: the geometry's signature, independent of the sensors.
pub fn variance_coefficients(path: &Path) -> Vec<(Mat3, Mat3)> {
    let a = covariances(path, &unit_noise(1.0, 0.0));
    let b = covariances(path, &unit_noise(0.0, 1.0));
    a.into_iter().zip(b).collect()
}

fn unit_noise(sd: f64, sa: f64) -> MeasurementNoise {
    match MeasurementNoise::new(sd, sa) {
        Ok(n) => n,
        // 0 and 1 are valid standard deviations.
        Err(_) => unreachable!("constant noise values are valid"),
    }
}

/// `(σ_x, σ_y, σ_θ)` after each step by the thesis' closed forms, eq. 43-45 and eq. 42, for
/// strictly alternating steps with robot 1's initial pose as the frame (`θ_0 = 0`). Implemented
/// term by term as printed (O(n²)); used to check [`covariances`] on the thesis' own case.
pub fn thesis_closed_form(
    measurements: &[StepMeasurement],
    noise: &MeasurementNoise,
) -> Vec<[f64; 3]> {
    let (sd2, sa2) = (noise.sigma_d().powi(2), noise.sigma_alpha().powi(2));
    // φ_i = θ_{i-1} + α_{i,s}, with θ_{i-1} = Σ_{j<i} ψ_j.
    let mut phis = Vec::with_capacity(measurements.len());
    let mut theta = 0.0;
    for m in measurements {
        phis.push(theta + m.alpha_s());
        theta += m.alpha_s() + std::f64::consts::PI - m.alpha_t();
    }
    (1..=measurements.len())
        .map(|n| {
            let (mut vx, mut vy) = (0.0, 0.0);
            for i in 0..n {
                let r = measurements[i].r();
                vx += r * r * phis[i].cos().powi(2) * sd2;
                vy += r * r * phis[i].sin().powi(2) * sd2;
            }
            for j in 0..n {
                let omega = if j == 0 { 1.0 } else { 2.0 }; // eq. 45
                let (mut ps, mut pc) = (0.0, 0.0);
                for i in j..n {
                    ps += measurements[i].r() * phis[i].sin();
                    pc += measurements[i].r() * phis[i].cos();
                }
                vx += omega * ps * ps * sa2;
                vy += omega * pc * pc * sa2;
            }
            [
                vx.sqrt(),
                vy.sqrt(),
                (2.0 * n as f64).sqrt() * noise.sigma_alpha(),
            ]
        })
        .collect()
}
