//! Direct transcription (Hermite–Simpson, N intervals, free final time) and an ℓ1-penalty SQP
//! with a convexified Lagrangian Hessian and a trust region; every QP is solved by Clarabel
//! (method and evidence: docs/planner.md).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};

use crate::scenario::{Rectangle, Scenario, ellipse_level};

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

/// Lowest eigenvalue (scaled variables) kept in each segment's Hessian block. Clipping at 0
/// (a convex QP) over-estimates the curvature: the per-block positive parts add up where the
/// blocks' negative parts would have cancelled, and on the singular stretches of these
/// minimum-time problems (speed between bounds while turning on the spot, or hugging the
/// ellipse) the steps became too short — (c) needed 16 iterations at N = 200, (d) 17-25,
/// stopping at t_f 2e-5 above the solution. A floor of −3e-2 needs 5 and 8, and 8 and 12 at
/// N = 1000 where −1e-2 needed 18 (measured −1e-4 … −1e-1, −1 and no floor: docs/planner.md).
const NEGATIVE_CURVATURE: f64 = 3e-2;

/// Weight of the ω-smoothness regulariser `λ Σ (ω_{k+1} − ω_k)²` (keeps ω from chattering on
/// straight stretches; small against t_f).
const SMOOTH: f64 = 1e-4;
/// ℓ1 penalty weight of the merit function.
/// Initial ℓ1 penalty weight of the merit function. The penalty is exact once it exceeds the
/// largest multiplier; it is raised to twice the largest QP multiplier whenever that is larger.
/// (A large weight makes the linear model blind to the penalty's second-order growth along the
/// step — the Maratos effect — and the trust region then crawls: ρ = 100 needed 200+ iterations
/// on scenario (b) where ρ = 10 needs 6; the multipliers of (a)-(d) are at most 8.6.)
const RHO0: f64 = 10.0;

#[derive(Default)]
struct Eval {
    f: f64,
    /// Closest points τ* per segment and position constraint (see [`closest_taus`]).
    taus: Vec<f64>,
    /// Defects (3N).
    c: Vec<f64>,
    /// Triplets of the defects' Jacobian.
    jc: Vec<(usize, usize, f64)>,
    /// Inequality values (≥ 0 feasible).
    g: Vec<f64>,
    /// Triplets of the inequalities' Jacobian.
    jg: Vec<(usize, usize, f64)>,
}

/// The cubic Hermite basis `(h00, h10, h01, h11)` at `tau`: `p(τ) = h00 p_k + h10 h ṗ_k +
/// h01 p_{k+1} + h11 h ṗ_{k+1}`.
fn hermite_basis(tau: f64) -> [f64; 4] {
    let (t2, t3) = (tau * tau, tau * tau * tau);
    [
        2.0 * t3 - 3.0 * t2 + 1.0,
        t3 - 2.0 * t2 + tau,
        -2.0 * t3 + 3.0 * t2,
        t3 - t2,
    ]
}

/// The position at fraction `tau` of segment `k` on the Hermite cubic through both nodes'
/// positions and velocities (the collocation polynomial of Hermite–Simpson).
pub(crate) fn hermite_position(l: &Layout, z: &[f64], k: usize, tau: f64) -> [f64; 2] {
    let h = z[l.t()] / l.n as f64;
    let [h00, h10, h01, h11] = hermite_basis(tau);
    let (v0, v1) = (z[l.v(k)], z[l.v(k + 1)]);
    let (s0, c0) = z[l.th(k)].sin_cos();
    let (s1, c1) = z[l.th(k + 1)].sin_cos();
    [
        h00 * z[l.x(k)] + h01 * z[l.x(k + 1)] + h * (h10 * v0 * s0 + h11 * v1 * s1),
        h00 * z[l.y(k)] + h01 * z[l.y(k + 1)] + h * (h10 * v0 * c0 + h11 * v1 * c1),
    ]
}

/// Partial derivatives of a position: `(variable index, ∂x/∂var, ∂y/∂var)`, the first `len`.
type PointDerivatives = ([(usize, f64, f64); 9], usize);

/// [`hermite_position`] and its partial derivatives (no allocation: this runs for every
/// constraint row of every evaluation).
fn hermite_point(l: &Layout, z: &[f64], k: usize, tau: f64) -> ([f64; 2], PointDerivatives) {
    if tau == 0.0 {
        let mut d = [(0, 0.0, 0.0); 9];
        d[0] = (l.x(k), 1.0, 0.0);
        d[1] = (l.y(k), 0.0, 1.0);
        return ([z[l.x(k)], z[l.y(k)]], (d, 2));
    }
    let n = l.n as f64;
    let h = z[l.t()] / n;
    let [h00, h10, h01, h11] = hermite_basis(tau);
    let (v0, v1) = (z[l.v(k)], z[l.v(k + 1)]);
    let (s0, c0) = z[l.th(k)].sin_cos();
    let (s1, c1) = z[l.th(k + 1)].sin_cos();
    let f0 = [v0 * s0, v0 * c0];
    let f1 = [v1 * s1, v1 * c1];
    let d = [
        (l.x(k), h00, 0.0),
        (l.x(k + 1), h01, 0.0),
        (l.y(k), 0.0, h00),
        (l.y(k + 1), 0.0, h01),
        (l.th(k), h * h10 * v0 * c0, -h * h10 * v0 * s0),
        (l.th(k + 1), h * h11 * v1 * c1, -h * h11 * v1 * s1),
        (l.v(k), h * h10 * s0, h * h10 * c0),
        (l.v(k + 1), h * h11 * s1, h * h11 * c1),
        (
            l.t(),
            (h10 * f0[0] + h11 * f1[0]) / n,
            (h10 * f0[1] + h11 * f1[1]) / n,
        ),
    ];
    (hermite_position(l, z, k, tau), (d, 9))
}

/// Distance from the start and the target over which the back-off tapers, m.
const TAPER_M: f64 = 1.0;

/// The back-off at position `p` and its gradient: `backoff`, except within [`TAPER_M`] of the
/// start or the target, where it tapers quadratically to 0. Start and target may lie exactly
/// on a constraint (on the ring, even pointing out of it), so the robot must be allowed to sit
/// there while it turns on the spot; leaving a constraint it gains clearance quadratically
/// with distance at any curvature, so a quadratic taper stays feasible.
fn pad(s: &Scenario, backoff: f64, p: [f64; 2]) -> (f64, [f64; 2]) {
    let near = [[s.start[0], s.start[1]], s.target]
        .into_iter()
        .map(|c| (c, (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    match near {
        Some((c, d2)) if d2 < TAPER_M * TAPER_M => {
            let k = backoff / (TAPER_M * TAPER_M);
            (k * d2, [2.0 * k * (p[0] - c[0]), 2.0 * k * (p[1] - c[1])])
        }
        _ => (backoff, [0.0, 0.0]),
    }
}

/// Defects and inequalities with their Jacobians (eq. 50 transcribed, eq. 54-61).
///
/// Transcription: Hermite–Simpson with controls linear between nodes. Since eq. 50 does not
/// depend on the position, the collocation midpoint needs only the heading and speed there,
/// which linear controls give exactly: `θ_c = (θ_k + θ_{k+1})/2 + h (ω_k − ω_{k+1})/8`,
/// `v_c = (v_k + v_{k+1})/2`; the position defects are Simpson's rule
/// `x_{k+1} − x_k − h/6 (f_k + 4 f_c + f_{k+1})`, the heading defect (ω linear, so θ̇
/// integrates exactly) the trapezoidal rule.
fn evaluate(s: &Scenario, l: &Layout, z: &[f64], backoff: f64, midpoints: bool) -> Eval {
    let n = l.n;
    let t = z[l.t()];
    let mut ev = Eval {
        c: Vec::with_capacity(3 * n),
        jc: Vec::with_capacity(3 * n * 12),
        ..Eval::default()
    };
    let taus = closest_taus(s, l, z, backoff, midpoints);
    let stride = row_count(s);
    for k in 0..n {
        segment(
            s,
            l,
            z,
            k,
            backoff,
            &taus[k * stride..(k + 1) * stride],
            None,
            &mut ev,
        );
    }
    ev.taus = taus;
    let mut f = t;
    for k in 0..n {
        f += SMOOTH * (z[l.w(k + 1)] - z[l.w(k)]).powi(2);
    }
    ev.f = f;
    ev
}

/// Appends segment `k`'s three defects and its constraint points' rows to `ev`. With `needed`
/// (the multipliers of the segment's rows) a row whose multiplier is zero is not evaluated:
/// it is pushed as 0 without Jacobian entries (the Hessian needs only the other rows).
#[allow(clippy::too_many_arguments)]
fn segment(
    s: &Scenario,
    l: &Layout,
    z: &[f64],
    k: usize,
    backoff: f64,
    taus: &[f64],
    needed: Option<&[f64]>,
    ev: &mut Eval,
) {
    let n = l.n;
    let nn = n as f64;
    let h = z[l.t()] / nn;
    let Eval { c, jc, g, jg, .. } = ev;
    {
        let (th0, th1) = (z[l.th(k)], z[l.th(k + 1)]);
        let (v0, v1) = (z[l.v(k)], z[l.v(k + 1)]);
        let (w0, w1) = (z[l.w(k)], z[l.w(k + 1)]);
        let thc = 0.5 * (th0 + th1) + h * (w0 - w1) / 8.0;
        let vc = 0.5 * (v0 + v1);
        let (s0, c0) = th0.sin_cos();
        let (s1, c1) = th1.sin_cos();
        let (sc, cc) = thc.sin_cos();
        // Row 3k: x, with f = v sin θ (derivative in θ: v cos θ); row 3k+1: y, f = v cos θ
        // (derivative −v sin θ).
        for (i, (f, df)) in [
            ([v0 * s0, vc * sc, v1 * s1], [v0 * c0, vc * cc, v1 * c1]),
            ([v0 * c0, vc * cc, v1 * c1], [-v0 * s0, -vc * sc, -v1 * s1]),
        ]
        .into_iter()
        .enumerate()
        {
            let row = c.len();
            let (a, b) = if i == 0 {
                (l.x(k), l.x(k + 1))
            } else {
                (l.y(k), l.y(k + 1))
            };
            let sum = f[0] + 4.0 * f[1] + f[2];
            c.push(z[b] - z[a] - h / 6.0 * sum);
            let unit = [sc, cc][i];
            let unit0 = [s0, c0][i];
            let unit1 = [s1, c1][i];
            jc.push((row, b, 1.0));
            jc.push((row, a, -1.0));
            jc.push((
                row,
                l.t(),
                -sum / (6.0 * nn) - h / 6.0 * 4.0 * df[1] * (w0 - w1) / (8.0 * nn),
            ));
            jc.push((row, l.th(k), -h / 6.0 * (df[0] + 2.0 * df[1])));
            jc.push((row, l.th(k + 1), -h / 6.0 * (df[2] + 2.0 * df[1])));
            jc.push((row, l.v(k), -h / 6.0 * (unit0 + 2.0 * unit)));
            jc.push((row, l.v(k + 1), -h / 6.0 * (unit1 + 2.0 * unit)));
            jc.push((row, l.w(k), -h * h / 12.0 * df[1]));
            jc.push((row, l.w(k + 1), h * h / 12.0 * df[1]));
        }
        let row = c.len();
        c.push(th1 - th0 - 0.5 * h * (w0 + w1));
        jc.push((row, l.th(k + 1), 1.0));
        jc.push((row, l.th(k), -1.0));
        jc.push((row, l.t(), -0.5 / nn * (w0 + w1)));
        jc.push((row, l.w(k), -0.5 * h));
        jc.push((row, l.w(k + 1), -0.5 * h));
    }
    // The segment's first node (not the fixed start) against every constraint, then each
    // constraint at its own closest point τ*_j of the segment.
    let stride = row_count(s);
    let mut rows: Vec<(usize, f64, bool)> = Vec::with_capacity(2 * stride);
    if k > 0 {
        rows.extend((0..stride).map(|j| (j, 0.0, true)));
    }
    rows.extend((0..stride).map(|j| (j, taus[j], false)));
    for (i, (j, tau, node)) in rows.into_iter().enumerate() {
        // Rows without a multiplier add nothing to the Lagrangian's derivatives.
        if needed.is_some_and(|m| m[i] == 0.0) {
            g.push(0.0);
            continue;
        }
        // A closest point at a node duplicates that node's own row (the start and the target
        // are fixed): the copy would only split the multiplier and break the QP's constraint
        // qualification, so it is left out (+∞, screened from every QP).
        if !node && (tau == 0.0 || tau == 1.0) {
            g.push(f64::INFINITY);
            continue;
        }
        // An ellipse contact at a node, held at the segment's midpoint (see `closest_taus`).
        let tau = if !node && tau == MIDPOINT { 0.5 } else { tau };
        // A rectangle's corner crossing, followed to the current trajectory.
        let crossing = (tau >= CROSSING)
            .then(|| {
                let r = &s.rectangles[j - 6 - s.ellipses.len()];
                rectangle_crossing(s, l, z, k, r, tau - CROSSING, backoff)
            })
            .flatten();
        let tau = match crossing {
            Some((tc, _, _)) => tc,
            None if tau >= CROSSING => tau - CROSSING,
            None => tau,
        };
        let (p, (dp, len)) = hermite_point(l, z, k, tau);
        let (val, grad) = match crossing {
            Some((_, v, gr)) => (v, gr),
            None => row_value(s, j, p, backoff),
        };
        let row = g.len();
        g.push(val);
        for &(var, dx, dy) in &dp[..len] {
            let v = grad[0] * dx + grad[1] * dy;
            if v != 0.0 {
                jg.push((row, var, v));
            }
        }
    }
}

/// Position constraints per point, numbered as [`Scenario::margin`] numbers them: the
/// visibility range, the clearance from the stationary robot, the four walls (x with ε), every
/// ellipse, every rectangle. (The nodes also carry the walls as variable bounds; the rows keep
/// the segments between nodes inside them with the back-off.)
fn row_count(s: &Scenario) -> usize {
    6 + s.ellipses.len() + s.rectangles.len()
}

/// Inequality rows of segment `k` (its first node's, unless it is the start, and its closest
/// points').
fn rows_here(s: &Scenario, k: usize) -> usize {
    (if k > 0 { 2 } else { 1 }) * row_count(s)
}

/// Inequality rows before segment `k` (segment 0 has no node row: its first node is fixed).
fn rows_before(s: &Scenario, k: usize) -> usize {
    if k == 0 {
        0
    } else {
        (2 * k - 1) * row_count(s)
    }
}

/// Value (≥ 0 feasible) and position gradient of position constraint `j` at `p` with every
/// clearance enlarged by the back-off [`pad`] (eq. 55-58, 60, 61). Infinite walls give +∞ (and
/// are screened out of every QP).
fn row_value(s: &Scenario, j: usize, p: [f64; 2], backoff: f64) -> (f64, [f64; 2]) {
    let (pd, gp) = pad(s, backoff, p);
    let ne = s.ellipses.len();
    let minus_pad = |(v, g): (f64, [f64; 2])| (v - pd, [g[0] - gp[0], g[1] - gp[1]]);
    match j {
        0 | 1 => {
            let (dx, dy) = (p[0] - s.stationary[0], p[1] - s.stationary[1]);
            let d = dx.hypot(dy).max(1e-9);
            if j == 0 {
                minus_pad((s.r_max - d, [-dx / d, -dy / d]))
            } else {
                minus_pad((d - s.eps, [dx / d, dy / d]))
            }
        }
        2 => minus_pad((p[0] - (s.x_bounds[0] + s.eps), [1.0, 0.0])),
        3 => minus_pad(((s.x_bounds[1] - s.eps) - p[0], [-1.0, 0.0])),
        4 => minus_pad((p[1] - s.y_bounds[0], [0.0, 1.0])),
        5 => minus_pad((s.y_bounds[1] - p[1], [0.0, -1.0])),
        j if j < 6 + ne => {
            let e = &s.ellipses[j - 6];
            let (q, gr) = ellipse_level(e, s.eps + pd, p);
            // ∂q/∂pad through both enlarged semi-axes.
            let (sn, cs) = e.rho.sin_cos();
            let (dx, dy) = (p[0] - e.cx, p[1] - e.cy);
            let (u, w) = (dx * cs + dy * sn, dx * sn - dy * cs);
            let (a, b) = (e.a + s.eps + pd, e.b + s.eps + pd);
            let dq = -2.0 * u * u / a.powi(3) - 2.0 * w * w / b.powi(3);
            (q - 1.0, [gr[0] + dq * gp[0], gr[1] + dq * gp[1]])
        }
        j => {
            let [u, w] = rectangle_faces(s, &s.rectangles[j - 6 - ne], p, backoff);
            let (m, gr) = if u.0 >= w.0 { u } else { w };
            (m - 1.0, gr)
        }
    }
}

/// Samples per segment of [`closest_taus`]' search (at τ = 0, 1/9, …, 1).
const CLOSEST_SAMPLES: usize = 9;

/// For every segment and position constraint, the fraction τ* ∈ [0, 1] of the segment where the
/// Hermite cubic comes closest to violating it (sampled at ninths, refined by a parabola
/// through the best sample and its neighbours; near activity, smooth rows by Newton's method,
/// and a best sample at a node checked for a dip between it and the next sample,
/// [`edge_minimum`]). Constraining the value there keeps the whole
/// segment clear, not just its ends; its gradient at fixed τ* is the gradient of the minimum
/// (envelope theorem).
///
/// A minimum at a node is that node's own row, and the segment's row is left out. With
/// `midpoints`, a convex obstacle's row ([`contact_row`]: an ellipse or the stationary robot)
/// near activity whose minimum is at a node is held at the segment's midpoint instead
/// ([`MIDPOINT`]): along a contact arc the row is nearly flat over
/// the segment, its minimum jumps between a node and the interior from one iterate to the
/// next, and a row the QP never saw was violated after the step (1e-5 … 4e-5; scenario (d)
/// at N = 200 then needed 8-15 iterations depending on rounding, 6 with the midpoint rows).
fn closest_taus(s: &Scenario, l: &Layout, z: &[f64], backoff: f64, midpoints: bool) -> Vec<f64> {
    let stride = row_count(s);
    let mut out = Vec::with_capacity(l.n * stride);
    let mut vals = vec![[0.0f64; CLOSEST_SAMPLES + 1]; stride];
    let at = |i: usize| i as f64 / CLOSEST_SAMPLES as f64;
    for k in 0..l.n {
        for i in 0..=CLOSEST_SAMPLES {
            let p = hermite_position(l, z, k, at(i));
            for (j, v) in vals.iter_mut().enumerate() {
                v[i] = row_value(s, j, p, backoff).0;
            }
        }
        for (j, v) in vals.iter().enumerate() {
            let best = (0..=CLOSEST_SAMPLES)
                .min_by(|&a, &b| v[a].total_cmp(&v[b]))
                .unwrap_or(0);
            let mut tau = at(best);
            if best > 0 && best < CLOSEST_SAMPLES {
                let (a, b, c) = (v[best - 1], v[best], v[best + 1]);
                let den = a - 2.0 * b + c;
                if den > 0.0 {
                    tau += 0.5 * (a - c) / den / CLOSEST_SAMPLES as f64;
                }
            }
            let mut tau = tau.clamp(0.0, 1.0);
            // Near activity: interior minima of the smooth rows refined by Newton's method, the
            // rectangles' minima at a corner crossing located exactly.
            if v.iter().any(|&x| x < 1.0) {
                if smooth_row(s, j) {
                    if tau > 0.0 && tau < 1.0 {
                        tau = refine_tau(s, l, z, k, j, tau, backoff, 3);
                    } else {
                        tau = edge_minimum(s, l, z, k, j, tau, v[best], backoff);
                    }
                } else {
                    let r = &s.rectangles[j - 6 - s.ellipses.len()];
                    let mut found: Option<(f64, f64)> = None;
                    for (lo, hi) in [
                        (best.saturating_sub(1), best),
                        (best, (best + 1).min(CLOSEST_SAMPLES)),
                    ] {
                        if lo == hi {
                            continue;
                        }
                        let bound = found.map_or(v[best] + 1e-12, |f| f.1);
                        let bracket = (at(lo), at(hi));
                        if let Some(c) = bracket_crossing(s, l, z, k, r, bracket, backoff, bound) {
                            found = Some(c);
                        }
                    }
                    if let Some((tc, _)) = found {
                        tau = tc + CROSSING;
                    }
                }
            }
            if midpoints
                && (tau == 0.0 || tau == 1.0)
                && contact_row(s, j)
                && v.iter().any(|&x| x < MIDPOINT_NEAR)
            {
                tau = MIDPOINT;
            }
            out.push(tau);
        }
    }
    out
}

/// Whether row `j` is a smooth convex obstacle's, along which an optimal path slides in a
/// contact arc: an ellipse's (eq. 60) or the stationary robot's clearance (row 1, r ≥ ε, a
/// circle). Not the visibility ring (row 0: the path stays inside that circle) nor the walls
/// (straight).
///
/// The stationary robot joined the ellipses in session 9: in `twobot explore` (100 m tunnel,
/// seed 3, step 3) a segment whose closest point to it sat at a node (its row left out) dipped
/// 7e-5 m into the clearance after every step, however small — the QP never saw that row —
/// and the trust region collapsed over 14 iterations (ratios down to −15 644). With the row
/// held at the midpoint the step ends at 8.111 s instead of 8.181 s; over the 175 explore
/// steps SQP iterations fell 1781 → 1631 and driving time 712.22 → 712.17 s, no step more than
/// 0.26 % slower (that one from a start heading 0.015° apart; on its own file unchanged);
/// (a)-(d), twenty obstacles and seed-2 step 7 unchanged at N = 50-1000.
fn contact_row(s: &Scenario, j: usize) -> bool {
    j == 1 || (j >= 6 && smooth_row(s, j))
}

/// The τ of [`closest_taus`] that marks a row held at its segment's midpoint.
const MIDPOINT: f64 = -1.0;

/// How near activity (row value at some sample) a convex obstacle's row must come for its
/// midpoint row (see [`closest_taus`]).
const MIDPOINT_NEAR: f64 = 0.02;

/// Largest defect at which the QP goes without the defects' elastic slacks (the iteration is
/// repeated elastic when that QP is infeasible). 1e-2 saved 5 % on (b), (c) but sent a
/// `twobot explore` step (seed 2, step 7) to a 15 % worse local optimum in 143 iterations
/// instead of 10 (3e-4 did too): a QP forced onto the linearised defects far from
/// feasibility steers the coarse phase towards other optima.
const HARD_DEFECTS: f64 = 1e-4;

/// The same threshold for the first QP of a solve started from a coarser grid's converged
/// solution ([`SolveOptions::refining`]): its defects (about 1e-3 on (a)-(d)) are that grid's
/// discretisation error, which the linearised defects absorb inside the first trust region, so
/// that QP goes without the defects' slacks too: −5 % instructions on (c), −4 % on (d) at
/// N = 200, −18 % on (c) at N = 100. (Tried first before the turn-first initial trajectory of
/// `init::trajectories`, it sent the same explore step to 1.80 s instead of 1.40 s: that step's
/// coarse solution was 47 % off the fine optimum; with the turn-first start it is not.)
const HARD_DEFECTS_RESAMPLED: f64 = 1e-2;

/// The second-order correction is tried only when the step's ratio of actual to predicted
/// merit reduction is below this. It costs a second QP solve (Clarabel has no warm start);
/// above 0.3 the step is accepted anyway and the next QP corrects the second-order error:
/// −7 % instructions on (d), −3 % on (c), −21 % on (b) at N = 200, the thin ellipse −30 %
/// (0.75, the threshold for growing the trust region, tried the correction on most steps).
const SOC_BELOW: f64 = 0.3;

/// Largest constraint violation after a step at which a refining solve grows its trust
/// region on the objective's ratio alone (see `solve`). Scenarios (c) and (d) at N = 200 move
/// v by up to 3.3 m/s where their fine optimum stops and turns on the spot (the coarse grid
/// averages that into a slow-down): with the merit's ratio alone (0.52-0.71 on those steps)
/// the region stayed at 0.5-1 and (c) took 6 fine iterations, (d) 7; with this rule 5 and 6
/// (−15 % instructions on both, (a), (b) within 2 %; docs/performance.md, session 8).
const GROW_NEAR_FEASIBLE: f64 = 1e-5;

/// Largest trust region (scaled) of a refining solve. At 4, (d)'s step from TR 2 (which wanted
/// 0.05-1) came out of Clarabel as a numerical error on the bounded-negative-curvature QP and
/// was repeated convex: one wasted QP. At 1, (d) needs 11 iterations.
const FINE_DELTA_MAX: f64 = 2.0;

/// Whether row `j` is a smooth function of the position (every row but the rectangles').
fn smooth_row(s: &Scenario, j: usize) -> bool {
    j < 6 + s.ellipses.len()
}

/// The two terms of eq. 61 for rectangle `r` at `p`, with the clearance ε and the back-off
/// [`pad`]: `|x − cx|/(p + ε + pad)` and `|y − cy|/(q + ε + pad)`, each with its position
/// gradient. The point is clear when the larger is ≥ 1.
fn rectangle_faces(s: &Scenario, r: &Rectangle, p: [f64; 2], backoff: f64) -> [(f64, [f64; 2]); 2] {
    let (pd, gp) = pad(s, backoff, p);
    let mut out = [(0.0, [0.0; 2]); 2];
    for (i, (half, centre)) in [(r.p, r.cx), (r.q, r.cy)].into_iter().enumerate() {
        let size = half + s.eps + pd;
        let d = p[i] - centre;
        let v = d.abs() / size;
        // The half size grows with the pad: ∂v/∂pad = −v/size.
        let mut g = [-v / size * gp[0], -v / size * gp[1]];
        g[i] += d.signum() / size;
        out[i] = (v, g);
    }
    out
}

/// Offset marking a rectangle row's τ as a crossing: stored as `τ_c + CROSSING`.
const CROSSING: f64 = 2.0;

/// Where a segment passes a rectangle's corner, `max(U(τ), W(τ))` of eq. 61 is smallest at a
/// kink, the crossing `U = W` on the corner's diagonal. Held at a fixed τ, that row would take
/// one face's gradient and flip faces from one iterate to the next; instead its value is taken
/// at the crossing `τ_c(z)` itself, `h(z) = U(τ_c(z), z)`, which is smooth (implicit function
/// theorem) with gradient `β ∇U + α ∇W`, `α = U'/(U' − W')`, `β = −W'/(U' − W')` (primes: ∂/∂τ).
/// From the start `tau0`, Newton's method on `U − W = 0` (τ-derivatives by central
/// differences). Returns `(τ_c, value, position gradient)`, or `None` when the crossing is
/// lost or is not a minimum of the max (then `α ∉ [0, 1]`).
#[allow(clippy::too_many_arguments)]
fn rectangle_crossing(
    s: &Scenario,
    l: &Layout,
    z: &[f64],
    k: usize,
    r: &Rectangle,
    tau0: f64,
    backoff: f64,
) -> Option<(f64, f64, [f64; 2])> {
    const D: f64 = 1e-6;
    let faces = |t: f64| rectangle_faces(s, r, hermite_position(l, z, k, t), backoff);
    let diff = |t: f64| {
        let [u, w] = faces(t);
        u.0 - w.0
    };
    let mut tau = tau0;
    for _ in 0..20 {
        let f = diff(tau);
        let df = (diff(tau + D) - diff(tau - D)) / (2.0 * D);
        if df == 0.0 || !df.is_finite() {
            return None;
        }
        let step = f / df;
        tau -= step;
        if !(0.0..=1.0).contains(&tau) {
            return None;
        }
        if step.abs() < 1e-15 {
            break;
        }
    }
    let [u, w] = faces(tau);
    if (u.0 - w.0).abs() > 1e-9 * u.0.max(1.0) {
        return None;
    }
    let [up, wp] = faces(tau + D);
    let [um, wm] = faces(tau - D);
    let (du, dw) = ((up.0 - um.0) / (2.0 * D), (wp.0 - wm.0) / (2.0 * D));
    let alpha = du / (du - dw);
    if !(0.0..=1.0).contains(&alpha) {
        return None;
    }
    let beta = 1.0 - alpha;
    let grad = [
        beta * u.1[0] + alpha * w.1[0],
        beta * u.1[1] + alpha * w.1[1],
    ];
    Some((tau, 0.5 * (u.0 + w.0) - 1.0, grad))
}

/// The crossing of segment `k` with rectangle `r`'s corner diagonal inside the sample bracket
/// `[lo, hi]` (where the larger face changes), if it is a minimum of the max and lower than
/// `value`: `(τ_c, value there)`.
#[allow(clippy::too_many_arguments)]
fn bracket_crossing(
    s: &Scenario,
    l: &Layout,
    z: &[f64],
    k: usize,
    r: &Rectangle,
    (lo, hi): (f64, f64),
    backoff: f64,
    value: f64,
) -> Option<(f64, f64)> {
    let diff = |t: f64| {
        let [u, w] = rectangle_faces(s, r, hermite_position(l, z, k, t), backoff);
        u.0 - w.0
    };
    let (mut a, mut b) = (lo, hi);
    let fa = diff(a);
    if fa.signum() == diff(b).signum() {
        return None;
    }
    for _ in 0..30 {
        let m = 0.5 * (a + b);
        if diff(m).signum() == fa.signum() {
            a = m;
        } else {
            b = m;
        }
    }
    let (tau, v, _) = rectangle_crossing(s, l, z, k, r, 0.5 * (a + b), backoff)?;
    (v < value).then_some((tau, v))
}

/// The minimum of smooth row `j` on segment `k` when its best sample is the node at `tau`
/// (0 or 1, value `at_node`): the row can still dip between that node and the next sample, a
/// ninth of the segment away ([`CLOSEST_SAMPLES`]), where no sample sees it. If it falls from
/// the node inwards, the interior minimum is found by Newton's method from half-way to the
/// next sample and taken when it is lower than the node's value.
///
/// Without it (session 9) the segment's row was left out or held at the midpoint while the
/// true minimum, at τ ≈ 0.92, was already violated by 8e-5: invisible to the QP at the current
/// point, found after every step however small, so every step was rejected until the trust
/// region collapsed. The hardest `twobot explore` steps took 24-35 fine iterations that way
/// (100 m tunnel seed 1 step 15: 35 → 7, seed 5 step 11: 26 → 9, seed 5 step 12: 24 → 12);
/// over the 175 explore steps SQP iterations fell 1631 → 1368 with the same t_f (−0.35 …
/// +0.10 % per step); (a)-(d) and twenty obstacles are unchanged at N = 50-1000.
#[allow(clippy::too_many_arguments)]
fn edge_minimum(
    s: &Scenario,
    l: &Layout,
    z: &[f64],
    k: usize,
    j: usize,
    tau: f64,
    at_node: f64,
    backoff: f64,
) -> f64 {
    const D: f64 = 1e-4;
    let g = |t: f64| row_value(s, j, hermite_position(l, z, k, t), backoff).0;
    let inward = if tau == 0.0 { D } else { 1.0 - D };
    if g(inward) >= at_node {
        return tau;
    }
    let half = 0.5 / CLOSEST_SAMPLES as f64;
    let start = if tau == 0.0 { half } else { 1.0 - half };
    let t = refine_tau(s, l, z, k, j, start, backoff, 6);
    if t > 0.0 && t < 1.0 && g(t) < at_node {
        t
    } else {
        tau
    }
}

/// Newton's method on `∂g_j(p(τ))/∂τ = 0` from `tau` (derivatives in τ by central
/// differences), `iterations` steps; stays inside `[0, 1]`. Used for the closest points
/// τ* of the smooth rows: at the base point to locate the minimum accurately, and inside the
/// Hessian's finite differences so that τ* follows the perturbed trajectory — the minimum's
/// curvature then includes the envelope term `−g_zτ g_ττ⁻¹ g_τz` that a fixed τ* would miss.
#[allow(clippy::too_many_arguments)]
fn refine_tau(
    s: &Scenario,
    l: &Layout,
    z: &[f64],
    k: usize,
    j: usize,
    mut tau: f64,
    backoff: f64,
    iterations: usize,
) -> f64 {
    const D: f64 = 1e-4;
    let g = |t: f64| row_value(s, j, hermite_position(l, z, k, t), backoff).0;
    for _ in 0..iterations {
        let (a, b, c) = (g(tau - D), g(tau), g(tau + D));
        let d2 = (a - 2.0 * b + c) / (D * D);
        if d2.is_nan() || d2 <= 0.0 {
            break;
        }
        let step = (c - a) / (2.0 * D) / d2;
        tau = (tau - step).clamp(D, 1.0 - D);
        if step.abs() < 1e-14 {
            break;
        }
    }
    tau
}

/// The variables segment `k`'s rows depend on.
fn segment_vars(l: &Layout, k: usize) -> [usize; 11] {
    [
        l.x(k),
        l.x(k + 1),
        l.y(k),
        l.y(k + 1),
        l.th(k),
        l.th(k + 1),
        l.v(k),
        l.v(k + 1),
        l.w(k),
        l.w(k + 1),
        l.t(),
    ]
}

/// Upper-triangle triplets of a modified Lagrangian Hessian `Σ λ_i ∇²c_i − Σ μ_j ∇²g_j`, one
/// segment at a time: each segment's 11 × 11 block (its defects and constraint points, in the
/// segment's variables) by central differences of its analytic gradient, its eigenvalues in
/// scaled variables (eigen-decomposition by faer) raised to at least `floor` — unless they all
/// are already, which a Cholesky factorisation of the shifted block tells at a fraction of the
/// cost (−4 … −7 % instructions per solve; the block is then kept as is). With `floor = 0`
/// every block, and so the sum, is positive semidefinite: the QP is convex. A negative floor
/// keeps bounded negative curvature (the trust region keeps the QP bounded).
#[allow(clippy::too_many_arguments)]
fn hessian(
    s: &Scenario,
    l: &Layout,
    z: &[f64],
    backoff: f64,
    taus: &[f64],
    lam: &[f64],
    mu: &[f64],
    floor: f64,
    out: &mut Vec<(usize, usize, f64)>,
) {
    let n = l.n;
    let stride = row_count(s);
    let mut zz = z.to_vec();
    // One buffer for every segment evaluation below (22 per segment and iteration).
    let mut buf = Eval {
        c: Vec::with_capacity(3),
        jc: Vec::with_capacity(32),
        g: Vec::with_capacity(2 * stride),
        jg: Vec::with_capacity(18 * stride),
        ..Eval::default()
    };
    let mut local = vec![0.0; stride];
    let mut grad = |zz: &[f64], k: usize, vars: &[usize; 11]| {
        // The closest points of the rows with a multiplier follow the perturbation.
        local.copy_from_slice(&taus[k * stride..(k + 1) * stride]);
        let t0 = rows_before(s, k) + if k > 0 { stride } else { 0 };
        for (j, t) in local.iter_mut().enumerate() {
            if mu[t0 + j] > 0.0 && *t > 0.0 && *t < 1.0 && smooth_row(s, j) {
                *t = refine_tau(s, l, zz, k, j, *t, backoff, 2);
            }
        }
        let ev = &mut buf;
        ev.c.clear();
        ev.jc.clear();
        ev.g.clear();
        ev.jg.clear();
        segment(
            s,
            l,
            zz,
            k,
            backoff,
            &local,
            Some(&mu[rows_before(s, k)..rows_before(s, k) + rows_here(s, k)]),
            ev,
        );
        let g0 = rows_before(s, k);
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
    for k in 0..n {
        let g0 = rows_before(s, k);
        let rows = rows_here(s, k);
        if lam[3 * k..3 * k + 3].iter().all(|v| *v == 0.0)
            && mu[g0..g0 + rows].iter().all(|v| *v == 0.0)
        {
            continue;
        }
        let vars = segment_vars(l, k);
        let sc: Vec<f64> = vars.iter().map(|&i| scale(l, i)).collect();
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
        // exists, a fraction of an eigen-decomposition's cost): the block stays as it is.
        let shifted =
            faer::Mat::<f64>::from_fn(11, 11, |i, j| a[(i, j)] - if i == j { floor } else { 0.0 });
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

fn violation(e: &Eval) -> f64 {
    let a = e.c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    e.g.iter().fold(a, |m, v| m.max(-v))
}

fn merit(e: &Eval, rho: f64) -> f64 {
    e.f + rho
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

/// Triplets → CSC (duplicates summed in the order given). A counting sort by column, then a
/// stable sort by row within each column: the same matrix as one stable sort of all triplets by
/// (column, row), at a fraction of its cost (this ran twice per QP over 10⁴ triplets).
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

/// Outcome of one SQP run.
#[derive(Debug, Clone, Default)]
pub(crate) struct SqpResult {
    pub z: Vec<f64>,
    pub iterations: usize,
    pub max_violation: f64,
    pub converged: bool,
}

/// A Clarabel solver with the sparsity pattern of its QP, for reuse by the next QP of the
/// same pattern (data update instead of a new ordering and symbolic factorisation).
struct QpCache {
    solver: DefaultSolver<f64>,
    p: (Vec<usize>, Vec<usize>),
    a: (Vec<usize>, Vec<usize>),
    shape: (usize, usize),
}

impl QpCache {
    fn new(
        solver: DefaultSolver<f64>,
        p: &CscMatrix<f64>,
        a: &CscMatrix<f64>,
        shape: (usize, usize),
    ) -> Self {
        Self {
            solver,
            p: (p.colptr.clone(), p.rowval.clone()),
            a: (a.colptr.clone(), a.rowval.clone()),
            shape,
        }
    }

    fn matches(&self, p: &CscMatrix<f64>, a: &CscMatrix<f64>, shape: (usize, usize)) -> bool {
        self.shape == shape
            && self.p.0 == p.colptr
            && self.p.1 == p.rowval
            && self.a.0 == a.colptr
            && self.a.1 == a.rowval
    }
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
    /// resampled: rows at the segments' midpoints for ellipse contacts at a node (see
    /// [`closest_taus`]) and the first QP without defect slacks below
    /// [`HARD_DEFECTS_RESAMPLED`]. Off on the coarse grid.
    pub refining: bool,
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
    let nv = l.len();
    let (lo, hi) = bounds(s, &l);
    for i in 0..nv {
        z[i] = z[i].clamp(lo[i], hi[i]);
    }
    let mut delta = delta0;
    let mut ev = evaluate(s, &l, &z, backoff, refining);
    let mut iterations = 0;
    let mut converged = false;
    // Multiplier estimates from the last accepted QP (defects, inequalities).
    let mut lam = vec![0.0; 3 * n];
    let mut mu = vec![0.0; ev.g.len()];
    let mut rho = RHO0;
    let mut force_elastic = false;
    let mut convex_retry = false;
    let mut cache: Option<QpCache> = None;
    for it in 0..max_iter {
        if it > 0 && hopeless(z[l.t()], it, violation(&ev)) {
            break;
        }
        iterations = it + 1;
        let ne = ev.c.len();
        // Inequalities that can become active inside the trust region: a row whose value exceeds
        // the largest change its linearisation can make over the region (Σ |∂g/∂z_i| Δ_i)
        // stays satisfied by the linear model, so leaving it out does not change the QP.
        let mut reach = vec![0.0f64; ev.g.len()];
        for &(row, cidx, v) in &ev.jg {
            reach[row] += v.abs() * delta * scale(&l, cidx);
        }
        let active: Vec<usize> = (0..ev.g.len())
            .filter(|&j| ev.g[j] <= 1.01 * reach[j] + 1e-9)
            .collect();
        let mut slot = vec![usize::MAX; ev.g.len()];
        for (i, &j) in active.iter().enumerate() {
            slot[j] = i;
        }
        // Elastic slacks only for violated rows: d = 0 stays feasible.
        let violated: Vec<usize> = active.iter().copied().filter(|&j| ev.g[j] < 0.0).collect();
        let ni = violated.len();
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
        let ns = if hard { 0 } else { ne };
        // QP variables: [d (nv) | s+ (ns) | s− (ns) | s_i (ni)].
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
        for i in 0..nv {
            // A little curvature on every step keeps the QP strictly convex.
            pt.push((i, i, 1e-6 / scale(&l, i).powi(2)));
        }
        let mut hl = Vec::new();
        // Bounded negative curvature first; the convex model when that QP fails or returns a
        // point its own model rates worse than no step (a nonconvex QP's KKT point need not be
        // its minimum; Clarabel assumes convexity).
        let indefinite = !convex_retry;
        convex_retry = false;
        if second_order && violation(&ev) < 1e-2 {
            let floor = if indefinite { -NEGATIVE_CURVATURE } else { 0.0 };
            hessian(s, &l, &z, backoff, &ev.taus, &lam, &mu, floor, &mut hl);
        }
        let indefinite = indefinite && !hl.is_empty();
        pt.extend_from_slice(&hl);
        for v in q.iter_mut().skip(nv) {
            *v = rho;
        }
        let p = csc(nq, nq, pt);
        let mut rows: Vec<(usize, usize, f64)> = Vec::new();
        let mut b: Vec<f64> = Vec::new();
        // Zero cone: linearised defects with elastic slacks, and the fixed variables.
        for &(r, cidx, v) in &ev.jc {
            rows.push((r, cidx, v));
        }
        for j in 0..ne {
            if !hard {
                rows.push((j, nv + j, -1.0));
                rows.push((j, nv + ne + j, 1.0));
            }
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
        // Nonnegative cone: linearised inequalities (slacks on the violated ones), slack signs,
        // bounds ∩ trust region.
        let mut r = nzero;
        for &(row, cidx, v) in &ev.jg {
            if slot[row] != usize::MAX {
                rows.push((r + slot[row], cidx, -v));
            }
        }
        for &j in &active {
            b.push(ev.g[j]);
        }
        for (i, &j) in violated.iter().enumerate() {
            rows.push((r + slot[j], nv + 2 * ns + i, -1.0));
        }
        r += active.len();
        for j in 0..(2 * ns + ni) {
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
            // Iterative refinement of every KKT solve costs a third of the QP time and does not
            // change an SQP step (the static regularisation's 1e-8 perturbation is far below
            // the SQP's tolerances).
            iterative_refinement_enable: false,
            // Closer to the boundary per interior-point step than the default 0.99: one
            // Clarabel iteration fewer on many of these QPs (−1 … −6 % instructions).
            max_step_fraction: 0.999,
            ..DefaultSettings::default()
        };
        // The previous QP's solver (its ordering and symbolic factorisation) is reused when the
        // sparsity pattern did not change, as near convergence it rarely does.
        let shape = (nzero, r - nzero);
        let reused = match cache.as_mut() {
            Some(c) if c.matches(&p, &a, shape) => c.solver.update_data(&p, &q, &a, &b).is_ok(),
            _ => false,
        };
        if !reused {
            let Ok(solver) = DefaultSolver::new(&p, &q, &a, &b, &cones, settings) else {
                break;
            };
            cache = Some(QpCache::new(solver, &p, &a, shape));
        }
        let Some(qp) = cache.as_mut() else {
            break;
        };
        let solver = &mut qp.solver;
        solver.solve();
        let ok = matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        );
        if !ok {
            if indefinite {
                convex_retry = true;
                continue;
            }
            if hard {
                force_elastic = true;
                continue;
            }
            delta *= 0.25;
            if delta < 1e-8 {
                break;
            }
            continue;
        }
        let d: Vec<f64> = solver.solution.x[..nv].to_vec();
        let duals = &solver.solution.z;
        let lam_new: Vec<f64> = duals[..ne].to_vec();
        let mut mu_new = vec![0.0; ev.g.len()];
        for &j in &active {
            mu_new[j] = duals[nzero + slot[j]].max(0.0);
        }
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
        let m0 = merit(&ev, rho);
        let pred = m0 - model;
        // The objective's share of it (the rest is the penalty on the linearised violations,
        // which over thousands of rows stays far above 1e-6 of t_f long after every row is
        // feasible to 1e-6).
        let gain = ev.f - model_f;
        let z_new: Vec<f64> = z.iter().zip(&d).map(|(a, b)| a + b).collect();
        let ev_new = evaluate(s, &l, &z_new, backoff, refining);
        let actual = m0 - merit(&ev_new, rho);
        let step = d
            .iter()
            .enumerate()
            .map(|(i, v)| v.abs() / scale(&l, i))
            .fold(0.0, f64::max);
        if indefinite && pred <= 1e-12 {
            convex_retry = true;
            continue;
        }
        // First-order optimality: the best step inside the trust region that satisfies the
        // linearised constraints changes the objective by at most 1e-6 of t_f, and the point is
        // feasible (every row to 1e-6).
        if gain.abs() <= 1e-6 * ev.f.abs().max(1.0) && violation(&ev) < 1e-6 {
            converged = true;
            break;
        }
        if pred <= 1e-12 {
            converged = violation(&ev) < 1e-6;
            break;
        }
        let mut ratio = actual / pred;
        let (mut z_new, mut ev_new, mut step) = (z_new, ev_new, step);
        // Second-order correction (Maratos effect): when the step's own curvature spoils the
        // merit — the constraints' second-order terms, which the linearised model cannot
        // see — the same QP is solved again with every constraint's constant shifted by
        // that measured second-order residual, `c(z+d) − J d` in place of `c(z)`, which
        // pulls the step back onto the constraints to third order.
        if ratio < SOC_BELOW && violation(&ev) < 1e-3 {
            let mut b2 = b.clone();
            for j in 0..ne {
                b2[j] = -(ev_new.c[j] - (lin_c[j] - ev.c[j]));
            }
            for &j in &active {
                let shifted = ev_new.g[j] - (lin_g[j] - ev.g[j]);
                if shifted.is_finite() {
                    b2[nzero + slot[j]] = shifted;
                }
            }
            // Same matrices: the cached solver only takes the new constants.
            let soc = cache.as_mut().map(|c| &mut c.solver);
            if let Some(soc) = soc.and_then(|c| c.update_b(&b2).is_ok().then_some(c)) {
                soc.solve();
                if matches!(
                    soc.solution.status,
                    SolverStatus::Solved | SolverStatus::AlmostSolved
                ) {
                    let d2 = &soc.solution.x[..nv];
                    let z2: Vec<f64> = z.iter().zip(d2).map(|(a, b)| a + b).collect();
                    let ev2 = evaluate(s, &l, &z2, backoff, refining);
                    let ratio2 = (m0 - merit(&ev2, rho)) / pred;
                    if ratio2 > ratio {
                        ratio = ratio2;
                        step = d2
                            .iter()
                            .enumerate()
                            .map(|(i, v)| v.abs() / scale(&l, i))
                            .fold(0.0, f64::max);
                        z_new = z2;
                        ev_new = ev2;
                    }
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
                    && violation(&ev) < GROW_NEAR_FEASIBLE);
            if grow && step > 0.9 * delta {
                let delta_max = if refining { FINE_DELTA_MAX } else { 20.0 };
                delta = (delta * 2.0).min(delta_max);
            }
            if violation(&ev) < 1e-7 && step < 1e-6 {
                converged = true;
                break;
            }
            // The step just taken changed the objective by less than the tolerance, from a
            // point that was not yet feasible to 1e-6, and made it so: the new point passes the
            // optimality test above without another QP.
            if gain.abs() <= 1e-6 * f_old.abs().max(1.0) && violation(&ev) < 1e-6 {
                converged = true;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Ellipse, Rectangle};

    /// A scenario around the test segment of [`arc_segment`]: stationary robot, ring and
    /// obstacles as given, the rest fixed.
    fn around_arc(
        stationary: [f64; 2],
        r_max: f64,
        ellipses: Vec<Ellipse>,
        rectangles: Vec<Rectangle>,
    ) -> Scenario {
        Scenario {
            start: [0.0, 0.0, 0.0],
            v_max: 5.0,
            w_max: 0.4,
            stationary,
            r_max,
            eps: 0.5,
            x_bounds: [-5.0, 9.0],
            y_bounds: [-5.0, 12.0],
            heading_bounds: None,
            target: [4.0, 1.0],
            ellipses,
            rectangles,
        }
    }

    /// One segment from (0, 0) to (4, 1), arching up to y ≈ 1.56 at x ≈ 2.
    fn arc_segment() -> (Layout, Vec<f64>) {
        let l = Layout { n: 1 };
        let mut z = vec![0.0; l.len()];
        z[l.x(1)] = 4.0;
        z[l.y(1)] = 1.0;
        z[l.th(0)] = 0.3;
        z[l.th(1)] = 2.0;
        z[l.v(0)] = 3.0;
        z[l.v(1)] = 3.0;
        z[l.t()] = 2.0;
        (l, z)
    }

    /// Row `j` of the one-segment scenario `s`: its closest point is the end node, so it is left
    /// out without midpoint rows and held at the midpoint (where it is clear by more than 0.01)
    /// with them; no other row changes.
    fn assert_held_at_midpoint(s: &Scenario, l: &Layout, z: &[f64], j: usize) {
        let plain = closest_taus(s, l, z, 0.0, false);
        let mid = closest_taus(s, l, z, 0.0, true);
        assert_eq!(plain[j], 1.0, "closest point not at the end node");
        assert_eq!(mid[j], MIDPOINT);
        for (i, (a, b)) in plain.iter().zip(&mid).enumerate() {
            if i != j {
                assert_eq!(a, b, "row {i} changed");
            }
        }
        let rows = |taus: &[f64]| {
            let mut ev = Eval::default();
            segment(s, l, z, 0, 0.0, taus, None, &mut ev);
            ev.g
        };
        assert!(
            rows(&plain)[j].is_infinite(),
            "a node contact is the node's row"
        );
        let at_mid = row_value(s, j, hermite_position(l, z, 0, 0.5), 0.0).0;
        assert_eq!(rows(&mid)[j], at_mid);
        assert!(at_mid > 0.01, "the midpoint is farther than the node");
    }

    #[test]
    fn an_ellipse_contact_at_a_node_is_held_at_the_midpoint() {
        // A circle of radius 1 (1.5 with ε) straight ahead of the segment's end, which comes
        // within 0.01 of its level: the segment's closest point is its end node.
        let (l, z) = arc_segment();
        let (sn, cs) = z[l.th(1)].sin_cos();
        let d = 1.5 * 1.01f64.sqrt();
        let circle = Ellipse {
            cx: 4.0 + d * sn,
            cy: 1.0 + d * cs,
            a: 1.0,
            b: 1.0,
            rho: 0.0,
        };
        let s = around_arc([2.0, -3.0], 20.0, vec![circle], vec![]);
        assert_held_at_midpoint(&s, &l, &z, 6);
    }

    #[test]
    fn a_contact_with_the_stationary_robot_at_a_node_is_held_at_the_midpoint() {
        // The stationary robot straight ahead of the segment's end, 1 cm beyond its clearance
        // ε = 0.5 m (row 1, r ≥ ε). Without its midpoint row an explore step's segment dipped
        // 7e-5 m into the clearance after every step (docs/planner.md, session 9).
        let (l, z) = arc_segment();
        let (sn, cs) = z[l.th(1)].sin_cos();
        let s = around_arc([4.0 + 0.51 * sn, 1.0 + 0.51 * cs], 20.0, vec![], vec![]);
        assert_held_at_midpoint(&s, &l, &z, 1);
    }

    /// The smallest of `g` over 100 001 evenly spaced τ in [0, 1]: `(τ, value)`.
    fn brute_force_min(g: impl Fn(f64) -> f64) -> (f64, f64) {
        let (mut best_t, mut best) = (0.0, f64::INFINITY);
        for i in 0..=100_000 {
            let t = f64::from(i) / 100_000.0;
            let v = g(t);
            if v < best {
                (best_t, best) = (t, v);
            }
        }
        (best_t, best)
    }

    /// The Newton-refined closest points τ* against a brute-force search over 100 001 points of
    /// one curved segment: same location (1e-4) and a value no higher than the brute-force
    /// minimum (the grid can only miss the true minimum from above). Two placements of the
    /// stationary robot give interior minima of the ring, the clearance and the ellipse rows,
    /// all below the refinement's activity gate (value < 1).
    #[test]
    fn closest_points_match_a_brute_force_search() {
        let mut checked = std::collections::BTreeSet::new();
        for (stationary, r_max) in [([2.5, -2.0], 4.0), ([2.0, 2.3], 8.0)] {
            let ellipse = Ellipse {
                cx: 2.0,
                cy: 2.6,
                a: 1.0,
                b: 0.4,
                rho: 0.0,
            };
            let s = around_arc(stationary, r_max, vec![ellipse], vec![]);
            let (l, z) = arc_segment();
            let taus = closest_taus(&s, &l, &z, 0.0, false);
            for (j, &tau) in taus.iter().enumerate() {
                let g = |t: f64| row_value(&s, j, hermite_position(&l, &z, 0, t), 0.0).0;
                let (best_t, best) = brute_force_min(g);
                if !smooth_row(&s, j) || best >= 1.0 || best_t == 0.0 || best_t == 1.0 {
                    continue;
                }
                checked.insert(j);
                assert!(
                    (tau - best_t).abs() < 1e-4,
                    "row {j}: τ* {tau} vs brute force {best_t}"
                );
                assert!(g(tau) <= best + 1e-12, "row {j}");
            }
        }
        // Rows 0 (ring), 1 (clearance from the stationary robot) and 6 (the ellipse).
        assert_eq!(checked.into_iter().collect::<Vec<_>>(), vec![0, 1, 6]);
    }

    /// A clearance minimum between the end node and the last interior sample (τ = 8/9): the
    /// best sample is the node, yet the segment comes 8 cm closer than the node at τ = 0.95.
    /// The closest point must be found there, not left at the node (where the QP would not
    /// see the dip; docs/planner.md, session 9).
    #[test]
    fn a_dip_between_a_node_and_the_next_sample_is_found() {
        let (l, z) = arc_segment();
        let at = |t: f64| hermite_position(&l, &z, 0, t);
        let (p, q) = (at(0.95), at(0.95 + 1e-6));
        let (tx, ty) = (q[0] - p[0], q[1] - p[1]);
        let norm = tx.hypot(ty);
        // On the left of the direction of travel: the segment bends away from it (clockwise).
        let gap = 0.5 + 0.02;
        let stationary = [p[0] - ty / norm * gap, p[1] + tx / norm * gap];
        let s = around_arc(stationary, 20.0, vec![], vec![]);
        let g = |t: f64| row_value(&s, 1, at(t), 0.0).0;
        let (best_t, best) = brute_force_min(g);
        assert!(
            best_t > 8.0 / 9.0 && best_t < 1.0,
            "set-up: minimum at τ = {best_t}"
        );
        assert!(
            g(1.0) < g(8.0 / 9.0),
            "set-up: the end node is the best sample"
        );
        assert!(g(1.0) - best > 0.05, "set-up: the dip is {}", g(1.0) - best);
        for midpoints in [false, true] {
            let tau = closest_taus(&s, &l, &z, 0.0, midpoints)[1];
            assert!(
                (tau - best_t).abs() < 1e-4,
                "τ* {tau} vs brute force {best_t}"
            );
            assert!(g(tau) <= best + 1e-12);
        }
    }

    /// A segment passing a rectangle's corner: its row is the crossing of the corner's diagonal
    /// (the brute-force minimum of eq. 61's max over the segment), and its gradient —
    /// through the moving crossing, `β ∇U + α ∇W` — matches central differences of the value
    /// with the crossing re-solved.
    #[test]
    fn corner_crossing_is_the_minimum_and_differentiable() {
        // Inflated by ε: [0.5, 2.5] × [−2, 0.5]; the segment passes its corner (0.5, 0.5).
        let rectangle = Rectangle {
            cx: 1.5,
            cy: -0.75,
            p: 0.5,
            q: 0.75,
        };
        let s = around_arc([3.0, 4.0], 8.0, vec![], vec![rectangle]);
        let (l, z) = arc_segment();
        let j = 6;
        let eval = |z: &[f64], taus: &[f64]| {
            let mut ev = Eval::default();
            segment(&s, &l, z, 0, 0.0, taus, None, &mut ev);
            ev
        };
        let taus = closest_taus(&s, &l, &z, 0.0, false);
        assert!(taus[j] >= CROSSING, "no crossing: τ = {}", taus[j]);
        let g = |t: f64| row_value(&s, j, hermite_position(&l, &z, 0, t), 0.0).0;
        let (best_t, best) = brute_force_min(g);
        assert!(
            (taus[j] - CROSSING - best_t).abs() < 1e-4,
            "τ_c {} vs {best_t}",
            taus[j]
        );
        let ev = eval(&z, &taus);
        // The grid misses a kink's minimum from above by at most its slopes (≈ 3) × 5e-6.
        assert!(
            ev.g[j] <= best + 1e-12 && ev.g[j] > best - 2e-5,
            "value {} vs {best}",
            ev.g[j]
        );
        assert!(ev.g[j] > 0.0 && ev.g[j] < 1.0);
        let mut analytic = vec![0.0; l.len()];
        for &(r, c, v) in &ev.jg {
            if r == j {
                analytic[c] += v;
            }
        }
        let mut moved = 0;
        for (i, &a) in analytic.iter().enumerate() {
            let h = 1e-6;
            let (mut zp, mut zm) = (z.clone(), z.clone());
            zp[i] += h;
            zm[i] -= h;
            let fd = (eval(&zp, &taus).g[j] - eval(&zm, &taus).g[j]) / (2.0 * h);
            assert!(
                (fd - a).abs() < 1e-6 * (1.0 + fd.abs()),
                "var {i}: analytic {a}, fd {fd}"
            );
            if fd.abs() > 1e-3 {
                moved += 1;
            }
        }
        // Both faces' variables (x and y of both nodes, headings, speeds, t_f) move it.
        assert!(moved >= 7, "only {moved} variables move the crossing");
    }

    /// Every Jacobian entry of the defects and inequalities against central differences, at
    /// pseudo-random points (with an ellipse, a rectangle and a back-off, so every row kind is
    /// present).
    #[test]
    #[allow(clippy::needless_range_loop)] // rows of three matrices at once
    fn jacobians_match_finite_differences() {
        let s = Scenario {
            start: [0.0, 0.0, 0.1],
            v_max: 5.0,
            w_max: 0.4,
            stationary: [3.0, 4.0],
            r_max: 6.0,
            eps: 0.5,
            x_bounds: [-5.0, 9.0],
            y_bounds: [-2.0, 12.0],
            heading_bounds: None,
            target: [6.0, 7.0],
            ellipses: vec![Ellipse {
                cx: 2.0,
                cy: 2.0,
                a: 1.0,
                b: 0.4,
                rho: 0.7,
            }],
            rectangles: vec![Rectangle {
                cx: 5.0,
                cy: 3.0,
                p: 0.8,
                q: 0.5,
            }],
        };
        let n = 12;
        let l = Layout { n };
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..3 {
            let mut z = vec![0.0; l.len()];
            for k in 0..=n {
                z[l.x(k)] = 6.0 * rnd() - 1.0;
                z[l.y(k)] = 8.0 * rnd() - 1.0;
                z[l.th(k)] = 6.0 * rnd() - 3.0;
                z[l.v(k)] = 5.0 * rnd();
                z[l.w(k)] = 0.8 * rnd() - 0.4;
            }
            z[l.t()] = 2.0 + 3.0 * rnd();
            let e = evaluate(&s, &l, &z, 0.01, true);
            // The closest points τ* are held fixed (their own motion does not enter the
            // gradient of the minimum).
            let fixed = |z: &[f64]| {
                let mut ev = Eval::default();
                let stride = row_count(&s);
                for k in 0..n {
                    segment(
                        &s,
                        &l,
                        z,
                        k,
                        0.01,
                        &e.taus[k * stride..(k + 1) * stride],
                        None,
                        &mut ev,
                    );
                }
                ev
            };
            let dense = |m: usize, trip: &[(usize, usize, f64)]| {
                let mut d = vec![vec![0.0; l.len()]; m];
                for &(r, c, v) in trip {
                    d[r][c] += v;
                }
                d
            };
            let jc = dense(e.c.len(), &e.jc);
            let jg = dense(e.g.len(), &e.jg);
            for i in 0..l.len() {
                let hstep = 1e-6;
                let mut zp = z.clone();
                zp[i] += hstep;
                let mut zm = z.clone();
                zm[i] -= hstep;
                let (ep, em) = (fixed(&zp), fixed(&zm));
                for r in 0..e.c.len() {
                    let fd = (ep.c[r] - em.c[r]) / (2.0 * hstep);
                    assert!(
                        (fd - jc[r][i]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "defect {r} var {i}: analytic {} fd {fd}",
                        jc[r][i]
                    );
                }
                for r in 0..e.g.len() {
                    // The rectangle's max(|u|, |w|) has kinks: skip rows whose active face
                    // changes inside the difference step.
                    if e.g.len() != ep.g.len() || !e.g[r].is_finite() {
                        continue;
                    }
                    let fd = (ep.g[r] - em.g[r]) / (2.0 * hstep);
                    let kink = {
                        let a = (ep.g[r] - e.g[r]) / hstep;
                        let b = (e.g[r] - em.g[r]) / hstep;
                        (a - b).abs() > 1e-3 * (1.0 + a.abs())
                    };
                    if kink {
                        continue;
                    }
                    assert!(
                        (fd - jg[r][i]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "inequality {r} var {i}: analytic {} fd {fd}",
                        jg[r][i]
                    );
                }
            }
        }
    }
}
