//! Hermite–Simpson transcription of one step (eq. 50 with the constraints of eq. 54-61): the
//! objective, the defects and the position rows with their Jacobians, the variable bounds, and
//! the resampling of a solution onto a finer grid.

use crate::Constraint;
use crate::closest::Closest;
use crate::hermite;
use crate::layout::Layout;
use crate::scenario::{Rectangle, Scenario, ellipse_level};

/// Weight of the ω-smoothness regulariser `λ Σ (ω_{k+1} − ω_k)²` (keeps ω from chattering on
/// straight stretches; small against t_f).
pub(crate) const SMOOTH: f64 = 1e-4;

/// Distance from the start and the target over which the back-off tapers, m.
const TAPER_M: f64 = 1.0;

/// One step's transcription on `layout.n` intervals.
#[derive(Clone, Copy)]
pub(crate) struct Transcription<'a> {
    /// The step.
    pub s: &'a Scenario,
    /// The decision vector.
    pub l: Layout,
    /// Extra clearance of every position row, m (see [`Transcription::pad`]).
    pub backoff: f64,
    /// Whether convex obstacles' contacts at a node are held at the segment's midpoint
    /// (see [`Closest::Midpoint`]).
    pub midpoints: bool,
}

/// The transcription's values at one point.
#[derive(Default)]
pub(crate) struct Eval {
    /// Objective: `t_f` plus the ω-smoothness term.
    pub f: f64,
    /// Closest point per segment and position row (see [`Transcription::closest_points`]).
    pub closest: Vec<Closest>,
    /// Defects (3N).
    pub c: Vec<f64>,
    /// Triplets of the defects' Jacobian.
    pub jc: Vec<(usize, usize, f64)>,
    /// Inequality values (≥ 0 feasible).
    pub g: Vec<f64>,
    /// Triplets of the inequalities' Jacobian.
    pub jg: Vec<(usize, usize, f64)>,
}

impl Eval {
    /// Largest violation of any defect or inequality.
    pub fn violation(&self) -> f64 {
        let a = self.c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        self.g.iter().fold(a, |m, v| m.max(-v))
    }

    /// The ℓ1 merit `f + ρ (Σ |c| + Σ max(−g, 0))`.
    pub fn merit(&self, rho: f64) -> f64 {
        self.f
            + rho
                * (self.c.iter().map(|v| v.abs()).sum::<f64>()
                    + self.g.iter().map(|v| (-v).max(0.0)).sum::<f64>())
    }
}

impl Transcription<'_> {
    /// Position rows per point, one per [`Constraint`]. (The nodes also carry the walls as
    /// variable bounds; the rows keep the segments between nodes inside them with the
    /// back-off.)
    pub fn row_count(&self) -> usize {
        Constraint::count(self.s.ellipses.len(), self.s.rectangles.len())
    }

    /// The constraint of position row `j`.
    pub fn row(&self, j: usize) -> Constraint {
        Constraint::at(j, self.s.ellipses.len())
    }

    /// Inequality rows of segment `k` (its first node's, unless it is the start, and its
    /// closest points').
    pub fn rows_here(&self, k: usize) -> usize {
        (if k > 0 { 2 } else { 1 }) * self.row_count()
    }

    /// Inequality rows before segment `k` (segment 0 has no node row: its first node is fixed).
    pub fn rows_before(&self, k: usize) -> usize {
        if k == 0 {
            0
        } else {
            (2 * k - 1) * self.row_count()
        }
    }

    /// The back-off at position `p` and its gradient: `backoff`, except within [`TAPER_M`] of
    /// the start or the target, where it tapers quadratically to 0. Start and target may lie
    /// exactly on a constraint (on the ring, even pointing out of it), so the robot must be
    /// allowed to sit there while it turns on the spot; leaving a constraint it gains clearance
    /// quadratically with distance at any curvature, so a quadratic taper stays feasible.
    fn pad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let s = self.s;
        let near = [[s.start[0], s.start[1]], s.target]
            .into_iter()
            .map(|c| (c, (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match near {
            Some((c, d2)) if d2 < TAPER_M * TAPER_M => {
                let k = self.backoff / (TAPER_M * TAPER_M);
                (k * d2, [2.0 * k * (p[0] - c[0]), 2.0 * k * (p[1] - c[1])])
            }
            _ => (self.backoff, [0.0, 0.0]),
        }
    }

    /// Value (≥ 0 feasible) and position gradient of position row `c` at `p` with every
    /// clearance enlarged by the back-off [`Transcription::pad`] (eq. 55-58, 60, 61). Infinite
    /// walls give +∞ (and are screened out of every QP).
    pub fn row_value(&self, c: Constraint, p: [f64; 2]) -> (f64, [f64; 2]) {
        let s = self.s;
        let (pd, gp) = self.pad(p);
        let minus_pad = |(v, g): (f64, [f64; 2])| (v - pd, [g[0] - gp[0], g[1] - gp[1]]);
        match c {
            Constraint::VisibilityRange | Constraint::Clearance => {
                let (dx, dy) = (p[0] - s.stationary[0], p[1] - s.stationary[1]);
                let d = dx.hypot(dy).max(1e-9);
                if c == Constraint::VisibilityRange {
                    minus_pad((s.r_max - d, [-dx / d, -dy / d]))
                } else {
                    minus_pad((d - s.eps, [dx / d, dy / d]))
                }
            }
            Constraint::XLower => minus_pad((p[0] - (s.x_bounds[0] + s.eps), [1.0, 0.0])),
            Constraint::XUpper => minus_pad(((s.x_bounds[1] - s.eps) - p[0], [-1.0, 0.0])),
            Constraint::YLower => minus_pad((p[1] - s.y_bounds[0], [0.0, 1.0])),
            Constraint::YUpper => minus_pad((s.y_bounds[1] - p[1], [0.0, -1.0])),
            Constraint::Ellipse(i) => {
                let e = &s.ellipses[i];
                let (q, gr) = ellipse_level(e, s.eps + pd, p);
                // ∂q/∂pad through both enlarged semi-axes.
                let (sn, cs) = e.rho.sin_cos();
                let (dx, dy) = (p[0] - e.cx, p[1] - e.cy);
                let (u, w) = (dx * cs + dy * sn, dx * sn - dy * cs);
                let (a, b) = (e.a + s.eps + pd, e.b + s.eps + pd);
                let dq = -2.0 * u * u / a.powi(3) - 2.0 * w * w / b.powi(3);
                (q - 1.0, [gr[0] + dq * gp[0], gr[1] + dq * gp[1]])
            }
            Constraint::Rectangle(i) => {
                let [u, w] = self.rectangle_faces(&s.rectangles[i], p);
                let (m, gr) = if u.0 >= w.0 { u } else { w };
                (m - 1.0, gr)
            }
        }
    }

    /// Row `c`'s value at fraction `tau` of segment `k`.
    pub fn row_at(&self, z: &[f64], k: usize, c: Constraint, tau: f64) -> f64 {
        self.row_value(c, hermite::position(&self.l, z, k, tau)).0
    }

    /// The two terms of eq. 61 for rectangle `r` at `p`, with the clearance ε and the back-off:
    /// `|x − cx|/(p + ε + pad)` and `|y − cy|/(q + ε + pad)`, each with its position gradient.
    /// The point is clear when the larger is ≥ 1.
    pub fn rectangle_faces(&self, r: &Rectangle, p: [f64; 2]) -> [(f64, [f64; 2]); 2] {
        let (pd, gp) = self.pad(p);
        let mut out = [(0.0, [0.0; 2]); 2];
        for (i, (half, centre)) in [(r.p, r.cx), (r.q, r.cy)].into_iter().enumerate() {
            let size = half + self.s.eps + pd;
            let d = p[i] - centre;
            let v = d.abs() / size;
            // The half size grows with the pad: ∂v/∂pad = −v/size.
            let mut g = [-v / size * gp[0], -v / size * gp[1]];
            g[i] += d.signum() / size;
            out[i] = (v, g);
        }
        out
    }

    /// Objective, defects and inequalities with their Jacobians at `z`.
    ///
    /// Hermite–Simpson with controls linear between nodes. Since eq. 50 does not depend on the
    /// position, the collocation midpoint needs only the heading and speed there, which linear
    /// controls give exactly: `θ_c = (θ_k + θ_{k+1})/2 + h (ω_k − ω_{k+1})/8`,
    /// `v_c = (v_k + v_{k+1})/2`; the position defects are Simpson's rule
    /// `x_{k+1} − x_k − h/6 (f_k + 4 f_c + f_{k+1})`, the heading defect (ω linear, so θ̇
    /// integrates exactly) the trapezoidal rule.
    pub fn evaluate(&self, z: &[f64]) -> Eval {
        let l = self.l;
        let n = l.n;
        let t = z[l.t()];
        let mut ev = Eval {
            c: Vec::with_capacity(3 * n),
            jc: Vec::with_capacity(3 * n * 12),
            ..Eval::default()
        };
        let closest = self.closest_points(z);
        let stride = self.row_count();
        for k in 0..n {
            self.segment(z, k, &closest[k * stride..(k + 1) * stride], None, &mut ev);
        }
        ev.closest = closest;
        let mut f = t;
        for k in 0..n {
            f += SMOOTH * (z[l.w(k + 1)] - z[l.w(k)]).powi(2);
        }
        ev.f = f;
        ev
    }

    /// Appends segment `k`'s three defects and its constraint points' rows to `ev`. With
    /// `needed` (the multipliers of the segment's rows) a row whose multiplier is zero is not
    /// evaluated: it is pushed as 0 without Jacobian entries (the Hessian needs only the other
    /// rows).
    pub fn segment(
        &self,
        z: &[f64],
        k: usize,
        closest: &[Closest],
        needed: Option<&[f64]>,
        ev: &mut Eval,
    ) {
        let l = &self.l;
        let nn = l.n as f64;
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
        // constraint at its own closest point of the segment.
        let stride = self.row_count();
        let node_rows = if k > 0 { stride } else { 0 };
        let points = (0..node_rows)
            .map(|j| (j, Closest::At(0.0), true))
            .chain((0..stride).map(|j| (j, closest[j], false)));
        for (i, (j, point, node)) in points.enumerate() {
            // Rows without a multiplier add nothing to the Lagrangian's derivatives.
            if needed.is_some_and(|m| m[i] == 0.0) {
                g.push(0.0);
                continue;
            }
            let row_c = self.row(j);
            let (tau, crossing) = match point {
                // A closest point at a node duplicates that node's own row (the start and the
                // target are fixed): the copy would only split the multiplier and break the
                // QP's constraint qualification, so it is left out (+∞, screened from every QP).
                Closest::At(t) if !node && (t == 0.0 || t == 1.0) => {
                    g.push(f64::INFINITY);
                    continue;
                }
                Closest::At(t) => (t, None),
                Closest::Midpoint => (0.5, None),
                // A rectangle's corner crossing, followed to the current trajectory.
                Closest::Crossing(t) => {
                    let found = match row_c {
                        Constraint::Rectangle(r) => {
                            self.rectangle_crossing(z, k, &self.s.rectangles[r], t)
                        }
                        _ => None,
                    };
                    match found {
                        Some((tc, v, gr)) => (tc, Some((v, gr))),
                        None => (t, None),
                    }
                }
            };
            let (p, (dp, len)) = hermite::point(l, z, k, tau);
            let (val, grad) = crossing.unwrap_or_else(|| self.row_value(row_c, p));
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

    /// Bounds `(lo, hi)` of every variable; the start pose and the final position are fixed
    /// (`lo == hi`).
    pub fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let (s, l) = (self.s, &self.l);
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
}

/// A trajectory on `nc` intervals resampled onto `n`: positions on the Hermite cubic of each
/// segment, heading integrated exactly from the linear turn rate, controls linear.
pub(crate) fn resample(zc: &[f64], nc: usize, n: usize) -> Vec<f64> {
    let (lc, l) = (Layout { n: nc }, Layout { n });
    let t = zc[lc.t()];
    let hc = t / nc as f64;
    let mut z = vec![0.0; l.len()];
    z[l.t()] = t;
    for j in 0..=n {
        let pos = j as f64 * nc as f64 / n as f64;
        let k = (pos.floor() as usize).min(nc - 1);
        let tau = pos - k as f64;
        let (v0, v1) = (zc[lc.v(k)], zc[lc.v(k + 1)]);
        let (w0, w1) = (zc[lc.w(k)], zc[lc.w(k + 1)]);
        let p = hermite::position(&lc, zc, k, tau);
        z[l.x(j)] = p[0];
        z[l.y(j)] = p[1];
        z[l.th(j)] = zc[lc.th(k)] + hc * (w0 * tau + 0.5 * (w1 - w0) * tau * tau);
        z[l.v(j)] = v0 + (v1 - v0) * tau;
        z[l.w(j)] = w0 + (w1 - w0) * tau;
    }
    z
}

#[cfg(test)]
mod tests {
    use proptest::collection::vec;
    use proptest::prelude::*;
    use proptest::test_runner::RngSeed;

    use super::*;
    use crate::{Ellipse, Rectangle};

    /// A step with an ellipse, a rectangle and a finite box, so every row kind is present.
    fn every_row_kind() -> Scenario {
        Scenario {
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
        }
    }

    const N: usize = 12;

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 32,
            failure_persistence: None,
            rng_seed: RngSeed::Fixed(50),
            ..ProptestConfig::default()
        })]

        /// Every Jacobian entry of the defects and inequalities against central differences,
        /// with a back-off, at any trajectory (the closest points held fixed: their own motion
        /// does not enter the gradient of the minimum).
        #[test]
        fn jacobians_match_finite_differences(
            x in vec(-1.0..5.0f64, N + 1),
            y in vec(-1.0..7.0f64, N + 1),
            th in vec(-3.0..3.0f64, N + 1),
            v in vec(0.0..5.0f64, N + 1),
            w in vec(-0.4..0.4f64, N + 1),
            t_f in 2.0..5.0f64,
        ) {
            let s = every_row_kind();
            let tr = Transcription { s: &s, l: Layout { n: N }, backoff: 0.01, midpoints: true };
            let l = tr.l;
            let mut z = vec![0.0; l.len()];
            for k in 0..=N {
                (z[l.x(k)], z[l.y(k)], z[l.th(k)]) = (x[k], y[k], th[k]);
                (z[l.v(k)], z[l.w(k)]) = (v[k], w[k]);
            }
            z[l.t()] = t_f;
            let e = tr.evaluate(&z);
            let stride = tr.row_count();
            let fixed = |z: &[f64]| {
                let mut ev = Eval::default();
                for k in 0..N {
                    tr.segment(z, k, &e.closest[k * stride..(k + 1) * stride], None, &mut ev);
                }
                ev
            };
            let dense = |m: usize, trip: &[(usize, usize, f64)]| {
                let mut d = vec![vec![0.0; l.len()]; m];
                for &(r, c, val) in trip {
                    d[r][c] += val;
                }
                d
            };
            let (jc, jg) = (dense(e.c.len(), &e.jc), dense(e.g.len(), &e.jg));
            for i in 0..l.len() {
                let h = 1e-6;
                let (mut zp, mut zm) = (z.clone(), z.clone());
                zp[i] += h;
                zm[i] -= h;
                let (ep, em) = (fixed(&zp), fixed(&zm));
                for (r, row) in jc.iter().enumerate() {
                    let fd = (ep.c[r] - em.c[r]) / (2.0 * h);
                    prop_assert!(
                        (fd - row[i]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "defect {} var {}: analytic {} fd {}", r, i, row[i], fd
                    );
                }
                for (r, row) in jg.iter().enumerate() {
                    if !e.g[r].is_finite() {
                        continue;
                    }
                    // The rectangle's max(|u|, |w|) has kinks: skip rows whose active face
                    // changes inside the difference step.
                    let (a, b) = ((ep.g[r] - e.g[r]) / h, (e.g[r] - em.g[r]) / h);
                    if (a - b).abs() > 1e-3 * (1.0 + a.abs()) {
                        continue;
                    }
                    let fd = (ep.g[r] - em.g[r]) / (2.0 * h);
                    prop_assert!(
                        (fd - row[i]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "inequality {} var {}: analytic {} fd {}", r, i, row[i], fd
                    );
                }
            }
        }
    }
}
