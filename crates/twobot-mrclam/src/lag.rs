//! The camera's time-stamp lag from the readings alone: a reading stamped `t` but taken at
//! `t − lag` saw the landmark from the heading the robot had `lag` earlier, so against poses at
//! `t` its bearing residual is `ω·lag` (`ω` the robot's turn rate). The least-squares slope of
//! the landmark bearings' residuals (against an estimate, robust-clipped) on the commanded
//! turn rate is the lag. No truth enters.

use twobot_eval::Trajectory;
use twobot_geom::wrap_angle;

use crate::{Dataset, Subject};

/// Residuals beyond this many robust σ are clipped.
const CLIP: f64 = 4.0;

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
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for r in &ds.robots {
        let Some(est) = estimates.iter().find(|e| e.robot() == r.id) else {
            continue;
        };
        for m in &r.readings {
            let Some(Subject::Landmark(l)) = ds.subject(m.barcode) else {
                continue;
            };
            let (Some(q), Some((p, _))) = (ds.landmarks.get(&l), est.at(m.t_s, max_dt_s)) else {
                continue;
            };
            let k = r.odometry.partition_point(|c| c.t_s <= m.t_s);
            let Some(cmd) = k.checked_sub(1).map(|i| r.odometry[i]) else {
                continue;
            };
            let (dx, dy) = (q[0] - p.x, q[1] - p.y);
            pts.push((
                cmd.w_rad_s,
                wrap_angle(m.bearing_rad - (dy.atan2(dx) - p.theta)),
            ));
        }
    }
    if pts.len() < 10 {
        return None;
    }
    let mut res: Vec<f64> = pts.iter().map(|p| p.1).collect();
    res.sort_by(f64::total_cmp);
    let med = res[res.len() / 2];
    let mut dev: Vec<f64> = res.iter().map(|v| (v - med).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let s = 1.4826 * dev[dev.len() / 2];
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
