//! Chained localization of two robots for any mover sequence, with first-order covariance
//! propagation.

use std::fmt;

use crate::{GeomError, Mat3, MeasurementNoise, Se2, StepMeasurement};

/// One of the two robots. Robot 1's initial pose is the world frame in the thesis; robot 2 moves
/// first there, but any sequence is accepted here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Robot {
    /// Robot 1.
    One,
    /// Robot 2.
    Two,
}

impl Robot {
    /// Both robots in order.
    pub const BOTH: [Robot; 2] = [Robot::One, Robot::Two];

    /// From the number used in files: `1` or `2`.
    pub fn from_number(n: i64) -> Result<Self, GeomError> {
        match n {
            1 => Ok(Robot::One),
            2 => Ok(Robot::Two),
            _ => Err(GeomError::InvalidRobot(n)),
        }
    }

    /// `1` or `2`.
    pub fn number(self) -> u8 {
        match self {
            Robot::One => 1,
            Robot::Two => 2,
        }
    }

    /// `0` or `1`, for indexing `[_; 2]` arrays.
    pub fn index(self) -> usize {
        match self {
            Robot::One => 0,
            Robot::Two => 1,
        }
    }

    /// The other robot (the stationary one when `self` moves).
    pub fn other(self) -> Robot {
        match self {
            Robot::One => Robot::Two,
            Robot::Two => Robot::One,
        }
    }
}

impl fmt::Display for Robot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.number())
    }
}

/// One localization step: which robot moved, and what was measured when it stopped. The other
/// robot stood still and is the reference of the measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The robot that moved.
    pub mover: Robot,
    /// Range and mutual bearings measured at the end of the move.
    pub measurement: StepMeasurement,
}

impl Step {
    /// A step.
    pub fn new(mover: Robot, measurement: StepMeasurement) -> Self {
        Self { mover, measurement }
    }
}

/// A pose with its 3×3 covariance over `(x, y, θ)` (m², m·rad, rad²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    /// The estimated pose.
    pub pose: Se2,
    /// Covariance of `(x, y, θ)`.
    pub covariance: Mat3,
}

impl PoseEstimate {
    /// A pose known exactly (zero covariance), e.g. robot 1's initial pose, which defines the frame.
    pub fn exact(pose: Se2) -> Self {
        Self {
            pose,
            covariance: Mat3::zeros(),
        }
    }
}

/// The mover's pose from the stationary robot's pose and the step measurement:
/// `A_0^n = A_0^{n-1} A_{n-1}^n` (eq. 25 with eq. 24).
pub fn locate(stationary: &Se2, m: &StepMeasurement) -> Se2 {
    stationary.compose(&m.relative_transform())
}

/// [`locate`] with the Jacobians with respect to the stationary pose (`J_s`, 3×3) and to the
/// measurement `(r, α_s, α_t)` (`J_m`, 3×3). For a stationary pose `(x, y, θ)` and
/// `φ = θ + α_s` (eq. 35-36):
///
/// ```text
/// J_s = [1 0 −r sin φ; 0 1 r cos φ; 0 0 1]
/// J_m = [cos φ −r sin φ 0; sin φ r cos φ 0; 0 1 −1]
/// ```
pub fn locate_with_jacobians(stationary: &Se2, m: &StepMeasurement) -> (Se2, Mat3, Mat3) {
    let (rel, j_rel) = m.relative_transform_with_jacobian();
    let (pose, j_s, j_b) = stationary.compose_with_jacobians(&rel);
    (pose, j_s, j_b * j_rel)
}

/// First-order covariance of the mover's new pose:
/// `Σ_new = J_s Σ_s J_sᵀ + J_m R J_mᵀ` with `R = diag((σ_d r)², σ_α², σ_α²)`. This generalises the
/// analytic covariance of Appendix A (eq. 97-103) to full 3×3 covariances.
pub fn propagate_covariance(
    stationary: &PoseEstimate,
    m: &StepMeasurement,
    noise: &MeasurementNoise,
) -> PoseEstimate {
    let (pose, j_s, j_m) = locate_with_jacobians(&stationary.pose, m);
    let cov =
        j_s * stationary.covariance * j_s.transpose() + j_m * noise.covariance(m) * j_m.transpose();
    // Symmetrise against rounding.
    let covariance = (cov + cov.transpose()) * 0.5;
    PoseEstimate { pose, covariance }
}

/// Chained localization (eq. 25) for any sequence of movers. `initial` holds robot 1's and robot
/// 2's initial poses; the result holds the mover's new pose for each step, in order. The
/// stationary robot's latest pose is always the reference, so a robot may move several times in a
/// row.
pub fn localize(initial: [Se2; 2], steps: &[Step]) -> Vec<Se2> {
    let mut current = initial;
    steps
        .iter()
        .map(|s| {
            let new = locate(&current[s.mover.other().index()], &s.measurement);
            current[s.mover.index()] = new;
            new
        })
        .collect()
}

/// [`localize`] with first-order covariance propagation (see [`propagate_covariance`]).
/// Each new pose depends on exactly one earlier estimate (the stationary robot's) and on new,
/// independent measurement errors, so the propagated marginal covariances are exact to first
/// order for any mover sequence.
pub fn localize_with_covariance(
    initial: [PoseEstimate; 2],
    steps: &[Step],
    noise: &MeasurementNoise,
) -> Vec<PoseEstimate> {
    localize_with_step_noise(initial, steps, |_| *noise)
}

/// [`localize_with_covariance`] with each step's own noise: `noise(k)` for step `k` (0-based),
/// e.g. a range σ measured per frame.
pub fn localize_with_step_noise(
    initial: [PoseEstimate; 2],
    steps: &[Step],
    noise: impl Fn(usize) -> MeasurementNoise,
) -> Vec<PoseEstimate> {
    let mut current = initial;
    steps
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let new =
                propagate_covariance(&current[s.mover.other().index()], &s.measurement, &noise(k));
            current[s.mover.index()] = new;
            new
        })
        .collect()
}

/// The closed form of eq. 30-31 for strictly alternating steps from robot 1 at the origin:
/// `θ_n = Σ ψ_i`, `x_n = Σ r_i cos(θ_{i-1} + α_is)`, `y_n = Σ r_i sin(θ_{i-1} + α_is)`.
///
/// Eq. 30 prints `ψ_{i-1}` inside the cosine; eq. 28-29 and eq. 36 show that the cumulative
/// heading `θ_{i-1} = ψ_1 + … + ψ_{i-1}` is meant (`docs/conventions.md`). Returns the traveller's
/// pose after each step (headings wrapped).
pub fn closed_form_alternating(measurements: &[StepMeasurement]) -> Vec<Se2> {
    let mut theta = 0.0;
    let (mut x, mut y) = (0.0, 0.0);
    measurements
        .iter()
        .map(|m| {
            let (s, c) = (theta + m.alpha_s()).sin_cos();
            x += m.r() * c;
            y += m.r() * s;
            theta += m.alpha_s() + std::f64::consts::PI - m.alpha_t();
            Se2::new(x, y, theta)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_numbers() {
        assert_eq!(Robot::from_number(1), Ok(Robot::One));
        assert_eq!(Robot::from_number(2), Ok(Robot::Two));
        assert_eq!(Robot::from_number(3), Err(GeomError::InvalidRobot(3)));
        assert_eq!(Robot::One.other(), Robot::Two);
        assert_eq!(Robot::Two.to_string(), "2");
    }

    #[test]
    fn eq29_second_step_by_hand() {
        // Eq. 29: x_{2,1} = r1 cos α11 + r2 cos(ψ1 + α22), θ_{2,1} = α11 − α12 + α22 − α21.
        let m1 = StepMeasurement::new(10.0, 0.4, 2.5).unwrap();
        let m2 = StepMeasurement::new(7.0, -0.3, 3.0).unwrap();
        let psi1 = 0.4 + std::f64::consts::PI - 2.5;
        let poses = localize(
            [Se2::identity(), Se2::new(5.0, 5.0, 1.0)],
            &[Step::new(Robot::Two, m1), Step::new(Robot::One, m2)],
        );
        let x = 10.0 * 0.4f64.cos() + 7.0 * (psi1 - 0.3).cos();
        let y = 10.0 * 0.4f64.sin() + 7.0 * (psi1 - 0.3).sin();
        let th = crate::wrap_angle(0.4 - 2.5 + -0.3 - 3.0);
        assert!((poses[1].x - x).abs() < 1e-12 && (poses[1].y - y).abs() < 1e-12);
        assert!(crate::wrap_angle(poses[1].theta - th).abs() < 1e-12);
    }

    #[test]
    fn repeated_mover_uses_latest_stationary_pose() {
        let m = StepMeasurement::new(5.0, 0.0, std::f64::consts::PI).unwrap();
        let poses = localize(
            [Se2::identity(), Se2::identity()],
            &[Step::new(Robot::Two, m), Step::new(Robot::Two, m)],
        );
        // Robot 1 did not move, so both of robot 2's poses are the same.
        assert_eq!(poses[0], poses[1]);
        assert!((poses[0].x - 5.0).abs() < 1e-12);
    }
}
