//! An occupancy grid of the plane: the free cells of a rectangle at a fixed resolution, for the
//! initialisation's shortest paths and the exploration's passability check and distance to the
//! tunnel's end.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rayon::prelude::*;

/// Cell size, m.
pub(crate) const RES: f64 = 0.2;

/// Cells at `(x0 + RES i, y0 + RES j)`, `i < nx`, `j < ny`, row-major; each free or not.
pub(crate) struct Grid {
    x0: f64,
    y0: f64,
    pub nx: usize,
    pub ny: usize,
    pub free: Vec<bool>,
}

/// The offsets of a cell's 4-neighbours, then its diagonal ones.
const NEIGHBOURS: [(i64, i64); 8] = [
    (-1, 0),
    (1, 0),
    (0, -1),
    (0, 1),
    (-1, -1),
    (-1, 1),
    (1, -1),
    (1, 1),
];

impl Grid {
    /// The grid with its lowest-left cell at `(x0, y0)`, whose cells are free where `free`
    /// says (evaluated row by row in parallel).
    pub fn new(
        x0: f64,
        y0: f64,
        nx: usize,
        ny: usize,
        free: impl Fn([f64; 2]) -> bool + Sync,
    ) -> Self {
        let mut cells = vec![false; nx * ny];
        cells
            .par_chunks_mut(nx.max(1))
            .enumerate()
            .for_each(|(j, row)| {
                for (i, cell) in row.iter_mut().enumerate() {
                    *cell = free([x0 + RES * i as f64, y0 + RES * j as f64]);
                }
            });
        Self {
            x0,
            y0,
            nx,
            ny,
            free: cells,
        }
    }

    /// The cell nearest to `p` (clamped into the grid).
    pub fn cell(&self, p: [f64; 2]) -> usize {
        let i = (((p[0] - self.x0) / RES).round().max(0.0) as usize).min(self.nx - 1);
        let j = (((p[1] - self.y0) / RES).round().max(0.0) as usize).min(self.ny - 1);
        j * self.nx + i
    }

    /// The centre of cell `c`.
    pub fn pos(&self, c: usize) -> [f64; 2] {
        [
            self.x0 + RES * (c % self.nx) as f64,
            self.y0 + RES * (c / self.nx) as f64,
        ]
    }

    /// The row of cell `c`.
    pub fn row(&self, c: usize) -> usize {
        c / self.nx
    }

    /// The free neighbours of cell `c` with the distance to each, m: 4-connected, or
    /// 8-connected with `diagonal`.
    pub fn free_neighbours(
        &self,
        c: usize,
        diagonal: bool,
    ) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (i, j) = ((c % self.nx) as i64, (c / self.nx) as i64);
        let offsets = if diagonal {
            &NEIGHBOURS[..]
        } else {
            &NEIGHBOURS[..4]
        };
        offsets.iter().filter_map(move |&(di, dj)| {
            let (a, b) = (i + di, j + dj);
            if a < 0 || b < 0 || a >= self.nx as i64 || b >= self.ny as i64 {
                return None;
            }
            let nc = b as usize * self.nx + a as usize;
            let step = if di != 0 && dj != 0 {
                RES * std::f64::consts::SQRT_2
            } else {
                RES
            };
            self.free[nc].then_some((nc, step))
        })
    }

    /// Dijkstra distances (m) and parents from the nearest of `sources` over free cells
    /// (8-connected), and the cells in the order they were settled (every parent before its
    /// children). Sources are reached whether free or not.
    pub fn shortest_paths(&self, sources: &[usize]) -> Tree {
        let n = self.nx * self.ny;
        let mut dist = vec![f64::INFINITY; n];
        let mut parent = vec![usize::MAX; n];
        let mut heap = BinaryHeap::new();
        for &s in sources {
            dist[s] = 0.0;
            heap.push(Settle(0.0, s));
        }
        let mut order = Vec::new();
        while let Some(Settle(d, c)) = heap.pop() {
            if d > dist[c] {
                continue;
            }
            order.push(c);
            for (nc, step) in self.free_neighbours(c, true) {
                let nd = d + step;
                if nd < dist[nc] {
                    dist[nc] = nd;
                    parent[nc] = c;
                    heap.push(Settle(nd, nc));
                }
            }
        }
        Tree {
            dist,
            parent,
            order,
        }
    }

    /// The cells a 4-connected path of free cells reaches from any of `starts` (which are
    /// reached themselves, free or not).
    pub fn flood(&self, starts: &[usize]) -> Vec<bool> {
        let mut seen = vec![false; self.free.len()];
        let mut stack = starts.to_vec();
        for &c in &stack {
            seen[c] = true;
        }
        while let Some(c) = stack.pop() {
            for (nc, _) in self.free_neighbours(c, false) {
                if !seen[nc] {
                    seen[nc] = true;
                    stack.push(nc);
                }
            }
        }
        seen
    }
}

/// A shortest-path tree on the grid ([`Grid::shortest_paths`]).
pub(crate) struct Tree {
    /// Distance of every cell from the sources, m (infinite where unreached).
    pub dist: Vec<f64>,
    /// Every cell's parent on its shortest path (`usize::MAX` at sources and unreached cells).
    pub parent: Vec<usize>,
    /// The reached cells in the order they were settled.
    pub order: Vec<usize>,
}

/// A heap entry: a cell and its tentative distance, the nearest first.
#[derive(PartialEq)]
struct Settle(f64, usize);
impl Eq for Settle {}
impl PartialOrd for Settle {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Settle {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall across a 2 m × 2 m box with a gap of one cell: reachable through the gap, not
    /// when the gap closes; diagonal steps are √2 cells long.
    #[test]
    fn a_wall_with_a_gap_is_passed_only_through_it() {
        let n = 11;
        for gap in [true, false] {
            let g = Grid::new(0.0, 0.0, n, n, |p| {
                let on_wall = (p[1] - 1.0).abs() < 0.05;
                !on_wall || (gap && (p[0] - 1.6).abs() < 0.05)
            });
            let reached = g.flood(&[g.cell([0.0, 0.0])]);
            assert_eq!(((n - 1) * n..n * n).any(|c| reached[c]), gap);
        }
        let g = Grid::new(0.0, 0.0, 3, 3, |_| true);
        let mut d: Vec<f64> = g.free_neighbours(4, true).map(|(_, s)| s).collect();
        d.sort_by(f64::total_cmp);
        assert_eq!(d.len(), 8);
        assert!((d[7] - RES * 2f64.sqrt()).abs() < 1e-15 && d[0] == RES);
    }
}
