//! Multi-step tunnel exploration (thesis sec. 7.1.4(2), Fig. 7.7-7.8, Table 7.7, Appendix E).
//!
//! The robots alternate: the stationary robot stays, the mover plans a minimum-time step to a
//! target inside the stationary robot's visibility annulus `ε ≤ r ≤ r_max`. New random ellipses
//! (seeded) appear within `r_max` ahead of the stationary robot (Appendix E `singleObs`: `Cx`
//! anywhere across the tunnel, `Cy ∈ [y_s, y_s + r_max]`, semi-axes in [0.5, 2] m, any
//! orientation, not too close to either robot, leaving a final position on the ring and the
//! tunnel open). Unlike the thesis, whose solver crashed with five obstacles and so kept only the
//! previous and the new one, every obstacle seen so far stays in every step's problem. A run
//! ends when a mover comes within ε of the tunnel's end (`y_ub`), or stops with the reason and
//! the problem of the step it could not take ([`Exploration::failed`]).
//!
//! Two policies choose the steps ([`Policy`]):
//! - `thesis` — Appendix E's greedy choice, the point of most advance on the ring `r = r_max`,
//!   with three fall-backs, each because a run otherwise stopped or wandered: when that point
//!   cannot be reached the next ones (at least 1.5 m apart, never behind the mover) are tried,
//!   up to eight; when the mover reaches none the other robot moves instead
//!   (`swap_when_stuck`); a new obstacle is drawn again when it makes the step infeasible (up to
//!   10 draws). New obstacles appear before every step.
//! - `search` (the default) — a depth-first search over step sequences that does not give up
//!   while a way is left within its budget (module `search`): targets on and inside the ring,
//!   screened by the mover's grid reach, forward steps before sideways ones, ranked by a
//!   look-ahead and the distance left to the end, the better progress per driving time of two
//!   verified plans driven, backtracking out of dead ends. New obstacles appear when the stationary robot stands further along the tunnel than
//!   ever before, and are never drawn again because a step failed.
//!
//! Whether the tunnel itself lets the robots through is decided apart from either policy
//! ([`passability`]); a tunnel its known obstacles close stops before the first step.
//!
//! `TUNNEL.toml` (every key optional; defaults after `=`): `max_steps = 40`,
//! `swap_when_stuck = true`, `policy = "search"` (or `"thesis"`), `search_candidates = 16`; `[tunnel]` `x = [-2, 7]`,
//! `y = [0, 30]` (m); `[robots]` `robot1_position = [5, 0]`, `robot1_theta_deg = 90`,
//! `robot2_position = [0, 0]`, `robot2_theta_deg = 90` (m; degrees counter-clockwise from +x,
//! REP-103; robot 2 moves first), `v_max = 5` (m/s), `w_max_deg_s = 22.5`; `[visibility]`
//! `r_max = 5`, `eps = 1` (m); `[obstacles]` `per_step = 1`, `semi_axes = [0.5, 2]` (m),
//! `robot_clearance_m = 0.5`, `target_clearance_m = 0.5`; any number of `[[ellipse]]` tables
//! (`center`, `semi_axes`, `angle_deg`, as in a scenario file): obstacles known before the run.
//! Top-level keys come before the first table.

mod config;
mod passability;
mod search;
mod targets;
mod thesis;

pub use config::*;
pub use passability::{Passability, passability};

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::scenario::ellipse_margin;
use crate::{Ellipse, Plan, PlanError, PlanOptions, Scenario};

/// One step of an exploration.
#[derive(Debug, Clone)]
pub struct ExploreStep {
    /// The moving robot, 1 or 2.
    pub mover: u8,
    /// The robots swapped roles in this step (the expected mover was stuck).
    pub swapped: bool,
    /// The step undoes an earlier one out of a dead end: the mover drives back to where that
    /// step started (search policy).
    pub backtrack: bool,
    /// The single-step problem solved (all obstacles so far).
    pub scenario: Scenario,
    /// Its solution.
    pub plan: Plan,
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct Exploration {
    /// The policy that chose the steps.
    pub policy: Policy,
    /// Driven steps, in order (backtracking steps included).
    pub steps: Vec<ExploreStep>,
    /// Every obstacle placed (the last ones may belong to a failed step).
    pub obstacles: Vec<Ellipse>,
    /// Both robots' final poses `[x, y, θ]` (m, rad; θ counter-clockwise from +x).
    pub robots: [[f64; 3]; 2],
    /// Whether a robot reached the tunnel's end.
    pub reached_end: bool,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
    /// New obstacles drawn again because they walled a step off (thesis policy).
    pub redrawn: usize,
    /// New obstacles not placed because 500 draws found no room for them (search policy; the
    /// thesis policy stops instead).
    pub unplaced: usize,
    /// Steps in which the robots swapped roles because the mover was stuck.
    pub swaps: usize,
    /// Steps driven back out of a dead end (search policy).
    pub backtracks: usize,
    /// Dead ends left without the way back (it could not be planned): the earlier
    /// configuration's candidates were tried from where the robots stood (search policy).
    pub unreturned: usize,
    /// Planner calls, the driven steps' included.
    pub plans: usize,
    /// On a stop, whatever its cause: the problem of the step that could not be taken — its
    /// mover's pose, the stationary robot and every obstacle known then (to rerun it alone
    /// with `twobot plan`).
    pub failed: Option<Scenario>,
}

impl Exploration {
    fn new(policy: Policy, robots: [[f64; 3]; 2]) -> Self {
        Self {
            policy,
            steps: Vec::new(),
            obstacles: Vec::new(),
            robots,
            reached_end: false,
            failure: None,
            redrawn: 0,
            unplaced: 0,
            swaps: 0,
            backtracks: 0,
            unreturned: 0,
            plans: 0,
            failed: None,
        }
    }

    /// Ends the run with `why` before `mover`'s next step, among `obstacles`.
    fn stop(&mut self, cfg: &TunnelConfig, mover: usize, obstacles: Vec<Ellipse>, why: String) {
        if self.failed.is_none() {
            self.failed = Some(targets::stop_problem(cfg, &self.robots, mover, &obstacles));
        }
        self.failure = Some(why);
        self.obstacles = obstacles;
    }

    /// Total driving time of the steps, s.
    pub fn driving_time_s(&self) -> f64 {
        self.steps.iter().map(|s| s.plan.t_f).sum()
    }
}

/// `n` steps, worded: "1 step", "2 steps".
fn steps(n: usize) -> String {
    if n == 1 {
        "1 step".into()
    } else {
        format!("{n} steps")
    }
}

/// A uniform draw in `[lo, hi)` (`lo` when the range is empty).
fn uniform(rng: &mut Xoshiro256PlusPlus, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Both robots' initial poses `[x, y, θ]` (m, rad).
fn initial_robots(cfg: &TunnelConfig) -> [[f64; 3]; 2] {
    let r = &cfg.robots;
    [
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
    ]
}

/// Appendix E `singleObs`: appends `obstacles.per_step` new ellipses ahead of the stationary
/// robot at `s` (`Cx` across the tunnel, `Cy ∈ [y_s, y_s + r_max]`), each clear of both robots
/// (`s` and the mover at `m`), leaving a final position on the ring and the tunnel open
/// ([`passability::tunnel_open`]); up to 500 draws each. `false` when one found no room (the
/// ones after it are not drawn).
fn draw_obstacles(
    cfg: &TunnelConfig,
    rng: &mut Xoshiro256PlusPlus,
    s: [f64; 2],
    m: [f64; 2],
    obstacles: &mut Vec<Ellipse>,
) -> bool {
    let (eps, r_max) = (cfg.visibility.eps, cfg.visibility.r_max);
    let [lo, hi] = cfg.obstacles.semi_axes;
    for _ in 0..cfg.obstacles.per_step {
        let mut placed = false;
        for _ in 0..500 {
            let e = Ellipse {
                cx: uniform(rng, cfg.tunnel.x[0], cfg.tunnel.x[1]),
                cy: uniform(rng, s[1], s[1] + r_max),
                a: uniform(rng, lo, hi),
                b: uniform(rng, lo, hi),
                rho: uniform(rng, 0.0, std::f64::consts::PI),
            };
            let clear = |p: [f64; 2]| ellipse_margin(&e, eps, p) >= cfg.obstacles.robot_clearance_m;
            if !(clear(s) && clear(m)) {
                continue;
            }
            obstacles.push(e);
            if targets::final_position(cfg, s, obstacles).is_some()
                && passability::tunnel_open(cfg, &[s, m], obstacles)
            {
                placed = true;
                break;
            }
            obstacles.pop();
        }
        if !placed {
            return false;
        }
    }
    true
}

/// Runs the exploration with `cfg.policy`, obstacles seeded by `seed`. `on_step` sees each
/// driven step (for progress output).
pub fn explore(
    cfg: &TunnelConfig,
    seed: u64,
    options: &PlanOptions,
    on_step: impl FnMut(usize, &ExploreStep),
) -> Result<Exploration, PlanError> {
    cfg.validate()?;
    options.validate()?;
    // A tunnel its known obstacles close is reported before any step.
    let verdict = passability(cfg, &cfg.ellipse);
    if !verdict.passable {
        let mut out = Exploration::new(cfg.policy, initial_robots(cfg));
        let why = format!(
            "the tunnel is impassable for the robots' eps: its known obstacles close it at y ≈ {:.1} m",
            verdict.reached_y_m
        );
        out.stop(cfg, 2, cfg.ellipse.clone(), why);
        return Ok(out);
    }
    let rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    Ok(match cfg.policy {
        Policy::Thesis => thesis::run(cfg, rng, options, on_step),
        Policy::Search => search::run(cfg, rng, options, on_step),
    })
}
