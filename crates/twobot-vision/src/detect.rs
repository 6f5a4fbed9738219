//! Ball and body detection: the [`Detector`] trait, the pure-Rust backend and the stages both
//! backends share (sub-pixel ball edges, body top surface, confidence).
//!
//! Pure-Rust pipeline:
//! 1. HSV mask (Appendix C thresholds, [`crate::ColorMask`]) with a chroma floor on 2 × 2 block
//!    means, connected components → candidate blobs.
//! 2. For each candidate, rays from its centre; on each ray the colours just inside and just
//!    beyond the nominal edge (linear light: a mixed edge pixel is a linear mix of both colours
//!    only there), every sample projected on the segment between them, and the first 50 %
//!    crossing that stays outside for a tenth of the radius, interpolated to sub-pixel.
//! 3. RANSAC then least squares of an axis-aligned ellipse `((u−u_c)/r_u)² + ((v−v_c)/r_v)² = 1`
//!    to the crossings (rays cut by an occluder or the frame border are outliers or dropped);
//!    three passes, each from the last fit. Balls under 8 px are then refined by the blur-aware
//!    model fit of `ball_model`.
//! 4. The body's top surface: in two bands beside the stick, below the ball, the row that best
//!    separates background above from a dark body below (mean linear luminance), refined to the
//!    50 % crossing.
//! 5. Confidence from the fraction of edge points on the ellipse, the arc they cover, the aspect
//!    and the body's darkness; the most confident candidate above `min_confidence` wins,
//!    otherwise [`VisionError::NotFound`].

use image::RgbImage;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::{Camera, ColorMask, Features, Target, VisionConfig, VisionError};

/// A detected target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Ball centre, radii and the body's top surface row.
    pub features: Features,
    /// Their standard deviations.
    pub sigma: FeatureSigma,
    /// In [0, 1].
    pub confidence: f64,
    /// Fraction of the ball's edge points on the fitted ellipse.
    pub inlier_fraction: f64,
    /// Fraction of the ball's outline covered by edge points.
    pub arc_coverage: f64,
    /// Mean luminance below the top surface over that above (dark body: small).
    pub body_ratio: f64,
}

/// Standard deviations of a detection's features, px: from the ball's edge residuals (or the
/// blur-aware fit of a small ball) and the spread of the top-surface edge across the body's
/// columns. Noise and texture show in them; a bias of the edge model does not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureSigma {
    /// Ball centre, either axis.
    pub center_px: f64,
    /// Top-surface row.
    pub surface_px: f64,
}

/// A target detector (one per backend).
pub trait Detector: Send + Sync {
    /// Backend name.
    fn name(&self) -> &'static str;
    /// Finds the target, or [`VisionError::NotFound`] when there is none.
    fn detect(&self, frame: &RgbImage) -> Result<Detection, VisionError>;
}

/// A coarse ball candidate.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Candidate {
    pub uc: f64,
    pub vc: f64,
    pub r: f64,
}

/// Linear-light access to an sRGB frame.
pub(crate) struct View<'a> {
    img: &'a [u8],
    w: usize,
    h: usize,
    lut: &'a [f32; 256],
}

impl<'a> View<'a> {
    pub(crate) fn new(frame: &'a RgbImage, lut: &'a [f32; 256]) -> Self {
        Self {
            img: frame.as_raw(),
            w: frame.width() as usize,
            h: frame.height() as usize,
            lut,
        }
    }

    #[inline]
    fn rgb(&self, u: usize, v: usize) -> [f32; 3] {
        let i = 3 * (v * self.w + u);
        [
            self.lut[self.img[i] as usize],
            self.lut[self.img[i + 1] as usize],
            self.lut[self.img[i + 2] as usize],
        ]
    }

    /// Frame width and height, px.
    pub(crate) fn size(&self) -> (usize, usize) {
        (self.w, self.h)
    }

    #[inline]
    pub(crate) fn green(&self, u: usize, v: usize) -> f32 {
        let [r, g, b] = self.rgb(u, v);
        g - 0.5 * (r + b)
    }

    /// Brightness as the largest linear channel (HSV value in linear light): a dark body
    /// against a saturated dark-blue wall differs little in luminance but much in this.
    #[inline]
    fn luminance(&self, u: usize, v: usize) -> f32 {
        let [r, g, b] = self.rgb(u, v);
        r.max(g).max(b)
    }

    /// Bilinear linear-light colour, `None` outside the frame.
    fn rgb_at(&self, u: f64, v: f64) -> Option<[f32; 3]> {
        if !(u >= 0.0 && v >= 0.0 && u <= (self.w - 1) as f64 && v <= (self.h - 1) as f64) {
            return None;
        }
        let (iu, iv) = ((u as usize).min(self.w - 2), (v as usize).min(self.h - 2));
        let (fu, fv) = ((u - iu as f64) as f32, (v - iv as f64) as f32);
        let (a, b) = (self.rgb(iu, iv), self.rgb(iu + 1, iv));
        let (c, d) = (self.rgb(iu, iv + 1), self.rgb(iu + 1, iv + 1));
        Some(std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * fu;
            top + (c[k] + (d[k] - c[k]) * fu - top) * fv
        }))
    }
}

/// The sRGB decoding table.
pub(crate) fn srgb_lut() -> [f32; 256] {
    let mut t = [0f32; 256];
    for (i, x) in t.iter_mut().enumerate() {
        *x = crate::color::srgb_decode(i as u8);
    }
    t
}

/// A fitted ball.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BallFit {
    pub uc: f64,
    pub vc: f64,
    pub ru: f64,
    pub rv: f64,
    pub inlier_fraction: f64,
    pub coverage: f64,
    /// Standard deviation of the centre, px (both axes).
    pub center_sigma_px: f64,
}

/// Standard deviation of a fitted centre from `n` edge points with RMS residual `rms` (px): a
/// circle fitted to points spread around it has `var(u_c) = var(v_c) = 2·rms²/n`.
pub(crate) fn center_sigma(rms: f64, n: usize) -> f64 {
    rms * (2.0 / n.max(1) as f64).sqrt()
}

/// Solves a small dense system by Gaussian elimination with partial pivoting.
#[allow(clippy::needless_range_loop)]
pub(crate) fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for col in 0..N {
        let piv = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-14 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..N {
            let f = a[row][col] / a[col][col];
            for k in col..N {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        let s: f64 = (row + 1..N).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}

/// Least-squares axis-aligned ellipse through points, or (with `aspect = Some(ru/rv)`) a circle
/// in coordinates where the ellipse of that aspect is round. Returns `(uc, vc, ru, rv)`.
fn fit_ellipse(pts: &[(f64, f64)], aspect: Option<f64>) -> Option<(f64, f64, f64, f64)> {
    if pts.len() < if aspect.is_some() { 3 } else { 4 } {
        return None;
    }
    let n = pts.len() as f64;
    let (mu, mv) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let scale = pts.iter().map(|p| (p.0 - mu).hypot(p.1 - mv)).sum::<f64>() / n;
    if scale.is_nan() || scale <= 1e-6 {
        return None;
    }
    if let Some(k) = aspect {
        // x = (u − mu)/(k s), y = (v − mv)/s: circle x² + y² + C x + D y + E = 0.
        let mut ata = [[0.0; 3]; 3];
        let mut atb = [0.0; 3];
        for p in pts {
            let (x, y) = ((p.0 - mu) / (k * scale), (p.1 - mv) / scale);
            let row = [x, y, 1.0];
            let rhs = -(x * x + y * y);
            for i in 0..3 {
                for j in 0..3 {
                    ata[i][j] += row[i] * row[j];
                }
                atb[i] += row[i] * rhs;
            }
        }
        let [c, d, e] = solve(ata, atb)?;
        let (xc, yc) = (-c / 2.0, -d / 2.0);
        let r2 = xc * xc + yc * yc - e;
        if r2.is_nan() || r2 <= 0.0 {
            return None;
        }
        let r = r2.sqrt();
        return Some((
            mu + xc * k * scale,
            mv + yc * scale,
            r * k * scale,
            r * scale,
        ));
    }
    // A x² + B y² + C x + D y = 1.
    let mut ata = [[0.0; 4]; 4];
    let mut atb = [0.0; 4];
    for p in pts {
        let (x, y) = ((p.0 - mu) / scale, (p.1 - mv) / scale);
        let row = [x * x, y * y, x, y];
        for i in 0..4 {
            for j in 0..4 {
                ata[i][j] += row[i] * row[j];
            }
            atb[i] += row[i];
        }
    }
    let [a, b, c, d] = solve(ata, atb)?;
    if !(a > 0.0 && b > 0.0) {
        return None;
    }
    let (xc, yc) = (-c / (2.0 * a), -d / (2.0 * b));
    let g = 1.0 + a * xc * xc + b * yc * yc;
    if g.is_nan() || g <= 0.0 {
        return None;
    }
    Some((
        mu + xc * scale,
        mv + yc * scale,
        (g / a).sqrt() * scale,
        (g / b).sqrt() * scale,
    ))
}

/// Approximate geometric distance of a point from an axis-aligned ellipse, px.
fn residual(e: (f64, f64, f64, f64), p: (f64, f64)) -> f64 {
    let (du, dv) = (p.0 - e.0, p.1 - e.1);
    let q = ((du / e.2).powi(2) + (dv / e.3).powi(2)).sqrt();
    let d = du.hypot(dv);
    if q < 1e-12 {
        e.2.min(e.3)
    } else {
        (d * (1.0 - 1.0 / q)).abs()
    }
}

/// Edge crossings along rays from `(uc, vc)`: `r_lo..r_hi` are the search limits in units of
/// the nominal radii `(ru, rv)`.
fn edge_points(
    view: &View,
    uc: f64,
    vc: f64,
    ru: f64,
    rv: f64,
    first: bool,
) -> (Vec<(f64, f64)>, usize) {
    let r = ru.max(rv);
    let rays = ((std::f64::consts::TAU * r / 1.5) as usize).clamp(24, 240);
    let (lo, hi) = if first { (0.35, 1.9) } else { (0.6, 1.45) };
    let step = 0.5f64.min(r / 8.0).max(0.2);
    let mut out = Vec::with_capacity(rays);
    let mut valid = 0;
    let mut colours: Vec<[f32; 3]> = Vec::new();
    let mut profile: Vec<f32> = Vec::new();
    let green = |c: &[f32; 3]| c[1] - 0.5 * (c[0] + c[2]);
    let chroma = |c: &[f32; 3]| green(c) / c[0].max(c[1]).max(c[2]).max(1e-6);
    for k in 0..rays {
        let phi = std::f64::consts::TAU * (k as f64 + 0.5) / rays as f64;
        let (dx, dy) = (phi.cos() * ru / r, phi.sin() * rv / r);
        // Parametrise by s in units of r along the (elliptical) direction.
        let n = (((hi - lo) * r) / step).ceil() as usize + 1;
        colours.clear();
        let mut inside_frame = true;
        for i in 0..n {
            let s = lo * r + i as f64 * step;
            match view.rgb_at(uc + s * dx, vc + s * dy) {
                Some(c) => colours.push(c),
                None => {
                    inside_frame = false;
                    break;
                }
            }
        }
        if !inside_frame || colours.len() < 4 {
            continue;
        }
        let s_of = |i: f64| lo * r + i * step;
        // Colours: inside just within the nominal edge (the greenest sample on a small ball),
        // outside just beyond it, each channel's median.
        let idx = |s: f64| (((s - lo * r) / step).round().max(0.0) as usize).min(colours.len() - 1);
        let median = |c: &[[f32; 3]]| -> [f32; 3] {
            std::array::from_fn(|k| {
                let mut v: Vec<f32> = c.iter().map(|x| x[k]).collect();
                v.sort_by(f32::total_cmp);
                v[v.len() / 2]
            })
        };
        let c_in = if r >= 10.0 {
            median(&colours[idx(0.62 * r)..=idx(0.85 * r)])
        } else {
            *colours[..=idx(0.75 * r)]
                .iter()
                .max_by(|a, b| green(a).total_cmp(&green(b)))
                .unwrap_or(&colours[0])
        };
        // Outside: the band just beyond the nominal edge — the colour an edge pixel mixes with;
        // texture further out (a checker square of another colour) is not.
        // The first pass starts from a blob's rough size, the later ones from a fit.
        let out_start = if first {
            1.22 * r
        } else {
            r + (0.08 * r).max(2.5)
        };
        let outside = &colours[idx(out_start)..=idx(out_start + (0.12 * r).max(2.0))];
        if outside.is_empty() {
            continue;
        }
        let c_out = median(outside);
        // The edge in colour, not in one channel combination: a ball's shaded bottom can be
        // less green than a teal wall, yet differ from it in every channel. Each sample is
        // projected on the segment from the outside to the inside colour (linear in the mix of
        // an edge pixel); the edge is where it reaches one half.
        let d: [f32; 3] = std::array::from_fn(|k| c_in[k] - c_out[k]);
        let d2 = d.iter().map(|x| x * x).sum::<f32>();
        if d2 < 0.008 * 0.008 || chroma(&c_in) <= chroma(&c_out) || green(&c_in) <= 0.0 {
            continue;
        }
        profile.clear();
        profile.extend(
            colours
                .iter()
                .map(|c| (0..3).map(|k| (c[k] - c_out[k]) * d[k]).sum::<f32>() / d2),
        );
        valid += 1;
        let thr = 0.5;
        let start = idx(if r >= 10.0 { 0.62 * r } else { 0.45 * r });
        // The first inside-to-outside crossing that stays outside for a tenth of the radius:
        // a seam or highlight inside the ball dips below the level and comes back at once;
        // texture beyond the silhouette may come back later.
        let run = ((0.1 * r / step).ceil() as usize).max(2);
        if let Some(i) = (start + 1..profile.len()).find(|&i| {
            profile[i - 1] >= thr
                && profile[i..(i + run).min(profile.len())]
                    .iter()
                    .all(|&p| p < thr)
        }) {
            let t = (profile[i - 1] - thr) / (profile[i - 1] - profile[i]);
            let s = s_of((i - 1) as f64 + t as f64);
            out.push((uc + s * dx, vc + s * dy));
        }
    }
    (out, valid)
}

/// Sub-pixel ball fit from a coarse candidate.
/// The aspect `r_u/r_v` of a ball's image centred at `(u, v)`: `(f_x/f_y) cos²e / cos α` (the
/// horizontal tangent planes stretch by `sec²α`, the vertical tangents in the column plane by
/// `sec²e / cos α`).
pub(crate) fn predicted_aspect(camera: &Camera, u: f64, v: f64) -> f64 {
    let alpha = camera.bearing_of_column(u);
    let e = ((v - camera.cy) * alpha.cos() / camera.fy).atan();
    camera.fx / camera.fy * e.cos().powi(2) / alpha.cos()
}

pub(crate) fn refine_ball(
    view: &View,
    cand: Candidate,
    camera: &Camera,
    seed: u64,
) -> Option<BallFit> {
    let aspect0 = predicted_aspect(camera, cand.uc, cand.vc);
    let (mut uc, mut vc, mut ru, mut rv) = (
        cand.uc,
        cand.vc,
        cand.r * aspect0.sqrt(),
        cand.r / aspect0.sqrt(),
    );
    let mut partial = false;
    let mut best: Option<BallFit> = None;
    for pass in 0..3 {
        let (pts, valid) = edge_points(view, uc, vc, ru, rv, pass == 0);
        if pts.len() < 8 || valid == 0 {
            return best;
        }
        let small = ru.max(rv) < 8.0;
        // Small, occluded or cut-off balls: the aspect from the camera model, centre and
        // radius free; otherwise all four ellipse parameters free.
        let fixed = (small || partial).then(|| predicted_aspect(camera, uc, vc));
        let minimal = if small { 3 } else { 4 };
        let tol = |e: (f64, f64, f64, f64)| (0.05 * e.2.max(e.3)).clamp(0.6, 3.0);
        // RANSAC (deterministic).
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ pass as u64);
        let mut best_model = None;
        let mut best_count = 0;
        let mut sample = Vec::with_capacity(minimal);
        for _ in 0..80 {
            sample.clear();
            while sample.len() < minimal {
                let p = pts[rng.random_range(0..pts.len())];
                if !sample.contains(&p) {
                    sample.push(p);
                }
            }
            let Some(m) = fit_ellipse(&sample, fixed) else {
                continue;
            };
            let ratio = m.2 / m.3;
            if !(0.6..1.8).contains(&ratio) || m.2.is_nan() || m.2 <= 1.0 {
                continue;
            }
            let t = tol(m);
            let count = pts.iter().filter(|p| residual(m, **p) < t).count();
            if count > best_count {
                best_count = count;
                best_model = Some(m);
            }
        }
        let mut model = best_model?;
        let mut inliers: Vec<(f64, f64)> = Vec::new();
        for _ in 0..3 {
            let t = tol(model);
            inliers = pts
                .iter()
                .copied()
                .filter(|p| residual(model, *p) < t)
                .collect();
            model = fit_ellipse(&inliers, fixed)?;
        }
        let t = tol(model);
        inliers.retain(|p| residual(model, *p) < t);
        let mut sectors = [false; 16];
        for p in &inliers {
            let a = ((p.1 - model.1) / model.3).atan2((p.0 - model.0) / model.2);
            let k = (((a + std::f64::consts::PI) / std::f64::consts::TAU * 16.0) as usize).min(15);
            sectors[k] = true;
        }
        let rms = (inliers
            .iter()
            .map(|p| residual(model, *p).powi(2))
            .sum::<f64>()
            / inliers.len().max(1) as f64)
            .sqrt();
        let fit = BallFit {
            uc: model.0,
            vc: model.1,
            ru: model.2,
            rv: model.3,
            inlier_fraction: inliers.len() as f64 / valid as f64,
            coverage: sectors.iter().filter(|s| **s).count() as f64 / 16.0,
            center_sigma_px: center_sigma(rms, inliers.len()),
        };
        (uc, vc, ru, rv) = (fit.uc, fit.vc, fit.ru, fit.rv);
        partial = partial || fit.coverage < 0.8 || fit.inlier_fraction < 0.8;
        best = Some(fit);
    }
    best
}

/// The body's top surface below a ball.
pub(crate) fn find_surface(
    view: &View,
    target: &Target,
    ball: (f64, f64, f64, f64),
) -> Option<Surface> {
    let (uc, vc, ru, rv) = ball;
    let k = (target.l_m - target.ball_radius()) / target.ball_radius();
    let expected = vc + k * rv;
    let (w, h) = (view.w as isize, view.h as isize);
    // Columns beside the stick, within the body.
    let inner = 0.35 * ru + 1.5;
    let outer = (1.25 * ru).max(inner + 2.0);
    let cols: Vec<usize> = (((uc - outer).ceil() as isize).max(0)
        ..=((uc + outer).floor() as isize).min(w - 1))
        .filter(|&u| (u as f64 - uc).abs() >= inner)
        .map(|u| u as usize)
        .collect();
    if cols.len() < 2 {
        return None;
    }
    let v_lo = (vc + 0.6 * k * rv).max(vc + rv + 2.0);
    let v_hi = vc + 1.45 * k * rv + 3.0;
    let depth = (0.3 * k * rv).max(3.0);
    let gap = 1.0 + 0.05 * rv;
    let row_lo = ((v_lo - depth - gap).floor() as isize).max(0);
    let row_hi = ((v_hi + depth + gap).ceil() as isize).min(h - 1);
    if row_hi - row_lo < 6 || expected > (h - 1) as f64 {
        return None;
    }
    let rows: Vec<f64> = (row_lo..=row_hi)
        .map(|v| {
            cols.iter()
                .map(|&u| view.luminance(u, v as usize) as f64)
                .sum::<f64>()
                / cols.len() as f64
        })
        .collect();
    let mut prefix = vec![0.0; rows.len() + 1];
    for (i, y) in rows.iter().enumerate() {
        prefix[i + 1] = prefix[i] + y;
    }
    let mean = |a: f64, b: f64| -> Option<f64> {
        let (a, b) = (
            (a - row_lo as f64).ceil().max(0.0) as usize,
            ((b - row_lo as f64).floor() as usize).min(rows.len() - 1),
        );
        (b >= a).then(|| (prefix[b + 1] - prefix[a]) / (b + 1 - a) as f64)
    };
    let mut best: Option<(f64, f64)> = None;
    let mut v = v_lo.ceil();
    while v <= v_hi.min((h - 1) as f64) {
        let above = mean(v - gap - depth, v - gap);
        let below = mean(v + gap, v + gap + depth);
        if let (Some(a), Some(b)) = (above, below)
            && a > 1e-5
        {
            let ratio = b / a;
            if best.is_none_or(|(_, r)| ratio < r) {
                best = Some((v, ratio));
            }
        }
        v += 1.0;
    }
    let (v0, ratio) = best?;
    let above = mean(v0 - gap - depth, v0 - gap)?;
    let below = mean(v0 + gap, v0 + gap + depth)?;
    // Darkness must hold across the band: most columns dark just below the edge.
    let probe = (v0 + gap + 0.5 * depth).round() as isize;
    if probe >= h {
        return None;
    }
    let dark_cols = cols
        .iter()
        .filter(|&&u| (view.luminance(u, probe as usize) as f64) < 0.5 * above)
        .count();
    if (dark_cols as f64) < 0.8 * cols.len() as f64 {
        return None;
    }
    // Sub-pixel: the 50 % crossing between both levels near v0.
    let thr = 0.5 * (above + below);
    let (s0, s1) = (
        ((v0 - gap - 2.0) as isize).max(row_lo),
        ((v0 + gap + 2.0) as isize).min(row_hi),
    );
    // Row centres at integers: with box-filtered pixels the 50 % level is reached exactly at
    // the edge, between the centres of rows v and v + 1.
    let crossing = |level: &dyn Fn(isize) -> f64| {
        (s0..s1).find_map(|v| {
            let (y0, y1) = (level(v), level(v + 1));
            (y0 >= thr && y1 < thr).then(|| v as f64 + (y0 - thr) / (y0 - y1))
        })
    };
    let edge = crossing(&|v| rows[(v - row_lo) as usize]).unwrap_or(v0);
    // Uncertainty: the spread of the same crossing column by column (texture, noise, a tilted
    // edge), over √n; at least a twentieth of a pixel.
    let mut per_col: Vec<f64> = cols
        .iter()
        .filter_map(|&u| crossing(&|v| view.luminance(u, v as usize) as f64))
        .collect();
    let sigma = if per_col.len() >= 3 {
        per_col.sort_by(f64::total_cmp);
        let med = per_col[per_col.len() / 2];
        let mut dev: Vec<f64> = per_col.iter().map(|x| (x - med).abs()).collect();
        dev.sort_by(f64::total_cmp);
        1.4826 * dev[dev.len() / 2] / (per_col.len() as f64).sqrt()
    } else {
        0.5
    };
    Some(Surface {
        row: edge,
        ratio,
        body_luminance: below,
        sigma_px: sigma.max(0.05),
    })
}

/// The body's top surface found below a ball.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Surface {
    /// Image row of the top surface's edge, px.
    pub row: f64,
    /// Mean luminance below the edge over that above.
    pub ratio: f64,
    /// Mean luminance of the body just below the edge.
    pub body_luminance: f64,
    /// Standard deviation of `row`, px.
    pub sigma_px: f64,
}

/// Median greenness `G − (R+B)/2` and luminance (linear light) inside 0.6 of a fitted ball.
pub(crate) fn ball_colour(view: &View, fit: &BallFit) -> (f64, f64) {
    let mut g = Vec::new();
    let mut y = Vec::new();
    let n = 9;
    for j in 0..n {
        for i in 0..n {
            let (x, z) = (
                2.0 * i as f64 / (n - 1) as f64 - 1.0,
                2.0 * j as f64 / (n - 1) as f64 - 1.0,
            );
            if x * x + z * z > 1.0 {
                continue;
            }
            let (u, v) = (fit.uc + 0.6 * x * fit.ru, fit.vc + 0.6 * z * fit.rv);
            if u < 0.0 || v < 0.0 || u > (view.w - 1) as f64 || v > (view.h - 1) as f64 {
                continue;
            }
            let (u, v) = (u.round() as usize, v.round() as usize);
            g.push(view.green(u, v) as f64);
            y.push(view.luminance(u, v) as f64);
        }
    }
    if g.is_empty() {
        return (0.0, 0.0);
    }
    g.sort_by(f64::total_cmp);
    y.sort_by(f64::total_cmp);
    (g[g.len() / 2], y[y.len() / 2])
}

/// The scores that make up a candidate's confidence, each in [0, 1].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scores {
    /// Edge points on the ellipse.
    pub shape: f64,
    /// Outline covered.
    pub arc: f64,
    /// Aspect `r_u/r_v` near the camera's `f_x/f_y`.
    pub aspect: f64,
    /// Body darker than the background above it.
    pub body: f64,
    /// Body darker than the ball.
    pub contrast: f64,
    /// Ball chroma: greenness over luminance.
    pub chroma: f64,
}

impl Scores {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        inlier_fraction: f64,
        coverage: f64,
        aspect_ratio: f64,
        expected_aspect: f64,
        body_ratio: f64,
        body_to_ball: f64,
        chroma: f64,
        min_chroma: f64,
    ) -> Self {
        let c = |x: f64| x.clamp(0.0, 1.0);
        Self {
            shape: c((inlier_fraction - 0.35) / 0.35),
            arc: c((coverage - 0.3) / 0.35),
            aspect: c(1.0 - ((aspect_ratio / expected_aspect).ln().abs() - 0.12) / 0.15),
            body: c((0.5 - body_ratio) / 0.25),
            contrast: c((0.4 - body_to_ball) / 0.2),
            chroma: c((chroma - 0.5 * min_chroma) / (0.5 * min_chroma)),
        }
    }

    pub(crate) fn confidence(&self) -> f64 {
        self.shape * self.arc * self.aspect * self.body * self.contrast * self.chroma
    }
}

/// The pure-Rust backend.
#[derive(Debug, Clone)]
pub struct RustDetector {
    setup: Setup,
}

/// What every backend holds: the validated configuration, its camera and the sRGB table.
#[derive(Debug, Clone)]
pub(crate) struct Setup {
    pub config: VisionConfig,
    pub camera: Camera,
    pub lut: [f32; 256],
}

impl Setup {
    pub(crate) fn new(config: &VisionConfig) -> Result<Self, VisionError> {
        config.validate()?;
        Ok(Self {
            config: *config,
            camera: config.camera.camera()?,
            lut: srgb_lut(),
        })
    }
}

impl RustDetector {
    /// A detector for a configuration.
    pub fn new(config: &VisionConfig) -> Result<Self, VisionError> {
        Ok(Self {
            setup: Setup::new(config)?,
        })
    }

    fn candidates(&self, frame: &RgbImage) -> Vec<Candidate> {
        blobs(
            frame,
            &self.setup.config.color,
            (&self.setup.lut, 0.5 * self.setup.config.detector.min_chroma),
            2,
            self.setup.config.detector.min_radius_px,
            self.setup.config.detector.max_radius_px,
        )
    }
}

/// Connected components of the colour mask sampled every `step` pixels.
fn blobs(
    frame: &RgbImage,
    mask: &ColorMask,
    (lut, min_chroma): (&[f32; 256], f64),
    step: usize,
    min_r: f64,
    max_r: f64,
) -> Vec<Candidate> {
    let (w, h) = (frame.width() as usize, frame.height() as usize);
    let raw = frame.as_raw();
    let (dw, dh) = (w.div_ceil(step), h.div_ceil(step));
    // Runs per decimated row, labelled with union-find.
    let mut runs: Vec<(usize, usize, usize, usize)> = Vec::new(); // (row, start, end_excl, label)
    let mut parent: Vec<usize> = Vec::new();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut prev_row: (usize, usize) = (0, 0);
    // The mask of each step × step block's mean colour: averaging halves sensor noise, which
    // otherwise gives dark grey pixels random hues and saturations above Appendix C's 25/256.
    let mut row_mask = vec![false; dw];
    let n = (step * step) as u32;
    for dy in 0..dh {
        let v0 = dy * step;
        for (du, m) in row_mask.iter_mut().enumerate() {
            let u0 = du * step;
            let (mut r, mut g, mut b, mut k) = (0u32, 0u32, 0u32, 0u32);
            for v in v0..(v0 + step).min(h) {
                let row = &raw[3 * (v * w + u0)..3 * (v * w + (u0 + step).min(w))];
                for px in row.chunks_exact(3) {
                    r += px[0] as u32;
                    g += px[1] as u32;
                    b += px[2] as u32;
                    k += 1;
                }
            }
            let k = if k == n { n } else { k.max(1) };
            let (r, g, b) = ((r / k) as u8, (g / k) as u8, (b / k) as u8);
            // Besides the hue band, a chroma floor in linear light: warm greys (hue ≈ 64°,
            // saturation ≈ 0.12, inside Appendix C's band) are not green.
            let (lr, lg, lb) = (lut[r as usize], lut[g as usize], lut[b as usize]);
            *m = g > r
                && g > b
                && mask.contains(r, g, b)
                && f64::from(lg - 0.5 * (lr + lb)) >= min_chroma * f64::from(lg);
        }
        let row_start = runs.len();
        let mut du = 0;
        while du < dw {
            if row_mask[du] {
                let s = du;
                while du < dw && row_mask[du] {
                    du += 1;
                }
                let label = parent.len();
                parent.push(label);
                for &(_, ps, pe, pl) in &runs[prev_row.0..prev_row.1] {
                    if ps < du && s < pe {
                        let (a, b) = (find(&mut parent, pl), find(&mut parent, label));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
                runs.push((dy, s, du, label));
            } else {
                du += 1;
            }
        }
        prev_row = (row_start, runs.len());
    }
    // Moments per root.
    #[derive(Default, Clone, Copy)]
    struct M {
        n: f64,
        su: f64,
        sv: f64,
        u0: usize,
        u1: usize,
        v0: usize,
        v1: usize,
    }
    let mut moments: std::collections::HashMap<usize, M> = std::collections::HashMap::new();
    for &(dy, s, e, l) in &runs {
        let root = find(&mut parent, l);
        let m = moments.entry(root).or_insert(M {
            u0: usize::MAX,
            v0: usize::MAX,
            ..M::default()
        });
        let len = (e - s) as f64;
        m.n += len;
        m.su += len * (s + e - 1) as f64 / 2.0;
        m.sv += len * dy as f64;
        m.u0 = m.u0.min(s);
        m.u1 = m.u1.max(e - 1);
        m.v0 = m.v0.min(dy);
        m.v1 = m.v1.max(dy);
    }
    let st = step as f64;
    let mut out: Vec<(f64, Candidate)> = moments
        .values()
        .filter_map(|m| {
            let area = m.n * st * st;
            let half_w = ((m.u1 - m.u0 + 1) as f64) * st / 2.0;
            let half_h = ((m.v1 - m.v0 + 1) as f64) * st / 2.0;
            let r = (area / std::f64::consts::PI)
                .sqrt()
                .max(half_w.max(half_h) * 0.8);
            // Compact blobs only: a disc fills π/4 of its box, a half disc as much; speckle
            // and thin strokes much less.
            let fill = m.n / (((m.u1 - m.u0 + 1) * (m.v1 - m.v0 + 1)) as f64);
            let elongation = half_w.max(half_h) / half_w.min(half_h);
            (m.n >= 3.0
                && fill >= 0.45
                && elongation <= 3.0
                && r >= min_r * 0.7
                && r <= max_r * 1.3)
                .then(|| {
                    (
                        area,
                        Candidate {
                            uc: m.su / m.n * st,
                            vc: m.sv / m.n * st,
                            r,
                        },
                    )
                })
        })
        .collect();
    out.sort_by(|a, b| b.0.total_cmp(&a.0));
    out.truncate(40);
    out.into_iter().map(|(_, c)| c).collect()
}

/// Balls smaller than this radius (px) are refined by the blur-aware model fit.
const SMALL_BALL_PX: f64 = 8.0;

/// Shared verification of ball fits: body search, confidence, best candidate.
pub(crate) fn verify(
    view: &View,
    config: &VisionConfig,
    camera: &Camera,
    fits: impl IntoIterator<Item = BallFit>,
) -> Result<Detection, VisionError> {
    let mut best: Option<Detection> = None;
    let mut reasons = Vec::new();
    for mut fit in fits {
        if fit.ru.max(fit.rv) < SMALL_BALL_PX
            && let Some(m) = crate::ball_model::fit(
                view,
                (fit.uc, fit.vc, fit.ru, fit.rv),
                predicted_aspect(camera, fit.uc, fit.vc),
            )
        {
            (fit.uc, fit.vc, fit.ru, fit.rv) = (m.uc, m.vc, m.ru, m.rv);
            // The model's formal σ does not see its own misfit: never below the edge fit's.
            fit.center_sigma_px = fit.center_sigma_px.max(m.sigma_u_px.max(m.sigma_v_px));
        }
        let r = fit.ru.max(fit.rv);
        if r < config.detector.min_radius_px || r > config.detector.max_radius_px {
            reasons.push(format!("ball radius {r:.1} px out of range"));
            continue;
        }
        let Some(surface) = find_surface(view, &config.target, (fit.uc, fit.vc, fit.ru, fit.rv))
        else {
            reasons.push(format!(
                "no dark body below the green blob at ({:.0}, {:.0})",
                fit.uc, fit.vc
            ));
            continue;
        };
        let (green, lum) = ball_colour(view, &fit);
        let scores = Scores::new(
            fit.inlier_fraction,
            fit.coverage,
            fit.ru / fit.rv,
            predicted_aspect(camera, fit.uc, fit.vc),
            surface.ratio,
            surface.body_luminance / lum.max(1e-6),
            green / lum.max(1e-6),
            config.detector.min_chroma,
        );
        let conf = scores.confidence();
        if conf < config.detector.min_confidence {
            reasons.push(format!(
                "blob at ({:.0}, {:.0}) has confidence {conf:.2} (shape {:.2}, arc {:.2}, aspect {:.2}, body {:.2}, contrast {:.2}, chroma {:.2})",
                fit.uc, fit.vc, scores.shape, scores.arc, scores.aspect, scores.body, scores.contrast, scores.chroma
            ));
            continue;
        }
        let d = Detection {
            features: Features {
                center_u: fit.uc,
                center_v: fit.vc,
                radius_u: fit.ru,
                radius_v: fit.rv,
                surface_v: surface.row,
            },
            sigma: FeatureSigma {
                center_px: fit.center_sigma_px,
                surface_px: surface.sigma_px,
            },
            confidence: conf,
            inlier_fraction: fit.inlier_fraction,
            arc_coverage: fit.coverage,
            body_ratio: surface.ratio,
        };
        if best.is_none_or(|b| conf > b.confidence) {
            best = Some(d);
        }
    }
    best.ok_or_else(|| VisionError::NotFound {
        reasons: reasons.into_iter().take(12).collect(),
    })
}

impl Detector for RustDetector {
    fn name(&self) -> &'static str {
        "rust"
    }

    fn detect(&self, frame: &RgbImage) -> Result<Detection, VisionError> {
        let view = View::new(frame, &self.setup.lut);
        let fits: Vec<BallFit> = self
            .candidates(frame)
            .into_iter()
            .enumerate()
            .filter_map(|(i, c)| refine_ball(&view, c, &self.setup.camera, i as u64))
            .collect();
        verify(&view, &self.setup.config, &self.setup.camera, fits)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_fit_recovers_parameters() {
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let a = k as f64 * 0.157;
                (300.0 + 21.0 * a.cos(), 200.0 + 19.0 * a.sin())
            })
            .collect();
        let (u, v, ru, rv) = fit_ellipse(&pts, None).unwrap();
        assert!((u - 300.0).abs() < 1e-9 && (v - 200.0).abs() < 1e-9);
        assert!((ru - 21.0).abs() < 1e-9 && (rv - 19.0).abs() < 1e-9);
        let (u, v, ru, rv) = fit_ellipse(&pts[..10], Some(21.0 / 19.0)).unwrap();
        assert!(
            (u - 300.0).abs() < 1e-9
                && (v - 200.0).abs() < 1e-9
                && (ru - 21.0).abs() < 1e-9
                && (rv - 19.0).abs() < 1e-9
        );
    }
}
