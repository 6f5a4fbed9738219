//! A robot's trajectory: poses (and optionally their covariances) at increasing times, with the
//! distance travelled along it and its pose at any time between two samples.

use nalgebra::Matrix3;
use twobot_geom::{Se2, wrap_angle};

use crate::EvalError;

/// One pose of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s (or a step index: any increasing key).
    pub t: f64,
    /// The pose (m, rad, heading counter-clockwise from +x).
    pub pose: Se2,
    /// Covariance of `(x, y, θ)` in world axes (m², m·rad, rad²), if known.
    pub covariance: Option<Matrix3<f64>>,
}

impl Sample {
    /// A sample without covariance.
    pub fn new(t: f64, pose: Se2) -> Self {
        Self {
            t,
            pose,
            covariance: None,
        }
    }

    /// The sample seen through `g` on the left: pose `g ∘ pose`, covariance rotated by `g`'s
    /// rotation (the world-axes covariance of the mapped pose).
    pub fn transformed(&self, g: &Se2) -> Sample {
        let (s, c) = g.theta.sin_cos();
        let r = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        Sample {
            t: self.t,
            pose: g.compose(&self.pose),
            covariance: self.covariance.map(|p| r * p * r.transpose()),
        }
    }
}

/// A robot's poses at strictly increasing times.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    robot: u32,
    samples: Vec<Sample>,
    /// Distance travelled from the first sample to each sample, m.
    distance: Vec<f64>,
}

impl Trajectory {
    /// A trajectory of `robot` from samples in increasing time; refuses repeated or decreasing
    /// times and non-finite values.
    pub fn new(robot: u32, samples: Vec<Sample>) -> Result<Self, EvalError> {
        let mut distance = Vec::with_capacity(samples.len());
        let mut total = 0.0;
        for (i, s) in samples.iter().enumerate() {
            let finite = s.t.is_finite() && s.pose.x.is_finite() && s.pose.y.is_finite();
            if !(finite && s.pose.theta.is_finite()) {
                return Err(EvalError::invalid(
                    "trajectory",
                    format!("robot {robot}, sample {}: non-finite time or pose", i + 1),
                ));
            }
            if let Some(c) = &s.covariance
                && c.iter().any(|v| !v.is_finite())
            {
                return Err(EvalError::invalid(
                    "trajectory",
                    format!("robot {robot} at t = {}: non-finite covariance", s.t),
                ));
            }
            if i > 0 {
                let prev = &samples[i - 1];
                if s.t <= prev.t {
                    return Err(EvalError::invalid(
                        "trajectory",
                        format!(
                            "robot {robot}: times must increase, got {} after {}",
                            s.t, prev.t
                        ),
                    ));
                }
                total += (s.pose.x - prev.pose.x).hypot(s.pose.y - prev.pose.y);
            }
            distance.push(total);
        }
        Ok(Self {
            robot,
            samples,
            distance,
        })
    }

    /// The robot.
    pub fn robot(&self) -> u32 {
        self.robot
    }

    /// The samples, in time order.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Where `t` falls: `Ok(i)` at sample `i`, `Err(i)` between samples `i - 1` and `i`.
    fn locate(&self, t: f64) -> Result<usize, usize> {
        self.samples.binary_search_by(|s| s.t.total_cmp(&t))
    }

    /// The pose and distance travelled at time `t`: a sample's own at its time, else linearly
    /// interpolated (heading along the shorter arc) between the samples around `t` when both
    /// are within `max_dt_s` of it; `None` otherwise.
    pub fn at(&self, t: f64, max_dt_s: f64) -> Option<(Se2, f64)> {
        match self.locate(t) {
            Ok(i) => Some((self.samples[i].pose, self.distance[i])),
            Err(i) if i > 0 && i < self.samples.len() => {
                let (a, b) = (&self.samples[i - 1], &self.samples[i]);
                if t - a.t > max_dt_s || b.t - t > max_dt_s {
                    return None;
                }
                let u = (t - a.t) / (b.t - a.t);
                let theta = a.pose.theta + u * wrap_angle(b.pose.theta - a.pose.theta);
                let pose = Se2::new(
                    a.pose.x + u * (b.pose.x - a.pose.x),
                    a.pose.y + u * (b.pose.y - a.pose.y),
                    wrap_angle(theta),
                );
                let d = self.distance[i - 1] + u * (self.distance[i] - self.distance[i - 1]);
                Some((pose, d))
            }
            Err(_) => None,
        }
    }

    /// Distance travelled from the first sample to the last, m.
    pub fn length(&self) -> f64 {
        self.distance.last().copied().unwrap_or(0.0)
    }

    /// The same trajectory with every sample mapped by [`Sample::transformed`].
    pub fn transformed(&self, g: &Se2) -> Trajectory {
        Trajectory {
            robot: self.robot,
            samples: self.samples.iter().map(|x| x.transformed(g)).collect(),
            distance: self.distance.clone(),
        }
    }
}
