//! Desired paths `r_d = f(α)` with their first two derivatives: the straight line of eq. 79-82
//! and a least-squares polynomial (eq. 87-93) fitted to any trajectory.

use faer::Mat;
use faer::linalg::solvers::SolveLstsq;

use crate::FollowError;
use twobot_geom::Se2;

use crate::polar::PolarFrame;

/// A desired path in the polar frame: `r_d = f(α)` for `α ∈ [0, alpha_end]`.
pub trait DesiredPath {
    /// `(f(α), f′(α), f″(α))`.
    fn eval(&self, alpha: f64) -> (f64, f64, f64);
    /// The target's α (the path ends there).
    fn alpha_end(&self) -> f64;
}

/// The straight line from `P_0` (α = 0, r = r_0) to `P_e` (α_e, r_e), eq. 79-82:
/// `f(α) = r_0 sin χ / sin(α + χ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StraightLine {
    r0: f64,
    alpha_e: f64,
    chi: f64,
    d: f64,
}

impl StraightLine {
    /// The line of a step. `χ` (eq. 80) is computed with `atan2`, so obtuse angles at `P_0` are
    /// handled (the `arcsin` of eq. 80 returns only acute ones). Requires `r_0 > 0`, `r_e > 0`,
    /// `0 < α_e < π` (the line must not pass through the stationary robot) and `P_0 ≠ P_e`.
    pub fn new(r0: f64, r_e: f64, alpha_e: f64) -> Result<Self, FollowError> {
        for (what, v) in [("r0", r0), ("r_e", r_e), ("alpha_e", alpha_e)] {
            if !v.is_finite() {
                return Err(FollowError::NonFinite(what));
            }
        }
        if r0 <= 0.0 || r_e <= 0.0 {
            return Err(FollowError::OnStationaryRobot);
        }
        if !(alpha_e > 0.0 && alpha_e < std::f64::consts::PI) {
            return Err(FollowError::Invalid(format!(
                "the target's angle from the initial radius must be in (0°, 180°) for a straight \
                 path that does not pass the stationary robot, got {:.3}°",
                alpha_e.to_degrees()
            )));
        }
        let d = (r0 * r0 + r_e * r_e - 2.0 * r0 * r_e * alpha_e.cos())
            .max(0.0)
            .sqrt(); // eq. 79
        if d < 1e-9 {
            return Err(FollowError::TargetIsStart);
        }
        let chi = (r_e * alpha_e.sin()).atan2(r0 - r_e * alpha_e.cos()); // eq. 80
        Ok(Self {
            r0,
            alpha_e,
            chi,
            d,
        })
    }

    /// The path length `d`, m (eq. 79).
    pub fn length(&self) -> f64 {
        self.d
    }

    /// `χ`, rad (eq. 80).
    pub fn chi(&self) -> f64 {
        self.chi
    }
}

impl DesiredPath for StraightLine {
    fn eval(&self, alpha: f64) -> (f64, f64, f64) {
        // Eq. 81-82.
        let k = self.r0 * self.chi.sin();
        let a = alpha + self.chi;
        let csc = 1.0 / a.sin();
        let cot = a.cos() / a.sin();
        (k * csc, -k * csc * cot, k * csc * (cot * cot + csc * csc))
    }

    fn alpha_end(&self) -> f64 {
        self.alpha_e
    }
}

/// A polynomial `r_d(α) = Σ c_k t^k` in the scaled parameter `t = 2α/α_e − 1 ∈ [−1, 1]`
/// (scaling keeps the least-squares problem well conditioned), fitted to trajectory points.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyPath {
    coef: Vec<f64>,
    alpha_e: f64,
    /// RMS of the fit residual in r, m.
    pub residual_rms: f64,
    /// Largest |residual| in r, m.
    pub residual_max: f64,
}

impl PolyPath {
    /// Least-squares fit (QR, faer) of order `order` to the trajectory `points` (world poses,
    /// first = start, last = target) seen from `frame`, with the end points weighted 10³ so the
    /// path starts at the robot and ends at the target. α must not decrease along the trajectory
    /// (choose the frame with [`PolarFrame::along`]).
    pub fn fit(frame: &PolarFrame, points: &[Se2], order: usize) -> Result<Self, FollowError> {
        if points.len() < 2 {
            return Err(FollowError::Invalid(
                "the path needs at least two points".into(),
            ));
        }
        if order + 1 > points.len() {
            return Err(FollowError::Invalid(format!(
                "polynomial order {order} needs at least {} points, the path has {}",
                order + 1,
                points.len()
            )));
        }
        let mut alpha = 0.0;
        let mut samples = Vec::with_capacity(points.len());
        for p in points {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(FollowError::NonFinite("path point"));
            }
            let s = frame.to_polar(p, alpha);
            if s.r <= 0.0 {
                return Err(FollowError::OnStationaryRobot);
            }
            alpha = s.alpha;
            samples.push((s.alpha, s.r));
        }
        for w in samples.windows(2) {
            if w[1].0 < w[0].0 - 1e-9 {
                return Err(FollowError::Invalid(
                    "α must not decrease along the path (the path must sweep around the \
                     stationary robot in one direction)"
                        .into(),
                ));
            }
        }
        let alpha_e = samples[samples.len() - 1].0;
        if alpha_e <= 0.0 {
            return Err(FollowError::TargetIsStart);
        }
        let n = samples.len();
        // The end points carry a large weight, so that the path starts at the robot and ends at
        // the target (a plain fit misses them by its residual, which the controller would then
        // have to correct as an initial error).
        let weight = |i: usize| if i == 0 || i + 1 == n { 1e3 } else { 1.0 };
        let a = Mat::<f64>::from_fn(n, order + 1, |i, k| {
            weight(i) * (2.0 * samples[i].0 / alpha_e - 1.0).powi(k as i32)
        });
        let b = Mat::<f64>::from_fn(n, 1, |i, _| weight(i) * samples[i].1);
        let x = a.qr().solve_lstsq(&b);
        let coef: Vec<f64> = (0..=order).map(|k| x[(k, 0)]).collect();
        if coef.iter().any(|c| !c.is_finite()) {
            return Err(FollowError::Invalid(format!(
                "the order-{order} fit is singular for these points (too few distinct α)"
            )));
        }
        let mut path = Self {
            coef,
            alpha_e,
            residual_rms: 0.0,
            residual_max: 0.0,
        };
        let mut ss = 0.0;
        for &(al, r) in &samples {
            let e = path.eval(al).0 - r;
            ss += e * e;
            path.residual_max = path.residual_max.max(e.abs());
        }
        path.residual_rms = (ss / n as f64).sqrt();
        Ok(path)
    }

    /// The coefficients in the scaled parameter `t`.
    pub fn coefficients(&self) -> &[f64] {
        &self.coef
    }
}

impl DesiredPath for PolyPath {
    fn eval(&self, alpha: f64) -> (f64, f64, f64) {
        let s = 2.0 / self.alpha_e;
        let t = s * alpha - 1.0;
        let (mut f, mut d1, mut d2) = (0.0, 0.0, 0.0);
        // Horner's scheme for the value and both derivatives at once.
        for &c in self.coef.iter().rev() {
            d2 = d2 * t + 2.0 * d1;
            d1 = d1 * t + f;
            f = f * t + c;
        }
        (f, d1 * s, d2 * s * s)
    }

    fn alpha_end(&self) -> f64 {
        self.alpha_e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_is_straight() {
        // Every point of f(α) lies on the segment P0–Pe, and the derivatives match finite
        // differences.
        let frame = PolarFrame::new(0.0, 0.0, -15.0, 0.0);
        let l = StraightLine::new(15.0, 21.2, 45f64.to_radians()).unwrap();
        let (x0, y0) = frame.point(0.0, 15.0);
        let (xe, ye) = frame.point(45f64.to_radians(), 21.2);
        assert!((l.length() - (xe - x0).hypot(ye - y0)).abs() < 1e-9);
        for i in 0..=20 {
            let a = 45f64.to_radians() * f64::from(i) / 20.0;
            let (f, d1, d2) = l.eval(a);
            let (x, y) = frame.point(a, f);
            let cross = (xe - x0) * (y - y0) - (ye - y0) * (x - x0);
            assert!(cross.abs() / l.length() < 1e-9);
            let h = 1e-5;
            let fd1 = (l.eval(a + h).0 - l.eval(a - h).0) / (2.0 * h);
            let fd2 = (l.eval(a + h).0 - 2.0 * f + l.eval(a - h).0) / (h * h);
            assert!((fd1 - d1).abs() < 1e-6 * (1.0 + d1.abs()));
            assert!((fd2 - d2).abs() < 1e-3 * (1.0 + d2.abs()));
        }
        assert!(StraightLine::new(0.0, 1.0, 0.5).is_err());
        assert!(StraightLine::new(1.0, 1.0, 0.0).is_err());
    }

    #[test]
    fn polynomial_reproduces_a_polynomial_and_its_derivatives() {
        // Points generated from r = 10 + 2α − α² (α in rad) are fitted exactly by order 2.
        let frame = PolarFrame::new(0.0, 0.0, 10.0, 0.0);
        let truth = |a: f64| 10.0 + 2.0 * a - a * a;
        let pts: Vec<Se2> = (0..=30)
            .map(|i| {
                let a = 0.8 * f64::from(i) / 30.0;
                let (x, y) = frame.point(a, truth(a));
                Se2 { x, y, theta: 0.0 }
            })
            .collect();
        let p = PolyPath::fit(&frame, &pts, 2).unwrap();
        assert!(p.residual_max < 1e-9);
        let (f, d1, d2) = p.eval(0.3);
        assert!(
            (f - truth(0.3)).abs() < 1e-9 && (d1 - 1.4).abs() < 1e-8 && (d2 + 2.0).abs() < 1e-7
        );
        assert!(PolyPath::fit(&frame, &pts[..3], 5).is_err());
    }
}
