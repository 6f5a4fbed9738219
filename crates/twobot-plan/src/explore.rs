//! Multi-step tunnel exploration (thesis sec. 7.1.4(2), Fig. 7.7-7.8, Table 7.7, Appendix E).
//!
//! The robots alternate: the stationary robot stays, the mover plans a minimum-time step to the
//! point of most advance in `y` on the stationary robot's visibility ring `r = r_max` that keeps
//! ε from the tunnel's x walls and a clearance from every obstacle (Appendix E `finalPos`).
//! Before each step new random ellipses (seeded) appear within `r_max` ahead of the stationary
//! robot (Appendix E `singleObs`: `Cx` anywhere across the tunnel, `Cy ∈ [y_s, y_s + r_max]`,
//! semi-axes in [0.5, 2] m, any orientation, not too close to either robot). Unlike the
//! thesis, whose solver crashed with five obstacles and so kept only the previous and the new
//! one, every obstacle seen so far stays in every step's problem. The run ends when a mover
//! comes within ε of the tunnel's end (`y_ub`), or stops with the reason.
//!
//! Extensions beyond Appendix E, each because a run otherwise stopped or wandered:
//! - when the most advanced ring point cannot be reached, the next ones (at least 1.5 m apart,
//!   never behind the mover) are tried, up to eight;
//! - when the mover reaches none, the other robot moves instead (`swap_when_stuck`);
//! - a new obstacle is drawn again when it would leave no final position, wall the tunnel off
//!   (a flood fill of the tunnel grid) or make the step infeasible (up to 10 draws).
//!
//! `TUNNEL.toml` (every key optional; defaults after `=`): `max_steps = 40`,
//! `swap_when_stuck = true`; `[tunnel]` `x = [-2, 7]`, `y = [0, 30]` (m); `[robots]`
//! `robot1_position = [5, 0]`, `robot1_theta_deg = 90`, `robot2_position = [0, 0]`,
//! `robot2_theta_deg = 90` (m; degrees counter-clockwise from +x, REP-103; robot 2 moves
//! first), `v_max = 5` (m/s), `w_max_deg_s = 22.5`; `[visibility]`
//! `r_max = 5`, `eps = 1` (m); `[obstacles]` `per_step = 1`, `semi_axes = [0.5, 2]` (m),
//! `robot_clearance_m = 0.5`, `target_clearance_m = 0.5`. Top-level keys come before the
//! first table.

use serde::Deserialize;

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::grid::{Grid, RES};
use crate::scenario::ellipse_margin;
use crate::{Ellipse, Plan, PlanError, PlanOptions, Scenario, plan};

/// Most steps of one exploration (`max_steps`): at 0.05-1 s of solving per step, up to about a
/// quarter of an hour.
pub const MAX_STEPS: usize = 1000;

/// Most new obstacles per step (`obstacles.per_step`).
pub const MAX_OBSTACLES_PER_STEP: usize = 100;

/// `TUNNEL.toml`; every table and field is optional, defaults are Table 7.7 and Appendix E.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TunnelConfig {
    /// `[tunnel]`.
    pub tunnel: TunnelSpec,
    /// `[robots]`.
    pub robots: RobotsSpec,
    /// `[visibility]`.
    pub visibility: VisibilitySpec,
    /// `[obstacles]`.
    pub obstacles: ObstacleSpec,
    /// Largest number of steps before giving up.
    pub max_steps: usize,
    /// When the mover cannot reach the ring (all targets tried, obstacles redrawn), let the
    /// other robot move instead (an extension; the thesis strictly alternates). Default true.
    pub swap_when_stuck: bool,
}

/// The tunnel (Table 7.7: x ∈ [−2, 7] m, y ∈ [0, 30] m).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TunnelSpec {
    /// x walls, m (the robots keep ε from them).
    pub x: [f64; 2],
    /// y extent, m; the run ends at `y[1]`.
    pub y: [f64; 2],
}

/// Initial poses and limits (Appendix E: stationary robot 1 at (5, 0), robot 2 at (0, 0), both
/// facing +y, θ = 90°; Table 7.7: v_max 5 m/s, ω_max π/8 rad/s). Headings counter-clockwise
/// from +x (REP-103).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotsSpec {
    /// Robot 1 (stationary in the first step), m.
    pub robot1_position: [f64; 2],
    /// Robot 1's heading, degrees counter-clockwise from +x.
    pub robot1_theta_deg: f64,
    /// Robot 2 (moves first), m.
    pub robot2_position: [f64; 2],
    /// Robot 2's heading, degrees counter-clockwise from +x.
    pub robot2_theta_deg: f64,
    /// m/s.
    pub v_max: f64,
    /// deg/s.
    pub w_max_deg_s: f64,
}

/// Table 7.7: r_max 5 m, ε 1 m.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisibilitySpec {
    /// m.
    pub r_max: f64,
    /// m.
    pub eps: f64,
}

/// Random obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleSpec {
    /// New ellipses per step (thesis: 1).
    pub per_step: usize,
    /// Semi-axis range, m (Appendix E: 0.5-2).
    pub semi_axes: [f64; 2],
    /// Clearance beyond ε a new obstacle keeps from both robots, m.
    pub robot_clearance_m: f64,
    /// Clearance beyond ε the chosen final position keeps from every obstacle, m.
    pub target_clearance_m: f64,
}

impl Default for TunnelSpec {
    fn default() -> Self {
        Self {
            x: [-2.0, 7.0],
            y: [0.0, 30.0],
        }
    }
}

impl Default for RobotsSpec {
    fn default() -> Self {
        Self {
            robot1_position: [5.0, 0.0],
            robot1_theta_deg: 90.0,
            robot2_position: [0.0, 0.0],
            robot2_theta_deg: 90.0,
            v_max: 5.0,
            w_max_deg_s: 22.5,
        }
    }
}

impl Default for VisibilitySpec {
    fn default() -> Self {
        Self {
            r_max: 5.0,
            eps: 1.0,
        }
    }
}

impl Default for ObstacleSpec {
    fn default() -> Self {
        Self {
            per_step: 1,
            semi_axes: [0.5, 2.0],
            robot_clearance_m: 0.5,
            target_clearance_m: 0.5,
        }
    }
}

impl Default for TunnelConfig {
    fn default() -> Self {
        Self {
            tunnel: TunnelSpec::default(),
            robots: RobotsSpec::default(),
            visibility: VisibilitySpec::default(),
            obstacles: ObstacleSpec::default(),
            max_steps: 40,
            swap_when_stuck: true,
        }
    }
}

impl TunnelConfig {
    /// Parses and validates a `TUNNEL.toml`.
    pub fn from_toml(text: &str) -> Result<Self, PlanError> {
        let moved = "[x_m, y_m, heading_deg] (heading clockwise from +y) is replaced by \
                     robotN_position = [x_m, y_m] and robotN_theta_deg, counter-clockwise from +x \
                     (REP-103): theta_deg = 90 − heading_deg";
        crate::scenario::legacy_keys(
            text,
            &[("robots", "robot1", moved), ("robots", "robot2", moved)],
        )?;
        let c: Self = toml::from_str(text).map_err(|e| PlanError::Parse {
            message: e.to_string(),
        })?;
        c.validate()?;
        Ok(c)
    }

    /// Checks the numbers.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |field: &str, reason: String| {
            Err(PlanError::Invalid {
                field: field.into(),
                reason,
            })
        };
        let t = &self.tunnel;
        let v = &self.visibility;
        let all_finite =
            t.x.iter()
                .chain(&t.y)
                .chain(&self.robots.robot1_position)
                .chain(&self.robots.robot2_position)
                .chain([&self.robots.robot1_theta_deg, &self.robots.robot2_theta_deg])
                .all(|x| x.is_finite());
        if !all_finite {
            return bad("tunnel, robots", "must be finite".into());
        }
        if !(t.x[1] - t.x[0] > 2.0 * v.eps && t.y[1] > t.y[0]) {
            return bad(
                "tunnel",
                format!(
                    "x {:?} must be wider than 2 eps and y {:?} increasing",
                    t.x, t.y
                ),
            );
        }
        if !(v.eps > 0.0 && v.r_max > 2.0 * v.eps && v.r_max.is_finite()) {
            return bad(
                "visibility",
                format!(
                    "needs 0 < 2 eps < r_max, got eps {} and r_max {}",
                    v.eps, v.r_max
                ),
            );
        }
        let o = &self.obstacles;
        if !(o.semi_axes[0] > 0.0 && o.semi_axes[1] >= o.semi_axes[0] && o.semi_axes[1].is_finite())
        {
            return bad(
                "obstacles.semi_axes",
                format!("must be 0 < min <= max, got {:?}", o.semi_axes),
            );
        }
        if !(o.robot_clearance_m >= 0.0 && o.target_clearance_m >= 0.0) {
            return bad(
                "obstacles.robot_clearance_m, target_clearance_m",
                format!(
                    "must be >= 0, got {} and {}",
                    o.robot_clearance_m, o.target_clearance_m
                ),
            );
        }
        if self.max_steps == 0 {
            return bad("max_steps", "must be at least 1".into());
        }
        crate::at_most(
            "max_steps",
            self.max_steps as u64,
            MAX_STEPS as u64,
            "each step is a minimum-time solve of 0.05-1 s",
        )?;
        crate::at_most(
            "obstacles.per_step",
            o.per_step as u64,
            MAX_OBSTACLES_PER_STEP as u64,
            "every obstacle adds constraint rows to every step's solve",
        )?;
        let cells = crate::grid_cells(t.x, t.y);
        crate::at_most(
            "tunnel grid cells (0.2 m over the tunnel)",
            cells,
            crate::MAX_GRID_CELLS,
            "the passability check grids the whole tunnel",
        )?;
        let (r1, r2) = (self.robots.robot1_position, self.robots.robot2_position);
        let d = (r1[0] - r2[0]).hypot(r1[1] - r2[1]);
        if d > v.r_max || d < v.eps {
            return bad(
                "robots",
                format!("start {d:.3} m apart, outside [eps, r_max]"),
            );
        }
        Ok(())
    }
}

/// One step of an exploration.
#[derive(Debug, Clone)]
pub struct ExploreStep {
    /// The moving robot, 1 or 2.
    pub mover: u8,
    /// The robots swapped roles in this step (the expected mover was stuck).
    pub swapped: bool,
    /// The single-step problem solved (all obstacles so far).
    pub scenario: Scenario,
    /// Its solution.
    pub plan: Plan,
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct Exploration {
    /// Completed steps, in order.
    pub steps: Vec<ExploreStep>,
    /// Every obstacle placed (the last ones may belong to a failed step).
    pub obstacles: Vec<Ellipse>,
    /// Both robots' final poses `[x, y, θ]` (m, rad; θ counter-clockwise from +x).
    pub robots: [[f64; 3]; 2],
    /// Whether a robot reached the tunnel's end.
    pub reached_end: bool,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
    /// New obstacles drawn again because they walled a step off.
    pub redrawn: usize,
    /// Steps in which the robots swapped roles because the mover was stuck.
    pub swaps: usize,
    /// The problem of the step that failed, when a planner failure stopped the run (to rerun
    /// it alone with `twobot plan`).
    pub failed: Option<Scenario>,
}

/// A uniform draw in `[lo, hi)` (`lo` when the range is empty).
fn uniform(rng: &mut Xoshiro256PlusPlus, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Whether a tunnel lets a robot through, independently of any exploration policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Passability {
    /// A disc of radius ε gets from the tunnel's start to within ε of its end.
    pub passable: bool,
    /// Where the way closes: the largest y such a disc reaches from the start, m (the end's y
    /// when passable).
    pub reached_y_m: f64,
}

/// Whether a disc of radius ε (the robots' clearance) can get from the tunnel's start row to
/// within ε of its end between the walls and `obstacles` (each grown by ε), on a 0.2 m grid —
/// a verdict on the tunnel, whatever the exploration policy does in it.
pub fn passability(cfg: &TunnelConfig, obstacles: &[Ellipse]) -> Passability {
    let (grid, goal_row) = tunnel_grid(cfg, obstacles, 0.0);
    let start_row: Vec<usize> = (0..grid.nx).filter(|&c| grid.free[c]).collect();
    let reached = grid.flood(&start_row);
    let top = (0..reached.len())
        .filter(|&c| reached[c])
        .map(|c| grid.row(c))
        .max();
    Passability {
        passable: top.is_some_and(|r| r >= goal_row),
        reached_y_m: top.map_or(cfg.tunnel.y[0], |r| grid.pos(r * grid.nx)[1]),
    }
}

/// The tunnel's 0.2 m grid between its x walls (kept ε away), free where a point keeps
/// `clearance_m` beyond ε from every obstacle, and the first row within ε of the tunnel's end.
fn tunnel_grid(cfg: &TunnelConfig, obstacles: &[Ellipse], clearance_m: f64) -> (Grid, usize) {
    let eps = cfg.visibility.eps;
    let (x0, x1) = (cfg.tunnel.x[0] + eps, cfg.tunnel.x[1] - eps);
    let (y0, y1) = (cfg.tunnel.y[0], cfg.tunnel.y[1]);
    let nx = ((x1 - x0) / RES).floor() as usize + 1;
    let ny = ((y1 - y0) / RES).floor() as usize + 1;
    let grid = Grid::new(x0, y0, nx, ny, |p| {
        obstacles
            .iter()
            .all(|e| ellipse_margin(e, eps, p) >= clearance_m)
    });
    let goal_row = (((y1 - eps - y0) / RES).ceil().max(0.0) as usize).min(ny - 1);
    (grid, goal_row)
}

/// Whether the tunnel stays passable: on a 0.2 m grid of the tunnel (ε from the x walls),
/// every robot position connects to the tunnel's end (within ε of `y_ub`) through cells that
/// keep ε + 0.2 m from every obstacle. (An extension: Appendix E redraws an obstacle only when
/// it is too close to a robot, so its tunnel could be walled off for good.)
pub(crate) fn tunnel_open(cfg: &TunnelConfig, from: &[[f64; 2]], obstacles: &[Ellipse]) -> bool {
    let (grid, goal_row) = tunnel_grid(cfg, obstacles, RES);
    // A robot's own cell may sit in an obstacle's margin band: the search starts from it anyway.
    from.iter().all(|&p| {
        let reached = grid.flood(&[grid.cell(p)]);
        (goal_row * grid.nx..reached.len()).any(|c| reached[c])
    })
}

/// A path the robot may drive: its RK4 re-integration clears every constraint by −1 mm and ends
/// within 1 cm of the target, and the transcription is feasible to 1e-3 (optimality is not
/// required; it is reported per step as `converged`).
fn verified(p: &Plan) -> bool {
    p.max_violation <= 1e-3 && p.min_clearance_m >= -1e-3 && p.final_position_error_m < 1e-2
}

/// Appendix E `finalPos`: the point of the ring `r = r_max` around `s` with the largest `y`
/// that keeps ε from the x walls, stays within the y extent and keeps `eps + clearance` from
/// every obstacle. `None` if no point qualifies.
pub(crate) fn final_position(
    cfg: &TunnelConfig,
    s: [f64; 2],
    obstacles: &[Ellipse],
) -> Option<[f64; 2]> {
    final_positions(cfg, s, obstacles).first().copied()
}

/// All admissible ring points, most advanced first, at least 1.5 m apart: the fall-backs when
/// the most advanced one cannot be reached (Appendix E checks admissibility, not reachability).
pub(crate) fn final_positions(
    cfg: &TunnelConfig,
    s: [f64; 2],
    obstacles: &[Ellipse],
) -> Vec<[f64; 2]> {
    let (r, eps) = (cfg.visibility.r_max, cfg.visibility.eps);
    let (x, y) = (cfg.tunnel.x, cfg.tunnel.y);
    let n = 4000;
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

/// Plans the move of the robot at `m` to the ring around `s`: the admissible targets (most
/// advanced first, ahead of the mover, not within ε of it — that would be no step at all), up to
/// [`TARGETS_TRIED`] of them until one gives a verified plan. `None` when no target is
/// admissible; otherwise the verified plan, or the last unverified one, or the error with the
/// problem that gave it.
fn plan_to_ring(
    cfg: &TunnelConfig,
    options: &PlanOptions,
    m: [f64; 3],
    s: [f64; 2],
    obstacles: &[Ellipse],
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
        let scenario = Scenario {
            start: m,
            v_max: cfg.robots.v_max,
            w_max: cfg.robots.w_max_deg_s.to_radians(),
            stationary: s,
            r_max: cfg.visibility.r_max,
            eps,
            x_bounds: cfg.tunnel.x,
            y_bounds: cfg.tunnel.y,
            heading_bounds: None,
            target,
            ellipses: obstacles.to_vec(),
            rectangles: Vec::new(),
        };
        let unverified = matches!(&result, Some(Ok(_)));
        match scenario.validate().and_then(|()| plan(&scenario, options)) {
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

/// Runs the exploration. `on_step` sees each completed step (for progress output).
pub fn explore(
    cfg: &TunnelConfig,
    seed: u64,
    options: &PlanOptions,
    mut on_step: impl FnMut(usize, &ExploreStep),
) -> Result<Exploration, PlanError> {
    cfg.validate()?;
    options.validate()?;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let r = &cfg.robots;
    let mut robots = [
        [
            r.robot1_position[0],
            r.robot1_position[1],
            r.robot1_theta_deg.to_radians(),
        ],
        [
            r.robot2_position[0],
            r.robot2_position[1],
            r.robot2_theta_deg.to_radians(),
        ],
    ];
    let (eps, r_max) = (cfg.visibility.eps, cfg.visibility.r_max);
    let mut obstacles: Vec<Ellipse> = Vec::new();
    let mut out = Exploration {
        steps: Vec::new(),
        obstacles: Vec::new(),
        robots,
        reached_end: false,
        failure: None,
        redrawn: 0,
        swaps: 0,
        failed: None,
    };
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
            for _ in 0..cfg.obstacles.per_step {
                let mut placed = false;
                for _ in 0..500 {
                    let [lo, hi] = cfg.obstacles.semi_axes;
                    let e = Ellipse {
                        cx: uniform(&mut rng, cfg.tunnel.x[0], cfg.tunnel.x[1]),
                        cy: uniform(&mut rng, s[1], s[1] + r_max),
                        a: uniform(&mut rng, lo, hi),
                        b: uniform(&mut rng, lo, hi),
                        rho: uniform(&mut rng, 0.0, std::f64::consts::PI),
                    };
                    let clear =
                        |p: [f64; 2]| ellipse_margin(&e, eps, p) >= cfg.obstacles.robot_clearance_m;
                    if !(clear(s) && clear([m[0], m[1]])) {
                        continue;
                    }
                    let mut with = obstacles.clone();
                    with.push(e);
                    if final_position(cfg, s, &with).is_some()
                        && tunnel_open(cfg, &[s, [m[0], m[1]]], &with)
                    {
                        obstacles = with;
                        placed = true;
                        break;
                    }
                }
                if !placed {
                    out.failure = Some(format!(
                        "step {}: no room for another obstacle after 500 draws",
                        step + 1
                    ));
                    out.obstacles = obstacles;
                    return Ok(out);
                }
            }
            let mut result = plan_to_ring(cfg, options, m, s, &obstacles);
            let stuck = !matches!(&result, Some(Ok((_, p))) if verified(p));
            if stuck && cfg.swap_when_stuck {
                // The mover cannot reach the ring: let the other robot move instead (an
                // extension; the thesis strictly alternates).
                let other = robots[2 - mover];
                let instead = plan_to_ring(cfg, options, other, [m[0], m[1]], &obstacles);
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
            if result.is_none() {
                if redraw {
                    out.redrawn += 1;
                    continue;
                }
                out.failure = Some(format!(
                    "step {}: no final position on the ring ahead of the mover, clear of walls and obstacles",
                    step + 1
                ));
                out.obstacles = obstacles;
                return Ok(out);
            }
            match result {
                Some(Ok(found)) => break found,
                Some(Err((_, PlanError::Infeasible(..)))) if redraw => out.redrawn += 1,
                Some(Err((sc, e))) => {
                    out.failed = Some(sc);
                    out.failure = Some(format!(
                        "step {}: robot {mover} from ({:.2}, {:.2}) with robot {} at ({:.2}, {:.2}), {} obstacles: {e}",
                        step + 1,
                        m[0],
                        m[1],
                        3 - mover,
                        s[0],
                        s[1],
                        obstacles.len()
                    ));
                    out.obstacles = obstacles;
                    return Ok(out);
                }
                None => {
                    out.failure = Some(format!("step {}: no final position tried", step + 1));
                    out.obstacles = obstacles;
                    return Ok(out);
                }
            }
        };
        let target = scenario.target;
        // A verified feasible path is driven even when the optimality test did not pass within
        // the iteration limit (reported per step as `converged = false`).
        if !verified(&p) {
            out.failed = Some(scenario.clone());
            out.failure = Some(format!(
                "step {}: the planner did not converge (max violation {:.2e}, clearance {:+.4} m at {})",
                step + 1,
                p.max_violation,
                p.min_clearance_m,
                p.tightest
            ));
            out.obstacles = obstacles;
            return Ok(out);
        }
        let end = p.states.last().copied().unwrap_or(m);
        robots[mover - 1] = [target[0], target[1], end[2]];
        // The end: a robot within ε of the tunnel's end (the walls may keep the ring from
        // reaching y_ub itself).
        let done = target[1] >= cfg.tunnel.y[1] - eps;
        let st = ExploreStep {
            mover: mover as u8,
            swapped,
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
    if !out.reached_end && out.failure.is_none() {
        out.failure = Some(format!(
            "the tunnel's end was not reached in {} steps",
            cfg.max_steps
        ));
    }
    out.obstacles = obstacles;
    Ok(out)
}
