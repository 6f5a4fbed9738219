//! The batch maximum-likelihood solve (the smoother): Gauss–Newton with Levenberg–Marquardt
//! damping when a step would raise the cost, robust kernels by reweighting, χ² gating, and the
//! marginal covariance of every pose at the optimum.

use nalgebra::{Matrix3, Matrix6};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use twobot_geom::{Se2, wrap_angle};

use crate::ldlt::{Numeric, SelectedInverse};
use crate::sparse::Structure;
use crate::{FuseError, Graph, Kernel, PoseKey};

/// Options of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Iteration limit.
    pub max_iterations: usize,
    /// Converged when the step norm is at most this times `1 + ‖x‖` (all estimated
    /// coordinates).
    pub tolerance: f64,
    /// Also converged when an accepted step, undamped or damped by under 1e-6 of the
    /// diagonal, lowered the cost by at most this times `1 + cost` (0: off; near a robust
    /// kernel's kinks the undamped step may never be accepted). On long real logs with a robust kernel the step norm shrinks only
    /// linearly while the cost has long stopped changing.
    pub cost_tolerance: f64,
    /// Robust kernel applied to every sensor reading (robot-to-robot and landmark; odometry
    /// and priors keep their Gaussian cost).
    pub kernel: Kernel,
    /// χ² gating: a measurement whose whitened squared residual at the optimum exceeds the
    /// χ²(dim) quantile of this probability is set aside and the solve repeated (reported in
    /// [`Solution::residuals`]). `None`: no gating.
    pub gate: Option<f64>,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-10,
            cost_tolerance: 0.0,
            kernel: Kernel::None,
            gate: None,
        }
    }
}

impl SolveOptions {
    /// Checks the options.
    pub fn validate(&self) -> Result<(), FuseError> {
        self.kernel.validate()?;
        if let Some(p) = self.gate
            && !(p > 0.0 && p < 1.0)
        {
            return Err(FuseError::Invalid {
                what: "gate",
                why: format!("a probability in (0, 1), got {p}"),
            });
        }
        if !(self.cost_tolerance >= 0.0 && self.cost_tolerance.is_finite()) {
            return Err(FuseError::Invalid {
                what: "cost tolerance",
                why: format!("finite and ≥ 0, got {}", self.cost_tolerance),
            });
        }
        if !(self.tolerance > 0.0 && self.tolerance.is_finite()) || self.max_iterations == 0 {
            return Err(FuseError::Invalid {
                what: "tolerance",
                why: "positive tolerance and at least one iteration".into(),
            });
        }
        Ok(())
    }
}

/// One measurement's fit at the optimum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residual {
    /// The caller's tag of the measurement (e.g. its file line).
    pub tag: u64,
    /// Number of scalar residuals.
    pub dim: usize,
    /// Whitened squared residual `‖e_w‖²` (χ²-distributed with `dim` degrees of freedom when
    /// the noise model fits).
    pub chi2: f64,
    /// Set aside by the χ² gate.
    pub gated: bool,
}

/// Marginal and joint covariances at the optimum.
pub struct Marginals {
    structure: Structure,
    numeric: Numeric,
    inverse: SelectedInverse,
}

impl Marginals {
    /// The marginal covariance of pose `p` (world axes; zero for a fixed pose).
    pub fn covariance(&self, p: usize) -> Matrix3<f64> {
        match self.structure.var_of.get(p).copied().flatten() {
            None => Matrix3::zeros(),
            Some(v) => self
                .structure
                .inverse_block(&self.inverse, v, v)
                .map_or_else(|| self.solve_block(v, v), |m| (m + m.transpose()) * 0.5),
        }
    }

    /// The joint covariance of poses `a` and `b` (`[[Σ_aa, Σ_ab], [Σ_ba, Σ_bb]]`).
    pub fn joint(&self, a: usize, b: usize) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        let (va, vb) = (
            self.structure.var_of.get(a).copied().flatten(),
            self.structure.var_of.get(b).copied().flatten(),
        );
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&self.covariance(a));
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&self.covariance(b));
        if let (Some(va), Some(vb)) = (va, vb) {
            let ab = self
                .structure
                .inverse_block(&self.inverse, va, vb)
                .unwrap_or_else(|| self.solve_block(va, vb));
            m.fixed_view_mut::<3, 3>(0, 3).copy_from(&ab);
            m.fixed_view_mut::<3, 3>(3, 0).copy_from(&ab.transpose());
        }
        m
    }

    /// Block `(va, vb)` of `H⁻¹` by three solves (for blocks off the factor's pattern).
    fn solve_block(&self, va: usize, vb: usize) -> Matrix3<f64> {
        let mut m = Matrix3::zeros();
        for j in 0..3 {
            let mut e = vec![0.0; self.structure.dim()];
            e[3 * vb + j] = 1.0;
            self.structure.solve(&self.numeric, &mut e);
            for i in 0..3 {
                m[(i, j)] = e[3 * va + i];
            }
        }
        m
    }
}

/// The result of a solve.
pub struct Solution {
    /// Every pose of the graph (fixed ones as given).
    pub poses: Vec<Se2>,
    /// Iterations run (all gating rounds).
    pub iterations: usize,
    /// Norm of the last step.
    pub step_norm: f64,
    /// `½ Σ ρ(‖e_w‖²)` over the measurements kept.
    pub cost: f64,
    /// `Σ ‖e_w‖²` over the measurements kept.
    pub chi2: f64,
    /// Degrees of freedom: scalar measurements kept minus estimated coordinates.
    pub dof: usize,
    /// Every measurement's fit, in the graph's order.
    pub residuals: Vec<Residual>,
    /// Covariances at the optimum.
    pub marginals: Marginals,
}

impl Solution {
    /// χ² per degree of freedom (≈ 1 when the noise model fits; NaN without redundancy).
    pub fn chi2_per_dof(&self) -> f64 {
        if self.dof == 0 {
            f64::NAN
        } else {
            self.chi2 / self.dof as f64
        }
    }
}

/// The χ²(`dim`) quantile of probability `p`.
pub fn chi2_quantile(dim: usize, p: f64) -> f64 {
    ChiSquared::new(dim as f64).map_or(f64::INFINITY, |c| c.inverse_cdf(p))
}

fn retract(x: &mut [Se2], structure: &Structure, delta: &[f64]) {
    for (v, &p) in structure.pose_of.iter().enumerate() {
        let q = &mut x[p];
        q.x += delta[3 * v];
        q.y += delta[3 * v + 1];
        q.theta = wrap_angle(q.theta + delta[3 * v + 2]);
    }
}

/// Storage of the normal equations at one point: `H`, `g`, and the second half's partial sums.
#[derive(Default)]
struct Normal {
    h: Vec<Matrix3<f64>>,
    g: Vec<f64>,
    half: (Vec<Matrix3<f64>>, Vec<f64>),
}

/// The normal equations of the active factors at `x`, with their robust weights, into `n`
/// (its storage reused); returns the cost. The factors are linearized in two halves, on two
/// threads when the pool has them; the halves are always summed the same way, so the result
/// does not depend on the thread count.
fn normal_equations(
    graph: &Graph,
    structure: &Structure,
    active: &[bool],
    x: &[Se2],
    kernel: Kernel,
    n: &mut Normal,
) -> f64 {
    let half = |range: std::ops::Range<usize>, h: &mut Vec<Matrix3<f64>>, g: &mut Vec<f64>| {
        structure.zero(h, g);
        let mut cost = 0.0;
        for i in range.filter(|&i| active[i]) {
            let e = &graph.entries[i];
            let lin = e.factor.linearize_with(x, e.w.as_ref());
            let s = lin.e.rows(0, lin.dim).norm_squared();
            let k = kernel.on(&e.factor);
            cost += 0.5 * k.cost(s);
            structure.accumulate(i, &lin, k.weight(s), h, g);
        }
        cost
    };
    let (all, mid) = (graph.entries.len(), graph.entries.len() / 2);
    let Normal {
        h,
        g,
        half: (h2, g2),
    } = n;
    let (first, second) = if rayon::current_num_threads() > 1 {
        rayon::join(|| half(0..mid, h, g), || half(mid..all, h2, g2))
    } else {
        (half(0..mid, h, g), half(mid..all, h2, g2))
    };
    for (a, b) in h.iter_mut().zip(h2.iter()) {
        *a += b;
    }
    for (a, b) in g.iter_mut().zip(g2.iter()) {
        *a += b;
    }
    first + second
}

fn cost_at(graph: &Graph, active: &[bool], x: &[Se2], kernel: Kernel) -> f64 {
    graph
        .entries
        .iter()
        .zip(active)
        .filter(|(_, a)| **a)
        .map(|(e, _)| {
            0.5 * kernel
                .on(&e.factor)
                .cost(e.factor.squared_error(x, e.w.as_ref()))
        })
        .sum()
}

fn undetermined(graph: &Graph, structure: &Structure, unknown: usize) -> FuseError {
    let pose = structure.pose_of.get(unknown / 3).copied().unwrap_or(0);
    FuseError::Undetermined {
        pose: graph.nodes.get(pose).map_or(PoseKey::new(0, 0), |n| n.key),
        direction: ["x", "y", "θ"][unknown % 3],
    }
}

/// `‖x‖` over the estimated coordinates.
fn scale_of(x: &[Se2], structure: &Structure) -> f64 {
    structure
        .pose_of
        .iter()
        .map(|&p| x[p].x * x[p].x + x[p].y * x[p].y + x[p].theta * x[p].theta)
        .sum::<f64>()
        .sqrt()
}

/// Gauss–Newton / Levenberg–Marquardt from `x` on the active factors.
fn optimize(
    graph: &Graph,
    structure: &Structure,
    active: &[bool],
    x: &mut [Se2],
    o: &SolveOptions,
) -> Result<(usize, f64, Option<Numeric>), FuseError> {
    let mut lambda = 0.0;
    let mut step_norm = f64::INFINITY;
    // The undamped factorization at the last accepted point: at convergence it gives the
    // covariance without factoring again (the last step is below the tolerance).
    let mut last: Option<Numeric> = None;
    let mut decrease = f64::INFINITY;
    // The normal equations at `x` and at the trial point (a trial is judged by its cost, which
    // its linearization gives; an accepted trial's linearization is the next iteration's).
    // Buffers reused across iterations (fresh ones would be fresh pages every time).
    let (mut now, mut next) = (Normal::default(), Normal::default());
    let mut cost = normal_equations(graph, structure, active, x, o.kernel, &mut now);
    // False after a step taken without its linearization (a step the cost cannot judge).
    let mut fresh = true;
    let mut trial = x.to_vec();
    let mut delta = vec![0.0; structure.dim()];
    for it in 1..=o.max_iterations {
        if !fresh {
            cost = normal_equations(graph, structure, active, x, o.kernel, &mut now);
            fresh = true;
        }
        let diag = structure.diagonal(&now.h);
        loop {
            let damping: Option<Vec<f64>> =
                (lambda > 0.0).then(|| diag.iter().map(|d| lambda * d.max(1e-12)).collect());
            let num = match structure.factor(&now.h, damping.as_deref()) {
                Ok(n) => n,
                Err(k) if lambda == 0.0 && it == 1 => {
                    return Err(undetermined(graph, structure, k));
                }
                Err(_) => {
                    lambda = if lambda == 0.0 { 1e-6 } else { lambda * 10.0 };
                    if lambda > 1e10 {
                        return Err(FuseError::NotConverged {
                            iterations: it,
                            step_norm,
                        });
                    }
                    continue;
                }
            };
            for (d, v) in delta.iter_mut().zip(&now.g) {
                *d = -v;
            }
            structure.solve(&num, &mut delta);
            let undamped = lambda == 0.0;
            trial.copy_from_slice(x);
            retract(&mut trial, structure, &delta);
            let norm = delta.iter().map(|d| d * d).sum::<f64>().sqrt();
            // A step under the tolerance is taken as it is (the cost cannot tell it from
            // rounding); others must not raise the cost.
            // Near the optimum (the model's predicted decrease below 1e-10 of the cost) the
            // cost cannot tell a good step from rounding either.
            let predicted: f64 = -0.5 * now.g.iter().zip(&delta).map(|(a, b)| a * b).sum::<f64>();
            let small = norm <= o.tolerance * (1.0 + scale_of(x, structure))
                || (lambda == 0.0 && predicted <= 1e-10 * (1.0 + cost));
            // The trial's cost only where it decides something.
            let trial_cost = if small && o.cost_tolerance == 0.0 {
                f64::NAN
            } else {
                normal_equations(graph, structure, active, &trial, o.kernel, &mut next)
            };
            if small || trial_cost <= cost * (1.0 + 1e-12) + 1e-300 {
                decrease = cost - trial_cost;
                x.copy_from_slice(&trial);
                if trial_cost.is_nan() {
                    fresh = false;
                } else {
                    std::mem::swap(&mut now, &mut next);
                    cost = trial_cost;
                }
                step_norm = norm;
                lambda = if lambda > 1e-9 { lambda / 10.0 } else { 0.0 };
                if let Some(old) = last.take() {
                    structure.recycle(old);
                }
                if undamped {
                    last = Some(num);
                } else {
                    structure.recycle(num);
                }
                break;
            }
            structure.recycle(num);
            lambda = if lambda == 0.0 { 1e-6 } else { lambda * 10.0 };
            if lambda > 1e10 {
                // No step lowers the cost: at the optimum to rounding if the GN step is tiny.
                step_norm = norm;
                break;
            }
        }
        if step_norm <= o.tolerance * (1.0 + scale_of(x, structure))
            || (o.cost_tolerance > 0.0
                && (last.is_some() || lambda < 1e-6)
                && decrease.abs() <= o.cost_tolerance * (1.0 + cost))
        {
            return Ok((it, step_norm, last));
        }
    }
    Err(FuseError::NotConverged {
        iterations: o.max_iterations,
        step_norm,
    })
}

/// Solves `graph` to its maximum-likelihood optimum, starting from incremental initial values
/// (`Graph` poses given a guess keep it).
pub fn solve(graph: &Graph, o: &SolveOptions) -> Result<Solution, FuseError> {
    let x0 = crate::init::initial_values(graph);
    solve_from(graph, x0, o)
}

/// [`solve`] from given starting values (one per pose of the graph; fixed poses are reset to
/// their known values).
pub fn solve_from(graph: &Graph, mut x: Vec<Se2>, o: &SolveOptions) -> Result<Solution, FuseError> {
    o.validate()?;
    if !graph.nodes.iter().any(|n| n.fixed) {
        return Err(FuseError::NoReferenceFrame);
    }
    for (p, n) in x.iter_mut().zip(&graph.nodes) {
        if n.fixed
            && let Some(g) = n.guess
        {
            *p = g;
        }
    }
    let fixed: Vec<bool> = graph.nodes.iter().map(|n| n.fixed).collect();
    let structure = Structure::new(&fixed, graph.entries.iter().map(|e| e.factor.poses()))?;
    let mut active = vec![true; graph.entries.len()];
    let mut iterations = 0;
    let mut step_norm;
    let mut last;
    loop {
        let (it, sn, num) = optimize(graph, &structure, &active, &mut x, o)?;
        iterations += it;
        step_norm = sn;
        last = num;
        let Some(p) = o.gate else { break };
        let mut gated_any = false;
        for (e, a) in graph.entries.iter().zip(active.iter_mut()) {
            if !*a || !e.factor.is_measurement() {
                continue;
            }
            let lin = e.factor.linearize_with(&x, e.w.as_ref());
            if lin.e.rows(0, lin.dim).norm_squared() > chi2_quantile(lin.dim, p) {
                *a = false;
                gated_any = true;
            }
        }
        if !gated_any {
            break;
        }
    }
    // The covariance at the optimum: the last undamped factorization (its point is within the
    // step tolerance of the optimum), or a fresh one when the last step was damped.
    let numeric = match last {
        Some(n) => n,
        None => {
            let mut n = Normal::default();
            normal_equations(graph, &structure, &active, &x, o.kernel, &mut n);
            structure
                .factor(&n.h, None)
                .map_err(|k| undetermined(graph, &structure, k))?
        }
    };
    let cost = cost_at(graph, &active, &x, o.kernel);
    let inverse = structure.selected_inverse(&numeric);
    let mut chi2 = 0.0;
    let mut kept_dims = 0;
    let residuals = graph
        .entries
        .iter()
        .zip(&active)
        .map(|(e, &a)| {
            let s = e.factor.squared_error(&x, e.w.as_ref());
            let dim = e.factor.dim();
            if a {
                chi2 += s;
                kept_dims += dim;
            }
            Residual {
                tag: e.tag,
                dim,
                chi2: s,
                gated: !a,
            }
        })
        .collect();
    Ok(Solution {
        poses: x,
        iterations,
        step_norm,
        cost,
        chi2,
        dof: kept_dims.saturating_sub(structure.dim()),
        residuals,
        marginals: Marginals {
            structure,
            numeric,
            inverse,
        },
    })
}
