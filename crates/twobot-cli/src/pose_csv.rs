//! The poses every command that estimates or generates poses writes (`localize`, `fuse`,
//! `path`): a poses CSV — an index column (`step` or `t_s`), `robot`, the pose
//! (`x_m,y_m,theta_deg`, heading counter-clockwise from +x) and, where known, its standard
//! deviations and the six entries of its covariance in world axes (`cov_xx_m2` m², `cov_xy_m2`
//! m², `cov_xtheta_m_rad` m·rad, `cov_yy_m2` m², `cov_ytheta_m_rad` m·rad, `cov_thetatheta_rad2`
//! rad²) — or, with `--format tum`, one TUM file per robot (`PREFIX_robotN.tum`,
//! `timestamp tx ty tz qx qy qz qw`) and the covariances in `PREFIX_cov.csv`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Result;
use twobot_eval::tum;
use twobot_geom::{Mat3, Se2};

use crate::io::input_err;
use crate::output::{Outputs, Slot};

/// The pose columns after the index column.
pub const POSE_COLUMNS: [&str; 4] = ["robot", "x_m", "y_m", "theta_deg"];

/// The covariance columns.
pub const COV_COLUMNS: [&str; 9] = [
    "sigma_x_m",
    "sigma_y_m",
    "sigma_theta_deg",
    "cov_xx_m2",
    "cov_xy_m2",
    "cov_xtheta_m_rad",
    "cov_yy_m2",
    "cov_ytheta_m_rad",
    "cov_thetatheta_rad2",
];

/// A number as the `csv` crate writes it: the shortest text that reads back to the same
/// `f64` (`ryu`), e.g. `10.0`, `0.2`, `1e-5`.
pub fn number(v: f64) -> String {
    if v.is_finite() {
        ryu::Buffer::new().format_finite(v).to_owned()
    } else {
        v.to_string()
    }
}

/// One pose of the output.
struct Row {
    /// The index column's text.
    index: String,
    /// The TUM timestamp (`NaN`: no time known, left out of TUM files).
    stamp: f64,
    robot: u32,
    pose: Se2,
    covariance: Option<Mat3>,
}

/// The poses a command writes, in order.
pub struct PoseCsv {
    index: &'static str,
    rows: Vec<Row>,
}

/// The covariance's text columns (standard deviations, then the upper triangle).
fn cov_fields(c: &Mat3) -> [String; 9] {
    let sd = |v: f64| v.max(0.0).sqrt();
    [
        sd(c[(0, 0)]),
        sd(c[(1, 1)]),
        sd(c[(2, 2)]).to_degrees(),
        c[(0, 0)],
        c[(0, 1)],
        c[(0, 2)],
        c[(1, 1)],
        c[(1, 2)],
        c[(2, 2)],
    ]
    .map(number)
}

impl PoseCsv {
    /// A table whose first column is `index` (`step` or `t_s`).
    pub fn new(index: &'static str) -> Self {
        Self {
            index,
            rows: Vec::new(),
        }
    }

    /// Adds a pose with its covariance; the index (a step or a time) is its TUM timestamp.
    pub fn push(&mut self, index: String, robot: u32, pose: &Se2, c: &Mat3) {
        let stamp = index.parse().unwrap_or(f64::NAN);
        self.push_stamped(index, stamp, robot, pose, Some(c));
    }

    /// Adds a pose with an explicit TUM timestamp (`NaN`: none) and optional covariance.
    pub fn push_stamped(
        &mut self,
        index: String,
        stamp: f64,
        robot: u32,
        pose: &Se2,
        covariance: Option<&Mat3>,
    ) {
        self.rows.push(Row {
            index,
            stamp,
            robot,
            pose: *pose,
            covariance: covariance.copied(),
        });
    }

    /// The robots, each with its rows' TUM lines, in order.
    fn per_robot(&self) -> BTreeMap<u32, Vec<(f64, Se2)>> {
        let mut m: BTreeMap<u32, Vec<(f64, Se2)>> = BTreeMap::new();
        for r in self.rows.iter().filter(|r| r.stamp.is_finite()) {
            m.entry(r.robot).or_default().push((r.stamp, r.pose));
        }
        m
    }

    /// The CSV text: covariance columns when any row has a covariance (empty where a row has
    /// none).
    pub fn bytes(&self) -> Vec<u8> {
        let with_cov = self.rows.iter().any(|r| r.covariance.is_some());
        let mut out = String::from(self.index);
        for c in POSE_COLUMNS
            .iter()
            .chain(COV_COLUMNS.iter().filter(|_| with_cov))
        {
            out.push(',');
            out.push_str(c);
        }
        out.push('\n');
        for r in &self.rows {
            let pose = [r.pose.x, r.pose.y, r.pose.theta.to_degrees()].map(number);
            out.push_str(&format!("{},{},{}", r.index, r.robot, pose.join(",")));
            if with_cov {
                let cov = r.covariance.as_ref().map(cov_fields);
                out.push(',');
                out.push_str(&cov.map_or_else(|| ",".repeat(8), |c| c.join(",")));
            }
            out.push('\n');
        }
        out.into_bytes()
    }

    /// The covariance sidecar of the TUM files: `timestamp,robot` and the covariance columns,
    /// one row per TUM line that has a covariance.
    fn sidecar(&self) -> Vec<u8> {
        let mut out = String::from("timestamp,robot");
        for c in COV_COLUMNS {
            out.push(',');
            out.push_str(c);
        }
        out.push('\n');
        for r in self.rows.iter().filter(|r| r.stamp.is_finite()) {
            if let Some(c) = &r.covariance {
                let t = tum::line(r.stamp, &r.pose);
                let stamp = t.split(' ').next().unwrap_or_default();
                out.push_str(&format!(
                    "{stamp},{},{}\n",
                    r.robot,
                    cov_fields(c).join(",")
                ));
            }
        }
        out.into_bytes()
    }
}

/// Pose file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// One poses CSV.
    Csv,
    /// One TUM file per robot, `PREFIX_robotN.tum`, and the covariances in `PREFIX_cov.csv`.
    Tum,
}

/// Where a command's poses go.
pub enum PoseOutput {
    /// A poses CSV.
    Csv(Slot),
    /// TUM files.
    Tum {
        /// One per robot.
        robots: BTreeMap<u32, Slot>,
        /// The covariance sidecar, when the command has covariances.
        covariance: Option<Slot>,
    },
}

/// `PREFIX_suffix`: the prefix's file name with a suffix, in the prefix's folder.
fn with_suffix(prefix: &Path, suffix: &str) -> PathBuf {
    let name = prefix
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    prefix.with_file_name(format!("{name}_{suffix}"))
}

impl PoseOutput {
    /// Declares the poses output of `--out` in `format` for `robots`; TUM needs `--out PREFIX`.
    pub fn declare(
        out: &mut Outputs,
        format: Format,
        path: Option<&Path>,
        robots: &[u32],
        with_covariance: bool,
    ) -> Result<Self> {
        match format {
            Format::Csv => Ok(Self::Csv(out.declare("--out", path)?)),
            Format::Tum => {
                let prefix = path.filter(|p| p.as_os_str() != "-").ok_or_else(|| {
                    input_err(
                        "--format tum writes one file per robot: give their common prefix with --out PREFIX (e.g. --out run/est, for run/est_robot1.tum …)",
                    )
                })?;
                let mut slots = BTreeMap::new();
                for &r in robots {
                    let p = with_suffix(prefix, &format!("robot{r}.tum"));
                    slots.insert(r, out.declare("--out", Some(&p))?);
                }
                let covariance = if with_covariance {
                    Some(out.declare("--out", Some(&with_suffix(prefix, "cov.csv")))?)
                } else {
                    None
                };
                Ok(Self::Tum {
                    robots: slots,
                    covariance,
                })
            }
        }
    }

    /// Hands the poses to the declared outputs.
    pub fn set(&self, out: &mut Outputs, poses: &PoseCsv) {
        match self {
            Self::Csv(slot) => out.set(*slot, poses.bytes()),
            Self::Tum { robots, covariance } => {
                let per = poses.per_robot();
                for (r, slot) in robots {
                    let lines = per.get(r).map(Vec::as_slice).unwrap_or_default();
                    out.set(*slot, tum::write(lines).into_bytes());
                }
                if let Some(slot) = covariance {
                    out.set(*slot, poses.sidecar());
                }
            }
        }
    }
}
