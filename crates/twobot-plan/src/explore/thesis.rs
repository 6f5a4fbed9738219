//! The thesis' greedy policy (Appendix E, sec. 7.1.4(2)): the next target is the most advanced
//! point of the ring `r = r_max`, one step at a time, with the fall-backs listed in the module
//! above (next ring points, a role swap, up to ten draws of the new obstacles); then it stops.

use rand_xoshiro::Xoshiro256PlusPlus;

use super::Policy;
use super::targets::{plan_to_ring, verified};
use super::{Exploration, ExploreStep, TunnelConfig, draw_obstacles, initial_robots};
use crate::{Ellipse, PlanError, PlanOptions};

/// Runs the greedy exploration.
pub(super) fn run(
    cfg: &TunnelConfig,
    mut rng: Xoshiro256PlusPlus,
    options: &PlanOptions,
    mut on_step: impl FnMut(usize, &ExploreStep),
) -> Exploration {
    let mut robots = initial_robots(cfg);
    let eps = cfg.visibility.eps;
    let mut obstacles: Vec<Ellipse> = cfg.ellipse.clone();
    let mut out = Exploration::new(Policy::Thesis, robots);
    let mut mover = 2usize;
    for step in 0..cfg.max_steps {
        let s = [robots[2 - mover][0], robots[2 - mover][1]];
        let m = robots[mover - 1];
        // New obstacles ahead of the stationary robot, clear of both robots and leaving a
        // final position. New obstacles that wall the step off (the planner finds no path)
        // are drawn again, as Appendix E's `singleObs` redraws obstacles too close to a robot.
        let before = obstacles.len();
        let mut attempt = 0;
        let mut swapped = false;
        let (scenario, p) = loop {
            attempt += 1;
            obstacles.truncate(before);
            if !draw_obstacles(cfg, &mut rng, s, [m[0], m[1]], &mut obstacles) {
                let why = format!(
                    "step {}: no room for another obstacle after 500 draws",
                    step + 1
                );
                out.stop(cfg, mover, obstacles, why);
                return out;
            }
            let mut result = plan_to_ring(cfg, options, m, s, &obstacles, &mut out.plans);
            let stuck = !matches!(&result, Some(Ok((_, p))) if verified(p));
            if stuck && cfg.swap_when_stuck {
                // The mover cannot reach the ring: let the other robot move instead (an
                // extension; the thesis strictly alternates).
                let other = robots[2 - mover];
                let instead = plan_to_ring(
                    cfg,
                    options,
                    other,
                    [m[0], m[1]],
                    &obstacles,
                    &mut out.plans,
                );
                if let Some(Ok((sc, p))) = instead
                    && verified(&p)
                {
                    mover = 3 - mover;
                    out.swaps += 1;
                    swapped = true;
                    result = Some(Ok((sc, p)));
                }
            }
            let redraw = attempt < 10 && cfg.obstacles.per_step > 0;
            match result {
                None if redraw => out.redrawn += 1,
                None => {
                    let why = format!(
                        "step {}: no final position on the ring ahead of the mover, clear of walls and obstacles",
                        step + 1
                    );
                    out.stop(cfg, mover, obstacles, why);
                    return out;
                }
                Some(Ok(found)) => break found,
                Some(Err((_, PlanError::Infeasible(..)))) if redraw => out.redrawn += 1,
                Some(Err((sc, e))) => {
                    let why = format!(
                        "step {}: robot {mover} from ({:.2}, {:.2}) with robot {} at ({:.2}, {:.2}), {} obstacles: {e}",
                        step + 1,
                        m[0],
                        m[1],
                        3 - mover,
                        s[0],
                        s[1],
                        obstacles.len()
                    );
                    out.failed = Some(sc);
                    out.stop(cfg, mover, obstacles, why);
                    return out;
                }
            }
        };
        let target = scenario.target;
        // A verified feasible path is driven even when the optimality test did not pass within
        // the iteration limit (reported per step as `converged = false`).
        if !verified(&p) {
            let why = format!(
                "step {}: the planner did not converge (max violation {:.2e}, clearance {:+.4} m at {})",
                step + 1,
                p.max_violation,
                p.min_clearance_m,
                p.tightest
            );
            out.failed = Some(scenario);
            out.stop(cfg, mover, obstacles, why);
            return out;
        }
        let end = p.states.last().copied().unwrap_or(m);
        robots[mover - 1] = [target[0], target[1], end[2]];
        // The end: a robot within ε of the tunnel's end (the walls may keep the ring from
        // reaching y_ub itself).
        let done = target[1] >= cfg.tunnel.y[1] - eps;
        let st = ExploreStep {
            mover: mover as u8,
            swapped,
            backtrack: false,
            scenario,
            plan: p,
        };
        on_step(step + 1, &st);
        out.steps.push(st);
        out.robots = robots;
        if done {
            out.reached_end = true;
            break;
        }
        mover = 3 - mover;
    }
    if !out.reached_end {
        let why = format!(
            "the tunnel's end was not reached in {}",
            super::steps(cfg.max_steps)
        );
        out.stop(cfg, mover, obstacles, why);
    } else {
        out.obstacles = obstacles;
    }
    out
}
