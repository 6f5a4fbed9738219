//! Factors: one measurement each, with its residual, its Jacobians with respect to the poses it
//! involves, and its whitening (the residual divided by its standard deviation, so that the
//! cost is ½‖e_w‖²).
//!
//! A pose is the coordinate triple `(x, y, θ)` in the world frame (metres, radians,
//! counter-clockwise from +x); Jacobians are with respect to those coordinates, as in
//! `twobot-geom` (eq. 35), and covariances come out in world axes.

use nalgebra::{Matrix3, Vector2, Vector3};
use twobot_geom::{Se2, wrap_angle};

use crate::FuseError;

/// What an observer measured of a target: range, bearing, or both.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Observation {
    /// Range (m) and bearing (rad, counter-clockwise from the observer's heading).
    RangeBearing {
        /// m.
        range: f64,
        /// rad.
        bearing: f64,
    },
    /// Range only, m.
    Range(f64),
    /// Bearing only, rad.
    Bearing(f64),
}

impl Observation {
    /// Number of scalar measurements (1 or 2).
    pub fn dim(&self) -> usize {
        match self {
            Observation::RangeBearing { .. } => 2,
            _ => 1,
        }
    }

    /// The range, if measured.
    pub fn range(&self) -> Option<f64> {
        match *self {
            Observation::RangeBearing { range, .. } | Observation::Range(range) => Some(range),
            Observation::Bearing(_) => None,
        }
    }

    /// The bearing, if measured.
    pub fn bearing(&self) -> Option<f64> {
        match *self {
            Observation::RangeBearing { bearing, .. } | Observation::Bearing(bearing) => {
                Some(bearing)
            }
            Observation::Range(_) => None,
        }
    }

    /// The noise-free observation of `target` from `observer` with the same parts as `self`.
    pub fn predicted(&self, observer: &Se2, target: &Vector2<f64>) -> Observation {
        let (dx, dy) = (target.x - observer.x, target.y - observer.y);
        let range = dx.hypot(dy);
        let bearing = wrap_angle(dy.atan2(dx) - observer.theta);
        match self {
            Observation::RangeBearing { .. } => Observation::RangeBearing { range, bearing },
            Observation::Range(_) => Observation::Range(range),
            Observation::Bearing(_) => Observation::Bearing(bearing),
        }
    }
}

/// Standard deviations of an observation's parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservationNoise {
    /// Range, m (used when the range is measured): its σ, or with a `range_fraction` the
    /// least it can be.
    pub sigma_range: f64,
    /// Bearing, rad (used when the bearing is measured).
    pub sigma_bearing: f64,
    /// The range σ's share of the range the poses predict: the range σ is
    /// `max(sigma_range, range_fraction · r̂)` at the predicted range `r̂` (the thesis' σ_d·d,
    /// eq. 35, of the true distance rather than the measured one: a σ of the measured range
    /// trusts short readings more, which biases the ranges short by about `2 σ_d²` and makes
    /// the covariance too small; of the predicted range the bias is `+σ_d²`); 0: `sigma_range`
    /// alone.
    pub range_fraction: f64,
}

impl ObservationNoise {
    /// σ's that do not depend on the range.
    pub fn fixed(sigma_range: f64, sigma_bearing: f64) -> Self {
        Self {
            sigma_range,
            sigma_bearing,
            range_fraction: 0.0,
        }
    }

    /// The range residual's row at predicted range `predicted` (measured `measured`): its
    /// σ, and the factor on the predicted range's Jacobian. With σ = `range_fraction · r̂` the
    /// whitened residual is `(r̂ − m) / (f r̂) = 1/f − m / (f r̂)`, whose derivative is
    /// `(m / r̂) · (dr̂/dx) / (f r̂)`: the Jacobian row times `m / r̂` over the same σ.
    fn range_row(&self, predicted: f64, measured: f64) -> (f64, f64) {
        let grown = self.range_fraction * predicted;
        if grown > self.sigma_range {
            (grown, measured / predicted)
        } else {
            (self.sigma_range, 1.0)
        }
    }
}

/// One measurement. Pose operands are indices into the graph's poses.
#[derive(Debug, Clone, PartialEq)]
pub enum Factor {
    /// An observer robot's pose sees a target robot's position.
    Robot {
        /// The observing pose.
        observer: usize,
        /// The observed pose (its position only enters).
        target: usize,
        /// What was measured.
        observation: Observation,
        /// Its noise.
        noise: ObservationNoise,
    },
    /// An observer sees a known fixed point (a landmark), world coordinates in m.
    Landmark {
        /// The observing pose.
        observer: usize,
        /// The landmark's position.
        point: [f64; 2],
        /// What was measured.
        observation: Observation,
        /// Its noise.
        noise: ObservationNoise,
    },
    /// The motion from one pose to another, in the frame of the first:
    /// `delta ≈ from⁻¹ ∘ to`. The residual is `log(delta⁻¹ ∘ from⁻¹ ∘ to)` (the SE(2)
    /// difference of the predicted and the measured increment, in the frame of the measured
    /// increment's end), and `covariance` is that residual's (m², m·rad, rad²).
    Odometry {
        /// The earlier pose.
        from: usize,
        /// The later pose.
        to: usize,
        /// The measured increment.
        delta: Se2,
        /// Its covariance (m², m·rad, rad²).
        covariance: Matrix3<f64>,
    },
    /// A Gaussian prior on a pose (world axes).
    Prior {
        /// The pose.
        pose: usize,
        /// The prior mean.
        mean: Se2,
        /// Its covariance.
        covariance: Matrix3<f64>,
    },
}

/// A factor linearized at a point: whitened residual `e` (first `dim` rows used) and whitened
/// Jacobians with respect to up to two poses (rows past `dim` zero, in `e` and the Jacobians).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Linearized {
    pub dim: usize,
    pub e: Vector3<f64>,
    pub jac: [Option<(usize, Matrix3<f64>)>; 2],
}

/// The whitening `W` of a covariance `Σ` (`Wᵀ W = Σ⁻¹`, `W = L⁻¹` for `Σ = L Lᵀ`).
pub(crate) fn whitening(cov: &Matrix3<f64>, what: &'static str) -> Result<Matrix3<f64>, FuseError> {
    if cov.iter().any(|v| !v.is_finite()) {
        return Err(FuseError::NonFinite {
            what,
            value: f64::NAN,
        });
    }
    let sym = (cov + cov.transpose()) * 0.5;
    let chol = sym.cholesky().ok_or_else(|| FuseError::NonPositive {
        what,
        value: sym.symmetric_eigenvalues().min(),
    })?;
    chol.l()
        .try_inverse()
        .ok_or(FuseError::NonPositive { what, value: 0.0 })
}

/// Range and bearing of `target` from `observer` with their Jacobians: rows `(range, bearing)`,
/// columns `(x, y, θ)` of the observer and `(x, y)` of the target (θ column zero).
fn range_bearing_jacobians(
    observer: &Se2,
    target: &Vector2<f64>,
) -> (f64, f64, [[f64; 3]; 2], [[f64; 3]; 2]) {
    let (dx, dy) = (target.x - observer.x, target.y - observer.y);
    let r2 = (dx * dx + dy * dy).max(f64::MIN_POSITIVE);
    let r = r2.sqrt();
    let bearing = wrap_angle(dy.atan2(dx) - observer.theta);
    let j_obs = [[-dx / r, -dy / r, 0.0], [dy / r2, -dx / r2, -1.0]];
    let j_tgt = [[dx / r, dy / r, 0.0], [-dy / r2, dx / r2, 0.0]];
    (r, bearing, j_obs, j_tgt)
}

/// One residual row: value, observer Jacobian row, target Jacobian row, σ.
type ObservationRow = (f64, [f64; 3], [f64; 3], f64);

/// Residual rows of an observation (the first `n` of the two are used).
fn observation_rows(
    observation: &Observation,
    noise: &ObservationNoise,
    observer: &Se2,
    target: &Vector2<f64>,
) -> ([ObservationRow; 2], usize) {
    let (r, b, jo, jt) = range_bearing_jacobians(observer, target);
    let mut rows = [(0.0, [0.0; 3], [0.0; 3], 1.0); 2];
    let mut n = 0;
    if let Some(range) = observation.range() {
        let (sigma, k) = noise.range_row(r, range);
        rows[n] = (r - range, jo[0].map(|v| k * v), jt[0].map(|v| k * v), sigma);
        n += 1;
    }
    if let Some(bearing) = observation.bearing() {
        rows[n] = (wrap_angle(b - bearing), jo[1], jt[1], noise.sigma_bearing);
        n += 1;
    }
    (rows, n)
}

impl Factor {
    /// A sensor reading (robot-to-robot or landmark), which gating acts on; odometry and
    /// priors are never gated (without them a pose would be left undetermined).
    pub fn is_measurement(&self) -> bool {
        matches!(self, Factor::Robot { .. } | Factor::Landmark { .. })
    }

    /// The poses this factor involves.
    pub fn poses(&self) -> [Option<usize>; 2] {
        match *self {
            Factor::Robot {
                observer, target, ..
            } => [Some(observer), Some(target)],
            Factor::Landmark { observer, .. } => [Some(observer), None],
            Factor::Odometry { from, to, .. } => [Some(from), Some(to)],
            Factor::Prior { pose, .. } => [Some(pose), None],
        }
    }

    /// Number of scalar residuals.
    pub fn dim(&self) -> usize {
        match self {
            Factor::Robot { observation, .. } | Factor::Landmark { observation, .. } => {
                observation.dim()
            }
            Factor::Odometry { .. } | Factor::Prior { .. } => 3,
        }
    }

    /// The whitened residual at `poses` (the graph's current values), `dim` rows.
    pub fn whitened_residual(&self, poses: &[Se2]) -> Vector3<f64> {
        self.linearize(poses).e
    }

    /// Linearizes at `poses`. Whitening matrices for odometry and priors are computed by the
    /// graph once and passed in `w`.
    pub(crate) fn linearize_with(&self, poses: &[Se2], w: Option<&Matrix3<f64>>) -> Linearized {
        let mut e = Vector3::zeros();
        match self {
            Factor::Robot {
                observer,
                target,
                observation,
                noise,
            } => {
                let t = poses[*target].translation();
                let (rows, n) = observation_rows(observation, noise, &poses[*observer], &t);
                let (mut jo, mut jt) = (Matrix3::zeros(), Matrix3::zeros());
                for (i, (v, ro, rt, s)) in rows.iter().take(n).enumerate() {
                    e[i] = v / s;
                    for c in 0..3 {
                        jo[(i, c)] = ro[c] / s;
                        jt[(i, c)] = rt[c] / s;
                    }
                }
                Linearized {
                    dim: n,
                    e,
                    jac: [Some((*observer, jo)), Some((*target, jt))],
                }
            }
            Factor::Landmark {
                observer,
                point,
                observation,
                noise,
            } => {
                let t = Vector2::new(point[0], point[1]);
                let (rows, n) = observation_rows(observation, noise, &poses[*observer], &t);
                let mut jo = Matrix3::zeros();
                for (i, (v, ro, _, s)) in rows.iter().take(n).enumerate() {
                    e[i] = v / s;
                    for c in 0..3 {
                        jo[(i, c)] = ro[c] / s;
                    }
                }
                Linearized {
                    dim: n,
                    e,
                    jac: [Some((*observer, jo)), None],
                }
            }
            Factor::Odometry {
                from, to, delta, ..
            } => {
                // e = log(delta⁻¹ ∘ (from⁻¹ ∘ to)): the increment's error in the frame of the
                // measured increment's end (GTSAM's BetweenFactor).
                let (pred, ja, jb) = poses[*from].between_with_jacobians(&poses[*to]);
                let (t, _, jt) = delta.inverse().compose_with_jacobians(&pred);
                let (raw, jl) = t.log_with_jacobian();
                let w = w.copied().unwrap_or_else(Matrix3::identity);
                let j = w * jl * jt;
                Linearized {
                    dim: 3,
                    e: w * raw,
                    jac: [Some((*from, j * ja)), Some((*to, j * jb))],
                }
            }
            Factor::Prior { pose, mean, .. } => {
                let p = &poses[*pose];
                let raw =
                    Vector3::new(p.x - mean.x, p.y - mean.y, wrap_angle(p.theta - mean.theta));
                let w = w.copied().unwrap_or_else(Matrix3::identity);
                Linearized {
                    dim: 3,
                    e: w * raw,
                    jac: [Some((*pose, w)), None],
                }
            }
        }
    }

    /// `‖e_w‖²` at `poses` without the Jacobians (for trial points).
    pub(crate) fn squared_error(&self, poses: &[Se2], w: Option<&Matrix3<f64>>) -> f64 {
        let obs = |o: &Observation, n: &ObservationNoise, from: &Se2, t: (f64, f64)| {
            let (dx, dy) = (t.0 - from.x, t.1 - from.y);
            let mut s = 0.0;
            if let Some(r) = o.range() {
                let predicted = dx.hypot(dy);
                let e = (predicted - r) / n.range_row(predicted, r).0;
                s += e * e;
            }
            if let Some(b) = o.bearing() {
                let e = wrap_angle(dy.atan2(dx) - from.theta - b) / n.sigma_bearing;
                s += e * e;
            }
            s
        };
        match self {
            Factor::Robot {
                observer,
                target,
                observation,
                noise,
            } => {
                let t = &poses[*target];
                obs(observation, noise, &poses[*observer], (t.x, t.y))
            }
            Factor::Landmark {
                observer,
                point,
                observation,
                noise,
            } => obs(observation, noise, &poses[*observer], (point[0], point[1])),
            Factor::Odometry {
                from, to, delta, ..
            } => {
                let pred = poses[*from].between(&poses[*to]);
                let raw = delta.inverse().compose(&pred).log();
                w.map_or(raw, |w| w * raw).norm_squared()
            }
            Factor::Prior { pose, mean, .. } => {
                let p = &poses[*pose];
                let raw =
                    Vector3::new(p.x - mean.x, p.y - mean.y, wrap_angle(p.theta - mean.theta));
                w.map_or(raw, |w| w * raw).norm_squared()
            }
        }
    }

    fn linearize(&self, poses: &[Se2]) -> Linearized {
        let w = match self {
            Factor::Odometry { covariance, .. } | Factor::Prior { covariance, .. } => {
                whitening(covariance, "covariance").ok()
            }
            _ => None,
        };
        self.linearize_with(poses, w.as_ref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn pose() -> impl Strategy<Value = Se2> {
        (-30.0..30.0f64, -30.0..30.0f64, -3.1..3.1f64).prop_map(|(x, y, t)| Se2::new(x, y, t))
    }

    /// Central differences of the whitened residual against the analytic Jacobians.
    fn check(f: &Factor, poses: &[Se2], w: Option<&Matrix3<f64>>) -> Result<(), TestCaseError> {
        let lin = f.linearize_with(poses, w);
        let s = lin.e.rows(0, lin.dim).norm_squared();
        prop_assert!(
            (f.squared_error(poses, w) - s).abs() <= 1e-12 * (1.0 + s),
            "{f:?}"
        );
        for (p, j) in lin.jac.iter().flatten() {
            for c in 0..3 {
                let h = 1e-6;
                let mut plus = poses.to_vec();
                let mut minus = poses.to_vec();
                let bump = |q: &mut Se2, d: f64| match c {
                    0 => q.x += d,
                    1 => q.y += d,
                    _ => q.theta += d,
                };
                bump(&mut plus[*p], h);
                bump(&mut minus[*p], -h);
                let (ep, em) = (f.linearize_with(&plus, w).e, f.linearize_with(&minus, w).e);
                for r in 0..lin.dim {
                    let fd = (ep[r] - em[r]) / (2.0 * h);
                    prop_assert!(
                        (fd - j[(r, c)]).abs() < 1e-5 * (1.0 + fd.abs()),
                        "{f:?} d{r}/d{c} of pose {p}: {fd} vs {}",
                        j[(r, c)]
                    );
                }
            }
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(5), ..ProptestConfig::default() })]

        #[test]
        fn every_factor_jacobian_matches_finite_differences(a in pose(), b in pose(), d in pose(), r in 1.0..20.0f64, t in -3.0..3.0f64) {
            prop_assume!((a.x - b.x).hypot(a.y - b.y) > 0.5);
            let poses = [a, b];
            // A fixed range σ, and one of the predicted range (the pair at least 0.5 m apart,
            // so 5 % of it is above the 0.02 m floor).
            for noise in [ObservationNoise::fixed(0.1, 0.01), ObservationNoise { sigma_range: 0.02, sigma_bearing: 0.01, range_fraction: 0.05 }] {
                for observation in [Observation::RangeBearing { range: r, bearing: t }, Observation::Range(r), Observation::Bearing(t)] {
                    check(&Factor::Robot { observer: 0, target: 1, observation, noise }, &poses, None)?;
                    check(&Factor::Landmark { observer: 0, point: [b.x, b.y], observation, noise }, &poses, None)?;
                }
            }
            let cov = Matrix3::new(0.04, 0.01, 0.0, 0.01, 0.09, 0.002, 0.0, 0.002, 0.01);
            let w = whitening(&cov, "test").unwrap();
            // The measured increment near the true one (the residual's log stays regular).
            let truth = a.between(&b);
            let delta = truth.compose(&Se2::new(0.1 * d.x / 30.0, 0.1 * d.y / 30.0, 0.1 * d.theta / 3.1));
            check(&Factor::Odometry { from: 0, to: 1, delta, covariance: cov }, &poses, Some(&w))?;
            check(&Factor::Prior { pose: 1, mean: d, covariance: cov }, &poses, Some(&w))?;
        }
    }
}
