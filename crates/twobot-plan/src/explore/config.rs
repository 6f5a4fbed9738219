//! `TUNNEL.toml`: the tunnel, the robots, their visibility and the random obstacles (Table 7.7,
//! Appendix E).

use serde::Deserialize;

use crate::scenario::ellipse_margin;
use crate::{Ellipse, PlanError};

/// Most steps of one exploration (`max_steps`): at 0.05-1 s of solving per step, up to about a
/// quarter of an hour.
pub const MAX_STEPS: usize = 1000;

/// Most known obstacles (`[[ellipse]]`).
pub const MAX_KNOWN_ELLIPSES: usize = 1000;

/// Most candidate steps planned per configuration (`search_candidates`).
pub const MAX_SEARCH_CANDIDATES: usize = 1000;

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
    /// How the next step is chosen (`policy = "search"`, the default, or `"thesis"`).
    pub policy: Policy,
    /// Search policy: candidate steps planned per configuration of the pair (on all its visits
    /// together) before it counts as a dead end and the search backs out of it.
    pub search_candidates: usize,
    /// `[[ellipse]]`: obstacles known before the run (a map of the tunnel), in every step's
    /// problem from the first; the random ones are added to them.
    pub ellipse: Vec<Ellipse>,
}

/// How an exploration chooses its steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    /// The thesis' greedy policy (Appendix E, sec. 7.1.4(2)): the most advanced point of the
    /// ring `r = r_max`, one step at a time; a few fall-backs, then it stops (Table 7.7's runs).
    Thesis,
    /// A depth-first search over step sequences: targets on and inside the ring, a one-step
    /// look-ahead, role swaps, and backtracking out of dead ends; it stops only when every
    /// sequence within its budget was tried.
    #[default]
    Search,
}

impl Policy {
    /// The name used in `TUNNEL.toml`, `--policy` and `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Thesis => "thesis",
            Self::Search => "search",
        }
    }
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
            policy: Policy::default(),
            search_candidates: 16,
            ellipse: Vec::new(),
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
        crate::at_most(
            "[[ellipse]] tables",
            self.ellipse.len() as u64,
            MAX_KNOWN_ELLIPSES as u64,
            "every obstacle adds constraint rows to every step's solve",
        )?;
        let starts = [self.robots.robot1_position, self.robots.robot2_position];
        for (i, e) in self.ellipse.iter().enumerate() {
            let field = format!("ellipse {}", i + 1);
            e.check(field.clone())?;
            for (k, p) in starts.iter().enumerate() {
                if ellipse_margin(e, v.eps, *p) < 0.0 {
                    return bad(
                        &field,
                        format!("comes within eps of robot {}'s start {p:?}", k + 1),
                    );
                }
            }
        }
        let counts = [
            (
                "search_candidates",
                self.search_candidates,
                MAX_SEARCH_CANDIDATES,
                "each candidate is a minimum-time solve of 0.05-1 s",
            ),
            (
                "max_steps",
                self.max_steps,
                MAX_STEPS,
                "each step is a minimum-time solve of 0.05-1 s",
            ),
        ];
        for (field, value, limit, why) in counts {
            if value == 0 {
                return bad(field, "must be at least 1".into());
            }
            crate::at_most(field, value as u64, limit as u64, why)?;
        }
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
