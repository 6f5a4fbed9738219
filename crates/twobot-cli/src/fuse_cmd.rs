//! `twobot fuse`: maximum-likelihood localization of N robots from every measurement
//! (twobot-fuse), in step form (`step,movers,…`) or time form (`t_s,…`).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use serde::Serialize;
use twobot_fuse::odometry::{Command, VelocityNoise};
use twobot_fuse::{
    FilterOptions, FuseError, Kernel, LoggedObservation, LoggedOdometry, LoggedStep, Observation,
    ObservationNoise, SolveOptions, StepLog, Team, TeamSensors, TimeLog, TimedObservation,
};
use twobot_geom::{Mat3, Se2};
use twobot_mc::Ellipse;

use crate::common;
use crate::io::{Row, Table, input_err};
use crate::output::Outputs;
use crate::pose_csv::{Format, PoseCsv, PoseOutput, number};
use twobot_plot as plot;

/// Estimation mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// Every pose from every measurement (batch).
    Smoother,
    /// Every pose from the measurements up to its step (online, fixed lag).
    Filter,
}

/// Arguments of `twobot fuse`.
#[derive(clap::Args)]
pub struct Args {
    /// Measurements CSV. Step form: `step,movers,observer,target,range_m,bearing_deg`
    /// (`movers` `;`-separated, the same on every row of a step; `range_m` or `bearing_deg` may
    /// be empty); time form: `t_s` instead of `step,movers`. Optional per row:
    /// `sigma_range_m`, `sigma_bearing_deg`. Bearings counter-clockwise from the observer's
    /// heading to the target.
    pub measurements: PathBuf,
    /// Odometry CSV. Step form: `step,robot,dx_m,dy_m,dtheta_deg` (the motion since the robot's
    /// previous pose, in that pose's frame; optional `sigma_dx_m,sigma_dy_m,sigma_dtheta_deg`);
    /// time form: `t_s,robot,v_m_s,w_deg_s` (velocity commands held until the robot's next row).
    #[arg(long, value_name = "ODO.csv")]
    pub odometry: Option<PathBuf>,
    /// A robot's pose known exactly at step 0 (or the start time), `ROBOT:X,Y,THETA_DEG`
    /// (repeatable). Robots without one are found from the measurements; at least one needs it.
    #[arg(
        long = "initial",
        value_name = "ROBOT:X,Y,THETA_DEG",
        allow_hyphen_values = true
    )]
    pub initial: Vec<String>,
    /// Range error as a fraction of the measured range (e.g. 0.043 for 4.3 %); required unless
    /// every row with a range has `sigma_range_m`.
    #[arg(long, value_name = "F")]
    pub sigma_d: Option<f64>,
    /// Bearing error, degrees; required unless every row with a bearing has
    /// `sigma_bearing_deg`.
    #[arg(long, value_name = "DEG")]
    pub sigma_alpha_deg: Option<f64>,
    /// Step-form odometry σ's for rows without their own, `DX_M,DY_M,DTHETA_DEG`.
    #[arg(long, value_name = "DX_M,DY_M,DTHETA_DEG")]
    pub odometry_sigma: Option<String>,
    /// Time-form velocity-command noise, `V_M_PER_SQRT_S,W_DEG_PER_SQRT_S`.
    #[arg(long, value_name = "V,W_DEG")]
    pub velocity_sigma: Option<String>,
    /// smoother (all measurements, batch) or filter (online, fixed lag).
    #[arg(long, value_enum, default_value_t = Mode::Smoother)]
    pub mode: Mode,
    /// Filter: steps a pose stays in the window after it stopped being current.
    #[arg(long, default_value_t = 5, value_name = "STEPS")]
    pub lag: usize,
    /// Robust kernel: none, huber:K or cauchy:K (K in standard deviations).
    #[arg(long, default_value = "none", value_name = "KERNEL")]
    pub robust: String,
    /// χ² gate: measurements whose residual exceeds the χ² quantile of probability P are set
    /// aside and listed in the summary (e.g. 0.999). Default: no gating.
    #[arg(long, value_name = "P")]
    pub gate: Option<f64>,
    /// Poses CSV `step|t_s,robot,x_m,y_m,theta_deg,sigma_x_m,sigma_y_m,sigma_theta_deg,cov_xx_m2,
    /// cov_xy_m2,cov_xtheta_m_rad,cov_yy_m2,cov_ytheta_m_rad,cov_thetatheta_rad2` (covariance of (x, y, θ) in world
    /// axes: m², m·rad, rad²), one row per robot per step (default: standard output).
    /// With `--format tum`, the prefix of `PREFIX_robotN.tum` and `PREFIX_cov.csv`.
    #[arg(long, short, value_name = "POSES.csv|PREFIX")]
    pub out: Option<PathBuf>,
    /// Poses as one CSV or as TUM files, one per robot (timestamps: `t_s` in time form, the
    /// step in step form).
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Summary JSON: status, mode, iterations, step_norm, cost, chi2, dof, chi2_per_dof, gated
    /// rows, solve_ms, and (smoother) every measurement's χ² with its file and line.
    #[arg(long, value_name = "SUMMARY.json")]
    pub json: Option<PathBuf>,
    /// Figure: every robot's path with 1σ/2σ ellipses (SVG).
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
}

/// Most rows of a measurements or odometry file.
const MAX_ROWS: usize = 10_000_000;

#[derive(Serialize)]
struct GatedRow {
    file: String,
    line: u64,
    chi2: f64,
}

/// One measurement's fit: its whitened squared residual (χ² with `dim` degrees of freedom when
/// the noise model fits).
#[derive(Serialize)]
struct ResidualRow {
    file: String,
    line: u64,
    dim: usize,
    chi2: f64,
    gated: bool,
}

#[derive(Serialize)]
struct Summary {
    status: &'static str,
    mode: &'static str,
    robots: Vec<u32>,
    steps: usize,
    measurements: usize,
    iterations: usize,
    step_norm: Option<f64>,
    cost: Option<f64>,
    chi2: Option<f64>,
    dof: Option<usize>,
    chi2_per_dof: Option<f64>,
    gated: Vec<GatedRow>,
    solve_ms: f64,
    /// Smoother: every measurement's χ² at the optimum, in file order.
    residuals: Vec<ResidualRow>,
}

pub fn parse_kernel(s: &str) -> Result<Kernel> {
    let bad = || {
        input_err(format!(
            "--robust '{s}': expected none, huber:K or cauchy:K with K > 0 (e.g. huber:1.345)"
        ))
    };
    let k = |v: &str| v.parse::<f64>().ok().filter(|k| k.is_finite() && *k > 0.0);
    match s.split_once(':') {
        None if s == "none" => Ok(Kernel::None),
        Some(("huber", v)) => k(v).map(Kernel::Huber).ok_or_else(bad),
        Some(("cauchy", v)) => k(v).map(Kernel::Cauchy).ok_or_else(bad),
        _ => Err(bad()),
    }
}

/// The columns shared by both forms.
struct Cols {
    observer: usize,
    target: usize,
    range: usize,
    bearing: usize,
    sigma_range: Option<usize>,
    sigma_bearing: Option<usize>,
}

/// Per-row sensor defaults.
pub struct Defaults {
    /// Range σ as a fraction of the range.
    pub sigma_d: Option<f64>,
    /// Bearing σ, rad.
    pub sigma_alpha: Option<f64>,
}

fn robot_id(t: &Table, row: &Row, col: usize, name: &str) -> Result<u32> {
    let v = t.integer(row, col, name)?;
    u32::try_from(v).ok().filter(|r| *r >= 1).ok_or_else(|| {
        t.at(
            row,
            name,
            format!("a robot id is a whole number ≥ 1, got {v}"),
        )
    })
}

fn optional(t: &Table, row: &Row, col: usize, name: &str) -> Result<Option<f64>> {
    if t.text(row, col).is_empty() {
        Ok(None)
    } else {
        t.number(row, col, name).map(Some)
    }
}

/// One measurement row: observer, target, observation and noise.
fn measurement(
    t: &Table,
    row: &Row,
    c: &Cols,
    d: &Defaults,
) -> Result<(u32, u32, Observation, ObservationNoise)> {
    let observer = robot_id(t, row, c.observer, "observer")?;
    let target = robot_id(t, row, c.target, "target")?;
    if observer == target {
        return Err(t.at(row, "target", format!("robot {observer} observes itself")));
    }
    let range = optional(t, row, c.range, "range_m")?;
    let bearing = optional(t, row, c.bearing, "bearing_deg")?.map(f64::to_radians);
    if let Some(r) = range
        && r <= 0.0
    {
        return Err(t.at(row, "range_m", format!("must be positive, got {r}")));
    }
    let observation = match (range, bearing) {
        (Some(range), Some(bearing)) => Observation::RangeBearing { range, bearing },
        (Some(r), None) => Observation::Range(r),
        (None, Some(b)) => Observation::Bearing(b),
        (None, None) => {
            return Err(t.at(
                row,
                "range_m",
                "both range_m and bearing_deg are empty".into(),
            ));
        }
    };
    let own = |col: Option<usize>, name: &str| -> Result<Option<f64>> {
        match col {
            None => Ok(None),
            Some(col) => {
                let v = optional(t, row, col, name)?;
                if let Some(v) = v
                    && v <= 0.0
                {
                    return Err(t.at(row, name, format!("must be positive, got {v}")));
                }
                Ok(v)
            }
        }
    };
    let sigma_range = match (range, own(c.sigma_range, "sigma_range_m")?) {
        (None, _) => 1.0,
        (Some(_), Some(s)) => s,
        (Some(r), None) => match d.sigma_d {
            Some(sd) => sd * r,
            None => {
                return Err(t.at(
                    row,
                    "sigma_range_m",
                    "no σ for this range: give --sigma-d or a sigma_range_m value".into(),
                ));
            }
        },
    };
    let sigma_bearing = match (bearing, own(c.sigma_bearing, "sigma_bearing_deg")?) {
        (None, _) => 1.0,
        (Some(_), Some(s)) => s.to_radians(),
        (Some(_), None) => d.sigma_alpha.ok_or_else(|| {
            t.at(
                row,
                "sigma_bearing_deg",
                "no σ for this bearing: give --sigma-alpha-deg or a sigma_bearing_deg value".into(),
            )
        })?,
    };
    if !(sigma_range > 0.0 && sigma_bearing > 0.0) {
        return Err(t.at(
            row,
            "range_m",
            "the σ of this row is zero (give σ > 0)".into(),
        ));
    }
    Ok((
        observer,
        target,
        observation,
        ObservationNoise::fixed(sigma_range, sigma_bearing),
    ))
}

fn movers_of(t: &Table, row: &Row, col: usize) -> Result<Vec<u32>> {
    let text = t.text(row, col);
    let mut v = Vec::new();
    for p in text.split(';').map(str::trim).filter(|p| !p.is_empty()) {
        let id = p
            .parse::<u32>()
            .ok()
            .filter(|r| *r >= 1)
            .ok_or_else(|| t.at(row, "movers", format!("'{p}' is not a robot id (≥ 1)")))?;
        v.push(id);
    }
    v.sort_unstable();
    if v.windows(2).any(|w| w[0] == w[1]) {
        return Err(t.at(row, "movers", format!("a robot listed twice in '{text}'")));
    }
    Ok(v)
}

/// Where the measurements come from and the σ's of the odometry.
pub struct Sources<'a> {
    /// Measurements CSV.
    pub measurements: &'a Path,
    /// Odometry CSV.
    pub odometry: Option<&'a Path>,
    /// `--odometry-sigma`.
    pub odometry_sigma: Option<&'a str>,
    /// `--velocity-sigma`.
    pub velocity_sigma: Option<&'a str>,
}

/// The parsed input: a step log, the times of its steps (time form), and every robot seen.
pub struct Input {
    /// The log.
    pub log: StepLog,
    /// Time of each step (time form).
    pub times: Option<Vec<f64>>,
    /// (file, line) of each tag.
    pub lines: BTreeMap<u64, (String, u64)>,
    /// Measurement rows.
    pub measurements: usize,
}

/// Reads the measurements (and odometry) files.
pub fn read(args: &Sources<'_>, initial: &BTreeMap<u32, Se2>, d: &Defaults) -> Result<Input> {
    let t = Table::read(args.measurements)?;
    if t.rows().len() > MAX_ROWS {
        return Err(input_err(format!(
            "{}: {} rows, at most {MAX_ROWS}",
            args.measurements.display(),
            t.rows().len()
        )));
    }
    let shown = args.measurements.display().to_string();
    let c = Cols {
        observer: t.column("observer")?,
        target: t.column("target")?,
        range: t.column("range_m")?,
        bearing: t.column("bearing_deg")?,
        sigma_range: t.column("sigma_range_m").ok(),
        sigma_bearing: t.column("sigma_bearing_deg").ok(),
    };
    let mut lines = BTreeMap::new();
    let mut robots: BTreeSet<u32> = initial.keys().copied().collect();
    let time_form = t.column("t_s").is_ok();
    let mut tag = 0u64;
    if time_form {
        let ct = t.column("t_s")?;
        let mut observations = Vec::new();
        for row in t.rows() {
            let t_s = t.number(row, ct, "t_s")?;
            let (observer, target, observation, noise) = measurement(&t, row, &c, d)?;
            robots.extend([observer, target]);
            tag += 1;
            lines.insert(tag, (shown.clone(), row.line));
            observations.push(TimedObservation {
                t_s,
                observer,
                target,
                observation,
                noise,
                tag,
            });
        }
        let mut commands: BTreeMap<u32, Vec<Command>> = BTreeMap::new();
        let mut velocity_noise = None;
        if let Some(odo) = args.odometry {
            let o = Table::read(odo)?;
            let (ct, cr, cv, cw) = (
                o.column("t_s")?,
                o.column("robot")?,
                o.column("v_m_s")?,
                o.column("w_deg_s")?,
            );
            for row in o.rows() {
                let t_s = o.number(row, ct, "t_s")?;
                let robot = robot_id(&o, row, cr, "robot")?;
                if !robots.contains(&robot) {
                    return Err(o.at(
                        row,
                        "robot",
                        format!("unknown robot id {robot} (not in {shown})"),
                    ));
                }
                let list = commands.entry(robot).or_default();
                if list.last().is_some_and(|l| l.t_s > t_s) {
                    return Err(o.at(
                        row,
                        "t_s",
                        format!("robot {robot}'s commands go back in time to {t_s} s"),
                    ));
                }
                list.push(Command {
                    t_s,
                    v_m_s: o.number(row, cv, "v_m_s")?,
                    w_rad_s: o.number(row, cw, "w_deg_s")?.to_radians(),
                });
            }
            let v = args.velocity_sigma.ok_or_else(|| {
                input_err("--odometry with velocity commands needs --velocity-sigma V_M_PER_SQRT_S,W_DEG_PER_SQRT_S")
            })?;
            let v = common::positive_numbers("--velocity-sigma", v, 2)?;
            velocity_noise = Some(VelocityNoise::new(v[0], v[1].to_radians()));
        }
        let start = observations
            .iter()
            .map(|o| o.t_s)
            .chain(commands.values().flat_map(|c| c.first().map(|c| c.t_s)))
            .fold(f64::INFINITY, f64::min);
        // The robots' first poses sit just before the first measurement or command.
        let start = start - 1e-6;
        let n = observations.len();
        let time_log = TimeLog {
            robots: robots
                .iter()
                .map(|r| (*r, initial.get(r).copied()))
                .collect(),
            observations,
            landmarks: Vec::new(),
            commands,
            velocity_noise,
            start_s: Some(start),
            nodes_s: Vec::new(),
        };
        let (log, times) = time_log
            .to_steps()
            .map_err(|e| input_err(format!("{shown}: {e}")))?;
        return Ok(Input {
            log,
            times: Some(times),
            lines,
            measurements: n,
        });
    }
    let (cs, cm) = (t.column("step")?, t.column("movers")?);
    let mut steps: Vec<LoggedStep> = Vec::new();
    let mut step_line: Vec<u64> = Vec::new();
    for row in t.rows() {
        let step = t.integer(row, cs, "step")?;
        let step = usize::try_from(step)
            .ok()
            .filter(|s| *s >= 1)
            .ok_or_else(|| {
                t.at(
                    row,
                    "step",
                    format!("a step is a whole number ≥ 1, got {step}"),
                )
            })?;
        let movers = movers_of(&t, row, cm)?;
        match steps.last() {
            Some(last) if last.step > step => {
                return Err(t.at(
                    row,
                    "step",
                    format!("steps must not decrease: {step} after {}", last.step),
                ));
            }
            Some(last) if last.step == step && last.movers != movers => {
                return Err(t.at(
                    row,
                    "movers",
                    format!(
                        "step {step}'s movers differ from those on line {}",
                        step_line.last().copied().unwrap_or(0)
                    ),
                ));
            }
            Some(last) if last.step == step => {}
            _ => {
                steps.push(LoggedStep {
                    step,
                    movers: movers.clone(),
                    observations: Vec::new(),
                    odometry: Vec::new(),
                    landmarks: Vec::new(),
                });
                step_line.push(row.line);
            }
        }
        robots.extend(movers.iter().copied());
        let (observer, target, observation, noise) = measurement(&t, row, &c, d)?;
        robots.extend([observer, target]);
        tag += 1;
        lines.insert(tag, (shown.clone(), row.line));
        if let Some(s) = steps.last_mut() {
            s.observations.push(LoggedObservation {
                observer,
                target,
                observation,
                noise,
                tag,
            });
        }
    }
    let measurements = tag as usize;
    if let Some(odo) = args.odometry {
        let o = Table::read(odo)?;
        let oshown = odo.display().to_string();
        let cols = ["step", "robot", "dx_m", "dy_m", "dtheta_deg"]
            .map(|n| o.column(n))
            .into_iter()
            .collect::<Result<Vec<_>>>()?;
        let own = [
            o.column("sigma_dx_m").ok(),
            o.column("sigma_dy_m").ok(),
            o.column("sigma_dtheta_deg").ok(),
        ];
        let default_sigma = args
            .odometry_sigma
            .map(|s| common::positive_numbers("--odometry-sigma", s, 3))
            .transpose()?;
        for row in o.rows() {
            let step = o.integer(row, cols[0], "step")?;
            let robot = robot_id(&o, row, cols[1], "robot")?;
            if !robots.contains(&robot) {
                return Err(o.at(
                    row,
                    "robot",
                    format!("unknown robot id {robot} (not in {shown})"),
                ));
            }
            let Some(s) = usize::try_from(step)
                .ok()
                .and_then(|k| steps.iter_mut().find(|s| s.step == k))
            else {
                return Err(o.at(row, "step", format!("step {step} is not a step of {shown}")));
            };
            if !s.movers.contains(&robot) {
                return Err(o.at(
                    row,
                    "robot",
                    format!("robot {robot} is not among step {step}'s movers"),
                ));
            }
            let delta = Se2::new(
                o.number(row, cols[2], "dx_m")?,
                o.number(row, cols[3], "dy_m")?,
                o.number(row, cols[4], "dtheta_deg")?.to_radians(),
            );
            let mut sig = [0.0; 3];
            for (k, name) in ["sigma_dx_m", "sigma_dy_m", "sigma_dtheta_deg"]
                .iter()
                .enumerate()
            {
                let v = match own[k] {
                    Some(c) => optional(&o, row, c, name)?,
                    None => None,
                };
                sig[k] = match (v, &default_sigma) {
                    (Some(v), _) if v > 0.0 => v,
                    (Some(v), _) => {
                        return Err(o.at(row, name, format!("must be positive, got {v}")));
                    }
                    (None, Some(d)) => d[k],
                    (None, None) => {
                        return Err(o.at(
                            row,
                            name,
                            "no σ: give --odometry-sigma DX_M,DY_M,DTHETA_DEG or this column"
                                .into(),
                        ));
                    }
                };
            }
            sig[2] = sig[2].to_radians();
            tag += 1;
            lines.insert(tag, (oshown.clone(), row.line));
            s.odometry.push(LoggedOdometry {
                robot,
                delta,
                covariance: Mat3::from_diagonal(&twobot_geom::Vec3::new(
                    sig[0] * sig[0],
                    sig[1] * sig[1],
                    sig[2] * sig[2],
                )),
                tag,
            });
        }
    }
    Ok(Input {
        log: StepLog {
            robots: robots
                .iter()
                .map(|r| (*r, initial.get(r).copied()))
                .collect(),
            steps,
        },
        times: None,
        lines,
        measurements,
    })
}

/// The message for a library error, naming the file.
pub fn fuse_error(file: &Path, times: Option<&[f64]>, e: FuseError) -> anyhow::Error {
    let shown = file.display();
    match e {
        FuseError::NotConverged { .. } => {
            anyhow::anyhow!("{shown}: the solve did not converge: {e}")
        }
        FuseError::Undetermined { pose, direction } => {
            let when = match times {
                Some(t) => format!(
                    "at t = {} s",
                    t.get(pose.index).copied().unwrap_or(f64::NAN)
                ),
                None => format!("at step {}", pose.index),
            };
            input_err(format!(
                "{shown}: robot {} is not determined by the measurements {when} (its pose is free in {direction}): add measurements of it or give its pose with --initial",
                pose.robot
            ))
        }
        other => input_err(format!("{shown}: {other}")),
    }
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let mut inputs = vec![args.measurements.clone()];
    inputs.extend(args.odometry.iter().cloned());
    let mut out = Outputs::new(&inputs);
    let json_slot = out.declare_opt("--json", args.json.as_deref())?;
    let plot_slot = out.declare_opt("--plot", args.plot.as_deref())?;
    let kernel = parse_kernel(&args.robust)?;
    if let Some(p) = args.gate
        && !(p > 0.0 && p < 1.0)
    {
        return Err(input_err(format!(
            "--gate {p}: a probability between 0 and 1 (e.g. 0.999)"
        )));
    }
    let mut initial = BTreeMap::new();
    for s in &args.initial {
        let (r, p) = common::parse_initial_any(s)?;
        if initial.insert(r, p).is_some() {
            return Err(input_err(format!("--initial given twice for robot {r}")));
        }
    }
    if initial.is_empty() {
        return Err(input_err(
            "the problem has no reference frame: give at least one robot's pose with --initial ROBOT:X,Y,THETA_DEG",
        ));
    }
    for (flag, v) in [
        ("--sigma-d", args.sigma_d),
        ("--sigma-alpha-deg", args.sigma_alpha_deg),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            return Err(input_err(format!("{flag} {v}: must be positive")));
        }
    }
    let defaults = Defaults {
        sigma_d: args.sigma_d,
        sigma_alpha: args.sigma_alpha_deg.map(f64::to_radians),
    };
    let sources = Sources {
        measurements: &args.measurements,
        odometry: args.odometry.as_deref(),
        odometry_sigma: args.odometry_sigma.as_deref(),
        velocity_sigma: args.velocity_sigma.as_deref(),
    };
    let input = read(&sources, &initial, &defaults)?;
    let data_robots: BTreeSet<u32> = input
        .log
        .steps
        .iter()
        .flat_map(|s| s.observations.iter().flat_map(|o| [o.observer, o.target]))
        .collect();
    if let Some(r) = initial.keys().find(|r| !data_robots.contains(r)) {
        return Err(input_err(format!(
            "--initial names robot {r}, which no row of {} mentions",
            args.measurements.display()
        )));
    }
    let times = input.times.as_deref();
    let index = |step: usize| -> String {
        match times {
            Some(t) => number(t.get(step).copied().unwrap_or(f64::NAN)),
            None => step.to_string(),
        }
    };
    let robots: Vec<u32> = input.log.robots.iter().map(|r| r.0).collect();
    let poses_out = PoseOutput::declare(&mut out, args.format, args.out.as_deref(), &robots, true)?;
    let mut rows = PoseCsv::new(if times.is_some() { "t_s" } else { "step" });
    let mut tracks: BTreeMap<u32, Vec<(f64, f64)>> = BTreeMap::new();
    let mut ellipses = Vec::new();
    let mut last_key: BTreeMap<u32, usize> = BTreeMap::new();
    let mut note = |robot: u32, key_index: usize, pose: &Se2, cov: &Mat3| {
        if last_key.insert(robot, key_index) != Some(key_index) {
            tracks.entry(robot).or_default().push((pose.x, pose.y));
            if cov.abs().max() > 0.0 {
                ellipses.push(((pose.x, pose.y), Ellipse::from_covariance(cov)));
            }
        }
    };
    let step_list: Vec<usize> = std::iter::once(0)
        .chain(input.log.steps.iter().map(|s| s.step))
        .collect();
    let t0 = Instant::now();
    let mut summary = Summary {
        status: "converged",
        mode: match args.mode {
            Mode::Smoother => "smoother",
            Mode::Filter => "filter",
        },
        robots: robots.clone(),
        steps: input.log.steps.len(),
        measurements: input.measurements,
        iterations: 0,
        step_norm: None,
        cost: None,
        chi2: None,
        dof: None,
        chi2_per_dof: None,
        gated: Vec::new(),
        solve_ms: 0.0,
        residuals: Vec::new(),
    };
    let gated_row = |tag: u64, chi2: f64| {
        let (file, line) = input.lines.get(&tag).cloned().unwrap_or_default();
        GatedRow { file, line, chi2 }
    };
    match args.mode {
        Mode::Smoother => {
            let o = SolveOptions {
                kernel,
                gate: args.gate,
                ..SolveOptions::default()
            };
            let s = input
                .log
                .smooth(&o)
                .map_err(|e| fuse_error(&args.measurements, times, e))?;
            summary.solve_ms = t0.elapsed().as_secs_f64() * 1e3;
            for &k in &step_list {
                for &r in &robots {
                    if let Some((key, pose, cov)) = s.at(r, k) {
                        rows.push(index(k), r, &pose, &cov);
                        note(r, key.index, &pose, &cov);
                    }
                }
            }
            let sol = &s.solution;
            summary.iterations = sol.iterations;
            summary.step_norm = Some(sol.step_norm);
            summary.cost = Some(sol.cost);
            summary.chi2 = Some(sol.chi2);
            summary.dof = Some(sol.dof);
            summary.chi2_per_dof = Some(sol.chi2_per_dof()).filter(|v| v.is_finite());
            summary.residuals = sol
                .residuals
                .iter()
                .map(|r| {
                    let (file, line) = input.lines.get(&r.tag).cloned().unwrap_or_default();
                    ResidualRow {
                        file,
                        line,
                        dim: r.dim,
                        chi2: r.chi2,
                        gated: r.gated,
                    }
                })
                .collect();
            summary.gated = sol
                .residuals
                .iter()
                .filter(|r| r.gated)
                .map(|r| gated_row(r.tag, r.chi2))
                .collect();
        }
        Mode::Filter => {
            let o = FilterOptions {
                lag_steps: args.lag,
                kernel,
                gate: args.gate,
                ..FilterOptions::default()
            };
            let (est, stats) = input
                .log
                .filter(&o)
                .map_err(|e| fuse_error(&args.measurements, times, e))?;
            summary.solve_ms = t0.elapsed().as_secs_f64() * 1e3;
            summary.iterations = stats.iterations;
            for (&r, p) in &initial {
                rows.push(index(0), r, p, &Mat3::zeros());
                note(r, 0, p, &Mat3::zeros());
            }
            for e in &est {
                rows.push(index(e.step), e.key.robot, &e.pose, &e.covariance);
                note(e.key.robot, e.key.index, &e.pose, &e.covariance);
            }
            summary.gated = stats
                .gated
                .iter()
                .map(|&t| gated_row(t, f64::NAN))
                .collect();
        }
    }
    eprintln!(
        "twobot fuse: {} robots, {} steps, {} measurements; {}: {}{}, {} gated, {:.1} ms",
        robots.len(),
        summary.steps,
        summary.measurements,
        summary.mode,
        crate::wording::count(summary.iterations, "iteration"),
        summary
            .chi2_per_dof
            .map(|c| format!(", χ²/dof {c:.3}"))
            .unwrap_or_default(),
        summary.gated.len(),
        summary.solve_ms
    );
    poses_out.set(&mut out, &rows);
    if let Some(slot) = json_slot {
        out.set(slot, serde_json::to_vec_pretty(&summary)?);
    }
    if let Some(slot) = plot_slot {
        // At most 300 ellipses, evenly spaced, so the figure stays readable.
        let every = ellipses.len().div_ceil(300).max(1);
        let fig = plot::TrackFigure {
            title: format!(
                "twobot fuse {} ({}): {} robots, {} steps, 1σ/2σ ellipses{}",
                args.measurements.display(),
                summary.mode,
                robots.len(),
                summary.steps,
                if every > 1 {
                    format!(" (every {every}th)")
                } else {
                    String::new()
                }
            ),
            tracks: robots
                .iter()
                .map(|r| tracks.remove(r).unwrap_or_default())
                .collect(),
            ellipses: ellipses.into_iter().step_by(every).collect(),
            clouds: Vec::new(),
            sigmas: None,
            ..Default::default()
        };
        out.set(slot, plot::render(&fig)?.into_bytes());
    }
    out.commit()
}

/// A team's noise-free log (σ's are set when the files are read back, by `fuse`'s flags).
pub fn team_log(team: &twobot_mc::TeamPath, mover_range: bool, odometry: bool) -> Result<StepLog> {
    let t = Team {
        initial: team.initial.clone(),
        steps: team.steps.iter().map(|(m, p)| (*m as u32, *p)).collect(),
    };
    let sensors = TeamSensors {
        sigma_d: 0.01,
        sigma_alpha: 1e-3,
        mover_range,
        odometry_per_sqrt_m: odometry.then_some([1e-3; 3]),
    };
    StepLog::from_team(&t, &sensors, false).map_err(|e| anyhow::anyhow!("formation: {e}"))
}

/// `fuse`'s step-form measurements CSV of a log.
pub fn measurement_csv(log: &StepLog) -> Vec<u8> {
    let mut s = String::from("step,movers,observer,target,range_m,bearing_deg\n");
    for st in &log.steps {
        let movers: Vec<String> = st.movers.iter().map(u32::to_string).collect();
        for o in &st.observations {
            let r = o
                .observation
                .range()
                .map(|r| r.to_string())
                .unwrap_or_default();
            let b = o
                .observation
                .bearing()
                .map(|b| b.to_degrees().to_string())
                .unwrap_or_default();
            s.push_str(&format!(
                "{},{},{},{},{r},{b}\n",
                st.step,
                movers.join(";"),
                o.observer,
                o.target
            ));
        }
    }
    s.into_bytes()
}

/// `fuse`'s step-form odometry CSV of a log.
pub fn odometry_csv(log: &StepLog) -> Vec<u8> {
    let mut s = String::from("step,robot,dx_m,dy_m,dtheta_deg\n");
    for st in &log.steps {
        for o in &st.odometry {
            s.push_str(&format!(
                "{},{},{},{},{}\n",
                st.step,
                o.robot,
                o.delta.x,
                o.delta.y,
                o.delta.theta.to_degrees()
            ));
        }
    }
    s.into_bytes()
}
