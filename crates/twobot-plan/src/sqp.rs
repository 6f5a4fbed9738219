//! The ℓ1-penalty SQP with a trust region and a second-order correction that solves one
//! transcription (method and evidence: docs/planner.md). Each iteration builds a QP from the
//! transcription ([`crate::qp`]) with the floored Lagrangian Hessian ([`crate::hessian`]),
//! solves it with Clarabel, and accepts, corrects or rejects its step by the merit's ratio of
//! actual to predicted reduction.

use crate::Scenario;
use crate::hessian::{Multipliers, NEGATIVE_CURVATURE};
use crate::layout::Layout;
use crate::qp::{Qp, QpInput, QpOutcome, QpSolver};
use crate::transcription::{SMOOTH, Transcription};

/// Initial ℓ1 penalty weight of the merit function. The penalty is exact once it exceeds the
/// largest multiplier; it is raised to twice the largest QP multiplier whenever that is larger.
/// (A large weight makes the linear model blind to the penalty's second-order growth along the
/// step — the Maratos effect — and the trust region then crawls; the multipliers of (a)-(d) are
/// at most 8.6.)
const RHO0: f64 = 10.0;

/// Largest defect at which the QP goes without the defects' elastic slacks (the iteration is
/// repeated elastic when that QP is infeasible). Larger values save QP size far from
/// feasibility but steer the coarse phase towards other local optima.
const HARD_DEFECTS: f64 = 1e-4;

/// The same threshold for the first QP of a solve started from a coarser grid's converged
/// solution ([`SolveOptions::refining`]): its defects (about 1e-3 on (a)-(d)) are that grid's
/// discretisation error, which the linearised defects absorb inside the first trust region.
const HARD_DEFECTS_RESAMPLED: f64 = 1e-2;

/// The second-order correction is tried only when the step's ratio of actual to predicted
/// merit reduction is below this: it costs a second QP solve, and above it the next QP
/// corrects the second-order error anyway.
const SOC_BELOW: f64 = 0.3;

/// Largest constraint violation after a step at which a refining solve grows its trust region
/// on the objective's ratio alone (see [`solve`]).
const GROW_NEAR_FEASIBLE: f64 = 1e-5;

/// Largest trust region (scaled) of a refining solve (a larger one gives Clarabel QPs with
/// bounded negative curvature that it fails on numerically).
const FINE_DELTA_MAX: f64 = 2.0;

/// Largest trust region (scaled) on the coarse grid.
const COARSE_DELTA_MAX: f64 = 20.0;

/// Outcome of one SQP run.
#[derive(Debug, Clone, Default)]
pub(crate) struct SqpResult {
    pub z: Vec<f64>,
    pub iterations: usize,
    pub max_violation: f64,
    pub converged: bool,
}

/// Settings of one SQP run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SolveOptions {
    /// Iteration limit.
    pub max_iter: usize,
    /// Initial trust region (scaled).
    pub delta0: f64,
    /// Clearance back-off, m.
    pub backoff: f64,
    /// Convexified second-order model (else first-order, the benchmark baseline).
    pub second_order: bool,
    /// A solve on a grid finer than the coarse one, started from the coarser grid's solution
    /// resampled: midpoint rows for convex contacts at a node
    /// ([`crate::closest::Closest::Midpoint`]) and the first QP without defect slacks below
    /// [`HARD_DEFECTS_RESAMPLED`]. Off on the coarse grid.
    pub refining: bool,
}

/// The largest scaled component of a step.
fn step_size(l: &Layout, d: &[f64]) -> f64 {
    d.iter()
        .enumerate()
        .map(|(i, v)| v.abs() / l.scale(i))
        .fold(0.0, f64::max)
}

/// Runs the SQP from `z0` (clipped into the bounds first). `hopeless(t_f, iteration,
/// violation)` is asked at the start of every iteration after the first; when it answers true
/// (another candidate already reached a clearly better solution) the run stops unconverged.
pub(crate) fn solve(
    s: &Scenario,
    n: usize,
    mut z: Vec<f64>,
    o: &SolveOptions,
    hopeless: &(dyn Fn(f64, usize, f64) -> bool + Sync),
) -> SqpResult {
    let SolveOptions {
        max_iter,
        delta0,
        backoff,
        second_order,
        refining,
    } = *o;
    let l = Layout { n };
    let tr = Transcription {
        s,
        l,
        backoff,
        midpoints: refining,
    };
    let nv = l.len();
    let (lo, hi) = tr.bounds();
    for i in 0..nv {
        z[i] = z[i].clamp(lo[i], hi[i]);
    }
    let mut delta = delta0;
    let mut ev = tr.evaluate(&z);
    let mut iterations = 0;
    let mut converged = false;
    // Multiplier estimates from the last accepted QP (defects, inequalities).
    let mut lam = vec![0.0; 3 * n];
    let mut mu = vec![0.0; ev.g.len()];
    let mut rho = RHO0;
    let mut force_elastic = false;
    let mut convex_retry = false;
    let mut solver = QpSolver::default();
    for it in 0..max_iter {
        if it > 0 && hopeless(z[l.t()], it, ev.violation()) {
            break;
        }
        iterations = it + 1;
        let ne = ev.c.len();
        // Near feasibility the linearised defects are solvable inside the trust region: the
        // QP then goes without their elastic slacks (a third smaller); if it turns out
        // infeasible, the iteration is repeated elastic.
        let defect_violation = ev.c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let hard_below = if refining && it == 0 {
            HARD_DEFECTS_RESAMPLED
        } else {
            HARD_DEFECTS
        };
        let hard = !force_elastic && defect_violation < hard_below;
        force_elastic = false;
        // Bounded negative curvature first; the convex model when that QP fails or returns a
        // point its own model rates worse than no step (a nonconvex QP's KKT point need not be
        // its minimum; Clarabel assumes convexity).
        let mut hl = Vec::new();
        let indefinite = !convex_retry;
        convex_retry = false;
        if second_order && ev.violation() < 1e-2 {
            let floor = if indefinite { -NEGATIVE_CURVATURE } else { 0.0 };
            let m = Multipliers { lam: &lam, mu: &mu };
            tr.hessian(&z, &ev.closest, &m, floor, &mut hl);
        }
        let indefinite = indefinite && !hl.is_empty();
        let qp = Qp::assemble(&QpInput {
            l,
            z: &z,
            ev: &ev,
            lo: &lo,
            hi: &hi,
            delta,
            rho,
            hard,
            hessian: &hl,
        });
        let sol = match solver.solve(&qp) {
            QpOutcome::Solved(sol) => sol,
            QpOutcome::Rejected => break,
            QpOutcome::Failed => {
                if indefinite {
                    convex_retry = true;
                } else if hard {
                    force_elastic = true;
                } else {
                    delta *= 0.25;
                    if delta < 1e-8 {
                        break;
                    }
                }
                continue;
            }
        };
        let d = sol.d;
        let (lam_new, mu_new) = qp.multipliers(&sol.duals, ev.g.len());
        let quad: f64 = hl
            .iter()
            .map(|&(i, j, h)| {
                if i == j {
                    0.5 * h * d[i] * d[i]
                } else {
                    h * d[i] * d[j]
                }
            })
            .sum();
        // Predicted merit reduction of the step from the quadratic model.
        let mut lin_c = ev.c.clone();
        for &(row, cidx, v) in &ev.jc {
            lin_c[row] += v * d[cidx];
        }
        let mut lin_g = ev.g.clone();
        for &(row, cidx, v) in &ev.jg {
            lin_g[row] += v * d[cidx];
        }
        let mut model_f = ev.f + d[l.t()] + quad;
        for k in 0..n {
            let (a_, b_) = (l.w(k), l.w(k + 1));
            let dw_new = (z[b_] + d[b_]) - (z[a_] + d[a_]);
            let dw = z[b_] - z[a_];
            model_f += SMOOTH * (dw_new * dw_new - dw * dw);
        }
        let model = model_f
            + rho
                * (lin_c.iter().map(|v| v.abs()).sum::<f64>()
                    + lin_g.iter().map(|v| (-v).max(0.0)).sum::<f64>());
        let m0 = ev.merit(rho);
        let pred = m0 - model;
        // The objective's share of it (the rest is the penalty on the linearised violations,
        // which over thousands of rows stays far above 1e-6 of t_f long after every row is
        // feasible to 1e-6).
        let gain = ev.f - model_f;
        let z_new: Vec<f64> = z.iter().zip(&d).map(|(a, b)| a + b).collect();
        let ev_new = tr.evaluate(&z_new);
        let actual = m0 - ev_new.merit(rho);
        let step = step_size(&l, &d);
        if indefinite && pred <= 1e-12 {
            convex_retry = true;
            continue;
        }
        // First-order optimality: the best step inside the trust region that satisfies the
        // linearised constraints changes the objective by at most 1e-6 of t_f, and the point is
        // feasible (every row to 1e-6).
        if gain.abs() <= 1e-6 * ev.f.abs().max(1.0) && ev.violation() < 1e-6 {
            converged = true;
            break;
        }
        if pred <= 1e-12 {
            converged = ev.violation() < 1e-6;
            break;
        }
        let mut ratio = actual / pred;
        let (mut z_new, mut ev_new, mut step) = (z_new, ev_new, step);
        // Second-order correction (Maratos effect): when the step's own curvature spoils the
        // merit — the constraints' second-order terms, which the linearised model cannot
        // see — the same QP is solved again with every constraint's constant shifted by
        // that measured second-order residual, `c(z+d) − J d` in place of `c(z)`, which
        // pulls the step back onto the constraints to third order.
        if ratio < SOC_BELOW && ev.violation() < 1e-3 {
            let mut b2 = qp.b.clone();
            for j in 0..ne {
                b2[j] = -(ev_new.c[j] - (lin_c[j] - ev.c[j]));
            }
            for &j in &qp.active {
                let shifted = ev_new.g[j] - (lin_g[j] - ev.g[j]);
                if shifted.is_finite() {
                    b2[qp.zero + qp.slot[j]] = shifted;
                }
            }
            if let Some(d2) = solver.solve_with_b(b2, nv) {
                let z2: Vec<f64> = z.iter().zip(&d2).map(|(a, b)| a + b).collect();
                let ev2 = tr.evaluate(&z2);
                let ratio2 = (m0 - ev2.merit(rho)) / pred;
                if ratio2 > ratio {
                    ratio = ratio2;
                    step = step_size(&l, &d2);
                    z_new = z2;
                    ev_new = ev2;
                }
            }
        }
        if ratio > 0.1 {
            let f_old = ev.f;
            z = z_new;
            ev = ev_new;
            lam = lam_new;
            mu = mu_new;
            // Multipliers at the penalty itself belong to rows whose elastic slack is active
            // (the linearisation cannot be satisfied inside the trust region): they measure ρ,
            // not the problem, and would double it every iteration.
            let largest = lam
                .iter()
                .map(|v| v.abs())
                .chain(mu.iter().copied())
                .filter(|&v| v < 0.9 * rho)
                .fold(0.0f64, f64::max);
            rho = rho.max(2.0 * largest);
            // On a refining solve the merit's ratio understates the model near feasibility:
            // the step leaves second-order residuals of about 1e-5 in the constraints, which
            // ρ times thousands of rows weighs against a gain of 1e-3 of t_f, and which the
            // next QP (without defect slacks) removes anyway. The trust region then also grows
            // when the objective fell as predicted and the new point is that nearly feasible
            // (and the step needed no second-order correction: ratio above `SOC_BELOW`).
            let objective_ratio = (f_old - ev.f) / gain;
            let grow = ratio > 0.75
                || (refining
                    && ratio > SOC_BELOW
                    && gain > 0.0
                    && objective_ratio > 0.75
                    && ev.violation() < GROW_NEAR_FEASIBLE);
            if grow && step > 0.9 * delta {
                let delta_max = if refining {
                    FINE_DELTA_MAX
                } else {
                    COARSE_DELTA_MAX
                };
                delta = (delta * 2.0).min(delta_max);
            }
            if ev.violation() < 1e-7 && step < 1e-6 {
                converged = true;
                break;
            }
            // The step just taken changed the objective by less than the tolerance, from a
            // point that was not yet feasible to 1e-6, and made it so: the new point passes the
            // optimality test above without another QP.
            if gain.abs() <= 1e-6 * f_old.abs().max(1.0) && ev.violation() < 1e-6 {
                converged = true;
                break;
            }
        } else {
            delta *= 0.25;
            if delta < 1e-9 {
                converged = ev.violation() < 1e-6;
                break;
            }
        }
    }
    SqpResult {
        max_violation: ev.violation(),
        z,
        iterations,
        converged,
    }
}
