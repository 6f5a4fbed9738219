//! `twobot localize`: poses and first-order covariances from step measurements.

use std::path::PathBuf;

use anyhow::Result;
use twobot_geom::{
    MeasurementNoise, PoseEstimate, Robot, Se2, Step, StepMeasurement, localize_with_step_noise,
};
use twobot_mc::Ellipse;

use crate::common;
use crate::io::{Table, input_err};
use crate::output::Outputs;
use crate::pose_csv::{Format, PoseCsv, PoseOutput};
use twobot_plot as plot;

/// Defaults: the thesis experiment's repeatability (sec. 6.3).
const DEFAULT_SIGMA_D: f64 = 0.01;
const DEFAULT_SIGMA_ALPHA_DEG: f64 = 0.3;

/// Arguments of `twobot localize`.
#[derive(clap::Args)]
pub struct Args {
    /// Steps CSV with columns `mover` (1 or 2), `r_m`, `alpha_s_deg`, `alpha_t_deg`, found by
    /// header name (any order; other columns are ignored). One row per step, in order.
    /// Optional per-step σ's (as `twobot vision-steps` writes): `sigma_r_m`, used unless
    /// `--sigma-d` is given, and `sigma_alpha_s_deg`/`sigma_alpha_t_deg`, whose larger value is
    /// the step's σ_α unless `--sigma-alpha-deg` is given.
    pub steps: PathBuf,
    /// Initial pose of a robot, `ROBOT:X,Y,THETA_DEG` (repeatable; m, m, degrees
    /// counter-clockwise from +x). Default: robot 1 at 0,0,0 (it defines the frame); robot 2
    /// unknown, which is allowed only when robot 2 moves before it is ever the stationary
    /// reference (its step-0 row is then left out).
    #[arg(long = "initial", value_name = "ROBOT:X,Y,THETA_DEG")]
    pub initial: Vec<String>,
    /// Range error as a fraction of range. Default 0.01, the thesis experiment's, with a
    /// warning: real cameras are often worse (MRCLAM: 0.043, docs/mrclam.md).
    #[arg(long, value_name = "F")]
    pub sigma_d: Option<f64>,
    /// Bearing error, degrees. Default 0.3, the thesis experiment's, with a warning (MRCLAM:
    /// 0.79°).
    #[arg(long, value_name = "F")]
    pub sigma_alpha_deg: Option<f64>,
    /// Output poses CSV (default: standard output): `step,robot,x_m,y_m,theta_deg,sigma_x_m,
    /// sigma_y_m,sigma_theta_deg,cov_xx_m2,cov_xy_m2,cov_xtheta_m_rad,cov_yy_m2,cov_ytheta_m_rad,
    /// cov_thetatheta_rad2`, one row per robot at step 0 and one for the mover of each step;
    /// the covariance is of (x, y, θ) in world axes (first-order, eq. 35-37).
    /// With `--format tum`, the prefix of `PREFIX_robotN.tum` and `PREFIX_cov.csv`.
    #[arg(long, short, value_name = "FILE|PREFIX")]
    pub out: Option<PathBuf>,
    /// Poses as one CSV or as TUM files, one per robot (timestamps: the steps CSV's `t_s` or
    /// `stamp_s` column when it has one, else the step; with times, the step-0 pose of the
    /// robot that moves first has no time and is left out).
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Also draw the localized paths with 1σ/2σ ellipses to an SVG file.
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
}

/// Reads a steps CSV.
pub fn read_steps(table: &Table) -> Result<Vec<Step>> {
    let cm = table.column("mover")?;
    let cr = table.column("r_m")?;
    let cs = table.column("alpha_s_deg")?;
    let ct = table.column("alpha_t_deg")?;
    table
        .rows()
        .iter()
        .map(|row| {
            let n = table.integer(row, cm, "mover")?;
            let mover = Robot::from_number(n)
                .map_err(|_| table.at(row, "mover", format!("must be 1 or 2, got {n}")))?;
            let r = table.number(row, cr, "r_m")?;
            if r <= 0.0 {
                return Err(table.at(row, "r_m", format!("range must be positive, got {r}")));
            }
            let a_s = table.number(row, cs, "alpha_s_deg")?.to_radians();
            let a_t = table.number(row, ct, "alpha_t_deg")?.to_radians();
            let m = StepMeasurement::new(r, a_s, a_t)
                .map_err(|e| table.at(row, "r_m", e.to_string()))?;
            Ok(Step::new(mover, m))
        })
        .collect()
}

/// Each step's noise: `sigma_r_m` (absolute range σ) and `sigma_alpha_s_deg`,
/// `sigma_alpha_t_deg` where the table has them (as `twobot vision-steps` writes) and the flag
/// (`--sigma-d`, `--sigma-alpha-deg`) is not given, the global model elsewhere. One σ_α serves
/// both bearings of a step in the model, the larger of the two.
fn read_step_noise(
    table: &Table,
    steps: &[Step],
    global: &MeasurementNoise,
    (range_flag, bearing_flag): (bool, bool),
) -> Result<Option<Vec<MeasurementNoise>>> {
    let col = |n: &str, flag: bool| if flag { None } else { table.column(n).ok() };
    let (cr, cs, ct) = (
        col("sigma_r_m", range_flag),
        col("sigma_alpha_s_deg", bearing_flag),
        col("sigma_alpha_t_deg", bearing_flag),
    );
    if cr.is_none() && cs.is_none() && ct.is_none() {
        return Ok(None);
    }
    let value = |row, c: Option<usize>, name: &str| -> Result<Option<f64>> {
        let Some(c) = c else { return Ok(None) };
        let v = table.number(row, c, name)?;
        if !(v.is_finite() && v >= 0.0) {
            return Err(table.at(row, name, format!("must be a non-negative σ, got {v}")));
        }
        Ok(Some(v))
    };
    table
        .rows()
        .iter()
        .zip(steps)
        .map(|(row, step)| {
            let sd =
                value(row, cr, "sigma_r_m")?.map_or(global.sigma_d(), |s| s / step.measurement.r());
            let bearings = [
                value(row, cs, "sigma_alpha_s_deg")?,
                value(row, ct, "sigma_alpha_t_deg")?,
            ];
            let sa = match bearings {
                [None, None] => global.sigma_alpha(),
                [a, b] => a.unwrap_or(0.0).max(b.unwrap_or(0.0)).to_radians(),
            };
            MeasurementNoise::new(sd, sa).map_err(|e| table.at(row, "sigma_r_m", e.to_string()))
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

/// The measurement time of each step from a `t_s` or `stamp_s` column, if the table has one,
/// indexed by step (entry 0 unused); times must increase.
fn read_stamps(table: &Table) -> Result<Option<Vec<f64>>> {
    let Some((col, name)) = ["t_s", "stamp_s"]
        .into_iter()
        .find_map(|n| table.column(n).ok().map(|c| (c, n)))
    else {
        return Ok(None);
    };
    let mut t = vec![f64::NAN];
    for row in table.rows() {
        let v = table.number(row, col, name)?;
        if t.len() > 1 && v <= t[t.len() - 1] {
            return Err(table.at(
                row,
                name,
                format!("times must increase, got {v} after {}", t[t.len() - 1]),
            ));
        }
        t.push(v);
    }
    Ok(Some(t))
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let given = common::initial_poses(&args.initial)?;
    let sd = args.sigma_d.unwrap_or(DEFAULT_SIGMA_D);
    let sa = args.sigma_alpha_deg.unwrap_or(DEFAULT_SIGMA_ALPHA_DEG);
    let noise = common::noise(sd, sa)?;
    let mut out = Outputs::new(&[&args.steps]);
    let poses_out = PoseOutput::declare(&mut out, args.format, args.out.as_deref(), &[1, 2], true)?;
    let plot_slot = out.declare_opt("--plot", args.plot.as_deref())?;
    let table = Table::read(&args.steps)?;
    let steps = read_steps(&table)?;
    let stamps = read_stamps(&table)?;
    let per_step = read_step_noise(
        &table,
        &steps,
        &noise,
        (args.sigma_d.is_some(), args.sigma_alpha_deg.is_some()),
    )?;
    // Robot 1 defines the frame; an unknown robot 2 must move before it is a reference.
    if given[1].is_none()
        && let Some(k) = steps.iter().position(|s| s.mover == Robot::One)
        && !steps[..k].iter().any(|s| s.mover == Robot::Two)
    {
        return Err(input_err(format!(
            "{}: step {} measures robot 1 from robot 2, whose initial pose is unknown: give it \
             with --initial 2:X,Y,THETA_DEG",
            args.steps.display(),
            k + 1
        )));
    }
    let initial = [
        given[0].unwrap_or_else(Se2::identity),
        given[1].unwrap_or_else(Se2::identity),
    ];
    if per_step.is_none() && (args.sigma_d.is_none() || args.sigma_alpha_deg.is_none()) {
        eprintln!(
            "twobot localize: warning: using the thesis experiment's sensor model for what was not \
             given (σ_d = 1 %, σ_α = 0.3°); on real robots (MRCLAM) the measured 4.3 %, 0.79° give \
             consistent covariances (NEES 1.9) where these give NEES 25.7: pass --sigma-d and \
             --sigma-alpha-deg"
        );
    }
    eprintln!(
        "twobot localize: {} steps from {}; sigma_d = {} ({}), sigma_alpha = {} deg ({})",
        steps.len(),
        args.steps.display(),
        sd,
        if args.sigma_d.is_some() {
            "given"
        } else {
            "default: thesis experiment"
        },
        sa,
        if args.sigma_alpha_deg.is_some() {
            "given"
        } else {
            "default: thesis experiment"
        },
    );
    let start = initial.map(PoseEstimate::exact);
    if per_step.is_some() {
        eprintln!(
            "twobot localize: per-step sigmas from {} (sigma_r_m, sigma_alpha_*_deg) where given",
            args.steps.display()
        );
    }
    let est = localize_with_step_noise(start, &steps, |k| match &per_step {
        Some(n) => n[k],
        None => noise,
    });

    let mut rows = PoseCsv::new("step");
    let stamp = |k: usize| match &stamps {
        Some(t) => t[k],
        None => k as f64,
    };
    for ((r, e), g) in Robot::BOTH.iter().zip(&start).zip(&given) {
        // Robot 2's unknown initial pose is left out (robot 1's default defines the frame).
        if g.is_some() || *r == Robot::One {
            // With measurement times, step 0 is stamped with step 1's time, when the robot
            // that stands still at step 1 was still there; the first mover's is not known.
            let t0 = match (&stamps, steps.first()) {
                (Some(_), Some(s)) if s.mover == *r => f64::NAN,
                (Some(t), _) => t[1],
                (None, _) => 0.0,
            };
            let robot = u32::from(r.number());
            rows.push_stamped("0".into(), t0, robot, &e.pose, Some(&e.covariance));
        }
    }
    for (k, (e, s)) in est.iter().zip(&steps).enumerate() {
        rows.push_stamped(
            (k + 1).to_string(),
            stamp(k + 1),
            u32::from(s.mover.number()),
            &e.pose,
            Some(&e.covariance),
        );
    }
    poses_out.set(&mut out, &rows);
    if let Some(slot) = plot_slot {
        let mut tracks = vec![
            vec![(initial[0].x, initial[0].y)],
            given[1].map(|p| vec![(p.x, p.y)]).unwrap_or_default(),
        ];
        for (e, s) in est.iter().zip(&steps) {
            tracks[s.mover.index()].push((e.pose.x, e.pose.y));
        }
        let fig = plot::TrackFigure {
            title: format!(
                "twobot localize {}: poses with 1σ/2σ ellipses (σ_d = {sd}, σ_α = {sa}°)",
                args.steps.display()
            ),
            tracks,
            ellipses: est
                .iter()
                .map(|e| {
                    (
                        (e.pose.x, e.pose.y),
                        Ellipse::from_covariance(&e.covariance),
                    )
                })
                .collect(),
            clouds: Vec::new(),
            sigmas: None,
            ..Default::default()
        };
        out.set(slot, plot::render(&fig)?.into_bytes());
    }
    out.commit()
}
