//! Global initialisation: shortest paths on a grid of the feasible region, one per homotopy
//! class (which side of each obstacle the path passes), each turned into an initial trajectory.

use rayon::prelude::*;

use crate::grid::{Grid, RES, Tree};
use crate::layout::Layout;
use crate::scenario::Scenario;

/// Clearance the grid path keeps, m.
const MARGIN: f64 = 0.15;

/// The grid of the visibility ring's bounding box (inside the walls), free where a point keeps
/// [`MARGIN`] from every constraint (−5 cm within 1 m of the start and the target, which may
/// lie on a constraint).
fn ring_grid(s: &Scenario) -> Option<Grid> {
    let r = s.r_max;
    let x0 = (s.stationary[0] - r).max(s.x_bounds[0] + s.eps) - RES;
    let x1 = (s.stationary[0] + r).min(s.x_bounds[1] - s.eps) + RES;
    let y0 = (s.stationary[1] - r).max(s.y_bounds[0]) - RES;
    let y1 = (s.stationary[1] + r).min(s.y_bounds[1]) + RES;
    if !(x1 > x0 && y1 > y0) {
        return None;
    }
    let nx = ((x1 - x0) / RES).ceil() as usize + 1;
    let ny = ((y1 - y0) / RES).ceil() as usize + 1;
    Some(Grid::new(x0, y0, nx, ny, |p| {
        let near_end = [[s.start[0], s.start[1]], s.target]
            .iter()
            .any(|e| (e[0] - p[0]).hypot(e[1] - p[1]) < 1.0);
        let need = if near_end { -0.05 } else { MARGIN };
        s.min_margin(p).0 >= need
    }))
}

fn chain(parent: &[usize], mut c: usize) -> Vec<usize> {
    let mut out = vec![c];
    while parent[c] != usize::MAX {
        c = parent[c];
        out.push(c);
    }
    out
}

/// Signed angle (rad) that the segment `a → b` sweeps around `c`.
fn sweep(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let (u, v) = ([a[0] - c[0], a[1] - c[1]], [b[0] - c[0], b[1] - c[1]]);
    (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1])
}

/// Winding of a polyline around a point (sum of the segments' sweeps, rad).
fn winding(path: &[[f64; 2]], c: [f64; 2]) -> f64 {
    path.windows(2).map(|s| sweep(s[0], s[1], c)).sum()
}

/// For every cell reached by a shortest-path tree, the winding around `c` of its tree path
/// from the root: accumulated parent to child in the order the cells were settled, one sweep
/// per cell.
fn tree_winding(g: &Grid, t: &Tree, c: [f64; 2]) -> Vec<f64> {
    let mut w = vec![0.0; t.dist.len()];
    for &i in &t.order {
        let p = t.parent[i];
        if p != usize::MAX {
            w[i] = w[p] + sweep(g.pos(p), g.pos(i), c);
        }
    }
    w
}

/// Up to `k` geometric paths from start to target, shortest first, in distinct homotopy classes
/// (the sign of their winding around each obstacle and around the stationary robot).
pub(crate) fn candidate_paths(s: &Scenario, k: usize) -> Vec<Vec<[f64; 2]>> {
    let Some(g) = ring_grid(s) else {
        return Vec::new();
    };
    let (a, b) = (g.cell([s.start[0], s.start[1]]), g.cell(s.target));
    let (ta, tb) = (g.shortest_paths(&[a]), g.shortest_paths(&[b]));
    let (da, pa, db, pb) = (&ta.dist, &ta.parent, &tb.dist, &tb.parent);
    let mut centres: Vec<[f64; 2]> = vec![s.stationary];
    centres.extend(s.ellipses.iter().map(|e| [e.cx, e.cy]));
    centres.extend(s.rectangles.iter().map(|r| [r.cx, r.cy]));
    // The winding of start → via → target around each centre, from the two trees: the path to
    // the via cell along the start's tree, then back along the target's (its sweep reversed).
    let windings: Vec<(Vec<f64>, Vec<f64>)> = centres
        .par_iter()
        .map(|&cc| (tree_winding(&g, &ta, cc), tree_winding(&g, &tb, cc)))
        .collect();
    // Via cells on a coarse lattice; path = start → via → target, the shortest per class.
    let mut best: Vec<(f64, Vec<bool>, usize)> = Vec::new();
    let step = 5;
    // Grid classes only where the grid joins start and target (a narrow gap may be the only
    // way, found below).
    let rows = if da[b].is_finite() { g.ny } else { 0 };
    for j in (0..rows).step_by(step) {
        for i in (0..g.nx).step_by(step) {
            let c = j * g.nx + i;
            if !g.free[c] || !da[c].is_finite() || !db[c].is_finite() {
                continue;
            }
            let len = da[c] + db[c];
            let sig: Vec<bool> = windings
                .iter()
                .map(|(wa, wb)| wa[c] - wb[c] > 0.0)
                .collect();
            match best.iter_mut().find(|f| f.1 == sig) {
                Some(f) if len < f.0 => *f = (len, sig, c),
                Some(_) => {}
                None => best.push((len, sig, c)),
            }
        }
    }
    let mut found: Vec<(f64, Vec<[f64; 2]>)> = best
        .into_iter()
        .map(|(len, _, c)| {
            let mut cells = chain(pa, c);
            cells.reverse();
            cells.extend(chain(pb, c).into_iter().skip(1));
            (len, cells.iter().map(|&c| g.pos(c)).collect())
        })
        .collect();
    found.extend(gap_paths(s, &g, &ta, &tb));
    found.sort_by(|x, y| x.0.total_cmp(&y.0));
    let found = found.into_iter().map(|f| f.1);
    // The classes are told apart on the grid paths, whose cell-by-cell wiggles can flip the
    // winding around a centre the path passes nearly in line with: two grid paths of different
    // signatures can string-pull to polylines of the same. Those are one class; the shorter
    // is kept. (Scenario (d): the stationary robot lies on the start-target line; two of the
    // three grid classes became the same polyline between ellipse and box, and both starts
    // converged to the same 6.05 s coarse path, 12 and 13 SQP iterations that delayed the
    // winner's start on two cores.)
    let mut out: Vec<(Vec<bool>, Vec<[f64; 2]>)> = Vec::new();
    for mut pts in found {
        if out.len() == k {
            break;
        }
        pts[0] = [s.start[0], s.start[1]];
        let last = pts.len() - 1;
        pts[last] = s.target;
        let pulled = shortcut(s, &pts);
        let sig: Vec<bool> = centres
            .iter()
            .map(|&cc| winding(&pulled, cc) > 0.0)
            .collect();
        if !out.iter().any(|o| o.0 == sig) {
            out.push((sig, pulled));
        }
    }
    out.into_iter().map(|o| o.1).collect()
}

/// Paths through the narrow gaps the grid cannot see ([`crate::gaps`]): start → the grid cell
/// beside the gap on one side → the gap's midpoint → the cell beside it on the other side →
/// target, each way round, the shorter one per gap, with its length (m). The cells beside a gap
/// are the first, along the way through it, 0.6-2.5 m out, that are free and reached from both
/// ends.
fn gap_paths(s: &Scenario, g: &Grid, ta: &Tree, tb: &Tree) -> Vec<(f64, Vec<[f64; 2]>)> {
    let mut out = Vec::new();
    for gap in crate::gaps::narrow_gaps(s) {
        // The cell beside the gap on side `sign`, reached in `tree`, and its distance out.
        let beside = |sign: f64, tree: &Tree| {
            [0.6, 0.9, 1.3, 1.8, 2.5].into_iter().find_map(|l| {
                let p = [
                    gap.mid[0] + sign * l * gap.through[0],
                    gap.mid[1] + sign * l * gap.through[1],
                ];
                let c = g.cell(p);
                (g.free[c] && tree.dist[c].is_finite()).then_some((c, l))
            })
        };
        // From the start's side `sign` through the gap to the target's other side.
        let way = |sign: f64| match (beside(sign, ta), beside(-sign, tb)) {
            (Some((a, la)), Some((b, lb))) => Some((ta.dist[a] + la + lb + tb.dist[b], a, b)),
            _ => None,
        };
        let Some((len, a, b)) = [way(-1.0), way(1.0)]
            .into_iter()
            .flatten()
            .min_by(|x, y| x.0.total_cmp(&y.0))
        else {
            continue;
        };
        let mut cells = chain(&ta.parent, a);
        cells.reverse();
        let mut pts: Vec<[f64; 2]> = cells.iter().map(|&c| g.pos(c)).collect();
        pts.push(gap.mid);
        pts.extend(chain(&tb.parent, b).iter().map(|&c| g.pos(c)));
        out.push((len, pts));
    }
    out
}

/// String pulling: drop intermediate points while the straight segment keeps the grid margin.
fn shortcut(s: &Scenario, pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let clear = |a: [f64; 2], b: [f64; 2]| {
        let n = ((a[0] - b[0]).hypot(a[1] - b[1]) / (RES * 0.5))
            .ceil()
            .max(1.0) as usize;
        (0..=n).all(|i| {
            let t = i as f64 / n as f64;
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            s.min_margin(p).0 >= -0.05
        })
    };
    let mut out = vec![pts[0]];
    let mut i = 0;
    while i < pts.len() - 1 {
        let mut j = pts.len() - 1;
        while j > i + 1 && !clear(pts[i], pts[j]) {
            j -= 1;
        }
        out.push(pts[j]);
        i = j;
    }
    out
}

/// The initial trajectories along a polyline (see [`trajectory`]): the one that turns on the
/// spot only when the start heading is more than 60° off the path's first direction, and, when
/// that heading error is smaller but still more than the robot could turn in the first half of
/// the drive at ω_max, a second one that turns on the spot first: a short step whose start
/// heading points towards a wall otherwise starts far from feasible and ends in a slower local
/// optimum (`fixtures/plan/explore_seed2_step7.toml`: 1.80 s instead of 1.40 s).
pub(crate) fn trajectories(s: &Scenario, n: usize, path: &[[f64; 2]]) -> Vec<Vec<f64>> {
    let (drive_first, turn0, t_drive) = trajectory(s, n, path, false);
    if turn0.abs() <= SPOT_TURN && turn0.abs() > 0.5 * s.w_max * t_drive {
        vec![drive_first, trajectory(s, n, path, true).0]
    } else {
        vec![drive_first]
    }
}

/// Start-heading error above which the initial trajectory always turns on the spot first.
const SPOT_TURN: f64 = std::f64::consts::FRAC_PI_3;

/// An initial trajectory along a polyline: a turn on the spot at ω_max from the start heading
/// to the path's first direction (when they differ by more than 60°, or always with
/// `turn_first`), then N + 1 nodes evenly spaced in time along the path at constant speed,
/// heading along the path (planner convention); `t_f` from the turn, the length and the path's
/// own turns. Also returns the start heading's error against the path's first direction (rad)
/// and the driving time (s).
fn trajectory(s: &Scenario, n: usize, path: &[[f64; 2]], turn_first: bool) -> (Vec<f64>, f64, f64) {
    use std::f64::consts::PI;
    let l = Layout { n };
    let mut cum = vec![0.0];
    for w in path.windows(2) {
        let d = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        cum.push(cum[cum.len() - 1] + d);
    }
    let total = cum[cum.len() - 1].max(1e-6);
    let at = |sdist: f64| {
        let i = cum.partition_point(|&c| c < sdist).clamp(1, path.len() - 1);
        let (a, b) = (path[i - 1], path[i]);
        let seg = (cum[i] - cum[i - 1]).max(1e-12);
        let t = ((sdist - cum[i - 1]) / seg).clamp(0.0, 1.0);
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    };
    let unwrap_near = |mut th: f64, near: f64| {
        while th - near > PI {
            th -= 2.0 * PI;
        }
        while th - near < -PI {
            th += 2.0 * PI;
        }
        th
    };
    // Heading along the path at arc length `sd`.
    let dir = |sd: f64| {
        let (a, b) = (at(sd), at((sd + 0.05).min(total)));
        let (a, b) = if (b[0] - a[0]).hypot(b[1] - a[1]) < 1e-9 {
            (at((sd - 0.05).max(0.0)), at(sd))
        } else {
            (a, b)
        };
        (b[0] - a[0]).atan2(b[1] - a[1])
    };
    let first = unwrap_near(dir(0.0), s.start[2]);
    let turn0 = first - s.start[2];
    let t_turn = if turn_first || turn0.abs() > SPOT_TURN {
        turn0.abs() / s.w_max
    } else {
        0.0
    };
    // The path's own turning (sampled), for the driving time.
    let mut bends = 0.0;
    let mut prev = first;
    for i in 1..=50 {
        let th = unwrap_near(dir(total * i as f64 / 50.0), prev);
        bends += (th - prev).abs();
        prev = th;
    }
    let t_drive = (total / (0.9 * s.v_max)).max(bends / (0.9 * s.w_max));
    let t = t_turn + t_drive;
    let h = t / n as f64;
    let mut z = vec![0.0; l.len()];
    z[l.t()] = t;
    let mut th_prev = s.start[2];
    for k in 0..=n {
        let tk = k as f64 * h;
        if tk < t_turn {
            z[l.x(k)] = s.start[0];
            z[l.y(k)] = s.start[1];
            z[l.th(k)] = s.start[2] + turn0.signum() * s.w_max * tk;
            z[l.v(k)] = 0.0;
            z[l.w(k)] = turn0.signum() * s.w_max;
        } else {
            let sd = total * ((tk - t_turn) / t_drive).min(1.0);
            let p = at(sd);
            z[l.x(k)] = p[0];
            z[l.y(k)] = p[1];
            z[l.th(k)] = if k == 0 {
                s.start[2]
            } else {
                unwrap_near(dir(sd), th_prev)
            };
            z[l.v(k)] = total / t_drive;
        }
        th_prev = z[l.th(k)];
    }
    for k in 0..=n {
        if k as f64 * h >= t_turn {
            let kk = k.min(n - 1);
            z[l.w(k)] = ((z[l.th(kk + 1)] - z[l.th(kk)]) / h).clamp(-s.w_max, s.w_max);
        }
    }
    (z, turn0, t_drive)
}
