//! Step targets on (and inside) the stationary robot's visibility ring, and the planned step to
//! them.

use super::TunnelConfig;
use crate::scenario::ellipse_margin;
use crate::{Ellipse, Plan, PlanError, PlanOptions, Scenario, plan};

/// A path the robot may drive: its RK4 re-integration clears every constraint by −1 mm and ends
/// within 1 cm of the target, and the transcription is feasible to 1e-3 (optimality is not
/// required; it is reported per step as `converged`).
pub(super) fn verified(p: &Plan) -> bool {
    p.max_violation <= 1e-3 && p.min_clearance_m >= -1e-3 && p.final_position_error_m < 1e-2
}

/// Appendix E `finalPos`: the point of the ring `r = r_max` around `s` with the largest `y`
/// that keeps ε from the x walls, stays within the y extent and keeps `eps + clearance` from
/// every obstacle. `None` if no point qualifies.
pub(super) fn final_position(
    cfg: &TunnelConfig,
    s: [f64; 2],
    obstacles: &[Ellipse],
) -> Option<[f64; 2]> {
    final_positions(cfg, s, obstacles).first().copied()
}

/// All admissible ring points, most advanced first, at least 1.5 m apart: the fall-backs when
/// the most advanced one cannot be reached (Appendix E checks admissibility, not reachability).
pub(super) fn final_positions(
    cfg: &TunnelConfig,
    s: [f64; 2],
    obstacles: &[Ellipse],
) -> Vec<[f64; 2]> {
    ring_points(cfg, s, cfg.visibility.r_max, obstacles, 4000)
}

/// The admissible points of the circle of radius `r` around `s` (`n` samples): ε inside the x
/// walls, within the y extent, `eps + target_clearance_m` from every obstacle; most advanced in
/// `y` first, at least 1.5 m apart.
pub(super) fn ring_points(
    cfg: &TunnelConfig,
    s: [f64; 2],
    r: f64,
    obstacles: &[Ellipse],
    n: usize,
) -> Vec<[f64; 2]> {
    let eps = cfg.visibility.eps;
    let (x, y) = (cfg.tunnel.x, cfg.tunnel.y);
    let mut pts: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            [s[0] + r * a.cos(), s[1] + r * a.sin()]
        })
        .filter(|p| p[0] >= x[0] + eps && p[0] <= x[1] - eps && p[1] >= y[0] && p[1] <= y[1])
        .filter(|p| {
            obstacles
                .iter()
                .all(|e| ellipse_margin(e, eps, *p) >= cfg.obstacles.target_clearance_m)
        })
        .collect();
    pts.sort_by(|a, b| b[1].total_cmp(&a[1]));
    let mut out: Vec<[f64; 2]> = Vec::new();
    for p in pts {
        if out.iter().all(|q| (q[0] - p[0]).hypot(q[1] - p[1]) >= 1.5) {
            out.push(p);
        }
    }
    out
}

/// The single-step problem of the robot at `m` driving to `target` inside the visibility ring
/// of the stationary robot at `s`, among `obstacles`, in the tunnel of `cfg`.
pub(super) fn step_problem(
    cfg: &TunnelConfig,
    m: [f64; 3],
    s: [f64; 2],
    target: [f64; 2],
    obstacles: &[Ellipse],
) -> Scenario {
    Scenario {
        start: m,
        v_max: cfg.robots.v_max,
        w_max: cfg.robots.w_max_deg_s.to_radians(),
        stationary: s,
        r_max: cfg.visibility.r_max,
        eps: cfg.visibility.eps,
        x_bounds: cfg.tunnel.x,
        y_bounds: cfg.tunnel.y,
        heading_bounds: None,
        target,
        ellipses: obstacles.to_vec(),
        rectangles: Vec::new(),
    }
}

/// Validates and plans `scenario`, counting the call in `plans`.
pub(super) fn solve(
    scenario: &Scenario,
    options: &PlanOptions,
    plans: &mut usize,
) -> Result<Plan, PlanError> {
    *plans += 1;
    scenario.validate().and_then(|()| plan(scenario, options))
}

/// The problem of the step a run stopped before, for `failed_step.toml`: `mover` (1 or 2) from
/// its pose in `robots` to the most advanced admissible ring point around the other robot — or,
/// when none is admissible, the most advanced ring point inside the walls whatever the
/// obstacles (so `twobot plan` shows what blocks it).
pub(super) fn stop_problem(
    cfg: &TunnelConfig,
    robots: &[[f64; 3]; 2],
    mover: usize,
    obstacles: &[Ellipse],
) -> Scenario {
    let m = robots[mover - 1];
    let s = [robots[2 - mover][0], robots[2 - mover][1]];
    let target = final_position(cfg, s, obstacles)
        .or_else(|| final_position(cfg, s, &[]))
        .unwrap_or([m[0], m[1]]);
    step_problem(cfg, m, s, target, obstacles)
}

/// Plans the move of the robot at `m` to the ring around `s`: the admissible targets (most
/// advanced first, ahead of the mover, not within ε of it — that would be no step at all), up to
/// [`TARGETS_TRIED`] of them until one gives a verified plan. `None` when no target is
/// admissible; otherwise the verified plan, or the last unverified one, or the error with the
/// problem that gave it.
pub(super) fn plan_to_ring(
    cfg: &TunnelConfig,
    options: &PlanOptions,
    m: [f64; 3],
    s: [f64; 2],
    obstacles: &[Ellipse],
    plans: &mut usize,
) -> Option<Result<(Scenario, Plan), (Scenario, PlanError)>> {
    let eps = cfg.visibility.eps;
    // Fall-backs never lead backwards: a target below the mover's own y would only make the
    // pair wander; the other robot moving instead (or new obstacles) is the better remedy.
    let targets: Vec<[f64; 2]> = final_positions(cfg, s, obstacles)
        .into_iter()
        .filter(|t| (t[0] - m[0]).hypot(t[1] - m[1]) > eps && t[1] > m[1])
        .collect();
    if targets.is_empty() {
        return None;
    }
    let mut result = None;
    for &target in targets.iter().take(TARGETS_TRIED) {
        let scenario = step_problem(cfg, m, s, target, obstacles);
        let unverified = matches!(&result, Some(Ok(_)));
        match solve(&scenario, options, plans) {
            Ok(p) => {
                // A plan that fails its verification is kept only until a later target gives
                // a verified one.
                let good = verified(&p);
                if good || !unverified {
                    result = Some(Ok((scenario, p)));
                }
                if good {
                    break;
                }
            }
            Err(e @ PlanError::Infeasible(..)) if !unverified => result = Some(Err((scenario, e))),
            Err(PlanError::Infeasible(..)) => {}
            Err(e) => {
                result = Some(Err((scenario, e)));
                break;
            }
        }
    }
    result
}

/// Ring targets tried per step before the new obstacles are drawn again.
pub(crate) const TARGETS_TRIED: usize = 8;
