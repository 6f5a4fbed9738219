//! `twobot path`: the thesis' path families as pose and step files.

use std::path::{Path as FsPath, PathBuf};

use anyhow::Result;
use clap::builder::TypedValueParser as _;
use serde::Serialize;
use twobot_mc::{Advance, Path, PathSpec, Shape, TeamPath};

use crate::io::{Table, csv_bytes, input_err};
use crate::output::Outputs;
use crate::pose_csv::{Format, PoseCsv, PoseOutput};
use twobot_plot as plot;

/// Arguments of `twobot path`.
#[derive(clap::Args)]
pub struct Args {
    /// Reference curve: straight (along +y), s (two semicircles along +x), square (closed loop).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(["straight", "s", "square"])
        .try_map(|v| v.parse::<Shape>()))]
    pub shape: Shape,
    /// Advancing pattern: parallel, alternating, following (rear robot moves first) or
    /// following-lead-first.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(
        ["parallel", "alternating", "following", "following-lead-first"])
        .try_map(|v| v.parse::<Advance>()))]
    pub advance: Advance,
    /// Number of steps (two robots alternate, robot 2 first; more take turns from the rear).
    #[arg(long, default_value_t = 25)]
    pub steps: usize,
    /// Robots in the formation (2 to 8; more than 2 leapfrog on parallel lanes).
    #[arg(long, default_value_t = 2)]
    pub robots: usize,
    /// Arc length of the reference curve covered, m (the system advances length/steps per step).
    #[arg(long, default_value_t = 200.0)]
    pub length: f64,
    /// Lane spacing (parallel, alternating; default 6 m) or closed-up gap (following; default
    /// 2 m), m.
    #[arg(long)]
    pub spacing: Option<f64>,
    /// Output poses CSV `step,robot,x_m,y_m,theta_deg` (default: standard output); with
    /// `--format tum` the prefix of `PREFIX_robotN.tum` (timestamps: the step).
    #[arg(long, short, value_name = "POSES.csv|PREFIX")]
    pub out: Option<PathBuf>,
    /// Poses as one CSV or as TUM files (one per robot, e.g. for evo).
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Also write the noise-free measurements as a steps CSV for `twobot localize`.
    #[arg(long, value_name = "STEPS.csv")]
    pub steps_out: Option<PathBuf>,
    /// Also write the noise-free measurements in `twobot fuse`'s step form: at each step every
    /// stationary robot's range and bearing to the mover, and the mover's bearing back.
    #[arg(long, value_name = "MEAS.csv")]
    pub measurements_out: Option<PathBuf>,
    /// With --measurements-out: the mover measures the range back too.
    #[arg(long)]
    pub mover_range: bool,
    /// Also write the movers' noise-free odometry (`twobot fuse --odometry`, step form).
    #[arg(long, value_name = "ODO.csv")]
    pub odometry_out: Option<PathBuf>,
    /// Also draw the robots' paths to an SVG file.
    #[arg(long, value_name = "FIG.svg")]
    pub plot: Option<PathBuf>,
}

#[derive(Serialize)]
struct StepRow {
    step: usize,
    mover: u8,
    r_m: f64,
    alpha_s_deg: f64,
    alpha_t_deg: f64,
}

/// Every robot's pose at step 0 and the mover's after each step.
pub fn team_rows(team: &TeamPath) -> PoseCsv {
    let mut rows = PoseCsv::new("step");
    let mut add = |step: usize, robot: usize, p: &twobot_geom::Se2| {
        rows.push_stamped(step.to_string(), step as f64, robot as u32, p, None);
    };
    for (k, p) in team.initial.iter().enumerate() {
        add(0, k + 1, p);
    }
    for (k, (m, p)) in team.steps.iter().enumerate() {
        add(k + 1, *m, p);
    }
    rows
}

/// Each robot's positions, initial pose first.
fn team_tracks(team: &TeamPath) -> Vec<Vec<(f64, f64)>> {
    let mut tracks: Vec<Vec<(f64, f64)>> = team.initial.iter().map(|p| vec![(p.x, p.y)]).collect();
    for (m, p) in &team.steps {
        tracks[m - 1].push((p.x, p.y));
    }
    tracks
}

/// Reads a poses CSV (`step,robot,x_m,y_m,theta_deg`) of any number of robots: step 0 holds
/// every robot's initial pose (robots numbered 1, 2, …, n), step k (1, 2, …, each exactly once)
/// the mover's pose after step k. Returns the team and the line of each step's row.
pub fn read_team_lines(file: &FsPath) -> Result<(TeamPath, Vec<u64>)> {
    let t = Table::read(file)?;
    let cols = ["step", "robot", "x_m", "y_m", "theta_deg"]
        .map(|c| t.column(c))
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
    let mut initial: Vec<Option<twobot_geom::Se2>> = Vec::new();
    let mut steps: Vec<Option<(u64, usize, twobot_geom::Se2)>> = Vec::new();
    for row in t.rows() {
        let step = t.integer(row, cols[0], "step")?;
        let n = t.integer(row, cols[1], "robot")?;
        let robot = usize::try_from(n)
            .ok()
            .filter(|r| (1..=PathSpec::MAX_ROBOTS).contains(r))
            .ok_or_else(|| {
                t.at(
                    row,
                    "robot",
                    format!("must be 1 to {}, got {n}", PathSpec::MAX_ROBOTS),
                )
            })?;
        let x = t.number(row, cols[2], "x_m")?;
        let y = t.number(row, cols[3], "y_m")?;
        let th = t.number(row, cols[4], "theta_deg")?.to_radians();
        let pose = twobot_geom::Se2::new(x, y, th);
        match usize::try_from(step) {
            Err(_) => return Err(t.at(row, "step", format!("must be 0 or positive, got {step}"))),
            Ok(0) => {
                if initial.len() < robot {
                    initial.resize(robot, None);
                }
                if initial[robot - 1].replace(pose).is_some() {
                    return Err(t.at(row, "robot", format!("step 0 lists robot {robot} twice")));
                }
            }
            Ok(k) if k > t.rows().len() => {
                return Err(t.at(
                    row,
                    "step",
                    format!(
                        "step {k} in a file of {} rows (steps must run 1, 2, …, n)",
                        t.rows().len()
                    ),
                ));
            }
            Ok(k) => {
                if steps.len() < k {
                    steps.resize(k, None);
                }
                if let Some((line, _, _)) = steps[k - 1] {
                    return Err(t.at(
                        row,
                        "step",
                        format!("step {k} already given on line {line}"),
                    ));
                }
                steps[k - 1] = Some((row.line, robot, pose));
            }
        }
    }
    let shown = file.display();
    let initial: Vec<twobot_geom::Se2> = initial
        .iter()
        .enumerate()
        .map(|(k, p)| {
            p.ok_or_else(|| {
                input_err(format!(
                    "{shown}: step 0 has no initial pose of robot {} (it must list robots 1 to {})",
                    k + 1,
                    initial.len()
                ))
            })
        })
        .collect::<Result<_>>()?;
    if initial.len() < 2 {
        return Err(input_err(format!(
            "{shown}: step 0 must give the initial poses of both robot 1 and robot 2 (and of any further robot)"
        )));
    }
    let mut lines = Vec::with_capacity(steps.len());
    let mut team_steps = Vec::with_capacity(steps.len());
    for (k, s) in steps.into_iter().enumerate() {
        let (line, robot, pose) = s.ok_or_else(|| {
            input_err(format!(
                "{shown}: step {} is missing (steps must run 1, 2, …, n)",
                k + 1
            ))
        })?;
        if robot > initial.len() {
            return Err(input_err(format!(
                "{shown}:{line}: field 'robot': robot {robot} has no initial pose at step 0"
            )));
        }
        lines.push(line);
        team_steps.push((robot, pose));
    }
    if team_steps.is_empty() {
        return Err(input_err(format!("{shown}: no steps after step 0")));
    }
    Ok((
        TeamPath {
            initial,
            steps: team_steps,
        },
        lines,
    ))
}

/// [`read_team_lines`] without the lines.
pub fn read_team(file: &FsPath) -> Result<TeamPath> {
    read_team_lines(file).map(|t| t.0)
}

/// Reads a two-robot poses CSV (see [`read_team_lines`]) as a path.
pub fn read_poses(file: &FsPath) -> Result<Path> {
    let (team, lines) = read_team_lines(file)?;
    let shown = file.display();
    if team.initial.len() != 2 {
        return Err(input_err(format!(
            "{shown}: {} robots; this needs a two-robot path (for more, use `simulate --fuse`)",
            team.initial.len()
        )));
    }
    let robot = |m: usize| {
        if m == 1 {
            twobot_geom::Robot::One
        } else {
            twobot_geom::Robot::Two
        }
    };
    let steps = team
        .steps
        .iter()
        .map(|(m, pose)| twobot_mc::PathStep {
            mover: robot(*m),
            pose: *pose,
        })
        .collect();
    Path::new([team.initial[0], team.initial[1]], steps).map_err(|e| match e {
        twobot_mc::McError::Step { step, source } => input_err(format!(
            "{shown}:{}: field 'x_m': step {step}: {source}",
            lines[step - 1]
        )),
        other => input_err(format!("{shown}: {other}")),
    })
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let spec = PathSpec {
        shape: args.shape,
        advance: args.advance,
        steps: args.steps,
        length: args.length,
        spacing: args.spacing.unwrap_or(match args.advance {
            Advance::Following | Advance::FollowingLeadFirst => 2.0,
            _ => 6.0,
        }),
    };
    let mut out = Outputs::new::<&FsPath>(&[]);
    let robots: Vec<u32> = (1..=args.robots as u32).collect();
    let poses_out =
        PoseOutput::declare(&mut out, args.format, args.out.as_deref(), &robots, false)?;
    let steps_slot = out.declare_opt("--steps-out", args.steps_out.as_deref())?;
    let plot_slot = out.declare_opt("--plot", args.plot.as_deref())?;
    let meas_slot = out.declare_opt("--measurements-out", args.measurements_out.as_deref())?;
    let odo_slot = out.declare_opt("--odometry-out", args.odometry_out.as_deref())?;
    if args.robots != 2 && args.steps_out.is_some() {
        return Err(input_err(
            "--steps-out is the two-robot steps CSV of `twobot localize`; with --robots > 2 use --measurements-out",
        ));
    }
    let team = spec
        .team(args.robots)
        .map_err(|e| input_err(e.to_string()))?;
    poses_out.set(&mut out, &team_rows(&team));
    // The two-robot path's measurements (for --steps-out and the summary's ranges).
    let two = (args.robots == 2)
        .then(|| spec.generate())
        .transpose()
        .map_err(|e| input_err(e.to_string()))?;
    if let (Some(slot), Some(path)) = (steps_slot, &two) {
        let rows: Vec<StepRow> = path
            .measurements()
            .iter()
            .enumerate()
            .map(|(k, s)| StepRow {
                step: k + 1,
                mover: s.mover.number(),
                r_m: s.measurement.r(),
                alpha_s_deg: s.measurement.alpha_s().to_degrees(),
                alpha_t_deg: s.measurement.alpha_t().to_degrees(),
            })
            .collect();
        out.set(slot, csv_bytes(&rows)?);
    }
    if meas_slot.is_some() || odo_slot.is_some() {
        let log = crate::fuse_cmd::team_log(&team, args.mover_range, odo_slot.is_some())?;
        out.set_opt(meas_slot, || Ok(crate::fuse_cmd::measurement_csv(&log)))?;
        out.set_opt(odo_slot, || Ok(crate::fuse_cmd::odometry_csv(&log)))?;
    }
    if let Some(slot) = plot_slot {
        let fig = plot::TrackFigure {
            title: format!(
                "{} path, {} advancing: {} robots, {} steps, {} m, spacing {} m",
                spec.shape, spec.advance, args.robots, spec.steps, spec.length, spec.spacing
            ),
            tracks: team_tracks(&team),
            ellipses: Vec::new(),
            clouds: Vec::new(),
            sigmas: None,
            ..Default::default()
        };
        out.set(slot, plot::render(&fig)?.into_bytes());
    }
    out.commit()?;
    let ranges: Vec<f64> = two
        .iter()
        .flat_map(|p| p.measurements().iter().map(|s| s.measurement.r()))
        .collect();
    eprintln!(
        "twobot path: {} path, {} advancing, {} robots, {} steps over {} m (spacing {} m){}",
        spec.shape,
        spec.advance,
        args.robots,
        spec.steps,
        spec.length,
        spec.spacing,
        match (
            ranges.iter().copied().reduce(f64::min),
            ranges.iter().copied().reduce(f64::max)
        ) {
            (Some(lo), Some(hi)) => format!(", ranges {lo:.2}-{hi:.2} m"),
            _ => String::new(),
        }
    );
    Ok(())
}
