//! Whether a tunnel lets the robots through, whatever the exploration policy does in it.

use super::TunnelConfig;
use crate::Ellipse;
use crate::grid::{Grid, RES};
use crate::scenario::ellipse_margin;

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

/// The distance to the tunnel's end (within ε of `y_ub`) along the free space of the 0.2 m grid:
/// ε inside the x walls and beyond ε from every obstacle known (the unknown tunnel ahead counts
/// as free) — the search policy's measure of progress, which sees a pocket as a detour rather
/// than as advance in `y`.
pub(super) struct DistanceToEnd {
    grid: Grid,
    dist: Vec<f64>,
}

impl DistanceToEnd {
    /// The distances among `obstacles`.
    pub(super) fn new(cfg: &TunnelConfig, obstacles: &[Ellipse]) -> Self {
        let (grid, goal_row) = tunnel_grid(cfg, obstacles, 0.0);
        let goal: Vec<usize> = (goal_row * grid.nx..grid.free.len())
            .filter(|&c| grid.free[c])
            .collect();
        let dist = grid.shortest_paths(&goal).dist;
        Self { grid, dist }
    }

    /// The distance from `p`, m: that of its cell, or of the nearest free neighbour's plus the
    /// step (infinite where no way leads to the end).
    pub(super) fn at(&self, p: [f64; 2]) -> f64 {
        let c = self.grid.cell(p);
        self.grid
            .free_neighbours(c, true)
            .map(|(n, step)| self.dist[n] + step)
            .fold(self.dist[c], f64::min)
    }
}

/// Where the mover at `m` can drive while the robot at `s` stands: the cells of a 0.2 m grid
/// over the visibility annulus `ε ≤ |p − s| ≤ r_max` that keep ε from the x walls and from
/// every obstacle and connect to the mover's cell — a cheap screen of step targets before the
/// planner is asked (a target outside it has no path the grid sees).
pub(super) struct Reach {
    grid: Grid,
    reached: Vec<bool>,
}

impl Reach {
    /// The reach of the mover at `m` around the stationary robot at `s`.
    pub(super) fn new(cfg: &TunnelConfig, s: [f64; 2], m: [f64; 2], obstacles: &[Ellipse]) -> Self {
        let (eps, r_max) = (cfg.visibility.eps, cfg.visibility.r_max);
        let x0 = (s[0] - r_max).max(cfg.tunnel.x[0] + eps);
        let x1 = (s[0] + r_max).min(cfg.tunnel.x[1] - eps);
        let y0 = (s[1] - r_max).max(cfg.tunnel.y[0]);
        let y1 = (s[1] + r_max).min(cfg.tunnel.y[1]);
        let nx = ((x1 - x0).max(0.0) / RES).floor() as usize + 1;
        let ny = ((y1 - y0).max(0.0) / RES).floor() as usize + 1;
        let grid = Grid::new(x0, y0, nx, ny, |p| {
            let r = (p[0] - s[0]).hypot(p[1] - s[1]);
            (eps..=r_max).contains(&r) && obstacles.iter().all(|e| ellipse_margin(e, eps, p) >= 0.0)
        });
        let reached = grid.flood(&[grid.cell(m)]);
        Self { grid, reached }
    }

    /// Whether `p` (or a cell beside it) is reached.
    pub(super) fn reaches(&self, p: [f64; 2]) -> bool {
        let c = self.grid.cell(p);
        self.reached[c]
            || self
                .grid
                .free_neighbours(c, true)
                .any(|(n, _)| self.reached[n])
    }
}
