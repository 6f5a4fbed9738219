//! The search policy: a depth-first search over step sequences with the minimum-time planner as
//! its step.
//!
//! At each configuration of the pair the candidate steps are both robots' moves (the expected
//! mover's and, with `swap_when_stuck`, the other's) to admissible points on three circles around
//! the stationary robot — the ring `r = r_max` and two inside it, for shorter steps where the
//! ring is blocked (in a corridor too narrow for the robots to pass each other the rear one
//! closes up and the front one goes on) — that the mover's grid reach inside the visibility
//! annulus includes ([`Reach`]). They are ranked: forward steps (at least [`MIN_PROGRESS_M`]
//! nearer the tunnel's end along the free space known, [`DistanceToEnd`], which sees a pocket's
//! far end as far) before sideways ones; then those from whose target the next mover still has
//! an admissible ring point ahead (a one-step look-ahead); then by the distance left. They are
//! planned in that order until [`BATCH`] verify (sideways ones only when no forward one did), and
//! the one with the most progress per second of driving is driven.
//!
//! A configuration whose candidates all fail (or whose `search_candidates` plans are spent) is a
//! dead end: the robot that arrived there drives back to where it came from (a backtracking
//! step, planned and verified like any other) and the next candidate of the earlier
//! configuration is tried; when the way back cannot be planned (an obstacle seen at the dead end
//! may close it) the earlier configuration's candidates are tried from where the robots stand.
//! Configurations already visited (both robots within 1 m) are not entered again.
//!
//! New obstacles appear (Appendix E's draw, ahead of the stationary robot) when the stationary
//! robot stands further along the tunnel than at every earlier draw — the tunnel is revealed as
//! the pair advances, and wandering or returning adds nothing — and are never drawn again
//! because a step failed: the world does not bend to the policy.

use rand_xoshiro::Xoshiro256PlusPlus;

use super::passability::{DistanceToEnd, Reach};
use super::targets::{ring_points, solve, step_problem, verified};
use super::{Exploration, ExploreStep, Policy, TunnelConfig, draw_obstacles, initial_robots};
use crate::{Ellipse, Plan, PlanOptions, Scenario};

/// Radii of the target circles around the stationary robot, as fractions of `r_max` (a circle
/// within ε + 0.25 m of the stationary robot is left out).
pub const TARGET_RADII: [f64; 3] = [1.0, 0.7, 0.4];

/// Verified candidates compared per step (by progress per driving time).
pub const BATCH: usize = 2;

/// The least a forward step brings its mover nearer the tunnel's end along the free space, m;
/// the other (sideways) steps are tried only when no forward one verifies.
pub const MIN_PROGRESS_M: f64 = 0.1;

/// Two configurations whose robots are both within this distance (m) count as the same.
const SAME_CONFIGURATION_M: f64 = 1.0;

fn xy(p: [f64; 3]) -> [f64; 2] {
    [p[0], p[1]]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// A step to try: robot `mover` (1 or 2) to `target`.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    mover: usize,
    target: [f64; 2],
    /// It brings the mover at least [`MIN_PROGRESS_M`] nearer the end.
    forward: bool,
}

/// A configuration of the pair on the search path.
struct Node {
    /// Its candidates, best first.
    candidates: Vec<Candidate>,
    /// Candidates planned here so far.
    planned: usize,
    /// The mover the robots' alternation expects here.
    expected: usize,
    /// The driven step that arrived here (an index into the run's steps; `None` at the start).
    arrival: Option<usize>,
    /// The distance to the end among the obstacles known when it was computed (obstacles only
    /// ever grow, so their count tells when it is stale).
    to_end: DistanceToEnd,
    /// That count.
    known: usize,
}

/// The candidate steps from `robots`, best first (module docs), leaving out those that lead to
/// a configuration already `visited`.
fn candidates(
    cfg: &TunnelConfig,
    robots: &[[f64; 3]; 2],
    expected: usize,
    obstacles: &[Ellipse],
    to_end: &DistanceToEnd,
    visited: &[[[f64; 2]; 2]],
) -> Vec<Candidate> {
    let (eps, r_max) = (cfg.visibility.eps, cfg.visibility.r_max);
    let movers: &[usize] = if cfg.swap_when_stuck {
        &[expected, 3 - expected]
    } else {
        &[expected]
    };
    let mut ranked: Vec<(bool, f64, bool, Candidate)> = Vec::new();
    for &k in movers {
        let (m, s) = (xy(robots[k - 1]), xy(robots[2 - k]));
        let reach = Reach::new(cfg, s, m, obstacles);
        let from = to_end.at(m);
        for f in TARGET_RADII {
            let r = f * r_max;
            if r < eps + 0.25 {
                continue;
            }
            for t in ring_points(cfg, s, r, obstacles, 1000) {
                let left = to_end.at(t);
                if dist(t, m) <= eps || !left.is_finite() || !reach.reaches(t) {
                    continue;
                }
                let forward = left <= from - MIN_PROGRESS_M;
                let mut at = [s; 2];
                at[k - 1] = t;
                let seen = visited.iter().any(|v| {
                    dist(v[0], at[0]) < SAME_CONFIGURATION_M
                        && dist(v[1], at[1]) < SAME_CONFIGURATION_M
                });
                if seen {
                    continue;
                }
                let onward = ring_points(cfg, t, r_max, obstacles, 360)
                    .iter()
                    .any(|p| dist(*p, s) > eps && p[1] > s[1]);
                let c = Candidate {
                    mover: k,
                    target: t,
                    forward,
                };
                ranked.push((onward, left, k == expected, c));
            }
        }
    }
    ranked.sort_by(|a, b| {
        b.3.forward
            .cmp(&a.3.forward)
            .then(b.0.cmp(&a.0))
            .then(a.1.total_cmp(&b.1))
            .then(b.2.cmp(&a.2))
    });
    ranked.into_iter().map(|c| c.3).collect()
}

/// Drives a verified step: records it, moves its robot.
fn drive(
    out: &mut Exploration,
    robots: &mut [[f64; 3]; 2],
    step: ExploreStep,
    on_step: &mut impl FnMut(usize, &ExploreStep),
) {
    let k = usize::from(step.mover);
    let t = step.scenario.target;
    let heading = step.plan.states.last().map_or(robots[k - 1][2], |s| s[2]);
    robots[k - 1] = [t[0], t[1], heading];
    out.robots = *robots;
    on_step(out.steps.len() + 1, &step);
    out.steps.push(step);
}

/// Progress per driving time, m/s: the mover's distance to the end reduced, over the plan's
/// `t_f`.
fn progress_rate(to_end: &DistanceToEnd, sc: &Scenario, p: &Plan) -> f64 {
    (to_end.at([sc.start[0], sc.start[1]]) - to_end.at(sc.target)) / p.t_f.max(1e-9)
}

/// Plans `scenario` and returns the plan when it verifies.
fn verified_plan(scenario: &Scenario, options: &PlanOptions, plans: &mut usize) -> Option<Plan> {
    solve(scenario, options, plans).ok().filter(verified)
}

/// Runs the search exploration.
pub(super) fn run(
    cfg: &TunnelConfig,
    mut rng: Xoshiro256PlusPlus,
    options: &PlanOptions,
    mut on_step: impl FnMut(usize, &ExploreStep),
) -> Exploration {
    let mut robots = initial_robots(cfg);
    let eps = cfg.visibility.eps;
    let mut obstacles: Vec<Ellipse> = cfg.ellipse.clone();
    let mut out = Exploration::new(Policy::Search, robots);
    let mut visited = vec![[xy(robots[0]), xy(robots[1])]];
    // The stationary robot's y at the last draw of new obstacles.
    let mut frontier = f64::NEG_INFINITY;
    // Arriving at a configuration: new obstacles ahead of the stationary robot when it stands
    // beyond the frontier, then the candidates.
    let mut arrive = |robots: &[[f64; 3]; 2],
                      expected: usize,
                      arrival: Option<usize>,
                      obstacles: &mut Vec<Ellipse>,
                      visited: &[[[f64; 2]; 2]],
                      out: &mut Exploration| {
        let (s, m) = (xy(robots[2 - expected]), xy(robots[expected - 1]));
        if s[1] > frontier {
            frontier = s[1];
            if !draw_obstacles(cfg, &mut rng, s, m, obstacles) {
                out.unplaced += 1;
            }
        }
        let to_end = DistanceToEnd::new(cfg, obstacles);
        Node {
            candidates: candidates(cfg, robots, expected, obstacles, &to_end, visited),
            planned: 0,
            expected,
            arrival,
            to_end,
            known: obstacles.len(),
        }
    };
    let root = arrive(&robots, 2, None, &mut obstacles, &visited, &mut out);
    let mut stack = vec![root];
    while let Some(node) = stack.last_mut() {
        if out.steps.len() >= cfg.max_steps {
            let why = format!(
                "the tunnel's end was not reached in {} ({} of them back out of dead ends)",
                super::steps(cfg.max_steps),
                out.backtracks
            );
            out.stop(cfg, node.expected, obstacles, why);
            return out;
        }
        // Plan candidates in rank order until BATCH verify (or the budget is spent); drive the
        // one with the most progress per driving time. The other verified ones stay for a
        // later visit (after a backtrack), the failed ones are dropped.
        let mut batch: Vec<(usize, Scenario, Plan)> = Vec::new();
        let mut i = 0;
        while batch.len() < BATCH
            && node.planned < cfg.search_candidates
            && i < node.candidates.len()
        {
            let c = node.candidates[i];
            // A sideways step only when no forward one verifies.
            if !c.forward && !batch.is_empty() {
                break;
            }
            let k = c.mover;
            let sc = step_problem(cfg, robots[k - 1], xy(robots[2 - k]), c.target, &obstacles);
            node.planned += 1;
            match verified_plan(&sc, options, &mut out.plans) {
                Some(p) => {
                    batch.push((i, sc, p));
                    i += 1;
                }
                None => {
                    node.candidates.remove(i);
                }
            }
        }
        if node.known != obstacles.len() {
            node.to_end = DistanceToEnd::new(cfg, &obstacles);
            node.known = obstacles.len();
        }
        let to_end = &node.to_end;
        let rate = |b: &(usize, Scenario, Plan)| progress_rate(to_end, &b.1, &b.2);
        let best = batch.into_iter().max_by(|a, b| rate(a).total_cmp(&rate(b)));
        if let Some((i, sc, p)) = best {
            let c = node.candidates.remove(i);
            let k = c.mover;
            let swapped = k != node.expected;
            out.swaps += usize::from(swapped);
            let step = ExploreStep {
                mover: k as u8,
                swapped,
                backtrack: false,
                scenario: sc,
                plan: p,
            };
            drive(&mut out, &mut robots, step, &mut on_step);
            if c.target[1] >= cfg.tunnel.y[1] - eps {
                out.reached_end = true;
                out.obstacles = obstacles;
                return out;
            }
            visited.push([xy(robots[0]), xy(robots[1])]);
            let arrival = Some(out.steps.len() - 1);
            let next = arrive(&robots, 3 - k, arrival, &mut obstacles, &visited, &mut out);
            stack.push(next);
            continue;
        }
        // A dead end: every candidate tried.
        let Some(arrival) = node.arrival else {
            let why = format!(
                "the search policy tried every step sequence within its budget ({} candidates \
                 per configuration, {} backtracks) and found no way on",
                cfg.search_candidates, out.backtracks
            );
            let expected = node.expected;
            out.stop(cfg, expected, obstacles, why);
            return out;
        };
        let came = &out.steps[arrival];
        let k = usize::from(came.mover);
        let back = [came.scenario.start[0], came.scenario.start[1]];
        let sc = step_problem(
            cfg,
            robots[k - 1],
            came.scenario.stationary,
            back,
            &obstacles,
        );
        stack.pop();
        let Some(p) = verified_plan(&sc, options, &mut out.plans) else {
            out.unreturned += 1;
            continue;
        };
        out.backtracks += 1;
        let step = ExploreStep {
            mover: k as u8,
            swapped: false,
            backtrack: true,
            scenario: sc,
            plan: p,
        };
        drive(&mut out, &mut robots, step, &mut on_step);
    }
    out
}
