//! The smoother's fit to its own measurements, which needs no truth: per kind of measurement,
//! the whitened squared residuals at the optimum against the χ² law they follow when the
//! noise model is right. A model whose σ's fit gives a mean a little under 1 per scalar (the
//! estimate takes a share of the information) and a median near χ²'s. Errors the estimate
//! follows (correlated in time) do not show in the fit; only a truth reveals them.

use std::collections::HashSet;

use statrs::distribution::{ChiSquared, ContinuousCDF};
use statrs::statistics::{Data, OrderStatistics};
use twobot_fuse::Residual;

/// The fit of one kind of measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KindFit {
    /// Measurements kept (not gated).
    pub n: usize,
    /// Mean whitened squared residual per scalar, `Σ χ² / Σ dim` (≈ 1 when the σ's fit).
    pub mean_per_dim: f64,
    /// Median whitened squared residual over the median of χ²(dim) (≈ 1 when the σ's fit,
    /// whatever the tails).
    pub median_ratio: f64,
}

/// The fit of every kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// Odometry increments.
    pub odometry: Option<KindFit>,
    /// Robot-to-robot readings.
    pub robots: Option<KindFit>,
    /// Landmark readings.
    pub landmarks: Option<KindFit>,
    /// All kept measurements: `χ² / (scalars − estimated coordinates)`.
    pub chi2_per_dof: f64,
}

fn kind_fit<'a>(residuals: impl Iterator<Item = &'a Residual>) -> Option<KindFit> {
    let kept: Vec<&Residual> = residuals.filter(|r| !r.gated).collect();
    let dim = kept.first()?.dim;
    let scalars: usize = kept.iter().map(|r| r.dim).sum();
    let mean_per_dim = kept.iter().map(|r| r.chi2).sum::<f64>() / scalars as f64;
    let median = Data::new(kept.iter().map(|r| r.chi2).collect::<Vec<_>>()).median();
    let law = ChiSquared::new(dim as f64).ok()?.inverse_cdf(0.5);
    Some(KindFit {
        n: kept.len(),
        mean_per_dim,
        median_ratio: median / law,
    })
}

/// The fit of a solution's `residuals` (tags: 0 odometry, `landmark_tags` the landmark
/// readings, any other a robot-to-robot reading).
pub(crate) fn fit(residuals: &[Residual], landmark_tags: &HashSet<u64>, chi2_per_dof: f64) -> Fit {
    let kind = |r: &Residual| match r.tag {
        0 => 0,
        t if landmark_tags.contains(&t) => 2,
        _ => 1,
    };
    let of = |k| kind_fit(residuals.iter().filter(|r| kind(r) == k));
    Fit {
        odometry: of(0),
        robots: of(1),
        landmarks: of(2),
        chi2_per_dof,
    }
}
