//! Robust kernels: the cost of a factor with whitened squared residual `s = ‖e_w‖²` is
//! `½ ρ(s)` instead of `½ s`, solved by iteratively reweighted least squares (weight `ρ'(s)`).

use crate::FuseError;

/// A robust kernel, with its threshold `k` in standard deviations (of the whitened residual).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Kernel {
    /// Plain least squares, `ρ(s) = s`.
    #[default]
    None,
    /// Huber: quadratic within `k`, linear beyond (`ρ(s) = 2k√s − k²`).
    Huber(f64),
    /// Cauchy: `ρ(s) = k² ln(1 + s/k²)`.
    Cauchy(f64),
}

impl Kernel {
    /// Checks the threshold is positive and finite.
    pub fn validate(&self) -> Result<(), FuseError> {
        match *self {
            Kernel::None => Ok(()),
            Kernel::Huber(k) | Kernel::Cauchy(k) if k.is_finite() && k > 0.0 => Ok(()),
            Kernel::Huber(k) | Kernel::Cauchy(k) => Err(FuseError::NonPositive {
                what: "robust kernel threshold",
                value: k,
            }),
        }
    }

    /// `ρ(s)`.
    pub fn cost(&self, s: f64) -> f64 {
        match *self {
            Kernel::None => s,
            Kernel::Huber(k) => {
                let r = s.sqrt();
                if r <= k { s } else { 2.0 * k * r - k * k }
            }
            Kernel::Cauchy(k) => k * k * (s / (k * k)).ln_1p(),
        }
    }

    /// The kernel for `f`: itself on a sensor reading, none on odometry and priors (whose
    /// errors are Gaussian by construction; down-weighting them would let an outlier move a
    /// robot freely).
    pub(crate) fn on(self, f: &crate::Factor) -> Kernel {
        if f.is_measurement() {
            self
        } else {
            Kernel::None
        }
    }

    /// The IRLS weight `ρ'(s)` (1 for plain least squares).
    pub fn weight(&self, s: f64) -> f64 {
        match *self {
            Kernel::None => 1.0,
            Kernel::Huber(k) => {
                let r = s.sqrt();
                if r <= k { 1.0 } else { k / r }
            }
            Kernel::Cauchy(k) => 1.0 / (1.0 + s / (k * k)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_the_derivatives_of_the_costs() {
        for k in [Kernel::None, Kernel::Huber(1.345), Kernel::Cauchy(2.0)] {
            for s in [0.01, 0.5, 1.0, 3.0, 40.0] {
                let h = 1e-6 * s;
                let d = (k.cost(s + h) - k.cost(s - h)) / (2.0 * h);
                assert!((d - k.weight(s)).abs() < 1e-6, "{k:?} at {s}: {d}");
            }
        }
        assert!(
            Kernel::Huber(0.0).validate().is_err() && Kernel::Cauchy(f64::NAN).validate().is_err()
        );
    }
}
