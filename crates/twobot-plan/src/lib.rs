#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

use std::time::Instant;

mod closest;
mod constraint;
mod error;
pub mod explore;
mod frame;
mod gaps;
mod grid;
mod hermite;
mod hessian;
mod init;
mod layout;
mod qp;
mod race;
mod scenario;
mod sqp;
mod transcription;
mod verify;

pub use constraint::Constraint;
pub use scenario::{Ellipse, Rectangle, Scenario};

use layout::Layout;
use transcription::resample;
use verify::{Verification, verify};

pub use error::{Infeasibility, PlanError};

/// Most transcription intervals per step: 100 is the default; scenario (d) solves in about
/// 0.3 s at 1000 and 4 s at 10 000 (`twobot plan fixtures/plan/d.toml --intervals 10000`).
pub const MAX_INTERVALS: usize = 10_000;

/// Most homotopy classes tried per step: each runs on its own thread.
pub const MAX_CANDIDATES: usize = 32;

/// Most cells of an occupancy grid (0.2 m cells; the initialisation's grid spans the
/// visibility ring, the exploration's the tunnel): 4·10⁶ cells is a ring of r_max ≈ 200 m or a
/// 9 m × 17 km tunnel, and about 100 MB of grid data.
pub const MAX_GRID_CELLS: u64 = 4_000_000;

impl PlanOptions {
    /// Checks the options against the limits ([`MAX_INTERVALS`], [`MAX_CANDIDATES`]).
    pub fn validate(&self) -> Result<(), PlanError> {
        if self.intervals < 4 {
            return Err(PlanError::Invalid {
                field: "intervals".into(),
                reason: format!("must be at least 4, got {}", self.intervals),
            });
        }
        crate::at_most(
            "intervals",
            self.intervals as u64,
            MAX_INTERVALS as u64,
            "the solve's memory and time grow with the intervals",
        )?;
        crate::at_most(
            "candidates",
            self.candidates as u64,
            MAX_CANDIDATES as u64,
            "each candidate runs on a thread of its own",
        )?;
        Ok(())
    }
}

/// `Err(PlanError::Limit)` when `requested > limit`.
pub(crate) fn at_most(
    what: &'static str,
    requested: u64,
    limit: u64,
    why: &'static str,
) -> Result<(), PlanError> {
    if requested > limit {
        return Err(PlanError::Limit {
            what,
            requested,
            limit,
            why,
        });
    }
    Ok(())
}

/// Cells of a 0.2 m grid over `[x0, x1] × [y0, y1]`, saturating (for checks before allocating).
pub(crate) fn grid_cells(x: [f64; 2], y: [f64; 2]) -> u64 {
    let side = |a: f64, b: f64| ((b - a) / 0.2).max(0.0).ceil().min(1e12) as u64 + 2;
    side(x[0], x[1]).saturating_mul(side(y[0], y[1]))
}

/// Solver options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanOptions {
    /// Transcription intervals N.
    pub intervals: usize,
    /// Homotopy classes tried (each gives one initial trajectory, or two when the start heading
    /// suggests turning on the spot first).
    pub candidates: usize,
    /// SQP iteration limit per candidate.
    pub max_iterations: usize,
    /// RK4 substeps per interval in the verification.
    pub verify_substeps: usize,
    /// Back-off, m: the transcription keeps this much more clearance than the constraints ask
    /// (tapering quadratically to 0 within 1 m of the start and the target), so that the RK4
    /// re-integration, which differs from the Hermite–Simpson path by micrometres to a
    /// millimetre on long coarse steps, still clears every constraint.
    pub backoff_m: f64,
    /// Second-order SQP: the QPs carry a convexified Hessian of the Lagrangian (see the crate
    /// docs). `false` gives the first-order method (sequential linear programming in a trust
    /// region), kept as the benchmarks' baseline.
    pub second_order: bool,
}

impl Default for PlanOptions {
    fn default() -> Self {
        Self {
            intervals: 100,
            candidates: 4,
            max_iterations: 200,
            verify_substeps: 20,
            backoff_m: 2e-3,
            second_order: true,
        }
    }
}

/// A planned step. Two plans are equal when every field but the wall time `solve_ms` is.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The SQP met its feasibility and optimality tolerances and the re-integration verified.
    pub converged: bool,
    /// Final time, s.
    pub t_f: f64,
    /// Node times, s.
    pub t: Vec<f64>,
    /// States `(x, y, θ)` at the nodes (θ counter-clockwise from +x, wrapped to `[-π, π)`).
    pub states: Vec<[f64; 3]>,
    /// Controls `(v, ω)` at the nodes (m/s; ω counter-clockwise positive, rad/s).
    pub controls: Vec<[f64; 2]>,
    /// SQP iterations of the kept candidate.
    pub iterations: usize,
    /// Largest constraint violation of the transcription at the solution.
    pub max_violation: f64,
    /// Smallest signed clearance (m) of the RK4 re-integration against every constraint.
    pub min_clearance_m: f64,
    /// The constraint with the smallest clearance.
    pub tightest: Constraint,
    /// Distance of the re-integrated end point from the target, m.
    pub final_position_error_m: f64,
    /// Path length, m.
    pub path_length_m: f64,
    /// Wall time of the whole solve (all candidates), ms.
    pub solve_ms: f64,
    /// `t_f` of every candidate tried (`NaN` when it did not converge).
    pub candidate_t_f: Vec<f64>,
}

impl PartialEq for Plan {
    fn eq(&self, o: &Self) -> bool {
        // Destructured so that a new field must be added here.
        let Plan {
            converged,
            t_f,
            t,
            states,
            controls,
            iterations,
            max_violation,
            min_clearance_m,
            tightest,
            final_position_error_m,
            path_length_m,
            solve_ms: _,
            candidate_t_f,
        } = self;
        *converged == o.converged
            && *t_f == o.t_f
            && *t == o.t
            && *states == o.states
            && *controls == o.controls
            && *iterations == o.iterations
            && *max_violation == o.max_violation
            && *min_clearance_m == o.min_clearance_m
            && *tightest == o.tightest
            && *final_position_error_m == o.final_position_error_m
            && *path_length_m == o.path_length_m
            && candidate_t_f.len() == o.candidate_t_f.len()
            && candidate_t_f
                .iter()
                .zip(&o.candidate_t_f)
                .all(|(a, b)| a == b || a.is_nan() && b.is_nan())
    }
}

/// Plans the step.
pub fn plan(scenario: &Scenario, o: &PlanOptions) -> Result<Plan, PlanError> {
    let t0 = Instant::now();
    scenario.validate()?;
    o.validate()?;
    // Solved in the planner's convention (eq. 50); the plan is converted back below.
    let s = &scenario.planner_frame();
    let mut paths = init::candidate_paths(s, o.candidates.max(1));
    if paths.is_empty() {
        return Err(PlanError::Infeasible(Infeasibility::NoPath));
    }
    paths.truncate(o.candidates.max(1));
    let n = o.intervals;
    let l = Layout { n };
    let ok = |r: &sqp::SqpResult, v: &Verification| {
        r.converged && v.min_clearance >= -1e-3 && v.final_error < 1e-2
    };
    // Phase 1, on a coarse grid (Hermite–Simpson is accurate enough there to rank the
    // homotopy classes): every candidate, a few SQP iterations each.
    let nc = n.min(COARSE_INTERVALS);
    let coarse: Vec<(Vec<f64>, f64)> = if nc < n {
        // Different homotopy classes can give the same initial trajectory: solve it once.
        let mut starts: Vec<Vec<f64>> = Vec::new();
        for z0 in paths.iter().flat_map(|p| init::trajectories(s, nc, p)) {
            if !starts.iter().any(|z| same(z, &z0)) {
                starts.push(z0);
            }
        }
        // Once one candidate has converged, another is abandoned when it is still 25 % slower
        // after 8 iterations from a point within 1 cm of feasible (it would not be refined,
        // which needs 10 %, and t_f rarely falls by another 12 % that late), or still violates
        // a constraint by more than 1 mm after 15 and is already slower (it would be scored as
        // infeasible). "Already slower" keeps the cut from depending on which candidate
        // converged first: which candidates count as converged is decided by iteration counts,
        // not wall time ([`race`]).
        race::Race::run(starts.len(), |c, race| {
            let r = sqp::solve(
                s,
                nc,
                starts[c].clone(),
                &sqp::SolveOptions {
                    max_iter: COARSE_ITERATIONS,
                    delta0: 1.0,
                    backoff: o.backoff_m,
                    second_order: o.second_order,
                    refining: false,
                },
                &|t, it, violation| race.hopeless(c, t, it, violation),
            );
            let score = if r.max_violation < 1e-3 {
                r.z[Layout { n: nc }.t()]
            } else {
                f64::INFINITY
            };
            race.finish(
                c,
                r.iterations,
                if r.converged { score } else { f64::INFINITY },
            );
            (r.z, score)
        })
    } else {
        paths
            .iter()
            .flat_map(|p| init::trajectories(s, n, p))
            .map(|z0| (z0, 0.0))
            .collect()
    };
    // Phase 2, on the requested grid: the candidates whose coarse t_f is within 10 % of the
    // best (at most `REFINED`), or all if none was nearly feasible on the coarse grid.
    let best_coarse = coarse.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
    let mut order: Vec<usize> = (0..coarse.len()).collect();
    order.sort_by(|&a, &b| coarse[a].1.total_cmp(&coarse[b].1));
    let keep: Vec<usize> = if nc < n && best_coarse.is_finite() {
        // Two homotopy classes often converge to the same coarse path: refine it once.
        let mut keep: Vec<usize> = Vec::new();
        for i in order {
            if coarse[i].1 <= 1.1 * best_coarse
                && keep.len() < REFINED
                && !keep.iter().any(|&j| same(&coarse[i].0, &coarse[j].0))
            {
                keep.push(i);
            }
        }
        keep
    } else {
        order
    };
    // A candidate still 5 % slower than one already verified after 20 iterations of a solve,
    // from a nearly feasible point, is abandoned (it would have to improve by more than 5 %
    // from there to win). "Already" counts iterations over all grids, not wall time
    // ([`race`]), so which candidate finishes first does not matter.
    let results: Vec<(sqp::SqpResult, Verification)> = race::Race::run(keep.len(), |c, race| {
        // Through the intermediate grids to the requested one, each solve started from the
        // previous grid's solution.
        let mut grid = if nc < n { nc } else { n };
        let mut z = coarse[keep[c]].0.clone();
        let mut r = sqp::SqpResult::default();
        let mut iterations = 0;
        for m in refinement_grids(grid, n) {
            let z0 = if m == grid {
                std::mem::take(&mut z)
            } else {
                resample(&z, grid, m)
            };
            let before = iterations;
            r = sqp::solve(
                s,
                m,
                z0,
                &sqp::SolveOptions {
                    max_iter: o.max_iterations,
                    delta0: if nc < n && grid == nc {
                        FINE_DELTA0
                    } else {
                        1.0
                    },
                    backoff: o.backoff_m,
                    second_order: o.second_order,
                    refining: nc < n,
                },
                &|t, it, violation| {
                    race.cut(c, before + it, violation < 1e-4 && it >= 20, |best| {
                        t > 1.05 * best
                    })
                },
            );
            iterations += r.iterations;
            grid = m;
            z = r.z.clone();
        }
        r.iterations = iterations;
        let v = verify(s, n, &r.z, o.verify_substeps);
        let score = if ok(&r, &v) {
            r.z[l.t()]
        } else {
            f64::INFINITY
        };
        race.finish(c, iterations, score);
        (r, v)
    });
    let candidate_t_f = results
        .iter()
        .map(|(r, v)| if ok(r, v) { r.z[l.t()] } else { f64::NAN })
        .collect();
    let best = results
        .iter()
        .filter(|(r, v)| ok(r, v))
        .min_by(|a, b| a.0.z[l.t()].total_cmp(&b.0.z[l.t()]))
        .or_else(|| {
            results
                .iter()
                .min_by(|a, b| a.0.max_violation.total_cmp(&b.0.max_violation))
        });
    let Some((r, v)) = best else {
        return Err(PlanError::Infeasible(Infeasibility::NoCandidate));
    };
    let z = &r.z;
    let t_f = z[l.t()];
    let mut length = 0.0;
    for k in 0..n {
        length += (z[l.x(k + 1)] - z[l.x(k)]).hypot(z[l.y(k + 1)] - z[l.y(k)]);
    }
    Ok(Plan {
        converged: ok(r, v),
        t_f,
        t: (0..=n).map(|k| t_f * k as f64 / n as f64).collect(),
        states: (0..=n)
            .map(|k| {
                [
                    z[l.x(k)],
                    z[l.y(k)],
                    frame::heading_from_planner(z[l.th(k)]),
                ]
            })
            .collect(),
        controls: (0..=n)
            .map(|k| [z[l.v(k)], frame::swap_rate(z[l.w(k)])])
            .collect(),
        iterations: r.iterations,
        max_violation: r.max_violation,
        min_clearance_m: v.min_clearance,
        tightest: v.tightest,
        final_position_error_m: v.final_error,
        path_length_m: length,
        solve_ms: t0.elapsed().as_secs_f64() * 1e3,
        candidate_t_f,
    })
}

/// The grids the candidates are solved on after the coarse phase: `n` itself, preceded by
/// intermediate grids 8 times finer than the one before while `n` is more than 10 times finer
/// (24 → 192 → 1000 for N = 1000; a direct 24 → 200 for N = 200). Each level's solution is
/// nearly converged on the next, so the expensive fine QPs are few: at N = 1000, (a)-(d) took
/// 3/3/5/15 iterations on the fine grid started from the coarse one, 1/1/3/4 started from 192.
fn refinement_grids(from: usize, n: usize) -> Vec<usize> {
    let mut grids = Vec::new();
    let mut g = from;
    while n > 10 * g {
        g *= 8;
        grids.push(g);
    }
    grids.push(n);
    grids
}

/// Whether two trajectories agree to 1e-6 in every variable.
fn same(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6)
}

/// Grid of the first phase (ranking the homotopy classes).
const COARSE_INTERVALS: usize = 24;
/// SQP iterations per candidate in the first phase.
const COARSE_ITERATIONS: usize = 40;
/// Initial trust region (scaled) of the first solve after the coarse grid: its start is
/// already a converged coarse solution, which a full-size first step only overshoots (it was
/// rejected on (a)-(d)). From an intermediate grid the start is closer still and the full
/// region (1) is taken: (c) at N = 1000 then needs 3 fine iterations instead of 4.
const FINE_DELTA0: f64 = 0.25;
/// Candidates carried to the requested grid.
const REFINED: usize = 2;
