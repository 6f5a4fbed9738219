//! A dataset folder as downloaded (Leung, Halpern, Barfoot, Liu, IJRR 30(8), 2011):
//! `Barcodes.dat` (subject → barcode; subjects 1-5 are robots, 6-20 landmarks),
//! `Landmark_Groundtruth.dat`, and per robot `RobotN_Odometry.dat` (velocity commands),
//! `RobotN_Measurement.dat` (range and bearing to a barcode) and `RobotN_Groundtruth.dat`
//! (Vicon). Times are Unix seconds, angles radians counter-clockwise (REP-103).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use twobot_eval::{Sample, Trajectory};
use twobot_fuse::odometry::Command;
use twobot_geom::Se2;

use crate::{MrclamError, dat};

/// One reading of a robot's camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Time, s.
    pub t_s: f64,
    /// The barcode seen.
    pub barcode: u32,
    /// Range, m.
    pub range_m: f64,
    /// Bearing from the robot's heading, rad (counter-clockwise).
    pub bearing_rad: f64,
    /// Line in the measurement file.
    pub line: usize,
}

/// What a barcode is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Subject {
    /// A robot (1-5 in MRCLAM).
    Robot(u32),
    /// A landmark with its subject number (6-20).
    Landmark(u32),
}

/// One robot's logs.
#[derive(Debug, Clone)]
pub struct RobotLog {
    /// The robot's subject number.
    pub id: u32,
    /// Velocity commands in time order.
    pub odometry: Vec<Command>,
    /// Camera readings in time order.
    pub readings: Vec<Reading>,
    /// Vicon poses.
    pub truth: Trajectory,
    /// Ground-truth rows dropped because their time repeated or went back.
    pub truth_dropped: usize,
}

/// A whole dataset.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The folder.
    pub dir: PathBuf,
    /// The robots, by subject number.
    pub robots: Vec<RobotLog>,
    /// Barcode → subject.
    pub barcodes: BTreeMap<u32, Subject>,
    /// Landmark subject → position (world, m).
    pub landmarks: BTreeMap<u32, [f64; 2]>,
    /// Readings of barcodes that `Barcodes.dat` does not list, by barcode: counted, not used.
    pub unknown_barcodes: BTreeMap<u32, usize>,
    /// Things a user should know (e.g. dataset 9's doubtful ground truth).
    pub warnings: Vec<String>,
}

fn integer(path: &Path, line: usize, field: &'static str, v: f64) -> Result<u32, MrclamError> {
    if v >= 0.0 && v.fract() == 0.0 && v <= f64::from(u32::MAX) {
        Ok(v as u32)
    } else {
        Err(MrclamError::Parse {
            path: path.to_owned(),
            line,
            field,
            reason: format!("expected a whole number, got {v}"),
        })
    }
}

/// The robots' numbers found in `dir` (files `RobotN_Odometry.dat`), ascending.
fn robot_numbers(dir: &Path) -> Result<Vec<u32>, MrclamError> {
    let entries = std::fs::read_dir(dir).map_err(|e| MrclamError::Missing {
        path: dir.to_owned(),
        reason: e.to_string(),
    })?;
    let mut ids: Vec<u32> = entries
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let rest = name.strip_prefix("Robot")?;
            let (n, kind) = rest.split_once('_')?;
            matches!(kind, "Odometry.dat" | "Measurement.dat" | "Groundtruth.dat")
                .then(|| n.parse().ok())
                .flatten()
        })
        .collect();
    ids.sort_unstable();
    ids.dedup();
    Ok(ids)
}

impl Dataset {
    /// Reads the dataset in `dir`.
    pub fn load(dir: &Path) -> Result<Self, MrclamError> {
        let ids = robot_numbers(dir)?;
        if ids.is_empty() {
            return Err(MrclamError::NoRobots {
                dir: dir.to_owned(),
            });
        }
        let path = dir.join("Barcodes.dat");
        let mut barcodes = BTreeMap::new();
        for r in dat::read(&path, &["subject", "barcode"])? {
            let subject = integer(&path, r.line, "subject", r.values[0])?;
            let code = integer(&path, r.line, "barcode", r.values[1])?;
            let s = if ids.contains(&subject) || subject <= 5 {
                Subject::Robot(subject)
            } else {
                Subject::Landmark(subject)
            };
            barcodes.insert(code, s);
        }
        let path = dir.join("Landmark_Groundtruth.dat");
        let mut landmarks = BTreeMap::new();
        for r in dat::read(&path, &["subject", "x_m", "y_m", "sigma_x_m", "sigma_y_m"])? {
            let subject = integer(&path, r.line, "subject", r.values[0])?;
            landmarks.insert(subject, [r.values[1], r.values[2]]);
        }
        let mut robots = Vec::new();
        let mut unknown_barcodes: BTreeMap<u32, usize> = BTreeMap::new();
        for &id in &ids {
            let path = dir.join(format!("Robot{id}_Odometry.dat"));
            let mut odometry: Vec<Command> = dat::read(&path, &["time_s", "v_m_s", "w_rad_s"])?
                .into_iter()
                .map(|r| Command {
                    t_s: r.values[0],
                    v_m_s: r.values[1],
                    w_rad_s: r.values[2],
                })
                .collect();
            odometry.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
            let path = dir.join(format!("Robot{id}_Measurement.dat"));
            let mut readings = Vec::new();
            for r in dat::read(&path, &["time_s", "barcode", "range_m", "bearing_rad"])? {
                let barcode = integer(&path, r.line, "barcode", r.values[1])?;
                if !barcodes.contains_key(&barcode) {
                    *unknown_barcodes.entry(barcode).or_default() += 1;
                    continue;
                }
                readings.push(Reading {
                    t_s: r.values[0],
                    barcode,
                    range_m: r.values[2],
                    bearing_rad: r.values[3],
                    line: r.line,
                });
            }
            readings.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
            let path = dir.join(format!("Robot{id}_Groundtruth.dat"));
            let mut samples: Vec<Sample> = Vec::new();
            let mut truth_dropped = 0;
            for r in dat::read(&path, &["time_s", "x_m", "y_m", "theta_rad"])? {
                let [t, x, y, th] = [r.values[0], r.values[1], r.values[2], r.values[3]];
                if samples.last().is_some_and(|s| t <= s.t) {
                    truth_dropped += 1;
                    continue;
                }
                samples.push(Sample::new(t, Se2::new(x, y, th)));
            }
            if samples.is_empty() {
                return Err(MrclamError::invalid(
                    "ground truth",
                    format!("{}: no rows", path.display()),
                ));
            }
            let truth = Trajectory::new(id, samples).map_err(|e| {
                MrclamError::invalid("ground truth", format!("{}: {e}", path.display()))
            })?;
            robots.push(RobotLog {
                id,
                odometry,
                readings,
                truth,
                truth_dropped,
            });
        }
        let mut warnings = Vec::new();
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().to_lowercase())
            .unwrap_or_default();
        if name.ends_with("dataset9") {
            warnings.push(
                "dataset 9's ground truth is reported wrong by other users of MRCLAM: treat its \
                 errors with suspicion"
                    .into(),
            );
        }
        Ok(Self {
            dir: dir.to_owned(),
            robots,
            barcodes,
            landmarks,
            unknown_barcodes,
            warnings,
        })
    }

    /// What `barcode` is on.
    pub fn subject(&self, barcode: u32) -> Option<Subject> {
        self.barcodes.get(&barcode).copied()
    }

    /// A robot's logs.
    pub fn robot(&self, id: u32) -> Option<&RobotLog> {
        self.robots.iter().find(|r| r.id == id)
    }

    /// The log's span, s: from the latest first ground-truth sample (every robot's start pose
    /// is known from then on) to the latest last one.
    pub fn span(&self) -> (f64, f64) {
        let first = self
            .robots
            .iter()
            .filter_map(|r| r.truth.samples().first().map(|s| s.t))
            .fold(f64::NEG_INFINITY, f64::max);
        let last = self
            .robots
            .iter()
            .filter_map(|r| r.truth.samples().last().map(|s| s.t))
            .fold(f64::NEG_INFINITY, f64::max);
        (first, last)
    }
}
