//! The camera's time-stamp lag from the readings alone: a reading stamped `t` but taken at
//! `t − lag` saw the landmark from the heading the robot had `lag` earlier, so against poses at
//! `t` its bearing residual is `ω·lag` (`ω` the robot's turn rate). The least-squares slope of
//! the landmark bearings' residuals (against an estimate, robust-clipped) on the commanded
//! turn rate is the lag. No truth enters.

use twobot_eval::Trajectory;

use crate::Dataset;
use crate::calibration::robust_sigma;
use crate::correlation::{CLIP, landmark_residuals};

/// The lag estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LagEstimate {
    /// The lag, s (positive: readings are stamped late).
    pub lag_s: f64,
    /// Its standard error from the regression, s.
    pub sigma_s: f64,
    /// Landmark readings used.
    pub n: usize,
}

/// The lag from the landmark bearings' residuals against `estimates` (one trajectory per
/// robot, interpolated between samples at most `max_dt_s` apart); `None` with fewer than 10
/// readings or no turning.
pub fn lag_from_residuals(
    ds: &Dataset,
    estimates: &[Trajectory],
    max_dt_s: f64,
) -> Option<LagEstimate> {
    // (commanded turn rate, bearing residual) of every landmark reading under a command.
    let pts: Vec<(f64, f64)> = landmark_residuals(ds, estimates, max_dt_s)
        .iter()
        .filter_map(|e| {
            let cmds = &ds.robot(e.robot)?.odometry;
            let k = cmds.partition_point(|c| c.t_s <= e.t_s).checked_sub(1)?;
            Some((cmds[k].w_rad_s, e.bearing))
        })
        .collect();
    if pts.len() < 10 {
        return None;
    }
    let (med, s) = robust_sigma(&pts.iter().map(|p| p.1).collect::<Vec<_>>());
    let n = pts.len() as f64;
    let ys: Vec<f64> = pts
        .iter()
        .map(|p| med + (p.1 - med).clamp(-CLIP * s, CLIP * s))
        .collect();
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = pts
        .iter()
        .zip(&ys)
        .map(|(p, y)| (p.0 - mx) * (y - my))
        .sum();
    let slope = sxy / sxx;
    let resid: f64 = pts
        .iter()
        .zip(&ys)
        .map(|(p, y)| (y - my - slope * (p.0 - mx)).powi(2))
        .sum();
    Some(LagEstimate {
        lag_s: slope,
        sigma_s: (resid / (n - 2.0) / sxx).sqrt(),
        n: pts.len(),
    })
}
