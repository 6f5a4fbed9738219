//! `twobot mrclam DATASET_DIR`: a UTIAS MRCLAM dataset's raw logs fused (twobot-fuse) in the
//! configurations a user compares, each evaluated against the Vicon truth (twobot-eval), and
//! the thesis' single steps on the mutual pairs; a report folder.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use serde::Serialize;
use twobot_eval::Trajectory;
use twobot_fuse::odometry::VelocityNoise;
use twobot_mrclam::{
    BuildOptions, Dataset, MrclamError, RangeCorrection, Report, RunOptions, Sensors,
};

use crate::common;
use crate::evaluate_cmd::SummaryOut;
use crate::io::input_err;
use crate::output::Outputs;
use crate::pose_csv::{PoseCsv, number};

/// Arguments of `twobot mrclam`.
/// `--velocity-sigma` as given (checked where it is used, with the flag named); its default is
/// twobot-mrclam's velocity-command noise.
/// `--estimate-speed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SpeedArg {
    /// The commands' speeds as given.
    None,
    /// One scale for the whole team.
    Team,
    /// One scale per robot.
    Robot,
}

#[derive(Debug, Clone)]
pub struct VelocitySigma(String);

impl Default for VelocitySigma {
    fn default() -> Self {
        Self(format!(
            "{},{}",
            twobot_mrclam::VELOCITY_SIGMA_V_M,
            twobot_mrclam::VELOCITY_SIGMA_W_DEG
        ))
    }
}

impl std::fmt::Display for VelocitySigma {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::str::FromStr for VelocitySigma {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(Self(s.to_owned()))
    }
}

#[derive(clap::Args)]
pub struct Args {
    /// The dataset folder as downloaded (Barcodes.dat, Landmark_Groundtruth.dat,
    /// RobotN_Odometry.dat, RobotN_Measurement.dat, RobotN_Groundtruth.dat).
    pub dataset: PathBuf,
    /// Report folder: report.md, report.json, team_error.svg, nees.svg, path_robotN.svg,
    /// truth.csv and one poses CSV per configuration (for `twobot evaluate`).
    #[arg(long, short, value_name = "DIR", default_value = "mrclam-report")]
    pub out: PathBuf,
    /// Write into a non-empty --out folder, replacing the files an earlier run wrote there.
    #[arg(long)]
    pub force: bool,
    /// Also the configurations with the landmark readings.
    #[arg(long)]
    pub landmarks: bool,
    /// Window start, s after the first time every robot has ground truth.
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    pub start: f64,
    /// Window length, s (default: to the end of the log).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Range error as a fraction of range (the default: measured on MRCLAM).
    #[arg(long, default_value_t = twobot_mrclam::MEASURED_RANGE_FRACTION, value_name = "F")]
    pub sigma_d: f64,
    /// Bearing error, degrees (the default: measured on MRCLAM).
    #[arg(long, default_value_t = twobot_mrclam::MEASURED_BEARING_DEG, value_name = "DEG")]
    pub sigma_alpha_deg: f64,
    /// The bearing error's near-range part, m: a reading at range r has bearing σ
    /// √(σ_α² + (M / r)²) (0: σ_α at every range; the report measures it).
    #[arg(long, default_value_t = 0.0, value_name = "M")]
    pub bearing_offset: f64,
    /// Take the range readings as depths along the camera's axis: each range is the reading
    /// divided by cos(bearing) (the report's calibration shows why).
    #[arg(long)]
    pub range_depth: bool,
    /// Scales of the range readings, `ROBOTS,LANDMARKS`: each reading is divided by its
    /// subject's (the report measures them against the truth).
    #[arg(long, value_name = "R,L")]
    pub range_scale: Option<String>,
    /// Velocity-command noise, `V_M_PER_SQRT_S,W_DEG_PER_SQRT_S`.
    #[arg(long, default_value_t = VelocitySigma::default(), value_name = "V,W_DEG")]
    pub velocity_sigma: VelocitySigma,
    /// Slip of the robots, m/√s: horizontal motion the commands cannot make, in every
    /// direction (the default: measured on MRCLAM; the report measures it against the truth).
    #[arg(long, default_value_t = twobot_mrclam::VELOCITY_SIGMA_SLIP_M, value_name = "M")]
    pub slip_sigma: f64,
    /// Camera time-stamp lag, s (a reading stamped t was taken at t − lag); the report
    /// measures it against the truth.
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "S",
        allow_hyphen_values = true
    )]
    pub lag: f64,
    /// Delay with which the robots follow their velocity commands, s (a command stamped t
    /// moves the robot from t + S; the default: measured on MRCLAM; the report measures it
    /// against the truth).
    #[arg(long, default_value_t = twobot_mrclam::COMMAND_LAG_S, value_name = "S")]
    pub command_lag: f64,
    /// Turn-rate offset added to every moving command, °/s (the report measures the commands
    /// against the truth).
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "DEG_S",
        allow_hyphen_values = true
    )]
    pub turn_offset_deg_s: f64,
    /// Speed the robots drive at per commanded unit (every command's speed is multiplied by
    /// it; the report measures the commands against the truth).
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR")]
    pub speed_scale: f64,
    /// Range readings of one subject by one robot within this many seconds share their
    /// information (each range σ × √n, n the readings of that subject within ± half of it;
    /// the report measures how long range errors last); 0: independent.
    #[arg(long, default_value_t = 3.0, value_name = "S")]
    pub burst: f64,
    /// The σ's of the errors that last (range, speed, slip) times this: errors correlated
    /// across readings and time carry less information than independent ones (the bearing and
    /// turn-rate σ's stay); 1.87 is what the first half of dataset 6 asks for, and the second
    /// half bears it out (docs/mrclam.md). The thesis' single steps keep the σ's as given.
    #[arg(long, default_value_t = 1.0, value_name = "K")]
    pub sigma_inflation: f64,
    /// Each reading's range σ of its measured range, fixed (otherwise the σ fraction of the
    /// range the poses predict: a σ of the measured range trusts short readings more and
    /// makes the covariance too small where the range error is large; docs/mrclam.md).
    #[arg(long)]
    pub range_sigma_of_measured: bool,
    /// What the smoother estimates of the commands' speed scale with the poses: one for the
    /// whole team, one per robot, or none.
    #[arg(long, value_enum, default_value_t = SpeedArg::Team, value_name = "WHAT")]
    pub estimate_speed: SpeedArg,
    /// Robust kernel on the readings: none, huber:K or cauchy:K.
    #[arg(long, default_value = "huber:1.345", value_name = "KERNEL")]
    pub robust: String,
    /// χ² gate probability for the readings (`none` to keep them all).
    #[arg(long, default_value = "0.999", value_name = "P")]
    pub gate: String,
    /// Every robot gets an estimated pose this often (the evaluation points), s.
    #[arg(long, default_value_t = 0.5, value_name = "S")]
    pub node_period: f64,
    /// The filter keeps this many steps in its window.
    #[arg(long, default_value_t = 5, value_name = "STEPS")]
    pub lag_steps: usize,
    /// Mutual pairs: B's reading of A within this many seconds of A's reading of B.
    #[arg(long, default_value_t = 0.05, value_name = "S")]
    pub pair_dt: f64,
    /// Also run this many model worlds made from the log's truth, in which the sensor model
    /// holds exactly, and set each configuration's mean NEES against their 95 % range: the
    /// test of the covariance for one log, whose errors along its trajectories are not
    /// independent (0: none; at least 2, at most 1000; each world costs about one run).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub worlds: usize,
    /// World k (from 0) is made with seed `S + k`.
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub world_seed: u64,
    /// Also find the σ inflation this log asks for (with --landmarks): the factor at which
    /// the landmark smoother's position NEES is 2, a few more runs of the landmark
    /// configuration (the value to give logs of these robots that have no truth).
    #[arg(long)]
    pub fit_inflation: bool,
    /// The robot whose path is drawn (default: the first).
    #[arg(long, value_name = "N")]
    pub plot_robot: Option<u32>,
}

/// The files `twobot mrclam` writes in its folder.
fn owned(rel: &Path) -> bool {
    let Some(name) = rel.to_str() else {
        return false;
    };
    matches!(
        name,
        "report.md" | "report.json" | "team_error.svg" | "nees.svg" | "truth.csv"
    ) || (name.starts_with("path_robot") && name.ends_with(".svg"))
        || (name.starts_with("poses_") && name.ends_with(".csv"))
}

fn mrclam_err(e: MrclamError) -> anyhow::Error {
    match e {
        MrclamError::Fuse(f) => anyhow::anyhow!("fusion failed: {f}"),
        other => input_err(other.to_string()),
    }
}

#[derive(Serialize)]
struct ConfigOut {
    configuration: &'static str,
    sources: &'static str,
    mode: &'static str,
    readings: usize,
    gated: usize,
    unconverged_filter_steps: usize,
    iterations: usize,
    /// `(robot, s)` the smoother estimated (empty when it did not).
    speed_scales: Vec<(u32, f64)>,
    team: SummaryOut,
    robots: Vec<(u32, SummaryOut)>,
    seconds: f64,
    /// The smoother's fit to its measurements (absent for a filter).
    #[serde(skip_serializing_if = "Option::is_none")]
    fit: Option<FitOut>,
}

/// One kind of measurement's fit: `[n, mean χ² per scalar, median χ² over χ²(dim)'s]`.
type KindOut = Option<(usize, f64, f64)>;

#[derive(Serialize)]
struct FitOut {
    odometry: KindOut,
    robot_to_robot: KindOut,
    landmarks: KindOut,
    chi2_per_dof: f64,
}

impl FitOut {
    fn of(f: &twobot_mrclam::Fit) -> Self {
        let k =
            |k: Option<twobot_mrclam::KindFit>| k.map(|k| (k.n, k.mean_per_dim, k.median_ratio));
        Self {
            odometry: k(f.odometry),
            robot_to_robot: k(f.robots),
            landmarks: k(f.landmarks),
            chi2_per_dof: f.chi2_per_dof,
        }
    }
}

#[derive(Serialize)]
struct PairsOut {
    pairs: usize,
    pair_dt_s: f64,
    rows: Vec<SingleOut>,
}

#[derive(Serialize)]
struct SingleOut {
    averaged_range: bool,
    model: String,
    sigma_d: f64,
    sigma_alpha_deg: f64,
    n: usize,
    position_mean_m: f64,
    position_median_m: f64,
    position_rms_m: f64,
    position_p95_m: f64,
    heading_std_deg: f64,
    nees_position: f64,
    inside_68: f64,
    inside_95: f64,
}

/// The σ inflation a log asks for.
#[derive(Serialize)]
struct InflationFitOut {
    /// The factor on the lasting σ's.
    factor: f64,
    /// The landmark smoother's mean position NEES with it (ideal 2).
    position_nees: f64,
    /// Runs of the landmark configuration the fit made.
    runs: usize,
}

#[derive(Serialize)]
struct ReportOut {
    dataset: String,
    robots: Vec<u32>,
    window_s: [f64; 2],
    unknown_barcodes: usize,
    warnings: Vec<String>,
    configurations: Vec<ConfigOut>,
    single_steps: PairsOut,
    lag_estimate_s: Option<f64>,
    /// The lasting σ's of the fusion (range, speed, slip) multiplied by this
    /// (`--sigma-inflation`).
    sigma_inflation: f64,
    /// The inflation this log asks for (`--fit-inflation`).
    #[serde(skip_serializing_if = "Option::is_none")]
    sigma_inflation_fit: Option<InflationFitOut>,
    /// The model worlds (`--worlds`).
    #[serde(skip_serializing_if = "Option::is_none")]
    worlds: Option<WorldsOut>,
    load_s: f64,
}

#[derive(Serialize)]
struct WorldsOut {
    n: usize,
    seed: u64,
    configurations: Vec<WorldOut>,
}

#[derive(Serialize)]
struct WorldOut {
    sources: &'static str,
    mode: &'static str,
    log_nees: f64,
    median: f64,
    range: [f64; 2],
    verdict: twobot_eval::Verdict,
    nees: Vec<f64>,
}

impl WorldsOut {
    fn of(w: &twobot_mrclam::Worlds) -> Self {
        Self {
            n: w.n,
            seed: w.seed,
            configurations: w
                .configurations
                .iter()
                .map(|c| WorldOut {
                    sources: c.sources.name(),
                    mode: c.mode.name(),
                    log_nees: c.log_nees,
                    median: c.median,
                    range: [c.range.0, c.range.1],
                    verdict: c.verdict,
                    nees: c.nees.clone(),
                })
                .collect(),
        }
    }
}

/// Poses at the nodes as a poses CSV (`t_s` relative to nothing: Unix seconds).
fn poses_csv(estimates: &[Trajectory]) -> Vec<u8> {
    let mut rows = PoseCsv::new("t_s");
    let mut all: Vec<(f64, u32, &twobot_eval::Sample)> = estimates
        .iter()
        .flat_map(|t| t.samples().iter().map(move |s| (s.t, t.robot(), s)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (t, r, s) in all {
        rows.push_stamped(number(t), t, r, &s.pose, s.covariance.as_ref());
    }
    rows.bytes()
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let mut out = Outputs::new::<&Path>(&[]);
    let dir = out.declare_dir("--out", &args.out, args.force, owned)?;
    let kernel = crate::fuse_cmd::parse_kernel(&args.robust)?;
    let gate = match args.gate.as_str() {
        "none" => None,
        g => Some(
            g.parse::<f64>()
                .ok()
                .filter(|p| *p > 0.0 && *p < 1.0)
                .ok_or_else(|| {
                    input_err(format!(
                        "--gate {g}: a probability between 0 and 1 (e.g. 0.999) or none"
                    ))
                })?,
        ),
    };
    let v = common::positive_numbers("--velocity-sigma", &args.velocity_sigma.0, 2)?;
    for (flag, x) in [
        ("--sigma-d", args.sigma_d),
        ("--sigma-alpha-deg", args.sigma_alpha_deg),
        ("--node-period", args.node_period),
        ("--slip-sigma", args.slip_sigma),
        ("--sigma-inflation", args.sigma_inflation),
    ] {
        if !(x.is_finite() && x > 0.0) {
            return Err(input_err(format!("{flag} {x}: must be positive")));
        }
    }
    if args.fit_inflation && !args.landmarks {
        return Err(input_err(
            "--fit-inflation needs --landmarks: the fit sets the landmark smoother's position NEES to 2",
        ));
    }
    if args.worlds != 0 {
        twobot_mrclam::check_worlds(args.worlds)
            .map_err(|e| input_err(format!("--worlds {}: {e} (or 0: none)", args.worlds)))?;
    }
    let scales = match &args.range_scale {
        Some(text) => common::positive_numbers("--range-scale", text, 2)?,
        None => vec![1.0, 1.0],
    };
    let correction = RangeCorrection {
        depth: args.range_depth,
        robot_scale: scales[0],
        landmark_scale: scales[1],
    };
    let t = Instant::now();
    let raw = Dataset::load(&args.dataset).map_err(mrclam_err)?;
    let load_s = t.elapsed().as_secs_f64();
    // A copy only when a correction changes the readings.
    let corrected = if correction.is_identity() {
        None
    } else {
        Some(raw.with_range_correction(&correction).map_err(mrclam_err)?)
    };
    let (ds, dropped) = corrected.as_ref().map_or((&raw, 0), |(d, n)| (d, *n));
    if dropped > 0 {
        eprintln!(
            "twobot mrclam: {dropped} readings beyond ±{:.0}° set aside (--range-depth)",
            twobot_mrclam::MAX_DEPTH_BEARING_RAD.to_degrees()
        );
    }
    for w in &ds.warnings {
        eprintln!("twobot mrclam: warning: {w}");
    }
    let unknown: usize = ds.unknown_barcodes.values().sum();
    if unknown > 0 {
        eprintln!(
            "twobot mrclam: {unknown} readings of barcodes not in Barcodes.dat ({}) set aside",
            ds.unknown_barcodes
                .iter()
                .map(|(b, n)| format!("{b}: {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let rec = RunOptions::recommended();
    let o = RunOptions {
        build: BuildOptions {
            landmarks: args.landmarks,
            start_s: args.start,
            duration_s: args.duration,
            node_period_s: args.node_period,
            sensors: Sensors {
                range_fraction: args.sigma_d,
                bearing_rad: args.sigma_alpha_deg.to_radians(),
                bearing_offset_m: args.bearing_offset,
                velocity: VelocityNoise {
                    sigma_v: v[0],
                    sigma_w: v[1].to_radians(),
                    sigma_slip: args.slip_sigma,
                },
                ..rec.build.sensors
            },
            reading_lag_s: args.lag,
            turn_offset_rad_s: args.turn_offset_deg_s.to_radians(),
            command_lag_s: args.command_lag,
            speed_scale: args.speed_scale,
            burst_s: args.burst,
            sigma_inflation: args.sigma_inflation,
            range_sigma_of_measured: args.range_sigma_of_measured,
            ..rec.build
        },
        landmarks: args.landmarks,
        kernel,
        gate,
        lag_steps: args.lag_steps,
        speed: match args.estimate_speed {
            SpeedArg::None => twobot_mrclam::SpeedEstimate::Off,
            SpeedArg::Team => twobot_mrclam::SpeedEstimate::Team,
            SpeedArg::Robot => twobot_mrclam::SpeedEstimate::PerRobot,
        },
        ..rec
    };
    let window = twobot_mrclam::build(ds, &o.build)
        .map_err(mrclam_err)?
        .window;
    let n_configs = if args.landmarks { 5 } else { 3 };
    let bar = indicatif::ProgressBar::new(n_configs);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} {msg} [{pos}/{len} configurations, {elapsed}]",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    bar.set_message("fusing");
    let results = twobot_mrclam::run(ds, &o, |label| {
        bar.inc(1);
        bar.set_message(format!("{label} done"));
    })
    .map_err(mrclam_err)?;
    bar.finish_and_clear();
    let inflation = if args.fit_inflation {
        let bar = indicatif::ProgressBar::new_spinner();
        bar.set_message("fitting the σ inflation");
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        let fit = twobot_mrclam::fit_inflation(ds, &o, &results).map_err(mrclam_err)?;
        bar.finish_and_clear();
        Some(fit)
    } else {
        None
    };
    let worlds = if args.worlds == 0 {
        None
    } else {
        let bar = indicatif::ProgressBar::new(args.worlds as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} model worlds [{bar:30}] {pos}/{len} ({elapsed}, {eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        let w = twobot_mrclam::worlds(ds, &o, &results, args.worlds, args.world_seed, |k| {
            bar.set_position(k as u64)
        })
        .map_err(mrclam_err)?;
        bar.finish_and_clear();
        Some(w)
    };
    let pairs = twobot_mrclam::mutual_pairs(ds, args.pair_dt, 0.05).map_err(mrclam_err)?;
    let single = if pairs.is_empty() {
        Vec::new()
    } else {
        twobot_mrclam::single_step_table(
            &pairs,
            &[
                ("thesis experiment", 0.01, 0.3f64.to_radians()),
                (
                    "given (flags)",
                    args.sigma_d,
                    args.sigma_alpha_deg.to_radians(),
                ),
            ],
        )
        .map_err(mrclam_err)?
    };
    // Of the readings as logged, whatever the correction (its figures are what the flags take).
    let calibration = twobot_mrclam::calibrate(&raw);
    let report = Report {
        dataset: ds,
        options: &o,
        window_s: (window.0 - ds.span().0, window.1 - window.0),
        results: &results,
        pairs: (pairs.len(), args.pair_dt),
        single: &single,
        calibration: calibration.clone(),
        range: correction,
        inflation,
    };
    let mut md = format!(
        "# twobot mrclam {}\n\nLeung, Halpern, Barfoot, Liu, \"The UTIAS multi-robot cooperative localization and mapping dataset\", IJRR 30(8), 2011. Load {load_s:.2} s.\n\n",
        args.dataset.display()
    );
    md.push_str(&twobot_mrclam::markdown(&report, true));
    if let Some(w) = &worlds {
        md.push_str(&twobot_mrclam::worlds_markdown(w));
    }
    for c in &results {
        let t = &c.evaluation.team;
        eprintln!(
            "twobot mrclam: {:<40} {:<8} team RMSE {:.3} m, max {:.3} m, heading {:.2}°, NEES {} ({}{}), {} gated, {:.0} ms",
            c.sources.describe(),
            c.mode.name(),
            t.position_m.rmse,
            t.position_m.max,
            t.heading_rad.rmse.to_degrees(),
            t.nees.map_or("—".into(), |n| format!("{:.2}", n.mean)),
            t.nees.map_or("—".into(), |n| n.verdict.to_string()),
            match (t.nees_position, t.nees_heading) {
                (Some(p), Some(h)) => format!("; position {:.2}, heading {:.2}", p.mean, h.mean),
                _ => String::new(),
            },
            c.gated,
            1e3 * (c.timings.build_s
                + c.timings.filter_s
                + c.timings.smoother_s
                + c.timings.evaluate_s),
        );
    }
    if let Some(s) = single
        .iter()
        .find(|r| !r.averaged_range && r.model.starts_with("given"))
    {
        eprintln!(
            "twobot mrclam: thesis single steps on {} mutual pairs: mean position error {:.3} m, NEES {:.2}",
            s.stats.n, s.stats.position_mean_m, s.stats.nees_position
        );
    }
    if let Some(w) = &worlds {
        for c in &w.configurations {
            eprintln!(
                "twobot mrclam: {:<40} {:<8} NEES {:.2} against {} model worlds' {:.2}-{:.2} (median {:.2}): {}",
                c.sources.describe(),
                c.mode.name(),
                c.log_nees,
                w.n,
                c.range.0,
                c.range.1,
                c.median,
                c.verdict
            );
        }
    }
    if let Some(fit) = &inflation {
        eprintln!(
            "twobot mrclam: σ inflation this log asks for: {:.3} (--sigma-inflation; landmark smoother's position NEES {:.3} with it, {} runs; for logs of these robots without truth)",
            fit.factor, fit.position_nees, fit.runs
        );
    }
    let json = ReportOut {
        dataset: args.dataset.display().to_string(),
        robots: ds.robots.iter().map(|r| r.id).collect(),
        window_s: [report.window_s.0, report.window_s.0 + report.window_s.1],
        unknown_barcodes: unknown,
        warnings: ds.warnings.clone(),
        configurations: results
            .iter()
            .map(|c| ConfigOut {
                configuration: c.sources.describe(),
                sources: c.sources.name(),
                mode: c.mode.name(),
                readings: c.readings,
                gated: c.gated,
                unconverged_filter_steps: c.unconverged_steps,
                iterations: c.iterations,
                speed_scales: c.speed_scales.0.clone(),
                team: SummaryOut::of(&c.evaluation.team),
                robots: c
                    .evaluation
                    .robots
                    .iter()
                    .map(|r| (r.robot, SummaryOut::of(&r.summary)))
                    .collect(),
                fit: c.fit.as_ref().map(FitOut::of),
                seconds: c.timings.build_s
                    + c.timings.filter_s
                    + c.timings.smoother_s
                    + c.timings.evaluate_s,
            })
            .collect(),
        single_steps: PairsOut {
            pairs: pairs.len(),
            pair_dt_s: args.pair_dt,
            rows: single
                .iter()
                .map(|r| SingleOut {
                    averaged_range: r.averaged_range,
                    model: r.model.clone(),
                    sigma_d: r.sigma_d,
                    sigma_alpha_deg: r.sigma_alpha_rad.to_degrees(),
                    n: r.stats.n,
                    position_mean_m: r.stats.position_mean_m,
                    position_median_m: r.stats.position_median_m,
                    position_rms_m: r.stats.position_rms_m,
                    position_p95_m: r.stats.position_p95_m,
                    heading_std_deg: r.stats.heading_std_rad.to_degrees(),
                    nees_position: r.stats.nees_position,
                    inside_68: r.stats.inside_68,
                    inside_95: r.stats.inside_95,
                })
                .collect(),
        },
        lag_estimate_s: calibration.as_ref().map(|c| c.lag_s),
        sigma_inflation: args.sigma_inflation,
        sigma_inflation_fit: inflation.as_ref().map(|f| InflationFitOut {
            factor: f.factor,
            position_nees: f.position_nees,
            runs: f.runs,
        }),
        worlds: worlds.as_ref().map(WorldsOut::of),
        load_s,
    };
    let robot = args
        .plot_robot
        .unwrap_or_else(|| ds.robots.first().map_or(1, |r| r.id));
    let truth = ds.robot(robot).ok_or_else(|| {
        input_err(format!(
            "--plot-robot {robot}: no such robot in the dataset"
        ))
    })?;
    // The truth over the window only, for the path figure.
    let window_truth = Trajectory::new(
        robot,
        truth
            .truth
            .samples()
            .iter()
            .filter(|s| s.t >= window.0 && s.t <= window.1)
            .copied()
            .collect(),
    )
    .map_err(|e| input_err(e.to_string()))?;
    let (team_svg, nees_svg, path_svg) =
        twobot_mrclam::figures(&results, window.0, robot, &window_truth)?;
    out.add_in_dir(&dir, Path::new("report.md"), md.into_bytes())?;
    out.add_in_dir(
        &dir,
        Path::new("report.json"),
        serde_json::to_vec_pretty(&json)?,
    )?;
    out.add_in_dir(&dir, Path::new("team_error.svg"), team_svg.into_bytes())?;
    out.add_in_dir(&dir, Path::new("nees.svg"), nees_svg.into_bytes())?;
    out.add_in_dir(
        &dir,
        Path::new(&format!("path_robot{robot}.svg")),
        path_svg.into_bytes(),
    )?;
    // Truth at the nodes, and each configuration's poses there, for `twobot evaluate`.
    if let Some(first) = results.first() {
        let truth_at: Vec<Trajectory> = first
            .evaluation
            .robots
            .iter()
            .filter_map(|r| {
                let samples: Vec<twobot_eval::Sample> = first
                    .evaluation
                    .errors
                    .iter()
                    .filter(|e| e.robot == r.robot)
                    .map(|e| twobot_eval::Sample::new(e.t, e.truth))
                    .collect();
                Trajectory::new(r.robot, samples).ok()
            })
            .collect();
        out.add_in_dir(&dir, Path::new("truth.csv"), poses_csv(&truth_at))?;
    }
    for c in &results {
        out.add_in_dir(
            &dir,
            Path::new(&format!("poses_{}_{}.csv", c.sources.name(), c.mode.name())),
            poses_csv(&c.estimates),
        )?;
    }
    out.clear_stale(&dir);
    out.commit()
}
