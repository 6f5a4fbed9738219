//! Estimated trajectories against true ones: each estimated pose matched with the true pose at
//! its time, then per robot and for the team the absolute position and heading errors, error as
//! a percentage of distance travelled, the relative pose error over a distance window and,
//! where covariances are given, NEES with its χ² bounds and a consistency verdict.

use std::collections::BTreeMap;

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use twobot_geom::Se2;

use crate::{
    ErrorStats, EvalError, NeesStats, Rpe, Sample, Trajectory, align_se2, nees, nees_heading,
    nees_position, rpe,
};

/// How to evaluate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// A true pose is interpolated at an estimate's time from the true samples around it when
    /// both are at most this far from it, s (0: times must coincide, e.g. step indices).
    pub max_dt_s: f64,
    /// Window of the relative pose error, m travelled (`None`: no RPE).
    pub rpe_window_m: Option<f64>,
    /// Map the estimates onto the truth by the best rigid SE(2) transform first (off by
    /// default: the estimates are absolute, in the frame of the initial poses).
    pub align: bool,
    /// Confidence of the NEES bounds (two-sided).
    pub confidence: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            max_dt_s: 0.0,
            rpe_window_m: None,
            align: false,
            confidence: 0.95,
        }
    }
}

/// One estimated pose's error against the truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseError {
    /// Time (or step).
    pub t: f64,
    /// The robot.
    pub robot: u32,
    /// Distance the robot travelled (true path) from its first matched pose, m.
    pub distance_m: f64,
    /// The true pose.
    #[serde(skip)]
    pub truth: Se2,
    /// The estimate (after alignment, if any).
    #[serde(skip)]
    pub estimate: Se2,
    /// `x̂ − x`, m.
    pub dx_m: f64,
    /// `ŷ − y`, m.
    pub dy_m: f64,
    /// `θ̂ − θ`, wrapped, rad.
    pub dtheta_rad: f64,
    /// Position error, m.
    pub position_m: f64,
    /// `√(σ_x² + σ_y²)` of the covariance (eq. 38's σ_total), m.
    pub sigma_position_m: Option<f64>,
    /// Heading standard deviation, rad.
    pub sigma_theta_rad: Option<f64>,
    /// NEES of `(dx, dy, dθ)`.
    pub nees: Option<f64>,
    /// NEES of `(dx, dy)` against the position block.
    pub nees_position: Option<f64>,
    /// NEES of `dθ`.
    pub nees_heading: Option<f64>,
    /// The estimate's covariance (after alignment, if any).
    #[serde(skip)]
    pub covariance: Option<Matrix3<f64>>,
}

/// A set of poses' errors (one robot, or the team).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Matched poses.
    pub matched: usize,
    /// Position error, m.
    pub position_m: ErrorStats,
    /// Absolute heading error, rad.
    pub heading_rad: ErrorStats,
    /// NEES of the poses with a positive-definite covariance (poses known exactly, e.g. the
    /// given initial poses, have none).
    pub nees: Option<NeesStats>,
    /// NEES of the same poses' positions (2 degrees of freedom).
    pub nees_position: Option<NeesStats>,
    /// NEES of the same poses' headings (1 degree of freedom).
    pub nees_heading: Option<NeesStats>,
}

/// One robot's evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RobotReport {
    /// The robot.
    pub robot: u32,
    /// Its errors.
    #[serde(flatten)]
    pub summary: Summary,
    /// Estimated poses without a true pose within `max_dt_s`.
    pub unmatched: usize,
    /// Distance travelled between the first and last matched poses (true path), m.
    pub distance_m: f64,
    /// The last matched pose's position error as a percentage of the distance travelled.
    pub final_error_pct_of_distance: Option<f64>,
    /// Relative pose error over the window.
    pub rpe: Option<Rpe>,
}

/// The rigid transform applied to the estimates (`--align se2`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Alignment {
    /// Translation x, m.
    pub x_m: f64,
    /// Translation y, m.
    pub y_m: f64,
    /// Rotation, rad.
    pub theta_rad: f64,
}

/// Everything evaluated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Per robot, in robot order.
    pub robots: Vec<RobotReport>,
    /// All robots' poses together.
    pub team: Summary,
    /// The alignment, if one was applied.
    pub alignment: Option<Alignment>,
    /// Every matched pose's error, per robot in time order.
    #[serde(skip)]
    pub errors: Vec<PoseError>,
}

/// An estimated sample with the true pose at its time.
struct Matched {
    truth: Se2,
    distance_m: f64,
    estimate: Sample,
}

fn summary(errors: &[PoseError], confidence: f64) -> Result<Option<Summary>, EvalError> {
    let Some(position_m) = ErrorStats::of(errors.iter().map(|e| e.position_m)) else {
        return Ok(None);
    };
    let heading_rad = ErrorStats::of(errors.iter().map(|e| e.dtheta_rad)).unwrap_or(position_m);
    // Poses known exactly (a singular covariance, e.g. given initial poses) have no NEES.
    let with_nees = || errors.iter().filter(|e| e.nees.is_some());
    let values: Vec<f64> = with_nees().filter_map(|e| e.nees).collect();
    let nees = NeesStats::of(&values, confidence)?;
    let values: Vec<f64> = with_nees().filter_map(|e| e.nees_position).collect();
    let nees_position = NeesStats::of_dof(&values, 2, confidence)?;
    let values: Vec<f64> = with_nees().filter_map(|e| e.nees_heading).collect();
    let nees_heading = NeesStats::of_dof(&values, 1, confidence)?;
    Ok(Some(Summary {
        matched: errors.len(),
        position_m,
        heading_rad,
        nees,
        nees_position,
        nees_heading,
    }))
}

fn check(o: &Options) -> Result<(), EvalError> {
    if !(o.max_dt_s.is_finite() && o.max_dt_s >= 0.0) {
        return Err(EvalError::invalid(
            "max_dt_s",
            format!("must be finite and ≥ 0, got {}", o.max_dt_s),
        ));
    }
    if let Some(w) = o.rpe_window_m
        && !(w.is_finite() && w > 0.0)
    {
        return Err(EvalError::invalid(
            "rpe_window_m",
            format!("must be finite and > 0, got {w}"),
        ));
    }
    crate::chi2_bounds(3, o.confidence, 1.0).map(|_| ())
}

/// Evaluates `estimate` against `truth` (one trajectory per robot in each; every estimated
/// robot needs a true trajectory).
pub fn evaluate(
    truth: &[Trajectory],
    estimate: &[Trajectory],
    o: &Options,
) -> Result<Evaluation, EvalError> {
    check(o)?;
    let truth: BTreeMap<u32, &Trajectory> = truth.iter().map(|t| (t.robot(), t)).collect();
    let mut estimates: Vec<&Trajectory> = estimate.iter().collect();
    estimates.sort_by_key(|t| t.robot());
    // Match first (alignment needs every pair).
    let mut matched: Vec<(u32, Vec<Matched>, usize)> = Vec::new();
    for est in &estimates {
        let tr = truth.get(&est.robot()).ok_or_else(|| {
            EvalError::invalid(
                "estimate",
                format!("robot {} has no true trajectory", est.robot()),
            )
        })?;
        let mut pairs = Vec::new();
        let mut unmatched = 0;
        for s in est.samples() {
            match tr.at(s.t, o.max_dt_s) {
                Some((truth, distance_m)) => pairs.push(Matched {
                    truth,
                    distance_m,
                    estimate: *s,
                }),
                None => unmatched += 1,
            }
        }
        matched.push((est.robot(), pairs, unmatched));
    }
    if matched.iter().all(|m| m.1.is_empty()) {
        return Err(EvalError::invalid(
            "estimate",
            format!(
                "no estimated pose has a true pose at its time (within {} s)",
                o.max_dt_s
            ),
        ));
    }
    let alignment = if o.align {
        let pts: Vec<([f64; 2], [f64; 2])> = matched
            .iter()
            .flat_map(|m| m.1.iter())
            .map(|m| {
                (
                    [m.estimate.pose.x, m.estimate.pose.y],
                    [m.truth.x, m.truth.y],
                )
            })
            .collect();
        Some(align_se2(&pts)?)
    } else {
        None
    };
    let mut robots = Vec::new();
    let mut all = Vec::new();
    for (robot, pairs, unmatched) in matched {
        let d0 = pairs.first().map_or(0.0, |p| p.distance_m);
        let errors: Vec<PoseError> = pairs
            .iter()
            .map(|m| {
                let s = match &alignment {
                    Some(g) => m.estimate.transformed(g),
                    None => m.estimate,
                };
                let (t, truth, d, est, cov) = (s.t, m.truth, m.distance_m, s.pose, s.covariance);
                let e: Vector3<f64> = est.error_from(&truth);
                PoseError {
                    t,
                    robot,
                    distance_m: d - d0,
                    truth,
                    estimate: est,
                    dx_m: e.x,
                    dy_m: e.y,
                    dtheta_rad: e.z,
                    position_m: e.x.hypot(e.y),
                    sigma_position_m: cov.map(|c| (c[(0, 0)] + c[(1, 1)]).max(0.0).sqrt()),
                    sigma_theta_rad: cov.map(|c| c[(2, 2)].max(0.0).sqrt()),
                    nees: cov.and_then(|c| nees(&e, &c)),
                    nees_position: cov.and_then(|c| nees_position(&e, &c)),
                    nees_heading: cov.and_then(|c| nees_heading(&e, &c)),
                    covariance: cov,
                }
            })
            .collect();
        let Some(summary) = summary(&errors, o.confidence)? else {
            robots.push(RobotReport {
                robot,
                summary: Summary {
                    matched: 0,
                    position_m: ErrorStats::empty(),
                    heading_rad: ErrorStats::empty(),
                    nees: None,
                    nees_position: None,
                    nees_heading: None,
                },
                unmatched,
                distance_m: 0.0,
                final_error_pct_of_distance: None,
                rpe: None,
            });
            continue;
        };
        let distance_m = errors.last().map_or(0.0, |e| e.distance_m);
        let final_error_pct_of_distance = errors
            .last()
            .filter(|_| distance_m > 1e-9)
            .map(|e| 100.0 * e.position_m / distance_m);
        let rpe = o.rpe_window_m.and_then(|w| {
            let m: Vec<(f64, Se2, Se2)> = errors
                .iter()
                .map(|e| (e.distance_m, e.truth, e.estimate))
                .collect();
            rpe(&m, w)
        });
        robots.push(RobotReport {
            robot,
            summary,
            unmatched,
            distance_m,
            final_error_pct_of_distance,
            rpe,
        });
        all.extend(errors);
    }
    let team = summary(&all, o.confidence)?.ok_or_else(|| {
        EvalError::invalid("estimate", "no estimated pose has a true pose at its time")
    })?;
    Ok(Evaluation {
        robots,
        team,
        alignment: alignment.map(|g| Alignment {
            x_m: g.x,
            y_m: g.y,
            theta_rad: g.theta,
        }),
        errors: all,
    })
}
