//! Direct transcription (trapezoidal, N intervals, free final time) and an ℓ1-penalty SQP with a
//! trust region; every QP is solved by Clarabel.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};

use crate::scenario::{Scenario, ellipse_level, rectangle_level};

/// Layout of the decision vector `z = [x_0..x_N, y, θ, v, ω, T]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    pub n: usize,
}

impl Layout {
    pub fn x(&self, k: usize) -> usize {
        k
    }
    pub fn y(&self, k: usize) -> usize {
        self.n + 1 + k
    }
    pub fn th(&self, k: usize) -> usize {
        2 * (self.n + 1) + k
    }
    pub fn v(&self, k: usize) -> usize {
        3 * (self.n + 1) + k
    }
    pub fn w(&self, k: usize) -> usize {
        4 * (self.n + 1) + k
    }
    pub fn t(&self) -> usize {
        5 * (self.n + 1)
    }
    pub fn len(&self) -> usize {
        5 * (self.n + 1) + 1
    }
}

/// Weight of the ω-smoothness regulariser `λ Σ (ω_{k+1} − ω_k)²` (keeps ω from chattering on
/// straight stretches; small against t_f).
const SMOOTH: f64 = 1e-4;
/// ℓ1 penalty weight of the merit function.
const RHO: f64 = 100.0;

struct Eval {
    f: f64,
    /// Defects (3N).
    c: Vec<f64>,
    /// Triplets of the defects' Jacobian.
    jc: Vec<(usize, usize, f64)>,
    /// Inequality values (≥ 0 feasible).
    g: Vec<f64>,
    /// Triplets of the inequalities' Jacobian.
    jg: Vec<(usize, usize, f64)>,
}

/// Where a position-based inequality is evaluated: node `k`, or the midpoint of segment `k`.
fn points(n: usize) -> Vec<(usize, usize, f64)> {
    // (index a, index b, weight of b): p = (1 − wb) p_a + wb p_b. Interior nodes and three
    // points inside every segment (nodes 0 and N are fixed and checked by validation).
    let mut p = Vec::with_capacity(4 * n);
    for k in 1..n {
        p.push((k, k, 0.0));
    }
    for k in 0..n {
        for w in [0.25, 0.5, 0.75] {
            p.push((k, k + 1, w));
        }
    }
    p
}

fn evaluate(s: &Scenario, l: &Layout, z: &[f64]) -> Eval {
    let n = l.n;
    let t = z[l.t()];
    let h = t / n as f64;
    let mut c = Vec::with_capacity(3 * n);
    let mut jc = Vec::with_capacity(3 * n * 8);
    for k in 0..n {
        let (th0, th1) = (z[l.th(k)], z[l.th(k + 1)]);
        let (v0, v1) = (z[l.v(k)], z[l.v(k + 1)]);
        let (s0, c0) = th0.sin_cos();
        let (s1, c1) = th1.sin_cos();
        let f0 = [v0 * s0, v0 * c0, z[l.w(k)]];
        let f1 = [v1 * s1, v1 * c1, z[l.w(k + 1)]];
        let rows = [
            (l.x(k), l.x(k + 1)),
            (l.y(k), l.y(k + 1)),
            (l.th(k), l.th(k + 1)),
        ];
        for (i, (a, b)) in rows.into_iter().enumerate() {
            let row = 3 * k + i;
            c.push(z[b] - z[a] - 0.5 * h * (f0[i] + f1[i]));
            jc.push((row, b, 1.0));
            jc.push((row, a, -1.0));
            jc.push((row, l.t(), -0.5 / n as f64 * (f0[i] + f1[i])));
        }
        // ∂F/∂θ, ∂F/∂v, ∂F/∂ω of both ends.
        let hh = -0.5 * h;
        jc.push((3 * k, l.th(k), hh * v0 * c0));
        jc.push((3 * k, l.th(k + 1), hh * v1 * c1));
        jc.push((3 * k, l.v(k), hh * s0));
        jc.push((3 * k, l.v(k + 1), hh * s1));
        jc.push((3 * k + 1, l.th(k), -hh * v0 * s0));
        jc.push((3 * k + 1, l.th(k + 1), -hh * v1 * s1));
        jc.push((3 * k + 1, l.v(k), hh * c0));
        jc.push((3 * k + 1, l.v(k + 1), hh * c1));
        jc.push((3 * k + 2, l.w(k), hh));
        jc.push((3 * k + 2, l.w(k + 1), hh));
    }
    let mut g = Vec::new();
    let mut jg = Vec::new();
    for (a, b, wb) in points(n) {
        let wa = 1.0 - wb;
        let p = [
            wa * z[l.x(a)] + wb * z[l.x(b)],
            wa * z[l.y(a)] + wb * z[l.y(b)],
        ];
        let mut push = |val: f64, grad: [f64; 2]| {
            let row = g.len();
            g.push(val);
            for (idx, w) in [(a, wa), (b, wb)] {
                if w != 0.0 {
                    jg.push((row, l.x(idx), w * grad[0]));
                    jg.push((row, l.y(idx), w * grad[1]));
                }
            }
        };
        let (dx, dy) = (p[0] - s.stationary[0], p[1] - s.stationary[1]);
        let d = dx.hypot(dy).max(1e-9);
        push(s.r_max - d, [-dx / d, -dy / d]);
        push(d - s.eps, [dx / d, dy / d]);
        for e in &s.ellipses {
            let (q, gr) = ellipse_level(e, s.eps, p);
            push(q - 1.0, gr);
        }
        for r in &s.rectangles {
            let (m, gr) = rectangle_level(r, s.eps, p);
            push(m - 1.0, gr);
        }
    }
    let mut f = t;
    for k in 0..n {
        f += SMOOTH * (z[l.w(k + 1)] - z[l.w(k)]).powi(2);
    }
    Eval { f, c, jc, g, jg }
}

fn violation(e: &Eval) -> f64 {
    let a = e.c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    e.g.iter().fold(a, |m, v| m.max(-v))
}

fn merit(e: &Eval) -> f64 {
    e.f + RHO
        * (e.c.iter().map(|v| v.abs()).sum::<f64>()
            + e.g.iter().map(|v| (-v).max(0.0)).sum::<f64>())
}

/// Bounds `(lo, hi)` of every variable and the fixed ones.
fn bounds(s: &Scenario, l: &Layout) -> (Vec<f64>, Vec<f64>) {
    let n = l.n;
    let mut lo = vec![f64::NEG_INFINITY; l.len()];
    let mut hi = vec![f64::INFINITY; l.len()];
    for k in 0..=n {
        lo[l.x(k)] = s.x_bounds[0] + s.eps;
        hi[l.x(k)] = s.x_bounds[1] - s.eps;
        lo[l.y(k)] = s.y_bounds[0];
        hi[l.y(k)] = s.y_bounds[1];
        if let Some([a, b]) = s.heading_bounds {
            lo[l.th(k)] = a;
            hi[l.th(k)] = b;
        }
        lo[l.v(k)] = 0.0;
        hi[l.v(k)] = s.v_max;
        lo[l.w(k)] = -s.w_max;
        hi[l.w(k)] = s.w_max;
    }
    lo[l.t()] = 1e-3;
    // Fixed: start pose and final position.
    for (i, v) in [
        (l.x(0), s.start[0]),
        (l.y(0), s.start[1]),
        (l.th(0), s.start[2]),
        (l.x(n), s.target[0]),
        (l.y(n), s.target[1]),
    ] {
        lo[i] = v;
        hi[i] = v;
    }
    (lo, hi)
}

fn scale(l: &Layout, i: usize) -> f64 {
    let n1 = l.n + 1;
    match i / n1 {
        0 | 1 => 1.0,
        2 => 0.3,
        3 => 1.0,
        4 => 0.2,
        _ => 0.5,
    }
}

/// Triplets → CSC (duplicates summed).
fn csc(m: usize, n: usize, mut t: Vec<(usize, usize, f64)>) -> CscMatrix<f64> {
    t.sort_by_key(|&(r, c, _)| (c, r));
    let mut colptr = vec![0usize; n + 1];
    let mut rowval = Vec::with_capacity(t.len());
    let mut nzval: Vec<f64> = Vec::with_capacity(t.len());
    let mut last: Option<(usize, usize)> = None;
    for (r, c, v) in t {
        if last == Some((r, c)) {
            if let Some(x) = nzval.last_mut() {
                *x += v;
            }
            continue;
        }
        rowval.push(r);
        nzval.push(v);
        colptr[c + 1] += 1;
        last = Some((r, c));
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// Outcome of one SQP run.
#[derive(Debug, Clone)]
pub(crate) struct SqpResult {
    pub z: Vec<f64>,
    pub iterations: usize,
    pub max_violation: f64,
    pub converged: bool,
}

/// Runs the SQP from `z0` (clipped into the bounds first). `hopeless(t_f)` is asked after every
/// accepted step from a nearly feasible point; when it answers true (another candidate already
/// verified a clearly faster solution) the run stops unconverged.
pub(crate) fn solve(
    s: &Scenario,
    n: usize,
    mut z: Vec<f64>,
    max_iter: usize,
    hopeless: &(dyn Fn(f64) -> bool + Sync),
) -> SqpResult {
    let l = Layout { n };
    let nv = l.len();
    let (lo, hi) = bounds(s, &l);
    for i in 0..nv {
        z[i] = z[i].clamp(lo[i], hi[i]);
    }
    let mut delta = 1.0;
    let mut ev = evaluate(s, &l, &z);
    let mut iterations = 0;
    let mut converged = false;
    for it in 0..max_iter {
        iterations = it + 1;
        let ne = ev.c.len();
        let ni = ev.g.len();
        // QP variables: [d (nv) | s+ (ne) | s− (ne) | s_i (ni)].
        let nq = nv + 2 * ne + ni;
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
        for i in 0..nv {
            // A little curvature on every step keeps the QP strictly convex.
            pt.push((i, i, 1e-6 / scale(&l, i).powi(2)));
        }
        for v in q.iter_mut().skip(nv) {
            *v = RHO;
        }
        let p = csc(nq, nq, pt);
        let mut rows: Vec<(usize, usize, f64)> = Vec::new();
        let mut b: Vec<f64> = Vec::new();
        // Zero cone: linearised defects with elastic slacks, and the fixed variables.
        for &(r, cidx, v) in &ev.jc {
            rows.push((r, cidx, v));
        }
        for j in 0..ne {
            rows.push((j, nv + j, -1.0));
            rows.push((j, nv + ne + j, 1.0));
            b.push(-ev.c[j]);
        }
        let mut nzero = ne;
        for i in 0..nv {
            if lo[i] == hi[i] {
                rows.push((nzero, i, 1.0));
                b.push(lo[i] - z[i]);
                nzero += 1;
            }
        }
        // Nonnegative cone: linearised inequalities with slacks, slack signs, bounds ∩ trust region.
        let mut r = nzero;
        for &(row, cidx, v) in &ev.jg {
            rows.push((r + row, cidx, -v));
        }
        for j in 0..ni {
            rows.push((r + j, nv + 2 * ne + j, -1.0));
            b.push(ev.g[j]);
        }
        r += ni;
        for j in 0..(2 * ne + ni) {
            rows.push((r, nv + j, -1.0));
            b.push(0.0);
            r += 1;
        }
        for i in 0..nv {
            if lo[i] == hi[i] {
                continue;
            }
            let tr = delta * scale(&l, i);
            let ub = (hi[i] - z[i]).min(tr);
            let lb = (lo[i] - z[i]).max(-tr);
            rows.push((r, i, 1.0));
            b.push(ub.max(0.0));
            r += 1;
            rows.push((r, i, -1.0));
            b.push((-lb).max(0.0));
            r += 1;
        }
        let a = csc(r, nq, rows);
        let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(nzero), NonnegativeConeT(r - nzero)];
        let settings = DefaultSettings::<f64> {
            verbose: false,
            max_iter: 200,
            ..DefaultSettings::default()
        };
        let Ok(mut solver) = DefaultSolver::new(&p, &q, &a, &b, &cones, settings) else {
            break;
        };
        solver.solve();
        let ok = matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        );
        if !ok {
            delta *= 0.25;
            if delta < 1e-8 {
                break;
            }
            continue;
        }
        let d: Vec<f64> = solver.solution.x[..nv].to_vec();
        // Predicted merit reduction of the step from the linear models.
        let mut lin_c = ev.c.clone();
        for &(row, cidx, v) in &ev.jc {
            lin_c[row] += v * d[cidx];
        }
        let mut lin_g = ev.g.clone();
        for &(row, cidx, v) in &ev.jg {
            lin_g[row] += v * d[cidx];
        }
        let mut model_f = ev.f + d[l.t()];
        for k in 0..n {
            let (a_, b_) = (l.w(k), l.w(k + 1));
            let dw_new = (z[b_] + d[b_]) - (z[a_] + d[a_]);
            let dw = z[b_] - z[a_];
            model_f += SMOOTH * (dw_new * dw_new - dw * dw);
        }
        let model = model_f
            + RHO
                * (lin_c.iter().map(|v| v.abs()).sum::<f64>()
                    + lin_g.iter().map(|v| (-v).max(0.0)).sum::<f64>());
        let m0 = merit(&ev);
        let pred = m0 - model;
        let z_new: Vec<f64> = z.iter().zip(&d).map(|(a, b)| a + b).collect();
        let ev_new = evaluate(s, &l, &z_new);
        let actual = m0 - merit(&ev_new);
        let step = d
            .iter()
            .enumerate()
            .map(|(i, v)| v.abs() / scale(&l, i))
            .fold(0.0, f64::max);
        // First-order optimality: the best linearised step inside the trust region cannot lower
        // the merit by more than 1e-6 of t_f, and the point is feasible (violation < 1e-6).
        if pred <= 1e-6 * ev.f.abs().max(1.0) && violation(&ev) < 1e-6 {
            converged = true;
            break;
        }
        if pred <= 1e-12 {
            converged = violation(&ev) < 1e-6;
            break;
        }
        let ratio = actual / pred;
        if ratio > 0.1 {
            z = z_new;
            ev = ev_new;
            if ratio > 0.75 && step > 0.9 * delta {
                delta = (delta * 2.0).min(20.0);
            }
            if violation(&ev) < 1e-7 && step < 1e-6 {
                converged = true;
                break;
            }
            if it >= 20 && violation(&ev) < 1e-4 && hopeless(z[l.t()]) {
                break;
            }
        } else {
            delta *= 0.25;
            if delta < 1e-9 {
                converged = violation(&ev) < 1e-6;
                break;
            }
        }
    }
    let max_violation = violation(&ev);
    SqpResult {
        z,
        iterations,
        max_violation,
        converged,
    }
}
