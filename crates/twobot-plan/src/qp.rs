//! The SQP's quadratic subproblem, assembled in Clarabel's form and solved by Clarabel, with the
//! solver kept for the next QP of the same sparsity pattern.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};

use crate::layout::Layout;
use crate::transcription::{Eval, SMOOTH};

/// What one QP is built from.
pub(crate) struct QpInput<'a> {
    pub l: Layout,
    /// The current point.
    pub z: &'a [f64],
    /// The transcription there.
    pub ev: &'a Eval,
    /// Variable bounds (`lo == hi`: fixed).
    pub lo: &'a [f64],
    pub hi: &'a [f64],
    /// Trust region (scaled).
    pub delta: f64,
    /// ℓ1 penalty weight of the elastic slacks.
    pub rho: f64,
    /// Without the defects' elastic slacks.
    pub hard: bool,
    /// Upper-triangle triplets of the Lagrangian Hessian (empty: first order).
    pub hessian: &'a [(usize, usize, f64)],
}

/// A QP `min ½ dᵀP d + qᵀd` s.t. `A d + s = b`, `s` in the zero cone (first `zero` rows) and the
/// nonnegative cone (the rest). Variables `[d (nv) | s+ (ns) | s− (ns) | s_i (violated)]`.
pub(crate) struct Qp {
    p: CscMatrix<f64>,
    q: Vec<f64>,
    a: CscMatrix<f64>,
    /// The constants of the constraints (rows of `A`).
    pub b: Vec<f64>,
    /// Rows in the zero cone: the linearised defects, then the fixed variables.
    pub zero: usize,
    /// Rows in the nonnegative cone.
    nonnegative: usize,
    /// Inequalities in the QP (those that can become active inside the trust region).
    pub active: Vec<usize>,
    /// Row of inequality `j` among the nonnegative rows (`usize::MAX` when left out).
    pub slot: Vec<usize>,
    /// Decision variables (the step `d`).
    nv: usize,
    /// Defects.
    ne: usize,
}

impl Qp {
    /// Assembles the QP of one SQP iteration: the linearised defects (with elastic slacks
    /// unless `hard`), the fixed variables, the linearised inequalities that can become active
    /// inside the trust region (elastic where violated), the slacks' signs and the bounds
    /// intersected with the trust region.
    pub fn assemble(i: &QpInput<'_>) -> Self {
        let (l, ev, z) = (&i.l, i.ev, i.z);
        let (n, nv) = (l.n, l.len());
        let ne = ev.c.len();
        // Inequalities that can become active inside the trust region: a row whose value
        // exceeds the largest change its linearisation can make over the region
        // (Σ |∂g/∂z_i| Δ_i) stays satisfied by the linear model, so leaving it out does not
        // change the QP.
        let mut reach = vec![0.0f64; ev.g.len()];
        for &(row, cidx, v) in &ev.jg {
            reach[row] += v.abs() * i.delta * l.scale(cidx);
        }
        let active: Vec<usize> = (0..ev.g.len())
            .filter(|&j| ev.g[j] <= 1.01 * reach[j] + 1e-9)
            .collect();
        let mut slot = vec![usize::MAX; ev.g.len()];
        for (k, &j) in active.iter().enumerate() {
            slot[j] = k;
        }
        // Elastic slacks only for violated rows: d = 0 stays feasible.
        let violated: Vec<usize> = active.iter().copied().filter(|&j| ev.g[j] < 0.0).collect();
        let ni = violated.len();
        let ns = if i.hard { 0 } else { ne };
        let nq = nv + 2 * ns + ni;
        let mut q = vec![0.0; nq];
        q[l.t()] = 1.0;
        let mut pt = Vec::new();
        for k in 0..n {
            let (a, b) = (l.w(k), l.w(k + 1));
            let dw = z[b] - z[a];
            q[a] -= 2.0 * SMOOTH * dw;
            q[b] += 2.0 * SMOOTH * dw;
            pt.push((a, a, 2.0 * SMOOTH));
            pt.push((b, b, 2.0 * SMOOTH));
            pt.push((a.min(b), a.max(b), -2.0 * SMOOTH));
        }
        for k in 0..nv {
            // A little curvature on every step keeps the QP strictly convex.
            pt.push((k, k, 1e-6 / l.scale(k).powi(2)));
        }
        pt.extend_from_slice(i.hessian);
        for v in q.iter_mut().skip(nv) {
            *v = i.rho;
        }
        let p = csc(nq, nq, pt);
        let mut rows: Vec<(usize, usize, f64)> = Vec::new();
        let mut b: Vec<f64> = Vec::new();
        // Zero cone: linearised defects with elastic slacks, and the fixed variables.
        for &(r, cidx, v) in &ev.jc {
            rows.push((r, cidx, v));
        }
        for j in 0..ne {
            if !i.hard {
                rows.push((j, nv + j, -1.0));
                rows.push((j, nv + ne + j, 1.0));
            }
            b.push(-ev.c[j]);
        }
        let mut zero = ne;
        for (k, ((&lo, &hi), &zk)) in i.lo.iter().zip(i.hi).zip(z).enumerate() {
            if lo == hi {
                rows.push((zero, k, 1.0));
                b.push(lo - zk);
                zero += 1;
            }
        }
        // Nonnegative cone: linearised inequalities (slacks on the violated ones), slack signs,
        // bounds ∩ trust region.
        let mut r = zero;
        for &(row, cidx, v) in &ev.jg {
            if slot[row] != usize::MAX {
                rows.push((r + slot[row], cidx, -v));
            }
        }
        for &j in &active {
            b.push(ev.g[j]);
        }
        for (k, &j) in violated.iter().enumerate() {
            rows.push((r + slot[j], nv + 2 * ns + k, -1.0));
        }
        r += active.len();
        for j in 0..(2 * ns + ni) {
            rows.push((r, nv + j, -1.0));
            b.push(0.0);
            r += 1;
        }
        for (k, ((&lo, &hi), &zk)) in i.lo.iter().zip(i.hi).zip(z).enumerate() {
            if lo == hi {
                continue;
            }
            let tr = i.delta * l.scale(k);
            let ub = (hi - zk).min(tr);
            let lb = (lo - zk).max(-tr);
            rows.push((r, k, 1.0));
            b.push(ub.max(0.0));
            r += 1;
            rows.push((r, k, -1.0));
            b.push((-lb).max(0.0));
            r += 1;
        }
        let a = csc(r, nq, rows);
        Self {
            p,
            q,
            a,
            b,
            zero,
            nonnegative: r - zero,
            active,
            slot,
            nv,
            ne,
        }
    }

    /// The multiplier estimates of the defects and of every inequality (0 for those left out)
    /// from the QP's duals.
    pub fn multipliers(&self, duals: &[f64], inequalities: usize) -> (Vec<f64>, Vec<f64>) {
        let lam = duals[..self.ne].to_vec();
        let mut mu = vec![0.0; inequalities];
        for &j in &self.active {
            mu[j] = duals[self.zero + self.slot[j]].max(0.0);
        }
        (lam, mu)
    }
}

/// A solved QP: the step and the duals of every row.
pub(crate) struct QpSolution {
    pub d: Vec<f64>,
    pub duals: Vec<f64>,
}

/// The outcome of one QP solve.
pub(crate) enum QpOutcome {
    Solved(QpSolution),
    /// Clarabel ran but did not solve it (infeasible, numerical trouble, iteration limit).
    Failed,
    /// Clarabel refused the data.
    Rejected,
}

/// A Clarabel solver with the sparsity pattern of its QP, for reuse by the next QP of the
/// same pattern (data update instead of a new ordering and symbolic factorisation).
struct Cached {
    solver: DefaultSolver<f64>,
    p: (Vec<usize>, Vec<usize>),
    a: (Vec<usize>, Vec<usize>),
    shape: (usize, usize),
}

impl Cached {
    fn matches(&self, qp: &Qp) -> bool {
        self.shape == (qp.zero, qp.nonnegative)
            && self.p.0 == qp.p.colptr
            && self.p.1 == qp.p.rowval
            && self.a.0 == qp.a.colptr
            && self.a.1 == qp.a.rowval
    }
}

/// Solves the QPs of one SQP run, reusing the previous QP's solver (its ordering and symbolic
/// factorisation) when the sparsity pattern did not change, as near convergence it rarely does.
#[derive(Default)]
pub(crate) struct QpSolver {
    cache: Option<Cached>,
}

fn settings() -> DefaultSettings<f64> {
    DefaultSettings::<f64> {
        verbose: false,
        max_iter: 200,
        // Iterative refinement of every KKT solve costs a third of the QP time and does not
        // change an SQP step (the static regularisation's 1e-8 perturbation is far below the
        // SQP's tolerances).
        iterative_refinement_enable: false,
        // Closer to the boundary per interior-point step than the default 0.99: one Clarabel
        // iteration fewer on many of these QPs.
        max_step_fraction: 0.999,
        ..DefaultSettings::default()
    }
}

impl QpSolver {
    /// Solves `qp`.
    pub fn solve(&mut self, qp: &Qp) -> QpOutcome {
        let reused = match self.cache.as_mut() {
            Some(c) if c.matches(qp) => c.solver.update_data(&qp.p, &qp.q, &qp.a, &qp.b).is_ok(),
            _ => false,
        };
        if !reused {
            let cones: [SupportedConeT<f64>; 2] =
                [ZeroConeT(qp.zero), NonnegativeConeT(qp.nonnegative)];
            let Ok(solver) = DefaultSolver::new(&qp.p, &qp.q, &qp.a, &qp.b, &cones, settings())
            else {
                return QpOutcome::Rejected;
            };
            self.cache = Some(Cached {
                solver,
                p: (qp.p.colptr.clone(), qp.p.rowval.clone()),
                a: (qp.a.colptr.clone(), qp.a.rowval.clone()),
                shape: (qp.zero, qp.nonnegative),
            });
        }
        let Some(c) = self.cache.as_mut() else {
            return QpOutcome::Rejected;
        };
        c.solver.solve();
        if !solved(&c.solver) {
            return QpOutcome::Failed;
        }
        QpOutcome::Solved(QpSolution {
            d: c.solver.solution.x[..qp.nv].to_vec(),
            duals: c.solver.solution.z.clone(),
        })
    }

    /// The last QP solved again with the constants `b` (same matrices): its step, if solved.
    pub fn solve_with_b(&mut self, b: Vec<f64>, nv: usize) -> Option<Vec<f64>> {
        let c = self.cache.as_mut()?;
        c.solver.update_b(&b).ok()?;
        c.solver.solve();
        solved(&c.solver).then(|| c.solver.solution.x[..nv].to_vec())
    }
}

fn solved(solver: &DefaultSolver<f64>) -> bool {
    matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    )
}

/// Triplets → CSC (duplicates summed in the order given). A counting sort by column, then a
/// stable sort by row within each column: the same matrix as one stable sort of all triplets by
/// (column, row), at a fraction of its cost (this runs twice per QP over 10⁴ triplets).
fn csc(m: usize, n: usize, t: Vec<(usize, usize, f64)>) -> CscMatrix<f64> {
    let mut start = vec![0usize; n + 1];
    for &(_, c, _) in &t {
        start[c + 1] += 1;
    }
    for c in 0..n {
        start[c + 1] += start[c];
    }
    let mut next = start.clone();
    let mut by_col = vec![(0usize, 0.0f64); t.len()];
    for (r, c, v) in t {
        by_col[next[c]] = (r, v);
        next[c] += 1;
    }
    let mut colptr = vec![0usize; n + 1];
    let mut rowval = Vec::with_capacity(by_col.len());
    let mut nzval: Vec<f64> = Vec::with_capacity(by_col.len());
    for c in 0..n {
        let col = &mut by_col[start[c]..start[c + 1]];
        col.sort_by_key(|&(r, _)| r);
        let mut last = None;
        for &(r, v) in col.iter() {
            if last == Some(r) {
                if let Some(x) = nzval.last_mut() {
                    *x += v;
                }
                continue;
            }
            rowval.push(r);
            nzval.push(v);
            last = Some(r);
        }
        colptr[c + 1] = rowval.len();
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}
