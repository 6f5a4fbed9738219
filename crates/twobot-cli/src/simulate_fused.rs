//! `twobot simulate POSES.csv --fuse MEAS.csv`: Monte Carlo of the fused estimate (twobot-fuse)
//! of an N-robot formation — each sample's measurements drawn with their σ's, smoothed, and
//! compared with the true poses; the sample σ next to the fused marginal σ, and the NEES.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;
use twobot_fuse::{McOptions, McStat, SolveOptions, Team, chi2_quantile};
use twobot_geom::Se2;

use crate::fuse_cmd::{Defaults, Sources, fuse_error, read};
use crate::io::{csv_bytes, input_err};
use crate::output::Slot;
use crate::{limits, path_cmd};

#[derive(Serialize)]
struct Row {
    step: usize,
    robot: u32,
    mean_err_x_m: f64,
    mean_err_y_m: f64,
    mean_err_theta_deg: f64,
    sigma_x_m: f64,
    sigma_y_m: f64,
    sigma_theta_deg: f64,
    sigma_total_m: f64,
    fused_sigma_x_m: f64,
    fused_sigma_y_m: f64,
    fused_sigma_theta_deg: f64,
    fused_sigma_total_m: f64,
    nees: f64,
}

#[derive(Serialize)]
struct FinalRobot {
    robot: u32,
    step: usize,
    sigma_total_m: f64,
    fused_sigma_total_m: f64,
    sigma_theta_deg: f64,
    fused_sigma_theta_deg: f64,
    nees: f64,
}

#[derive(Serialize)]
struct Summary {
    poses: String,
    measurements: String,
    robots: usize,
    steps: usize,
    samples: usize,
    seed: u64,
    sigma_d: f64,
    sigma_alpha_deg: f64,
    threads: usize,
    elapsed_ms: f64,
    /// Mean NEES over every robot and step, and its two-sided 95 % bounds for that many
    /// samples (χ²(3N)/N quantiles).
    mean_nees: f64,
    nees_bounds_95: [f64; 2],
    final_poses: Vec<FinalRobot>,
}

/// What `simulate` hands over.
pub struct Request<'a> {
    /// Poses CSV (the truth).
    pub poses: &'a std::path::Path,
    /// Where the measurements come from.
    pub sources: Sources<'a>,
    /// σ_d, σ_α (rad).
    pub sigma_d: f64,
    /// Bearing σ, rad.
    pub sigma_alpha: f64,
    /// Only robot 1's initial pose is known; the others are estimated.
    pub unknown_initial: bool,
    /// Samples, seed, threads.
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// Worker threads.
    pub threads: usize,
}

fn sd(v: f64) -> f64 {
    v.max(0.0).sqrt()
}

/// Runs the Monte Carlo and fills the declared outputs.
pub fn run(
    r: &Request<'_>,
    out: &mut crate::output::Outputs,
    stats_slot: Slot,
    json_slot: Option<Slot>,
) -> Result<()> {
    let truth = path_cmd::read_team(r.poses)?;
    let team = Team {
        initial: truth.initial.clone(),
        steps: truth.steps.iter().map(|(m, p)| (*m as u32, *p)).collect(),
    };
    let initial: BTreeMap<u32, Se2> = truth
        .initial
        .iter()
        .enumerate()
        .filter(|(k, _)| *k == 0 || !r.unknown_initial)
        .map(|(k, p)| ((k + 1) as u32, *p))
        .collect();
    let d = Defaults {
        sigma_d: Some(r.sigma_d),
        sigma_alpha: Some(r.sigma_alpha),
    };
    let input = read(&r.sources, &initial, &d)?;
    if input.times.is_some() {
        return Err(input_err(format!(
            "{}: simulate --fuse takes step-form measurements (step,movers,…)",
            r.sources.measurements.display()
        )));
    }
    if input.log.steps.len() != team.steps.len() {
        return Err(input_err(format!(
            "{} has {} steps, {} has {}: they must describe the same run",
            r.sources.measurements.display(),
            input.log.steps.len(),
            r.poses.display(),
            team.steps.len()
        )));
    }
    if input.log.robots.len() != team.initial.len() {
        return Err(input_err(format!(
            "{} names {} robots, {} has {}",
            r.sources.measurements.display(),
            input.log.robots.len(),
            r.poses.display(),
            team.initial.len()
        )));
    }
    let estimate = limits::monte_carlo_fused(r.samples, input.measurements, r.threads)?;
    if estimate > 10.0 {
        eprintln!(
            "twobot simulate: {} samples of {} measurements on {} threads: about {}",
            r.samples,
            input.measurements,
            r.threads,
            limits::duration(estimate)
        );
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(r.threads)
        .build()
        .context("cannot start worker threads")?;
    let bar = (std::io::stderr().is_terminal() && estimate > 2.0).then(|| {
        let b = indicatif::ProgressBar::new(r.samples as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} simulating the fused estimate [{bar:40}] {pos}/{len} samples ({eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let o = McOptions {
        samples: r.samples,
        seed: r.seed,
        solve: SolveOptions::default(),
    };
    let t0 = Instant::now();
    let stats: Vec<McStat> = pool
        .install(|| {
            twobot_fuse::monte_carlo_with_progress(&team, &input.log, &o, &|done| {
                if let Some(b) = &bar {
                    b.set_position(done as u64);
                }
            })
        })
        .map_err(|e| fuse_error(r.sources.measurements, None, e))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let elapsed = t0.elapsed().as_secs_f64();
    let rows: Vec<Row> = stats
        .iter()
        .map(|s| Row {
            step: s.step,
            robot: s.robot,
            mean_err_x_m: s.mean_error.x,
            mean_err_y_m: s.mean_error.y,
            mean_err_theta_deg: s.mean_error.z.to_degrees(),
            sigma_x_m: sd(s.covariance[(0, 0)]),
            sigma_y_m: sd(s.covariance[(1, 1)]),
            sigma_theta_deg: sd(s.covariance[(2, 2)]).to_degrees(),
            sigma_total_m: s.sigma_total(),
            fused_sigma_x_m: sd(s.predicted[(0, 0)]),
            fused_sigma_y_m: sd(s.predicted[(1, 1)]),
            fused_sigma_theta_deg: sd(s.predicted[(2, 2)]).to_degrees(),
            fused_sigma_total_m: s.predicted_sigma_total(),
            nees: s.nees,
        })
        .collect();
    out.set(stats_slot, csv_bytes(&rows)?);
    let last = team.steps.len();
    let final_poses: Vec<FinalRobot> = stats
        .iter()
        .filter(|s| s.step == last)
        .map(|s| FinalRobot {
            robot: s.robot,
            step: s.step,
            sigma_total_m: s.sigma_total(),
            fused_sigma_total_m: s.predicted_sigma_total(),
            sigma_theta_deg: sd(s.covariance[(2, 2)]).to_degrees(),
            fused_sigma_theta_deg: sd(s.predicted[(2, 2)]).to_degrees(),
            nees: s.nees,
        })
        .collect();
    let finite: Vec<f64> = stats
        .iter()
        .map(|s| s.nees)
        .filter(|v| v.is_finite())
        .collect();
    let mean_nees = finite.iter().sum::<f64>() / finite.len().max(1) as f64;
    let n = r.samples;
    let bounds = [
        chi2_quantile(3 * n, 0.025) / n as f64,
        chi2_quantile(3 * n, 0.975) / n as f64,
    ];
    for f in &final_poses {
        eprintln!(
            "twobot simulate: robot {} after step {}: σ_total {:.4} m (fused {:.4} m), σ_θ {:.3}° (fused {:.3}°), NEES {:.2}",
            f.robot,
            f.step,
            f.sigma_total_m,
            f.fused_sigma_total_m,
            f.sigma_theta_deg,
            f.fused_sigma_theta_deg,
            f.nees
        );
    }
    eprintln!(
        "twobot simulate: {} samples of the fused estimate in {:.3} s on {} threads; mean NEES {:.3} (95 % bounds {:.3}-{:.3})",
        r.samples, elapsed, r.threads, mean_nees, bounds[0], bounds[1]
    );
    out.set_opt(json_slot, || {
        Ok(serde_json::to_vec_pretty(&Summary {
            poses: r.poses.display().to_string(),
            measurements: r.sources.measurements.display().to_string(),
            robots: team.initial.len(),
            steps: last,
            samples: r.samples,
            seed: r.seed,
            sigma_d: r.sigma_d,
            sigma_alpha_deg: r.sigma_alpha.to_degrees(),
            threads: r.threads,
            elapsed_ms: elapsed * 1e3,
            mean_nees,
            nees_bounds_95: bounds,
            final_poses,
        })?)
    })?;
    Ok(())
}
