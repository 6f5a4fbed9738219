//! Normalised estimation error squared: per pose `e·P⁻¹·e` with `e = (x̂ − x, ŷ − y, θ̂ − θ)`,
//! which is χ²(3)-distributed when the covariance `P` is right; its two-sided bounds; the
//! average over `N` poses, whose `N`-fold is χ²(3N) when the errors are independent; and the
//! verdict it supports (Bar-Shalom, Li, Kirubarajan, *Estimation with Applications to Tracking
//! and Navigation*, sec. 5.4.2). The position part `(dx, dy)` against the covariance's 2 × 2
//! position block is χ²(2), the heading part `dθ²/P_θθ` χ²(1): which of them is off says where
//! the covariance is wrong.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::EvalError;

/// The NEES of one error against its covariance; `None` when the covariance is not positive
/// definite.
pub fn nees(e: &Vector3<f64>, p: &Matrix3<f64>) -> Option<f64> {
    let ch = p.cholesky()?;
    Some(e.dot(&ch.solve(e)))
}

/// The NEES of the position error `(dx, dy)` against the covariance's position block (its
/// marginal, χ²(2) when right); `None` when that block is not positive definite.
pub fn nees_position(e: &Vector3<f64>, p: &Matrix3<f64>) -> Option<f64> {
    let e2 = e.fixed_rows::<2>(0).into_owned();
    let ch = p.fixed_view::<2, 2>(0, 0).into_owned().cholesky()?;
    Some(e2.dot(&ch.solve(&e2)))
}

/// The NEES of the heading error against its variance (χ²(1) when right); `None` when the
/// variance is not positive.
pub fn nees_heading(e: &Vector3<f64>, p: &Matrix3<f64>) -> Option<f64> {
    (p[(2, 2)] > 0.0).then(|| e[2] * e[2] / p[(2, 2)])
}

/// The two-sided `confidence` interval of a χ²(`dof`) variable divided by `scale`.
pub fn chi2_bounds(dof: usize, confidence: f64, scale: f64) -> Result<(f64, f64), EvalError> {
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(EvalError::invalid(
            "confidence",
            format!("must lie strictly between 0 and 1, got {confidence}"),
        ));
    }
    let d = ChiSquared::new(dof as f64)
        .map_err(|e| EvalError::invalid("χ² degrees of freedom", e.to_string()))?;
    let tail = 0.5 * (1.0 - confidence);
    Ok((
        d.inverse_cdf(tail) / scale,
        d.inverse_cdf(1.0 - tail) / scale,
    ))
}

/// What the average NEES says about the covariance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The average NEES lies inside its bounds.
    Consistent,
    /// Above them: the errors are larger than the covariance says.
    Overconfident,
    /// Below them: the covariance is larger than the errors.
    Conservative,
}

impl Verdict {
    /// `value` against its two-sided `bounds`: above them overconfident, below them
    /// conservative, else consistent.
    pub fn of(value: f64, bounds: (f64, f64)) -> Self {
        if value > bounds.1 {
            Self::Overconfident
        } else if value < bounds.0 {
            Self::Conservative
        } else {
            Self::Consistent
        }
    }

    /// The verdict as a word: `consistent`, `overconfident` or `conservative`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Consistent => "consistent",
            Self::Overconfident => "overconfident",
            Self::Conservative => "conservative",
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// NEES over a set of poses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NeesStats {
    /// Degrees of freedom of one pose's NEES: 3 for the pose, 2 for its position, 1 for its
    /// heading.
    pub dof: usize,
    /// Poses with a usable covariance.
    pub n: usize,
    /// Average NEES (ideal: `dof`).
    pub mean: f64,
    /// Median NEES (ideal: the χ²(`dof`) median, 2.366 for 3).
    pub median: f64,
    /// The per-pose two-sided bounds (χ²(`dof`)).
    pub pose_bounds: (f64, f64),
    /// The average's two-sided bounds (χ²(`dof`·n)/n).
    pub mean_bounds: (f64, f64),
    /// Fraction of poses inside the per-pose bounds (ideal: the confidence).
    pub fraction_inside: f64,
    /// The average against its bounds.
    pub verdict: Verdict,
    /// The bounds' confidence.
    pub confidence: f64,
}

impl NeesStats {
    /// Statistics of per-pose NEES values (of whole poses, 3 degrees of freedom) at
    /// `confidence` (e.g. 0.95); `None` when empty.
    pub fn of(values: &[f64], confidence: f64) -> Result<Option<Self>, EvalError> {
        Self::of_dof(values, 3, confidence)
    }

    /// Statistics of per-pose NEES values of `dof` degrees of freedom at `confidence`; `None`
    /// when empty.
    pub fn of_dof(values: &[f64], dof: usize, confidence: f64) -> Result<Option<Self>, EvalError> {
        if values.is_empty() {
            return Ok(None);
        }
        let n = values.len();
        let pose_bounds = chi2_bounds(dof, confidence, 1.0)?;
        let mean_bounds = chi2_bounds(dof * n, confidence, n as f64)?;
        let mean = values.iter().sum::<f64>() / n as f64;
        let inside = values
            .iter()
            .filter(|v| **v >= pose_bounds.0 && **v <= pose_bounds.1)
            .count();
        let verdict = Verdict::of(mean, mean_bounds);
        let median = crate::ErrorStats::of(values.iter().copied()).map_or(f64::NAN, |s| s.median);
        Ok(Some(Self {
            dof,
            n,
            mean,
            median,
            pose_bounds,
            mean_bounds,
            fraction_inside: inside as f64 / n as f64,
            verdict,
            confidence,
        }))
    }
}
