//! The poses CSV every command that estimates poses writes (`localize`, `fuse`): an index
//! column (`step` or `t_s`), `robot`, the pose (`x_m,y_m,theta_deg`, heading counter-clockwise
//! from +x), its standard deviations, and the six entries of its covariance in world axes
//! (`cov_xx_m2` m², `cov_xy_m2` m², `cov_xtheta_m_rad` m·rad, `cov_yy_m2` m², `cov_ytheta_m_rad` m·rad,
//! `cov_thetatheta_rad2` rad²).

use twobot_geom::{Mat3, Se2};

/// The columns after the index column.
pub const COLUMNS: [&str; 13] = [
    "robot",
    "x_m",
    "y_m",
    "theta_deg",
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

/// Rows of a poses CSV, kept as text.
pub struct PoseCsv {
    index: &'static str,
    rows: Vec<Vec<String>>,
}

impl PoseCsv {
    /// A table whose first column is `index` (`step` or `t_s`).
    pub fn new(index: &'static str) -> Self {
        Self {
            index,
            rows: Vec::new(),
        }
    }

    /// Adds a pose with its covariance.
    pub fn push(&mut self, index: String, robot: u32, pose: &Se2, c: &Mat3) {
        let sd = |v: f64| v.max(0.0).sqrt();
        let values = [
            pose.x,
            pose.y,
            pose.theta.to_degrees(),
            sd(c[(0, 0)]),
            sd(c[(1, 1)]),
            sd(c[(2, 2)]).to_degrees(),
            c[(0, 0)],
            c[(0, 1)],
            c[(0, 2)],
            c[(1, 1)],
            c[(1, 2)],
            c[(2, 2)],
        ];
        let mut row = vec![index, robot.to_string()];
        row.extend(values.iter().map(|v| number(*v)));
        self.rows.push(row);
    }

    /// The CSV text.
    pub fn bytes(&self) -> Vec<u8> {
        let mut out = String::new();
        out.push_str(self.index);
        for c in COLUMNS {
            out.push(',');
            out.push_str(c);
        }
        out.push('\n');
        for r in &self.rows {
            out.push_str(&r.join(","));
            out.push('\n');
        }
        out.into_bytes()
    }
}
