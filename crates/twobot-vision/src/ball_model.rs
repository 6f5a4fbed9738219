//! Blur-aware model fit of a small ball's image: where a ball is a few pixels across, edge
//! crossings along rays are too few and too shading-biased (the lit top is brighter than the
//! shaded bottom, so a single 50 % level puts the bottom edge high). Instead every pixel of a
//! window — its colour projected on the segment from the background's colour to the ball's, so
//! that luminance counts as well as chroma (JPEG keeps chroma at half resolution in 8 × 8
//! blocks: on a ball 8 px across, greenness alone is blocky) — is fitted with a shaded,
//! blurred disc:
//!
//! `m(u, v) = B + (A₀ + A_v·δv/r_v + A_u·δu/r_u) · (Φ(x) − σ/(2r)·φ(x))`,  `x = (1 − ρ)·r/σ`,
//! `ρ = √((δu/r_u)² + (δv/r_v)²)`,
//!
//! with `Φ`, `φ` the normal CDF and density: a disc convolved with a Gaussian blur `Σ` (which
//! also takes the pixel's box filter and motion blur in any direction), `σ² = nᵀΣn` its width
//! across the edge along the normal `n`; the `σ/(2r)` term is the edge's curvature to first
//! order, without which a blurred small disc fits too small. `r_u = k·r`, `r_v = r`, the aspect
//! `k` from the camera model. Nine parameters (centre, radius, background `B`, brightness `A₀`
//! and its vertical and horizontal shading gradients, `Σ` as two log widths and a correlation)
//! by Levenberg–Marquardt with Huber weights; the centre's standard deviations from the
//! weighted residuals and `(JᵀWJ)⁻¹` (formal: they do not see a misfit of the model).

use statrs::function::erf::erfc;

use crate::detect::{View, greenness, solve};

/// A model-fitted ball.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ModelFit {
    pub uc: f64,
    pub vc: f64,
    pub ru: f64,
    pub rv: f64,
    /// Standard deviation of the centre column, px.
    pub sigma_u_px: f64,
    /// Standard deviation of the centre row, px.
    pub sigma_v_px: f64,
}

const NP: usize = 10;

fn phi(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

struct Window {
    pts: Vec<(f64, f64, f64)>,
    aspect: f64,
}

/// The disc's geometry and blur from the parameters, with the exponentials taken once.
#[derive(Clone, Copy)]
struct Shape {
    uc: f64,
    vc: f64,
    r: f64,
    ru: f64,
    su2: f64,
    sv2: f64,
    suv: f64,
}

impl Shape {
    fn new(p: &[f64; NP], aspect: f64) -> Self {
        let [uc, vc, r, lsu, _, _, _, _, lsv, q] = *p;
        let (su, sv) = (lsu.exp(), lsv.exp());
        Self {
            uc,
            vc,
            r,
            ru: aspect * r,
            su2: su * su,
            sv2: sv * sv,
            suv: 2.0 * q.tanh() * su * sv,
        }
    }

    /// The blurred disc `Φ(x) − σ/(2r)·φ(x)` at a pixel, and its normalised offsets.
    #[inline]
    fn at(&self, u: f64, v: f64) -> (f64, f64, f64) {
        let (du, dv) = ((u - self.uc) / self.ru, (v - self.vc) / self.r);
        let rho2 = du * du + dv * dv;
        let rho = rho2.sqrt();
        // The blur's width across the edge: the Gaussian's variance along the normal.
        let sigma2 = if rho2 > 1e-18 {
            (self.su2 * du * du + self.sv2 * dv * dv + self.suv * du * dv) / rho2
        } else {
            self.su2
        };
        let sigma = sigma2.max(1e-12).sqrt();
        let x = (1.0 - rho) * self.r / sigma;
        // Curvature: the blurred disc reaches Φ(x) less the part of the kernel outside the
        // curved edge, σ/(2r)·φ(x) to first order.
        let pdf = (-0.5 * x * x).exp()
            * (0.5 * std::f64::consts::FRAC_2_SQRT_PI / std::f64::consts::SQRT_2);
        (phi(x) - sigma / (2.0 * self.r) * pdf, du, dv)
    }
}

/// The model's value from the shape at a pixel: background plus shaded brightness times disc.
#[inline]
fn value(p: &[f64; NP], (e, du, dv): (f64, f64, f64)) -> f64 {
    p[4] + (p[5] + p[6] * dv + p[7] * du) * e
}

/// The shape parameters (differentiated numerically); the others enter linearly.
const NONLINEAR: [usize; 6] = [0, 1, 2, 3, 8, 9];

impl Window {
    /// Huber cost of the residuals at `p`, in units of `scale`.
    fn cost(&self, p: &[f64; NP], scale: f64) -> f64 {
        let shape = Shape::new(p, self.aspect);
        self.pts
            .iter()
            .map(|&(u, v, g)| huber((g - value(p, shape.at(u, v))) / scale))
            .sum()
    }
}

/// Huber's ρ with threshold 1.5 (in units of the residual scale).
fn huber(x: f64) -> f64 {
    let c = 1.5;
    if x.abs() <= c {
        0.5 * x * x
    } else {
        c * (x.abs() - 0.5 * c)
    }
}

fn huber_weight(x: f64) -> f64 {
    let c = 1.5;
    if x.abs() <= c { 1.0 } else { c / x.abs() }
}

/// Fits the model around a starting ellipse `(uc, vc, ru, rv)`; `aspect = r_u/r_v`. `None` when
/// the window leaves the frame, the fit does not converge or lands far from the start.
pub(crate) fn fit(view: &View, start: (f64, f64, f64, f64), aspect: f64) -> Option<ModelFit> {
    let (uc0, vc0, ru0, rv0) = start;
    let r0 = 0.5 * (ru0 / aspect + rv0);
    let margin = 0.8 * r0 + 6.0;
    let (u_lo, u_hi) = (
        (uc0 - aspect * r0 - margin).floor(),
        (uc0 + aspect * r0 + margin).ceil(),
    );
    let (v_lo, v_hi) = ((vc0 - r0 - margin).floor(), (vc0 + r0 + margin).ceil());
    let (w, h) = view.size();
    if u_lo < 0.0 || v_lo < 0.0 || u_hi > (w - 1) as f64 || v_hi > (h - 1) as f64 {
        return None;
    }
    // The fitted quantity: each pixel's colour projected on the segment from the background's
    // colour to the ball's (0 = background, 1 = the ball's greenest pixel), linear in the mix of
    // an edge pixel and carrying the luminance difference too — JPEG stores colour at half
    // resolution in blocks, luminance at full.
    let inside = |u: f64, v: f64| ((u - uc0) / (aspect * r0)).hypot((v - vc0) / r0);
    let mut colours = Vec::new();
    let mut border_c = Vec::new();
    let mut ball_c = [0f32; 3];
    let mut best_green = f32::NEG_INFINITY;
    for v in v_lo as usize..=v_hi as usize {
        for u in u_lo as usize..=u_hi as usize {
            let c = view.rgb(u, v);
            let rho = inside(u as f64, v as f64);
            if rho > 1.5 {
                border_c.push(c);
            } else if rho < 0.6 {
                let g = greenness(c);
                if g > best_green {
                    best_green = g;
                    ball_c = c;
                }
            }
            colours.push((u as f64, v as f64, c));
        }
    }
    if border_c.len() < 8 {
        return None;
    }
    let bg: [f32; 3] = std::array::from_fn(|k| {
        let mut x: Vec<f32> = border_c.iter().map(|c| c[k]).collect();
        x.sort_by(f32::total_cmp);
        x[x.len() / 2]
    });
    let d: [f64; 3] = std::array::from_fn(|k| f64::from(ball_c[k] - bg[k]));
    let d2 = d.iter().map(|x| x * x).sum::<f64>();
    if d2 < 1e-8 {
        return None;
    }
    let project = |c: [f32; 3]| {
        (0..3)
            .map(|k| (f64::from(c[k]) - f64::from(bg[k])) * d[k])
            .sum::<f64>()
            / d2
    };
    let pts: Vec<(f64, f64, f64)> = colours
        .iter()
        .map(|&(u, v, c)| (u, v, project(c)))
        .collect();
    let mut border: Vec<f64> = border_c.iter().map(|&c| project(c)).collect();
    if border.len() < 8 {
        return None;
    }
    border.sort_by(f64::total_cmp);
    let b0 = border[border.len() / 2];
    let peak = pts
        .iter()
        .filter(|&&(u, v, _)| ((u - uc0) / (aspect * r0)).hypot((v - vc0) / r0) < 0.6)
        .map(|p| p.2)
        .fold(f64::NEG_INFINITY, f64::max);
    if peak.is_nan() || peak - b0 <= 1e-3 {
        return None;
    }
    let win = Window { pts, aspect };
    // Residual scale: the border's spread (noise and texture), floored.
    let mad = {
        let mut d: Vec<f64> = border.iter().map(|g| (g - b0).abs()).collect();
        d.sort_by(f64::total_cmp);
        1.4826 * d[d.len() / 2]
    };
    let scale = mad.max(0.01 * (peak - b0)).max(1e-4);
    let p0 = [
        uc0,
        vc0,
        r0,
        0.8f64.ln(),
        b0,
        peak - b0,
        0.0,
        0.0,
        0.8f64.ln(),
        0.0,
    ];
    let (p, cost, jtj) = levenberg_marquardt(&win, p0, scale);
    let [uc, vc, r, ..] = p;
    if !((uc - uc0).hypot(vc - vc0) < 0.5 * r0 + 1.0 && r > 0.6 * r0 && r < 1.6 * r0) {
        return None;
    }
    // Covariance of the centre: s² (JᵀWJ)⁻¹, s² from the scaled Huber cost.
    let dof = (win.pts.len() as f64 - NP as f64).max(1.0);
    let s2 = 2.0 * cost * scale * scale / dof;
    let col = |k: usize| {
        let mut e = [0.0; NP];
        e[k] = 1.0;
        solve(jtj, e).map(|x| (s2 * x[k]).max(0.0).sqrt())
    };
    Some(ModelFit {
        uc,
        vc,
        ru: aspect * r,
        rv: r,
        sigma_u_px: col(0)?,
        sigma_v_px: col(1)?,
    })
}

/// Levenberg–Marquardt with Huber weights from `p0`: the parameters, their Huber cost and the
/// last weighted normal matrix `JᵀWJ`.
fn levenberg_marquardt(
    win: &Window,
    p0: [f64; NP],
    scale: f64,
) -> ([f64; NP], f64, [[f64; NP]; NP]) {
    let mut lambda = 1e-2;
    let mut p = p0;
    let mut cost = win.cost(&p, scale);
    let steps = [1e-3, 1e-3, 1e-3, 1e-3, 1e-5, 1e-5, 1e-5, 1e-5, 1e-3, 1e-5];
    let mut jtj = [[0.0; NP]; NP];
    for _ in 0..40 {
        // Normal equations with Huber weights and forward-difference Jacobian.
        jtj = [[0.0; NP]; NP];
        let mut jtr = [0.0; NP];
        let shape = Shape::new(&p, win.aspect);
        let shifted: Vec<(usize, Shape)> = NONLINEAR
            .iter()
            .map(|&k| {
                let mut q = p;
                q[k] += steps[k];
                (k, Shape::new(&q, win.aspect))
            })
            .collect();
        for &(u, v, g) in &win.pts {
            let at = shape.at(u, v);
            let (e, du, dv) = at;
            let m = value(&p, at);
            let res = g - m;
            let wgt = huber_weight(res / scale);
            let mut j = [0.0; NP];
            (j[4], j[5], j[6], j[7]) = (1.0, e, dv * e, du * e);
            for &(k, sh) in &shifted {
                j[k] = (value(&p, sh.at(u, v)) - m) / steps[k];
            }
            for a in 0..NP {
                jtr[a] += wgt * j[a] * res;
                for b in 0..NP {
                    jtj[a][b] += wgt * j[a] * j[b];
                }
            }
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut a = jtj;
            for (k, row) in a.iter_mut().enumerate() {
                row[k] += lambda * jtj[k][k].max(1e-12);
            }
            let Some(dp) = solve(a, jtr) else {
                lambda *= 10.0;
                continue;
            };
            let mut q = p;
            for k in 0..NP {
                q[k] += dp[k];
            }
            q[3] = q[3].clamp(0.3f64.ln(), 6f64.ln());
            q[8] = q[8].clamp(0.3f64.ln(), 6f64.ln());
            if q[2].is_nan() || q[2] <= 0.5 {
                lambda *= 10.0;
                continue;
            }
            let c = win.cost(&q, scale);
            if c < cost {
                let small = dp[0].abs().max(dp[1].abs()).max(dp[2].abs()) < 1e-4;
                p = q;
                cost = c;
                lambda = (lambda * 0.3).max(1e-6);
                improved = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (p, cost, jtj)
}
