//! `twobot evaluate`: estimated poses against ground truth (twobot-eval) — absolute and
//! relative errors per robot and for the team and, where the estimate has covariances, NEES
//! with its χ² bounds and a consistency verdict.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;
use serde::Serialize;
use twobot_eval::{
    ErrorStats, EvalError, Evaluation, NeesStats, Options, Sample, Summary, Trajectory, tum,
};
use twobot_geom::{Mat3, Se2};
use twobot_mc::Ellipse;

use crate::io::{Table, input_err};
use crate::output::Outputs;
use crate::pose_csv::{COV_COLUMNS, number};
use twobot_plot as plot;

/// Alignment before evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Align {
    /// None: the estimates are absolute, in the frame of the initial poses.
    None,
    /// The rigid SE(2) transform that best maps the estimated positions onto the true ones.
    Se2,
}

/// Arguments of `twobot evaluate`.
#[derive(clap::Args)]
pub struct Args {
    /// True poses: a poses CSV (`step` or `t_s`, `robot`, `x_m`, `y_m`, `theta_deg`; e.g.
    /// `twobot path` output) or a TUM file (`.tum`/`.txt`, or any file without commas) of
    /// robot `--robot`.
    #[arg(long, value_name = "TRUTH")]
    pub truth: PathBuf,
    /// Estimated poses: a poses CSV (`localize`/`fuse` output; the `cov_*` columns, when
    /// present, give NEES) or a TUM file of robot `--robot`.
    #[arg(long, value_name = "EST")]
    pub estimate: PathBuf,
    /// The robot a TUM file holds.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub robot: u32,
    /// Time inputs: the true pose at an estimate's time is interpolated between the true
    /// samples around it when both are at most this far away, s (steps must coincide).
    #[arg(long, default_value_t = 0.02, value_name = "S")]
    pub max_dt_s: f64,
    /// Relative pose error over this distance travelled, m (default: none).
    #[arg(long, value_name = "M")]
    pub rpe_window_m: Option<f64>,
    /// none (default) or se2: first map the estimates onto the truth rigidly.
    #[arg(long, value_enum, default_value_t = Align::None)]
    pub align: Align,
    /// Confidence of the NEES bounds (two-sided).
    #[arg(long, default_value_t = 0.95, value_name = "P")]
    pub confidence: f64,
    /// Per-pose errors CSV: `step|t_s,robot,distance_m,dx_m,dy_m,dtheta_deg,
    /// position_error_m,sigma_position_m,sigma_theta_deg,nees,nees_inside,nees_position,
    /// nees_heading`.
    #[arg(long, value_name = "ERRORS.csv")]
    pub out: Option<PathBuf>,
    /// Summary JSON: per robot and for the team, errors (RMSE, mean, median, max), % of
    /// distance, RPE, NEES with bounds and verdict.
    #[arg(long, value_name = "SUMMARY.json")]
    pub json: Option<PathBuf>,
    /// Figure (SVG): position error against distance with 3σ envelopes, NEES with its bounds,
    /// and the paths, true and estimated, with 2σ ellipses.
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
}

/// What the first column of an input counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Index {
    /// Steps (integers; matched exactly).
    Step,
    /// Times, s.
    Time,
    /// TUM timestamps: either.
    Stamp,
}

impl Index {
    /// The errors CSV's first column.
    pub fn column(self) -> &'static str {
        match self {
            Self::Step => "step",
            Self::Time | Self::Stamp => "t_s",
        }
    }
}

/// Trajectories read from one input.
pub struct Loaded {
    /// Its index.
    pub index: Index,
    /// One per robot.
    pub trajectories: Vec<Trajectory>,
}

fn is_tum(path: &Path) -> Result<bool> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext.eq_ignore_ascii_case("tum") || ext.eq_ignore_ascii_case("txt") {
        return Ok(true);
    }
    if ext.eq_ignore_ascii_case("csv") {
        return Ok(false);
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| input_err(format!("{}: cannot read: {e}", path.display())))?;
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    Ok(first.is_some_and(|l| !l.contains(',')))
}

fn eval_err(path: &Path, e: EvalError) -> anyhow::Error {
    match e {
        EvalError::Parse {
            line,
            field,
            reason,
        } => input_err(format!(
            "{}:{line}: field '{field}': {reason}",
            path.display()
        )),
        other => input_err(format!("{}: {other}", path.display())),
    }
}

/// Reads a TUM file as robot `robot`'s trajectory.
pub fn load_tum(path: &Path, robot: u32) -> Result<Loaded> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| input_err(format!("{}: cannot read: {e}", path.display())))?;
    let poses = tum::read(&text).map_err(|e| eval_err(path, e))?;
    if poses.is_empty() {
        return Err(input_err(format!(
            "{}: no poses (expected lines `timestamp tx ty tz qx qy qz qw`)",
            path.display()
        )));
    }
    let samples = poses.into_iter().map(|(t, p)| Sample::new(t, p)).collect();
    let traj = Trajectory::new(robot, samples).map_err(|e| eval_err(path, e))?;
    Ok(Loaded {
        index: Index::Stamp,
        trajectories: vec![traj],
    })
}

/// The six covariance entries of a poses CSV (after its three standard deviations).
const COV: &[&str] = COV_COLUMNS.split_at(3).1;

/// Reads a poses CSV: every robot's trajectory, covariances where the `cov_*` columns are.
pub fn load_csv(path: &Path) -> Result<Loaded> {
    let t = Table::read(path)?;
    let (ci, name, index) = if let Ok(c) = t.column("step") {
        (c, "step", Index::Step)
    } else if let Ok(c) = t.column("t_s") {
        (c, "t_s", Index::Time)
    } else {
        return Err(input_err(format!(
            "{}: no index column: expected 'step' or 't_s' (or give a TUM file)",
            path.display()
        )));
    };
    let cr = t.column("robot")?;
    let cols = [t.column("x_m")?, t.column("y_m")?, t.column("theta_deg")?];
    let cov_cols: Option<Vec<usize>> = COV.iter().map(|c| t.column(c).ok()).collect();
    let mut per: BTreeMap<u32, Vec<Sample>> = BTreeMap::new();
    for row in t.rows() {
        let k = t.number(row, ci, name)?;
        let robot = t.integer(row, cr, "robot")?;
        let robot = u32::try_from(robot)
            .ok()
            .filter(|r| *r > 0)
            .ok_or_else(|| {
                t.at(
                    row,
                    "robot",
                    format!("must be a positive integer, got {robot}"),
                )
            })?;
        let x = t.number(row, cols[0], "x_m")?;
        let y = t.number(row, cols[1], "y_m")?;
        let th = t.number(row, cols[2], "theta_deg")?.to_radians();
        let covariance = match &cov_cols {
            Some(c) if !t.text(row, c[0]).is_empty() => {
                let mut v = [0.0; 6];
                for (k, (&col, n)) in c.iter().zip(COV.iter().copied()).enumerate() {
                    v[k] = t.number(row, col, n)?;
                }
                Some(Mat3::new(
                    v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5],
                ))
            }
            _ => None,
        };
        let samples = per.entry(robot).or_default();
        if let Some(last) = samples.last()
            && k <= last.t
        {
            return Err(t.at(
                row,
                name,
                format!(
                    "robot {robot}: must increase from row to row of a robot, got {} after {}",
                    number(k),
                    number(last.t)
                ),
            ));
        }
        samples.push(Sample {
            t: k,
            pose: Se2::new(x, y, th),
            covariance,
        });
    }
    let trajectories = per
        .into_iter()
        .map(|(r, s)| Trajectory::new(r, s).map_err(|e| eval_err(path, e)))
        .collect::<Result<_>>()?;
    Ok(Loaded {
        index,
        trajectories,
    })
}

/// Reads a truth or estimate input of either kind.
pub fn load(path: &Path, robot: u32) -> Result<Loaded> {
    if is_tum(path)? {
        load_tum(path, robot)
    } else {
        load_csv(path)
    }
}

/// Error statistics in a unit of the caller's (`scale` multiplies every figure).
#[derive(Serialize)]
pub struct StatsOut {
    n: usize,
    rmse: f64,
    mean: f64,
    median: f64,
    max: f64,
}

impl StatsOut {
    /// `s` times `scale`.
    pub fn of(s: &ErrorStats, scale: f64) -> Self {
        Self {
            n: s.n,
            rmse: s.rmse * scale,
            mean: s.mean * scale,
            median: s.median * scale,
            max: s.max * scale,
        }
    }
}

#[derive(Serialize)]
struct RpeOut {
    window_m: f64,
    translation_m: StatsOut,
    rotation_deg: StatsOut,
}

/// A set of poses' errors, degrees at the edge.
#[derive(Serialize)]
pub struct SummaryOut {
    matched: usize,
    position_error_m: StatsOut,
    heading_error_deg: StatsOut,
    nees: Option<NeesStats>,
    nees_position: Option<NeesStats>,
    nees_heading: Option<NeesStats>,
}

impl SummaryOut {
    /// The library's summary with headings in degrees.
    pub fn of(s: &Summary) -> Self {
        Self {
            matched: s.matched,
            position_error_m: StatsOut::of(&s.position_m, 1.0),
            heading_error_deg: StatsOut::of(&s.heading_rad, 1f64.to_degrees()),
            nees: s.nees,
            nees_position: s.nees_position,
            nees_heading: s.nees_heading,
        }
    }
}

#[derive(Serialize)]
struct RobotOut {
    robot: u32,
    #[serde(flatten)]
    summary: SummaryOut,
    unmatched: usize,
    distance_m: f64,
    final_error_pct_of_distance: Option<f64>,
    rpe: Option<RpeOut>,
}

#[derive(Serialize)]
struct AlignmentOut {
    x_m: f64,
    y_m: f64,
    theta_deg: f64,
}

#[derive(Serialize)]
struct Report {
    truth: String,
    estimate: String,
    index: &'static str,
    max_dt_s: f64,
    robots: Vec<RobotOut>,
    team: SummaryOut,
    alignment: Option<AlignmentOut>,
}

fn report(args: &Args, index: Index, max_dt: f64, e: &Evaluation) -> Report {
    Report {
        truth: args.truth.display().to_string(),
        estimate: args.estimate.display().to_string(),
        index: index.column(),
        max_dt_s: max_dt,
        robots: e
            .robots
            .iter()
            .map(|r| RobotOut {
                robot: r.robot,
                summary: SummaryOut::of(&r.summary),
                unmatched: r.unmatched,
                distance_m: r.distance_m,
                final_error_pct_of_distance: r.final_error_pct_of_distance,
                rpe: r.rpe.map(|p| RpeOut {
                    window_m: p.window_m,
                    translation_m: StatsOut::of(&p.translation_m, 1.0),
                    rotation_deg: StatsOut::of(&p.rotation_rad, 1f64.to_degrees()),
                }),
            })
            .collect(),
        team: SummaryOut::of(&e.team),
        alignment: e.alignment.map(|a| AlignmentOut {
            x_m: a.x_m,
            y_m: a.y_m,
            theta_deg: a.theta_rad.to_degrees(),
        }),
    }
}

/// The position and heading parts of a summary's NEES, as printed after the whole pose's.
fn parts(s: &Summary) -> String {
    match (s.nees_position, s.nees_heading) {
        (Some(p), Some(h)) => format!(
            "; position NEES {:.2} (ideal 2, {}), heading NEES {:.2} (ideal 1, {})",
            p.mean, p.verdict, h.mean, h.verdict
        ),
        _ => String::new(),
    }
}

/// The per-pose errors CSV.
pub fn errors_csv(index: Index, e: &Evaluation) -> Vec<u8> {
    let (lo, hi) = e.team.nees.map_or((f64::NAN, f64::NAN), |n| n.pose_bounds);
    let mut out = format!(
        "{},robot,distance_m,dx_m,dy_m,dtheta_deg,position_error_m,sigma_position_m,sigma_theta_deg,nees,nees_inside,nees_position,nees_heading\n",
        index.column()
    );
    let opt = |v: Option<f64>| v.map(number).unwrap_or_default();
    for p in &e.errors {
        let t = if index == Index::Step {
            format!("{}", p.t)
        } else {
            number(p.t)
        };
        out.push_str(&format!(
            "{t},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            p.robot,
            number(p.distance_m),
            number(p.dx_m),
            number(p.dy_m),
            number(p.dtheta_rad.to_degrees()),
            number(p.position_m),
            opt(p.sigma_position_m),
            opt(p.sigma_theta_rad.map(f64::to_degrees)),
            opt(p.nees),
            p.nees
                .map(|v| u8::from(v >= lo && v <= hi).to_string())
                .unwrap_or_default(),
            opt(p.nees_position),
            opt(p.nees_heading),
        ));
    }
    out.into_bytes()
}

/// The figure: error against distance with 3σ, NEES with bounds, the paths with 2σ ellipses.
pub fn figure(title: &str, index: Index, e: &Evaluation) -> Result<String> {
    let mut err = Vec::new();
    let mut nees = Vec::new();
    let mut map = Vec::new();
    let robots: Vec<u32> = e.robots.iter().map(|r| r.robot).collect();
    let n_ell = e.errors.iter().filter(|p| p.covariance.is_some()).count();
    let every = n_ell.div_ceil(150).max(1);
    for &r in &robots {
        let mine: Vec<_> = e.errors.iter().filter(|p| p.robot == r).collect();
        err.push(plot::Series {
            name: format!("robot {r} error"),
            points: mine.iter().map(|p| (p.distance_m, p.position_m)).collect(),
        });
        let env: Vec<(f64, f64)> = mine
            .iter()
            .filter_map(|p| p.sigma_position_m.map(|s| (p.distance_m, 3.0 * s)))
            .collect();
        if !env.is_empty() {
            err.push(plot::Series {
                name: format!("robot {r} 3σ"),
                points: env,
            });
        }
        let nv: Vec<(f64, f64)> = mine
            .iter()
            .filter_map(|p| p.nees.map(|v| (p.t, v)))
            .collect();
        if !nv.is_empty() {
            nees.push(plot::Series {
                name: format!("robot {r}"),
                points: nv,
            });
        }
        map.push(plot::Series {
            name: format!("robot {r} truth"),
            points: mine.iter().map(|p| (p.truth.x, p.truth.y)).collect(),
        });
        map.push(plot::Series {
            name: format!("robot {r} estimate"),
            points: mine.iter().map(|p| (p.estimate.x, p.estimate.y)).collect(),
        });
    }
    let mut panels = vec![plot::Panel::lines(
        "position error against distance travelled",
        "distance travelled (m)",
        "position error (m)",
        err,
    )];
    if let Some(n) = e.team.nees {
        let (lo, hi) = n.pose_bounds;
        let x: Vec<f64> = e.errors.iter().map(|p| p.t).collect();
        let (x0, x1) = (
            x.iter().copied().fold(f64::INFINITY, f64::min),
            x.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        let pct = 100.0 * n.confidence;
        nees.push(plot::Series {
            name: format!("{pct:.0} % upper bound (χ²(3))"),
            points: vec![(x0, hi), (x1, hi)],
        });
        nees.push(plot::Series {
            name: format!("{pct:.0} % lower bound"),
            points: vec![(x0, lo), (x1, lo)],
        });
        let mut p = plot::Panel::lines(
            &format!(
                "NEES: mean {:.2} ({}), {:.0} % of poses inside the bounds",
                n.mean,
                n.verdict,
                100.0 * n.fraction_inside,
            ),
            match index {
                Index::Step => "step",
                _ => "time (s)",
            },
            "NEES",
            nees,
        );
        p.y_limits = Some((0.0, 3.0 * hi));
        panels.push(p);
    }
    let mut m = plot::Panel::lines(
        "paths, true and estimated, with 2σ ellipses",
        "x (m)",
        "y (m)",
        map,
    );
    m.equal_aspect = true;
    m.outlines = e
        .errors
        .iter()
        .filter_map(|p| p.covariance.map(|c| (p, c)))
        .step_by(every)
        .map(|(p, c)| plot::Outline {
            name: "2σ ellipse".into(),
            points: Ellipse::from_covariance(&c).outline((p.estimate.x, p.estimate.y), 2.0, 48),
            filled: false,
        })
        .collect();
    panels.push(m);
    Ok(plot::render_panels(title, &panels)?)
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let mut out = Outputs::new(&[&args.truth, &args.estimate]);
    let errors_slot = out.declare_opt("--out", args.out.as_deref())?;
    let json_slot = out.declare_opt("--json", args.json.as_deref())?;
    let plot_slot = out.declare_opt("--plot", args.plot.as_deref())?;
    if !(args.max_dt_s.is_finite() && args.max_dt_s >= 0.0) {
        return Err(input_err(format!(
            "--max-dt-s {}: must be finite and ≥ 0",
            args.max_dt_s
        )));
    }
    if let Some(w) = args.rpe_window_m
        && !(w.is_finite() && w > 0.0)
    {
        return Err(input_err(format!("--rpe-window-m {w}: must be positive")));
    }
    if !(args.confidence > 0.0 && args.confidence < 1.0) {
        return Err(input_err(format!(
            "--confidence {}: a probability strictly between 0 and 1 (e.g. 0.95)",
            args.confidence
        )));
    }
    let truth = load(&args.truth, args.robot)?;
    let est = load(&args.estimate, args.robot)?;
    let index = match (truth.index, est.index) {
        (Index::Step, Index::Time) | (Index::Time, Index::Step) => {
            return Err(input_err(format!(
                "{} is indexed by {} and {} by {}: both need steps or both times",
                args.truth.display(),
                truth.index.column(),
                args.estimate.display(),
                est.index.column()
            )));
        }
        (Index::Step, _) | (_, Index::Step) => Index::Step,
        (Index::Time, _) | (_, Index::Time) => Index::Time,
        _ => Index::Stamp,
    };
    // Steps match exactly; times within the tolerance.
    let max_dt = if index == Index::Step {
        0.0
    } else {
        args.max_dt_s
    };
    let o = Options {
        max_dt_s: max_dt,
        rpe_window_m: args.rpe_window_m,
        align: args.align == Align::Se2,
        confidence: args.confidence,
    };
    let e = twobot_eval::evaluate(&truth.trajectories, &est.trajectories, &o).map_err(|e| {
        input_err(format!(
            "{} against {}: {e}",
            args.estimate.display(),
            args.truth.display()
        ))
    })?;
    for r in &e.robots {
        let p = &r.summary.position_m;
        eprintln!(
            "twobot evaluate: robot {}: {} poses ({} unmatched), {:.2} m travelled; position error RMSE {:.4} m, mean {:.4}, median {:.4}, max {:.4}; heading RMSE {:.3}°{}{}",
            r.robot,
            r.summary.matched,
            r.unmatched,
            r.distance_m,
            p.rmse,
            p.mean,
            p.median,
            p.max,
            r.summary.heading_rad.rmse.to_degrees(),
            r.final_error_pct_of_distance
                .map(|v| format!("; final {v:.2} % of distance"))
                .unwrap_or_default(),
            r.summary
                .nees
                .map(|n| format!("; NEES {:.2} ({})", n.mean, n.verdict))
                .unwrap_or_default(),
        );
    }
    let t = &e.team;
    eprintln!(
        "twobot evaluate: team: {} poses; position error RMSE {:.4} m, max {:.4} m; heading RMSE {:.3}°{}",
        t.matched,
        t.position_m.rmse,
        t.position_m.max,
        t.heading_rad.rmse.to_degrees(),
        t.nees
            .map(|n| format!(
                "; NEES mean {:.2} (bounds {:.2}-{:.2} for {} poses: {}), {:.0} % of poses inside {:.3}-{:.3}",
                n.mean,
                n.mean_bounds.0,
                n.mean_bounds.1,
                n.n,
                n.verdict,
                100.0 * n.fraction_inside,
                n.pose_bounds.0,
                n.pose_bounds.1
            ) + &parts(t))
            .unwrap_or_else(|| "; no covariances, no NEES".into())
    );
    out.set_opt(errors_slot, || Ok(errors_csv(index, &e)))?;
    out.set_opt(json_slot, || {
        Ok(serde_json::to_vec_pretty(&report(args, index, max_dt, &e))?)
    })?;
    out.set_opt(plot_slot, || {
        let title = format!(
            "twobot evaluate: {} against {}",
            args.estimate.display(),
            args.truth.display()
        );
        Ok(figure(&title, index, &e)?.into_bytes())
    })?;
    out.commit()
}
