//! Monte Carlo of the fused estimate: the team's noise-free log perturbed by its own noise many
//! times, each draw smoothed, the errors against the truth collected per robot and step, next to
//! the fused marginal covariance (the estimator's own claim) and the NEES that compares them.
//!
//! Sample `i` draws from the xoshiro256++ stream seeded with `seed + i`, and samples are folded
//! in order, so results are identical for a seed whatever the thread count.

use nalgebra::{Matrix3, Vector3};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use rayon::prelude::*;
use twobot_geom::wrap_angle;

use crate::{FuseError, SolveOptions, StepLog, Team};

/// Options of a Monte Carlo run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McOptions {
    /// Samples (≥ 2).
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// The smoother's options for each sample.
    pub solve: SolveOptions,
}

/// Error statistics of one robot at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McStat {
    /// The step (0: the initial poses).
    pub step: usize,
    /// The robot.
    pub robot: u32,
    /// Mean error `(x, y, θ)` (m, m, rad).
    pub mean_error: Vector3<f64>,
    /// Sample covariance of the error.
    pub covariance: Matrix3<f64>,
    /// The fused marginal covariance on the noise-free log.
    pub predicted: Matrix3<f64>,
    /// Mean NEES `eᵀ Σ⁻¹ e` over the samples (Σ each sample's own marginal; 3 when consistent).
    pub nees: f64,
}

impl McStat {
    /// `√(σ_x² + σ_y²)` of the sample covariance, m.
    pub fn sigma_total(&self) -> f64 {
        (self.covariance[(0, 0)] + self.covariance[(1, 1)])
            .max(0.0)
            .sqrt()
    }

    /// `√(σ_x² + σ_y²)` of the fused marginal covariance, m.
    pub fn predicted_sigma_total(&self) -> f64 {
        (self.predicted[(0, 0)] + self.predicted[(1, 1)])
            .max(0.0)
            .sqrt()
    }
}

/// One sample's error and NEES per (step, robot) cell.
type Draw = Vec<(Vector3<f64>, f64)>;

/// Samples folded at once (bounds the memory of a run).
const CHUNK: usize = 256;

/// Monte Carlo of the smoother on `log` (noise-free, from `team`): per robot and step, the error
/// statistics against `team`'s true poses. Robots whose pose is fixed are skipped.
pub fn monte_carlo(team: &Team, log: &StepLog, o: &McOptions) -> Result<Vec<McStat>, FuseError> {
    monte_carlo_with_progress(team, log, o, &|_| {})
}

/// [`monte_carlo`], calling `progress(samples done)` after each chunk of samples.
pub fn monte_carlo_with_progress(
    team: &Team,
    log: &StepLog,
    o: &McOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<McStat>, FuseError> {
    if o.samples < 2 {
        return Err(FuseError::Invalid {
            what: "samples",
            why: format!("at least 2, got {}", o.samples),
        });
    }
    let truth = team.poses();
    let nominal = log.smooth(&o.solve)?;
    let robots: Vec<u32> = log
        .robots
        .iter()
        .map(|r| r.0)
        .filter(|&r| {
            (0..truth.len()).any(|k| {
                nominal
                    .at(r, k)
                    .is_some_and(|(_, _, c)| c != Matrix3::zeros())
            })
        })
        .collect();
    let cells: Vec<(usize, u32)> = (0..truth.len())
        .flat_map(|k| robots.iter().map(move |&r| (k, r)))
        .collect();
    let mut sum = vec![Vector3::zeros(); cells.len()];
    let mut sum2 = vec![Matrix3::zeros(); cells.len()];
    let mut nees = vec![0.0; cells.len()];
    let mut start = 0;
    while start < o.samples {
        let end = (start + CHUNK).min(o.samples);
        let draws: Vec<Result<Draw, FuseError>> = (start..end)
            .into_par_iter()
            .map(|i| {
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(o.seed.wrapping_add(i as u64));
                let s = log.perturbed(&mut rng).smooth(&o.solve)?;
                Ok(cells
                    .iter()
                    .map(|&(k, r)| {
                        let t = truth[k][r as usize - 1];
                        s.at(r, k)
                            .map_or((Vector3::zeros(), f64::NAN), |(_, p, c)| {
                                let e = Vector3::new(
                                    p.x - t.x,
                                    p.y - t.y,
                                    wrap_angle(p.theta - t.theta),
                                );
                                let q = c
                                    .try_inverse()
                                    .map_or(f64::NAN, |ci| (e.transpose() * ci * e)[0]);
                                (e, q)
                            })
                    })
                    .collect())
            })
            .collect();
        for d in draws {
            for (c, (e, q)) in d?.into_iter().enumerate() {
                sum[c] += e;
                sum2[c] += e * e.transpose();
                nees[c] += q;
            }
        }
        start = end;
        progress(end);
    }
    let n = o.samples as f64;
    Ok(cells
        .iter()
        .enumerate()
        .map(|(c, &(step, robot))| {
            let mean = sum[c] / n;
            let covariance = (sum2[c] - mean * mean.transpose() * n) / (n - 1.0);
            McStat {
                step,
                robot,
                mean_error: mean,
                covariance,
                predicted: nominal.at(robot, step).map_or_else(Matrix3::zeros, |x| x.2),
                nees: nees[c] / n,
            }
        })
        .collect())
}
