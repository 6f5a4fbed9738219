//! `twobot vision` (frames → ball, bearing and range) and `twobot vision-steps` (an experiment
//! folder → the steps CSV `twobot localize` reads).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use rayon::prelude::*;
use serde::Serialize;
use twobot_geom::Robot;
use twobot_vision::steps::{find_frame, frame_stem, step_measurement, step_range_sigma};
use twobot_vision::{
    Detector, FrameMeasurement, RangeModel, RustDetector, VisionConfig, VisionError, decode,
    measure,
};

use crate::io::{Table, csv_bytes, input_err};
use crate::output::Outputs;

/// Detector backend.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Backend {
    /// Pure Rust (default build).
    Rust,
    /// OpenCV (needs a build with the `opencv` feature).
    Opencv,
}

/// Range/bearing model.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Model {
    /// Eq. 47-49 as printed in the thesis.
    Thesis,
    /// Exact pinhole inversion (default).
    Pinhole,
}

impl From<Model> for RangeModel {
    fn from(m: Model) -> Self {
        match m {
            Model::Thesis => RangeModel::Thesis,
            Model::Pinhole => RangeModel::Pinhole,
        }
    }
}

/// Options shared by both subcommands.
#[derive(clap::Args)]
pub struct Common {
    /// Camera, target and detector settings (default: the thesis' camera and target).
    #[arg(long, value_name = "CAMERA.toml")]
    pub camera: Option<PathBuf>,
    /// Range/bearing model.
    #[arg(long, value_enum, default_value_t = Model::Pinhole)]
    pub model: Model,
    /// Detector backend.
    #[arg(long, value_enum, default_value_t = Backend::Rust)]
    pub backend: Backend,
}

/// Arguments of `twobot vision`.
#[derive(clap::Args)]
pub struct Args {
    /// Frames (PNG or JPEG) at the camera's resolution.
    #[arg(required = true, value_name = "FRAME")]
    pub frames: Vec<PathBuf>,
    #[command(flatten)]
    pub common: Common,
    /// Results CSV `file,found,ball_x_px,ball_y_px,ball_radius_px,feature_px,alpha_image_deg,
    /// range_m,confidence,sigma_alpha_image_deg,sigma_range_m` (default: standard output).
    #[arg(long, short, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Arguments of `twobot vision-steps`.
#[derive(clap::Args)]
pub struct StepsArgs {
    /// Folder of frames named `step<NNN>_robot<K>.<png|jpg|jpeg>` (e.g. `step001_robot2.jpg`).
    #[arg(long, value_name = "DIR")]
    pub frames: PathBuf,
    /// Turret angles `step,robot,turret_deg` (counter-clockwise from the robot's heading);
    /// optional column `role` (`stationary`/`mover`) per row.
    #[arg(long, value_name = "TURRET.csv")]
    pub turret: PathBuf,
    /// Without a `role` column: the robot that moves in step 1; movers then alternate.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub first_mover: u8,
    #[command(flatten)]
    pub common: Common,
    /// Steps CSV `step,mover,r_m,alpha_s_deg,alpha_t_deg,...` (default: standard output).
    #[arg(long, short, value_name = "STEPS.csv")]
    pub out: Option<PathBuf>,
}

fn load_config(path: Option<&Path>) -> Result<VisionConfig> {
    match path {
        None => Ok(VisionConfig::default()),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| input_err(format!("{}: cannot read: {e}", p.display())))?;
            VisionConfig::from_toml(&text).map_err(|e| input_err(format!("{}: {e}", p.display())))
        }
    }
}

fn detector(backend: Backend, config: &VisionConfig) -> Result<Box<dyn Detector>> {
    match backend {
        Backend::Rust => Ok(Box::new(RustDetector::new(config)?)),
        #[cfg(feature = "opencv")]
        Backend::Opencv => Ok(Box::new(twobot_vision::OpenCvDetector::new(config)?)),
        #[cfg(not(feature = "opencv"))]
        Backend::Opencv => Err(input_err(
            "--backend opencv: this twobot was built without the `opencv` feature (cargo build --features opencv)",
        )),
    }
}

#[derive(Serialize)]
struct FrameRow {
    file: String,
    found: bool,
    ball_x_px: Option<f64>,
    ball_y_px: Option<f64>,
    ball_radius_px: Option<f64>,
    feature_px: Option<f64>,
    alpha_image_deg: Option<f64>,
    range_m: Option<f64>,
    confidence: Option<f64>,
    sigma_alpha_image_deg: Option<f64>,
    sigma_range_m: Option<f64>,
}

/// A frame read and measured, or why not: `Err` = could not read/decode (reported, exit 1).
fn process(
    path: &Path,
    det: &dyn Detector,
    config: &VisionConfig,
    model: RangeModel,
) -> Result<Result<FrameMeasurement, VisionError>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let frame = decode(&bytes).map_err(|e| e.to_string())?;
    match measure(det, config, model, &frame) {
        Err(e @ VisionError::FrameSize { .. }) => Err(e.to_string()),
        other => Ok(other),
    }
}

/// Runs `twobot vision`.
pub fn run(a: &Args) -> Result<()> {
    let mut out = Outputs::new(&a.frames);
    if let Some(c) = &a.common.camera {
        out.add_input(c);
    }
    let slot = out.declare("--out", a.out.as_deref())?;
    let config = load_config(a.common.camera.as_deref())?;
    let det = detector(a.common.backend, &config)?;
    let model = a.common.model.into();
    let results: Vec<_> = a
        .frames
        .par_iter()
        .map(|p| process(p, det.as_ref(), &config, model))
        .collect();
    let mut rows = Vec::new();
    let mut failed = 0;
    for (path, r) in a.frames.iter().zip(results) {
        let file = path.display().to_string();
        match r {
            Err(why) => {
                eprintln!("twobot: {file}: {why}");
                failed += 1;
            }
            Ok(Err(e)) => {
                if !matches!(e, VisionError::NotFound { .. }) {
                    eprintln!("twobot: {file}: {e}");
                }
                rows.push(FrameRow {
                    file,
                    found: false,
                    ball_x_px: None,
                    ball_y_px: None,
                    ball_radius_px: None,
                    feature_px: None,
                    alpha_image_deg: None,
                    range_m: None,
                    confidence: None,
                    sigma_alpha_image_deg: None,
                    sigma_range_m: None,
                });
            }
            Ok(Ok(m)) => {
                let f = m.detection.features;
                rows.push(FrameRow {
                    file,
                    found: true,
                    ball_x_px: Some(f.center_u),
                    ball_y_px: Some(f.center_v),
                    ball_radius_px: Some(0.5 * (f.radius_u + f.radius_v)),
                    feature_px: Some(f.n_l()),
                    alpha_image_deg: Some(m.alpha_image.to_degrees()),
                    range_m: Some(m.range_m),
                    confidence: Some(m.detection.confidence),
                    sigma_alpha_image_deg: Some(m.sigma_alpha_image.to_degrees()),
                    sigma_range_m: Some(m.sigma_range_m),
                });
            }
        }
    }
    if failed > 0 {
        // Nothing is written: an existing output stays as it was.
        return Err(input_err(format!(
            "{failed} of {} frames could not be read (nothing written)",
            a.frames.len()
        )));
    }
    let found = rows.iter().filter(|r| r.found).count();
    out.set(slot, csv_bytes(&rows)?);
    out.commit()?;
    eprintln!(
        "twobot vision: {found} of {} frames with the target found ({} backend, {} range model)",
        rows.len(),
        det.name(),
        match model {
            RangeModel::Thesis => "thesis eq. 48-49",
            RangeModel::Pinhole => "pinhole",
        }
    );
    Ok(())
}

#[derive(Serialize)]
struct StepRow {
    step: u32,
    mover: u8,
    r_m: f64,
    alpha_s_deg: f64,
    alpha_t_deg: f64,
    range_stationary_m: f64,
    range_mover_m: f64,
    alpha_image_stationary_deg: f64,
    alpha_image_mover_deg: f64,
    min_confidence: f64,
    sigma_r_m: f64,
    sigma_alpha_s_deg: f64,
    sigma_alpha_t_deg: f64,
}

/// Runs `twobot vision-steps`.
pub fn run_steps(a: &StepsArgs) -> Result<()> {
    let mut out = Outputs::new(&[&a.turret]);
    if let Some(c) = &a.common.camera {
        out.add_input(c);
    }
    let config = load_config(a.common.camera.as_deref())?;
    let det = detector(a.common.backend, &config)?;
    let model: RangeModel = a.common.model.into();
    let table = Table::read(&a.turret)?;
    let (c_step, c_robot, c_turret) = (
        table.column("step")?,
        table.column("robot")?,
        table.column("turret_deg")?,
    );
    let c_role = table.column("role").ok();
    // step -> robot -> (turret rad, role)
    let mut steps: BTreeMap<u32, BTreeMap<u8, (f64, Option<bool>)>> = BTreeMap::new();
    for row in table.rows() {
        let step = table.integer(row, c_step, "step")?;
        let step = u32::try_from(step)
            .ok()
            .filter(|s| *s >= 1)
            .ok_or_else(|| {
                table.at(
                    row,
                    "step",
                    format!("must be a positive integer, got {step}"),
                )
            })?;
        let robot = table.integer(row, c_robot, "robot")?;
        let robot = Robot::from_number(robot)
            .map_err(|_| table.at(row, "robot", format!("must be 1 or 2, got {robot}")))?;
        let turret = table.number(row, c_turret, "turret_deg")?.to_radians();
        let role = match c_role {
            None => None,
            Some(c) => match table.text(row, c) {
                "stationary" => Some(false),
                "mover" => Some(true),
                other => {
                    return Err(table.at(
                        row,
                        "role",
                        format!("expected 'stationary' or 'mover', got '{other}'"),
                    ));
                }
            },
        };
        if steps
            .entry(step)
            .or_default()
            .insert(robot.number(), (turret, role))
            .is_some()
        {
            return Err(table.at(
                row,
                "robot",
                format!("step {step} has two rows for robot {}", robot.number()),
            ));
        }
    }
    let mut plan = Vec::new();
    let mut next_mover = a.first_mover;
    for (&step, robots) in &steps {
        let (Some(&(t1, r1)), Some(&(t2, r2))) = (robots.get(&1), robots.get(&2)) else {
            return Err(input_err(format!(
                "{}: step {step} needs one row for each robot",
                a.turret.display()
            )));
        };
        let mover = match (r1, r2) {
            (Some(true), Some(false)) => 1,
            (Some(false), Some(true)) => 2,
            (None, None) => next_mover,
            _ => {
                return Err(input_err(format!(
                    "{}: step {step}: exactly one robot must have role 'mover'",
                    a.turret.display()
                )));
            }
        };
        next_mover = 3 - mover;
        let (ts, tm) = if mover == 1 { (t2, t1) } else { (t1, t2) };
        plan.push((step, mover, ts, tm));
    }
    // Every frame is found before anything is computed, so the output can be checked against
    // all of them.
    let frame = |step: u32, robot: Robot| -> Result<PathBuf> {
        find_frame(&a.frames, step, robot)
            .map_err(|e| input_err(e.to_string()))?
            .ok_or_else(|| {
                input_err(format!(
                    "{}: no frame {}.png/.jpg",
                    a.frames.display(),
                    frame_stem(step, robot)
                ))
            })
    };
    let mut frames = BTreeMap::new();
    for &(step, _, _, _) in &plan {
        for robot in Robot::BOTH {
            let p = frame(step, robot)?;
            out.add_input(&p);
            frames.insert((step, robot.number()), p);
        }
    }
    let slot = out.declare("--out", a.out.as_deref())?;
    let one = |step: u32, robot: Robot| -> Result<FrameMeasurement> {
        let path = frames
            .get(&(step, robot.number()))
            .ok_or_else(|| anyhow!("step {step}: frame of robot {robot} not located"))?;
        match process(path, det.as_ref(), &config, model) {
            Err(why) => Err(input_err(format!("{}: {why}", path.display()))),
            Ok(Err(e)) => Err(anyhow!("{}: {e}", path.display())),
            Ok(Ok(m)) => Ok(m),
        }
    };
    let rows: Vec<Result<StepRow>> = plan
        .par_iter()
        .map(|&(step, mover, ts, tm)| {
            let mover_robot = if mover == 1 { Robot::One } else { Robot::Two };
            let stationary_robot = if mover == 1 { Robot::Two } else { Robot::One };
            let s = one(step, stationary_robot)?;
            let m = one(step, mover_robot)?;
            let meas = step_measurement(&s, ts, &m, tm).map_err(|e| anyhow!("step {step}: {e}"))?;
            Ok(StepRow {
                step,
                mover,
                r_m: meas.r(),
                alpha_s_deg: meas.alpha_s().to_degrees(),
                alpha_t_deg: meas.alpha_t().to_degrees(),
                range_stationary_m: s.range_m,
                range_mover_m: m.range_m,
                alpha_image_stationary_deg: s.alpha_image.to_degrees(),
                alpha_image_mover_deg: m.alpha_image.to_degrees(),
                min_confidence: s.detection.confidence.min(m.detection.confidence),
                sigma_r_m: step_range_sigma(&s, &m),
                sigma_alpha_s_deg: s.sigma_alpha_image.to_degrees(),
                sigma_alpha_t_deg: m.sigma_alpha_image.to_degrees(),
            })
        })
        .collect();
    let rows: Vec<StepRow> = rows.into_iter().collect::<Result<_>>()?;
    let n = rows.len();
    let min_conf = rows
        .iter()
        .map(|r| r.min_confidence)
        .fold(f64::INFINITY, f64::min);
    out.set(slot, csv_bytes(&rows)?);
    out.commit()?;
    eprintln!(
        "twobot vision-steps: {n} steps from {} (lowest detection confidence {min_conf:.2})",
        a.frames.display()
    );
    Ok(())
}
