//! Odometry from velocity commands: a robot's motion between two times from the commands
//! `(t, v, ω)` it executed (each held until the next), with the covariance of the increment.
//!
//! Over a piece of duration `dt` the robot drives `d = v dt` along an arc turning `φ = ω dt`;
//! the errors of `d` and `φ` are independent, zero-mean, with variances `σ_v² dt` and `σ_ω² dt`
//! (`σ_v` in m/√s, `σ_ω` in rad/√s: white noise on the velocities). The increment's covariance
//! is propagated through the composition of the pieces (each at most [`MAX_PIECE_S`] long).

use nalgebra::{Matrix2, Matrix3, Matrix3x2};
use twobot_geom::Se2;

use crate::FuseError;

/// Longest piece integrated at once, s.
pub const MAX_PIECE_S: f64 = 0.1;

/// A velocity command: from time `t_s` on, drive at `v_m_s` and turn at `w_rad_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Time the command starts, s.
    pub t_s: f64,
    /// Speed, m/s.
    pub v_m_s: f64,
    /// Turn rate, rad/s (counter-clockwise).
    pub w_rad_s: f64,
}

/// White-noise densities of the commanded velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityNoise {
    /// m/√s.
    pub sigma_v: f64,
    /// rad/√s.
    pub sigma_w: f64,
    /// Slip, m/√s: horizontal motion the commands cannot produce (wheels sliding sideways, a
    /// tracked point off the axle moving across as the robot turns), in every direction. The
    /// velocity model alone makes an increment's covariance singular sideways (the lateral
    /// error follows the heading's exactly), which is both untrue of wheels and an
    /// ill-conditioned factor.
    pub sigma_slip: f64,
}

/// The slip [`VelocityNoise::new`] assumes, as a fraction of the speed noise.
pub const DEFAULT_SLIP_FRACTION: f64 = 0.1;

impl VelocityNoise {
    /// Speed and turn-rate densities, with slip [`DEFAULT_SLIP_FRACTION`] of the speed's.
    pub fn new(sigma_v: f64, sigma_w: f64) -> Self {
        Self {
            sigma_v,
            sigma_w,
            sigma_slip: DEFAULT_SLIP_FRACTION * sigma_v,
        }
    }
}

/// The arc of length `d` turning `phi`, and its Jacobian with respect to `(d, φ)`.
fn arc(d: f64, phi: f64) -> (Se2, Matrix3x2<f64>) {
    // Chord of the arc: length d·sinc(φ/2), at φ/2 from the start heading.
    let h = 0.5 * phi;
    let (s, c) = h.sin_cos();
    let sinc = if h.abs() < 1e-6 {
        1.0 - h * h / 6.0
    } else {
        s / h
    };
    // d sinc / dh
    let dsinc = if h.abs() < 1e-6 {
        -h / 3.0
    } else {
        (c * h - s) / (h * h)
    };
    let chord = d * sinc;
    let pose = Se2::new(chord * c, chord * s, phi);
    let j = Matrix3x2::new(
        sinc * c,
        0.5 * d * (dsinc * c - sinc * s),
        sinc * s,
        0.5 * d * (dsinc * s + sinc * c),
        0.0,
        1.0,
    );
    (pose, j)
}

/// The motion from `t0` to `t1` (seconds, `t0 ≤ t1`) under `commands` (sorted by time; before
/// the first command the robot stands still), in the frame of the pose at `t0`, with the
/// covariance of its error in the frame of the increment's end (the odometry factor's form).
pub fn integrate(
    commands: &[Command],
    t0: f64,
    t1: f64,
    noise: &VelocityNoise,
) -> Result<(Se2, Matrix3<f64>), FuseError> {
    if !(t0.is_finite() && t1.is_finite() && t1 >= t0) {
        return Err(FuseError::Invalid {
            what: "odometry interval",
            why: format!("need finite t0 ≤ t1, got {t0} and {t1}"),
        });
    }
    let q = |dt: f64| {
        Matrix2::new(
            noise.sigma_v.powi(2) * dt,
            0.0,
            0.0,
            noise.sigma_w.powi(2) * dt,
        )
    };
    let mut pose = Se2::identity();
    let mut cov = Matrix3::zeros();
    // The command in force at t0.
    let mut k = commands.partition_point(|c| c.t_s <= t0);
    let mut t = t0;
    while t < t1 {
        let (v, w) = match k.checked_sub(1).and_then(|i| commands.get(i)) {
            Some(c) => (c.v_m_s, c.w_rad_s),
            None => (0.0, 0.0),
        };
        let until = commands.get(k).map_or(t1, |c| c.t_s.min(t1));
        let span = until - t;
        let pieces = (span / MAX_PIECE_S).ceil().max(1.0) as usize;
        let dt = span / pieces as f64;
        for _ in 0..pieces {
            let (step, j_step) = arc(v * dt, w * dt);
            let (next, j_a, j_b) = pose.compose_with_jacobians(&step);
            let jb = j_b * j_step;
            cov = j_a * cov * j_a.transpose() + jb * q(dt) * jb.transpose();
            pose = next;
        }
        t = until;
        if commands.get(k).is_some_and(|c| c.t_s <= t) {
            k += 1;
        }
    }
    // The covariance of the coordinates, expressed as that of the tangent error at the end
    // (`log(delta⁻¹ ∘ true)`, the odometry factor's residual): rotate into the end frame.
    let (s, c) = pose.theta.sin_cos();
    let m = Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0);
    let cov = m * cov * m.transpose();
    Ok((pose, (cov + cov.transpose()) * 0.5))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_constant_turn_is_an_exact_arc() {
        let cmds = [Command {
            t_s: 0.0,
            v_m_s: 1.0,
            w_rad_s: 0.5,
        }];
        let noise = VelocityNoise::new(0.1, 0.05);
        let (p, cov) = integrate(&cmds, 0.0, 2.0, &noise).unwrap();
        // Radius 2 m, turned 1 rad: (2 sin 1, 2 (1 − cos 1), 1).
        assert!(
            (p.x - 2.0 * 1f64.sin()).abs() < 1e-12
                && (p.y - 2.0 * (1.0 - 1f64.cos())).abs() < 1e-12
        );
        assert!((p.theta - 1.0).abs() < 1e-12);
        // Heading variance σ_ω² t.
        assert!((cov[(2, 2)] - 0.05f64.powi(2) * 2.0).abs() < 1e-15);
        // Standing still before the first command and after a stop.
        let cmds = [
            Command {
                t_s: 1.0,
                v_m_s: 2.0,
                w_rad_s: 0.0,
            },
            Command {
                t_s: 2.0,
                v_m_s: 0.0,
                w_rad_s: 0.0,
            },
        ];
        let (p, _) = integrate(&cmds, 0.0, 5.0, &noise).unwrap();
        assert!((p.x - 2.0).abs() < 1e-12 && p.y.abs() < 1e-12);
    }

    #[test]
    fn the_arc_jacobian_matches_finite_differences() {
        for (d, phi) in [(1.0, 0.3), (0.5, -1e-8), (2.0, 2.5)] {
            let (_, j) = arc(d, phi);
            for c in 0..2 {
                let h = 1e-7;
                let (a, b) = if c == 0 {
                    (arc(d + h, phi).0, arc(d - h, phi).0)
                } else {
                    (arc(d, phi + h).0, arc(d, phi - h).0)
                };
                let fd = [
                    (a.x - b.x) / (2.0 * h),
                    (a.y - b.y) / (2.0 * h),
                    (a.theta - b.theta) / (2.0 * h),
                ];
                for r in 0..3 {
                    assert!(
                        (fd[r] - j[(r, c)]).abs() < 1e-6,
                        "{d} {phi} ({r},{c}): {} vs {}",
                        fd[r],
                        j[(r, c)]
                    );
                }
            }
        }
    }
}
