//! `twobot simulate`: Monte Carlo accuracy of the localization along a poses CSV.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;
use twobot_mc::{ErrorStats, McConfig, McResult, MethodResult, Methods, StepResult};

use crate::io::{csv_bytes, input_err};
use crate::output::Outputs;
use crate::{common, limits, path_cmd, plot};

/// Arguments of `twobot simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Poses CSV `step,robot,x_m,y_m,theta_deg` (as written by `twobot path`): step 0 holds both
    /// robots, step k the mover's true pose after step k.
    pub poses: PathBuf,
    /// Range error as a fraction of range (e.g. 0.02 for 2 %).
    #[arg(long, value_name = "F")]
    pub sigma_d: f64,
    /// Bearing error, degrees.
    #[arg(long, value_name = "F")]
    pub sigma_alpha_deg: f64,
    /// Number of Monte Carlo samples N.
    #[arg(long, default_value_t = 10_000)]
    pub samples: usize,
    /// Seed of the random streams (results are identical for a seed whatever the thread count).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// exact, first-order or both (on the same draws).
    #[arg(long, default_value = "both")]
    pub method: Methods,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output statistics CSV, one row per step and method (default: standard output).
    #[arg(long, short, value_name = "STATS.csv")]
    pub out: Option<PathBuf>,
    /// Also write a JSON summary.
    #[arg(long, value_name = "SUMMARY.json")]
    pub json: Option<PathBuf>,
    /// Also draw the paths, sample clouds and 1σ/2σ ellipses, and σ, σ₁, σ₂ per step (SVG).
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
    /// Monte Carlo of the fused estimate (twobot-fuse) on these step-form measurements
    /// (`twobot path --robots N --measurements-out`) instead of the two-robot chain; POSES.csv
    /// is the truth, with any number of robots.
    #[arg(long, value_name = "MEAS.csv")]
    pub fuse: Option<PathBuf>,
    /// With --fuse: the movers' odometry (step form) and its σ's.
    #[arg(long, value_name = "ODO.csv", requires = "fuse")]
    pub odometry: Option<PathBuf>,
    /// With --fuse --odometry: `DX_M,DY_M,DTHETA_DEG` for rows without their own σ's.
    #[arg(long, value_name = "DX_M,DY_M,DTHETA_DEG", requires = "fuse")]
    pub odometry_sigma: Option<String>,
    /// With --fuse: only robot 1's initial pose is known; the others' are estimated too.
    #[arg(long, requires = "fuse")]
    pub unknown_initial: bool,
    /// Samples per step drawn as a cloud in the plot.
    #[arg(long, default_value_t = 200)]
    pub cloud: usize,
}

#[derive(Serialize)]
struct StatRow {
    step: usize,
    robot: u8,
    method: &'static str,
    mean_err_x_m: f64,
    mean_err_y_m: f64,
    mean_err_theta_deg: f64,
    sigma_total_m: f64,
    sigma_1_m: f64,
    sigma_2_m: f64,
    beta_deg: f64,
    sigma_x_m: f64,
    sigma_y_m: f64,
    sigma_theta_deg: f64,
    analytic_sigma_x_m: f64,
    analytic_sigma_y_m: f64,
    analytic_sigma_theta_deg: f64,
    analytic_sigma_total_m: f64,
}

impl StatRow {
    fn new(s: &StepResult, method: &'static str, st: &ErrorStats) -> Self {
        let e = st.ellipse();
        let a = &s.analytic;
        Self {
            step: s.step,
            robot: s.robot.number(),
            method,
            mean_err_x_m: st.mean_error.x,
            mean_err_y_m: st.mean_error.y,
            mean_err_theta_deg: st.mean_error.z.to_degrees(),
            sigma_total_m: st.sigma_total(),
            sigma_1_m: e.sigma_1,
            sigma_2_m: e.sigma_2,
            beta_deg: e.beta.to_degrees(),
            sigma_x_m: st.sigma_x(),
            sigma_y_m: st.sigma_y(),
            sigma_theta_deg: st.sigma_theta().to_degrees(),
            analytic_sigma_x_m: a.sigma_x(),
            analytic_sigma_y_m: a.sigma_y(),
            analytic_sigma_theta_deg: a.sigma_theta().to_degrees(),
            analytic_sigma_total_m: a.sigma_total(),
        }
    }
}

#[derive(Serialize)]
struct MethodSummary {
    sigma_total_m: f64,
    sigma_1_m: f64,
    sigma_2_m: f64,
    beta_deg: f64,
    sigma_x_m: f64,
    sigma_y_m: f64,
    sigma_theta_deg: f64,
    mean_err_x_m: f64,
    mean_err_y_m: f64,
    mean_err_theta_deg: f64,
    sigma_total_over_travelled: f64,
}

#[derive(Serialize)]
struct DifferencePoint {
    step: usize,
    /// Appendix B1's `errorBar`: √(mean|Δx|² + mean|Δy|²), m.
    thesis_error_bar_m: f64,
    rms_distance_m: f64,
}

#[derive(Serialize)]
struct Summary {
    poses: String,
    steps: usize,
    travelled_m: f64,
    samples: usize,
    seed: u64,
    sigma_d: f64,
    sigma_alpha_deg: f64,
    methods: Vec<&'static str>,
    threads: usize,
    elapsed_ms: f64,
    sample_steps_per_s: f64,
    final_step: usize,
    final_robot: u8,
    exact: Option<MethodSummary>,
    first_order: Option<MethodSummary>,
    analytic: MethodSummary,
    /// Exact vs first-order on the same draws, per step (both methods only).
    difference: Vec<DifferencePoint>,
}

fn method_summary(st: &ErrorStats, travelled: f64) -> MethodSummary {
    let e = st.ellipse();
    MethodSummary {
        sigma_total_m: st.sigma_total(),
        sigma_1_m: e.sigma_1,
        sigma_2_m: e.sigma_2,
        beta_deg: e.beta.to_degrees(),
        sigma_x_m: st.sigma_x(),
        sigma_y_m: st.sigma_y(),
        sigma_theta_deg: st.sigma_theta().to_degrees(),
        mean_err_x_m: st.mean_error.x,
        mean_err_y_m: st.mean_error.y,
        mean_err_theta_deg: st.mean_error.z.to_degrees(),
        sigma_total_over_travelled: st.sigma_total() / travelled,
    }
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let noise = common::noise(args.sigma_d, args.sigma_alpha_deg)?;
    if args.samples < 2 {
        return Err(input_err(format!(
            "--samples must be at least 2 (a sample covariance needs N ≥ 2), got {}",
            args.samples
        )));
    }
    let threads = limits::threads(args.threads)?;
    if args.cloud > limits::MAX_CLOUD {
        return Err(input_err(format!(
            "--cloud {}: at most {} samples per step are drawn",
            args.cloud,
            limits::MAX_CLOUD
        )));
    }
    let mut inputs = vec![args.poses.clone()];
    inputs.extend(args.fuse.iter().cloned());
    inputs.extend(args.odometry.iter().cloned());
    let mut out = Outputs::new(&inputs);
    let stats_slot = out.declare("--out", args.out.as_deref())?;
    let json_slot = out.declare_opt("--json", args.json.as_deref())?;
    if let Some(meas) = &args.fuse {
        if args.plot.is_some() {
            return Err(input_err(
                "--plot is not drawn with --fuse (use `twobot fuse --plot`)",
            ));
        }
        let req = crate::simulate_fused::Request {
            poses: &args.poses,
            sources: crate::fuse_cmd::Sources {
                measurements: meas,
                odometry: args.odometry.as_deref(),
                odometry_sigma: args.odometry_sigma.as_deref(),
                velocity_sigma: None,
            },
            sigma_d: args.sigma_d,
            sigma_alpha: args.sigma_alpha_deg.to_radians(),
            unknown_initial: args.unknown_initial,
            samples: args.samples,
            seed: args.seed,
            threads,
        };
        crate::simulate_fused::run(&req, &mut out, stats_slot, json_slot)?;
        return out.commit();
    }
    let plot_slot = out.declare_opt("--plot", args.plot.as_deref())?;
    let path = path_cmd::read_poses(&args.poses)?;
    let estimate = limits::monte_carlo(args.samples, path.len(), threads)?;
    if estimate > 10.0 {
        eprintln!(
            "twobot simulate: {} samples × {} steps on {threads} threads: about {}",
            args.samples,
            path.len(),
            limits::duration(estimate)
        );
    }
    let config = McConfig {
        samples: args.samples,
        seed: args.seed,
        methods: args.method,
        histogram: None,
        cloud: if args.plot.is_some() { args.cloud } else { 0 },
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")?;
    let threads = pool.current_num_threads();
    let work = (args.samples as u64) * (path.len() as u64);
    let bar = (std::io::stderr().is_terminal() && work > 20_000_000).then(|| {
        let b = indicatif::ProgressBar::new(args.samples as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} simulating [{bar:40}] {pos}/{len} samples ({eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let t0 = Instant::now();
    let result = pool.install(|| {
        twobot_mc::run_with_progress(&path, &noise, &config, &|done| {
            if let Some(b) = &bar {
                b.set_position(done as u64);
            }
        })
    });
    let elapsed = t0.elapsed().as_secs_f64();
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let result = result.map_err(|e| input_err(e.to_string()))?;

    out.set(stats_slot, csv_bytes(&stat_rows(&result))?);
    out.set_opt(json_slot, || {
        let summary = summary(args, &path, &result, threads, elapsed);
        Ok(serde_json::to_vec_pretty(&summary)?)
    })?;
    out.set_opt(plot_slot, || {
        Ok(plot::render(&figure(args, &path, &result))?.into_bytes())
    })?;
    eprintln!(
        "twobot simulate: {} samples x {} steps in {:.3} s on {threads} threads",
        args.samples,
        path.len(),
        elapsed
    );
    out.commit()
}

fn stat_rows(result: &McResult) -> Vec<StatRow> {
    let mut rows = Vec::new();
    for s in &result.steps {
        if let Some(m) = &s.exact {
            rows.push(StatRow::new(s, "exact", &m.stats));
        }
        if let Some(m) = &s.first_order {
            rows.push(StatRow::new(s, "first-order", &m.stats));
        }
    }
    rows
}

fn summary(
    args: &Args,
    path: &twobot_mc::Path,
    result: &McResult,
    threads: usize,
    elapsed: f64,
) -> Summary {
    let travelled = path.travelled();
    let last = &result.steps[result.steps.len() - 1];
    let m = args.method;
    Summary {
        poses: args.poses.display().to_string(),
        steps: path.len(),
        travelled_m: travelled,
        samples: result.samples,
        seed: result.seed,
        sigma_d: args.sigma_d,
        sigma_alpha_deg: args.sigma_alpha_deg,
        methods: [(m.exact, "exact"), (m.first_order, "first-order")]
            .into_iter()
            .filter_map(|(on, n)| on.then_some(n))
            .collect(),
        threads,
        elapsed_ms: elapsed * 1e3,
        sample_steps_per_s: (result.samples * path.len()) as f64 / elapsed.max(1e-9),
        final_step: last.step,
        final_robot: last.robot.number(),
        exact: last
            .exact
            .as_ref()
            .map(|r| method_summary(&r.stats, travelled)),
        first_order: last
            .first_order
            .as_ref()
            .map(|r| method_summary(&r.stats, travelled)),
        analytic: method_summary(&last.analytic, travelled),
        difference: result
            .steps
            .iter()
            .filter_map(|s| {
                s.difference.map(|d| DifferencePoint {
                    step: s.step,
                    thesis_error_bar_m: d.thesis_error_bar(),
                    rms_distance_m: d.rms_distance,
                })
            })
            .collect(),
    }
}

/// The method whose distribution is drawn: the exact one when it ran (it is the real one).
fn pick(s: &StepResult) -> Option<&MethodResult> {
    s.exact.as_ref().or(s.first_order.as_ref())
}

/// The largest "nice" factor (1, 2, 5 × 10ᵏ) not above `x`, at least 1.
fn nice_factor(x: f64) -> f64 {
    if !(x.is_finite() && x > 1.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&f| f <= x)
        .unwrap_or(1.0)
}

fn figure(args: &Args, path: &twobot_mc::Path, result: &McResult) -> plot::TrackFigure {
    let mut ellipses = Vec::new();
    let mut clouds = Vec::new();
    for s in &result.steps {
        if let Some(m) = pick(s) {
            let centre = (
                s.truth.x + m.stats.mean_error.x,
                s.truth.y + m.stats.mean_error.y,
            );
            ellipses.push((centre, m.stats.ellipse()));
            clouds.push((centre, m.cloud.clone()));
        }
    }
    let tracks: Vec<Vec<(f64, f64)>> = path
        .robot_tracks()
        .iter()
        .map(|t| t.iter().map(|p| (p.x, p.y)).collect())
        .collect();
    // Ellipses of a few decimetres on a path of hundreds of metres are invisible: magnified so
    // the largest 2σ ellipse spans about 8 % of the path (the legend gives the factor).
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in tracks.iter().flatten() {
        (lo[0], lo[1], hi[0], hi[1]) = (
            lo[0].min(p.0),
            lo[1].min(p.1),
            hi[0].max(p.0),
            hi[1].max(p.1),
        );
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let largest = ellipses.iter().map(|(_, e)| e.sigma_1).fold(0.0, f64::max);
    let scale = nice_factor(0.08 * extent / (4.0 * largest));
    // The samples are magnified about their centroid with the ellipses.
    let clouds = clouds
        .into_iter()
        .map(|(c, cloud)| {
            cloud
                .into_iter()
                .map(|p| (c.0 + scale * (p.0 - c.0), c.1 + scale * (p.1 - c.1)))
                .collect()
        })
        .collect();
    // σ against step for every method run, beside the analytic one.
    let per_step = |f: &dyn Fn(&StepResult) -> Option<f64>| -> Vec<(f64, f64)> {
        result
            .steps
            .iter()
            .filter_map(|s| f(s).map(|v| (s.step as f64, v)))
            .collect()
    };
    let methods = |g: fn(&ErrorStats) -> f64| {
        let mut v = Vec::new();
        if args.method.exact {
            v.push(plot::Series {
                name: "exact MC".into(),
                points: per_step(&|s| s.exact.as_ref().map(|m| g(&m.stats))),
            });
        }
        if args.method.first_order {
            v.push(plot::Series {
                name: "first-order MC".into(),
                points: per_step(&|s| s.first_order.as_ref().map(|m| g(&m.stats))),
            });
        }
        v.push(plot::Series {
            name: "analytic (eq. 36-37)".into(),
            points: per_step(&|s| Some(g(&s.analytic))),
        });
        v
    };
    plot::TrackFigure {
        title: format!(
            "twobot simulate {}: {} samples, seed {}, σ_d = {}, σ_α = {}°",
            args.poses.display(),
            result.samples,
            result.seed,
            args.sigma_d,
            args.sigma_alpha_deg
        ),
        tracks,
        ellipses,
        clouds,
        sigmas: None,
        side: vec![
            plot::Panel::lines(
                "position σ of the mover after each step",
                "step",
                "σ_total [m] (eq. 38)",
                methods(|st| st.sigma_total()),
            ),
            plot::Panel::lines(
                "heading σ of the mover after each step",
                "step",
                "σ_θ [°]",
                methods(|st| st.covariance[(2, 2)].max(0.0).sqrt().to_degrees()),
            ),
        ],
        ellipse_scale: scale,
    }
}
