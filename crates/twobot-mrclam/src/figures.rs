//! The report's figures: the team's position error and NEES against time for every
//! configuration, and one robot's true and estimated paths.

use std::collections::BTreeMap;

use twobot_eval::Trajectory;
use twobot_plot::{self as plot, PlotError};

use crate::ConfigResult;

/// `(team error, NEES, robot's path)` as SVG: times from `t0` (Unix s), the path of `robot`
/// with its true path `truth`.
pub fn figures(
    results: &[ConfigResult],
    t0: f64,
    robot: u32,
    truth: &Trajectory,
) -> Result<(String, String, String), PlotError> {
    let mut err = Vec::new();
    let mut nees = Vec::new();
    let mut bound: f64 = 0.0;
    for c in results {
        // Team error at each node: the RMS over the robots matched there.
        let mut at: BTreeMap<u64, (f64, f64, usize, f64, usize)> = BTreeMap::new();
        for e in &c.evaluation.errors {
            let k = at.entry(e.t.to_bits()).or_insert((e.t, 0.0, 0, 0.0, 0));
            k.1 += e.position_m * e.position_m;
            k.2 += 1;
            if let Some(v) = e.nees {
                k.3 += v;
                k.4 += 1;
            }
        }
        let mut pts: Vec<(f64, f64, f64)> = at
            .values()
            .map(|(t, s, n, v, m)| {
                (
                    t - t0,
                    (s / *n as f64).sqrt(),
                    if *m > 0 { v / *m as f64 } else { f64::NAN },
                )
            })
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        err.push(plot::Series {
            name: c.label(),
            points: pts.iter().map(|p| (p.0, p.1)).collect(),
        });
        nees.push(plot::Series {
            name: c.label(),
            points: pts
                .iter()
                .filter(|p| p.2.is_finite())
                .map(|p| (p.0, p.2))
                .collect(),
        });
        if let Some(n) = c.evaluation.team.nees {
            bound = bound.max(n.pose_bounds.1);
        }
    }
    let x1 = nees
        .iter()
        .flat_map(|s| s.points.last().map(|p| p.0))
        .fold(0.0, f64::max);
    let team = plot::render_panels(
        "twobot mrclam: team position error against time",
        &[plot::Panel::lines(
            "RMS over the robots at each node",
            "time since the window's start (s)",
            "team position error (m)",
            err,
        )],
    )?;
    nees.push(plot::Series {
        name: "NEES bound for one pose (χ²(3), 97.5 %)".into(),
        points: vec![(0.0, bound), (x1, bound)],
    });
    let mut panel = plot::Panel::lines(
        "mean NEES over the robots at each node (ideal 3; clipped at 60)",
        "time since the window's start (s)",
        "NEES",
        nees,
    );
    panel.y_limits = Some((0.0, 60.0));
    let nees_svg = plot::render_panels(
        "twobot mrclam: NEES of the team's poses against time",
        &[panel],
    )?;
    let mut map = vec![plot::Series {
        name: format!("robot {robot}: truth (Vicon)"),
        points: truth
            .samples()
            .iter()
            .map(|s| (s.pose.x, s.pose.y))
            .collect(),
    }];
    for c in results {
        if let Some(t) = c.estimates.iter().find(|t| t.robot() == robot) {
            map.push(plot::Series {
                name: c.label(),
                points: t.samples().iter().map(|s| (s.pose.x, s.pose.y)).collect(),
            });
        }
    }
    let mut m = plot::Panel::lines(
        &format!("robot {robot}: true and estimated paths"),
        "x (m)",
        "y (m)",
        map,
    );
    m.equal_aspect = true;
    let path = plot::render_panels(&format!("twobot mrclam: robot {robot}'s path"), &[m])?;
    Ok((team, nees_svg, path))
}
