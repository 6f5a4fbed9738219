//! The Lagrangian Hessian of the transcription, one segment block at a time, with its
//! eigenvalues floored.

use crate::closest::Closest;
use crate::transcription::{Eval, Transcription};

/// Lowest eigenvalue (scaled variables) kept in each segment's Hessian block. Flooring at 0 (a
/// convex QP) over-estimates the curvature: the per-block positive parts add up where the
/// blocks' negative parts would have cancelled, and on the singular stretches of these
/// minimum-time problems (speed between bounds while turning on the spot, or hugging an
/// ellipse) the steps become too short; a bounded negative floor, held by the trust region,
/// needs a third of the iterations (measured floors: docs/planner.md).
pub(crate) const NEGATIVE_CURVATURE: f64 = 3e-2;

/// Multiplier estimates: of the defects (`lam`, 3N) and of the inequalities (`mu`).
pub(crate) struct Multipliers<'a> {
    pub lam: &'a [f64],
    pub mu: &'a [f64],
}

impl Transcription<'_> {
    /// Appends the upper-triangle triplets of the modified Lagrangian Hessian
    /// `Σ λ_i ∇²c_i − Σ μ_j ∇²g_j` at `z` to `out`, one segment at a time: each segment's
    /// 11 × 11 block (its defects and constraint points, in the segment's variables) by central
    /// differences of its analytic gradient, its eigenvalues in scaled variables
    /// (eigen-decomposition by faer) raised to at least `floor` — unless they all are already,
    /// which a Cholesky factorisation of the shifted block tells at a fraction of the cost (the
    /// block is then kept as is). With `floor = 0` every block, and so the sum, is positive
    /// semidefinite: the QP is convex. A negative floor keeps bounded negative curvature (the
    /// trust region keeps the QP bounded).
    pub fn hessian(
        &self,
        z: &[f64],
        closest: &[Closest],
        m: &Multipliers<'_>,
        floor: f64,
        out: &mut Vec<(usize, usize, f64)>,
    ) {
        let (l, lam, mu) = (&self.l, m.lam, m.mu);
        let stride = self.row_count();
        let mut zz = z.to_vec();
        // One buffer for every segment evaluation below (22 per segment and iteration).
        let mut buf = Eval {
            c: Vec::with_capacity(3),
            jc: Vec::with_capacity(32),
            g: Vec::with_capacity(2 * stride),
            jg: Vec::with_capacity(18 * stride),
            ..Eval::default()
        };
        let mut local = vec![Closest::At(0.0); stride];
        let mut grad = |zz: &[f64], k: usize, vars: &[usize; 11]| {
            // The closest points of the rows with a multiplier follow the perturbation.
            local.copy_from_slice(&closest[k * stride..(k + 1) * stride]);
            let t0 = self.rows_before(k) + if k > 0 { stride } else { 0 };
            for (j, point) in local.iter_mut().enumerate() {
                let c = self.row(j);
                if let Closest::At(t) = *point
                    && mu[t0 + j] > 0.0
                    && t > 0.0
                    && t < 1.0
                    && c.is_smooth()
                {
                    *point = Closest::At(self.refine_tau(zz, k, c, t, 2));
                }
            }
            let ev = &mut buf;
            ev.c.clear();
            ev.jc.clear();
            ev.g.clear();
            ev.jg.clear();
            let g0 = self.rows_before(k);
            self.segment(zz, k, &local, Some(&mu[g0..g0 + self.rows_here(k)]), ev);
            let mut gr = [0.0; 11];
            for &(r, v, val) in &ev.jc {
                if let Some(i) = vars.iter().position(|&x| x == v) {
                    gr[i] += lam[3 * k + r] * val;
                }
            }
            for &(r, v, val) in &ev.jg {
                if let Some(i) = vars.iter().position(|&x| x == v) {
                    gr[i] -= mu[g0 + r] * val;
                }
            }
            gr
        };
        for k in 0..l.n {
            let g0 = self.rows_before(k);
            let rows = self.rows_here(k);
            if lam[3 * k..3 * k + 3].iter().all(|v| *v == 0.0)
                && mu[g0..g0 + rows].iter().all(|v| *v == 0.0)
            {
                continue;
            }
            let vars = l.segment_vars(k);
            let sc: Vec<f64> = vars.iter().map(|&i| l.scale(i)).collect();
            let mut h = [[0.0f64; 11]; 11];
            for j in 0..11 {
                let step = 1e-6 * sc[j];
                let v0 = zz[vars[j]];
                zz[vars[j]] = v0 + step;
                let gp = grad(&zz, k, &vars);
                zz[vars[j]] = v0 - step;
                let gm = grad(&zz, k, &vars);
                zz[vars[j]] = v0;
                for i in 0..11 {
                    // Scaled: ∂²/∂(z_i/s_i)∂(z_j/s_j).
                    h[i][j] = (gp[i] - gm[i]) / (2.0 * step) * sc[i] * sc[j];
                }
            }
            let a = faer::Mat::<f64>::from_fn(11, 11, |i, j| 0.5 * (h[i][j] + h[j][i]));
            // Every eigenvalue at least `floor` (a Cholesky factorisation of `a − floor I`
            // exists): the block stays as it is.
            let shifted = faer::Mat::<f64>::from_fn(11, 11, |i, j| {
                a[(i, j)] - if i == j { floor } else { 0.0 }
            });
            let block = if shifted.llt(faer::Side::Lower).is_ok() {
                a
            } else {
                let Ok(eig) = a.self_adjoint_eigen(faer::Side::Lower) else {
                    continue;
                };
                let (u, ev) = (eig.U(), eig.S());
                faer::Mat::<f64>::from_fn(11, 11, |i, j| {
                    (0..11)
                        .map(|e| ev[e].max(floor) * u[(i, e)] * u[(j, e)])
                        .sum()
                })
            };
            for i in 0..11 {
                for j in i..11 {
                    let val = block[(i, j)] / (sc[i] * sc[j]);
                    if val != 0.0 {
                        let (p, q) = (vars[i], vars[j]);
                        out.push((p.min(q), p.max(q), val));
                    }
                }
            }
        }
    }
}
