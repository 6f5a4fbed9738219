//! The sub-pixel ball stage: edge crossings along rays (each sample's colour projected between
//! the inside colour and the colour just beyond it), RANSAC and least-squares ellipses over
//! three passes.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::View;
use super::ellipse::{fit_ellipse, residual};
use super::view::greenness;
use crate::Camera;

/// A coarse ball candidate.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Candidate {
    pub uc: f64,
    pub vc: f64,
    pub r: f64,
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

/// The shortest distance beyond a sample at which its outside colour is read, px.
const LOOKAHEAD_MIN_PX: f64 = 2.0;
/// A colour within this distance of the inside colour (linear light) is no edge.
const MIN_STEP: f32 = 0.03;
/// A colour at least this fraction of the inside's chroma is still the ball.
const INSIDE_CHROMA: f32 = 0.75;
/// A sample this far off the line between the inside and outside colours (relative to their
/// distance) is no mix of them.
const OFF_LINE: f32 = 0.35;

/// One ray's samples and the colours read on it.
struct Ray {
    dx: f64,
    dy: f64,
    colours: Vec<[f32; 3]>,
    c_in: [f32; 3],
    width: Option<f64>,
}

/// The first inside-to-outside crossing of level one half at or after `start` that stays
/// outside for `run` samples: `level(j, i)` is sample `j`'s level judged as for a crossing
/// just before `i`. Returns the sample position of the crossing (fractional).
fn crossing(
    len: usize,
    start: usize,
    run: usize,
    level: impl Fn(usize, usize) -> f32,
) -> Option<f64> {
    let thr = 0.5;
    let i = (start + 1..len)
        .find(|&i| level(i - 1, i) >= thr && (i..(i + run).min(len)).all(|j| level(j, i) < thr))?;
    let (p0, p1) = (level(i - 1, i), level(i, i));
    Some((i - 1) as f64 + ((p0 - thr) / (p0 - p1)) as f64)
}

/// Edge crossings along rays from `(uc, vc)` about the nominal radii `(ru, rv)`, and the number
/// of rays that could hold one.
fn edge_points(
    view: &View,
    uc: f64,
    vc: f64,
    ru: f64,
    rv: f64,
    first: bool,
) -> (Vec<(f64, f64)>, usize) {
    let r = ru.max(rv);
    let n_rays = ((std::f64::consts::TAU * r / 1.5) as usize).clamp(24, 240);
    let (lo, hi) = if first { (0.35, 1.9) } else { (0.6, 1.45) };
    let step = 0.5f64.min(r / 8.0).max(0.2);
    let green = |c: &[f32; 3]| greenness(*c);
    let chroma = |c: &[f32; 3]| green(c) / c[0].max(c[1]).max(c[2]).max(1e-6);
    let idx = |s: f64, len: usize| (((s - lo * r) / step).round().max(0.0) as usize).min(len - 1);
    let s_of = |i: f64| lo * r + i * step;
    let start = |len| idx(if r >= 10.0 { 0.62 * r } else { 0.45 * r }, len);
    // The first crossing that stays outside for a tenth of the radius: a seam or highlight
    // inside the ball dips below the level and comes back at once; texture beyond the
    // silhouette may come back later.
    let run = ((0.1 * r / step).ceil() as usize).max(2);
    let median = |c: &[[f32; 3]]| -> [f32; 3] {
        std::array::from_fn(|k| {
            let mut v: Vec<f32> = c.iter().map(|x| x[k]).collect();
            v.sort_by(f32::total_cmp);
            v[v.len() / 2]
        })
    };
    let n = (((hi - lo) * r) / step).ceil() as usize + 1;
    let mut rays = Vec::with_capacity(n_rays);
    for k in 0..n_rays {
        let phi = std::f64::consts::TAU * (k as f64 + 0.5) / n_rays as f64;
        let (dx, dy) = (phi.cos() * ru / r, phi.sin() * rv / r);
        // Parametrise by s in units of r along the (elliptical) direction.
        let Some(colours) = (0..n)
            .map(|i| {
                let s = lo * r + i as f64 * step;
                view.rgb_at(uc + s * dx, vc + s * dy)
            })
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        if colours.len() < 4 {
            continue;
        }
        let len = colours.len();
        // Colours: inside just within the nominal edge (the greenest sample on a small ball),
        // outside just beyond it, each channel's median.
        let c_in = if r >= 10.0 {
            median(&colours[idx(0.62 * r, len)..=idx(0.85 * r, len)])
        } else {
            *colours[..=idx(0.75 * r, len)]
                .iter()
                .max_by(|a, b| green(a).total_cmp(&green(b)))
                .unwrap_or(&colours[0])
        };
        // Outside: the band just beyond the nominal edge. The first pass starts from a blob's
        // rough size, the later ones from a fit.
        let out_start = if first {
            1.22 * r
        } else {
            r + (0.08 * r).max(2.5)
        };
        let c_out =
            median(&colours[idx(out_start, len)..=idx(out_start + (0.12 * r).max(2.0), len)]);
        let d: [f32; 3] = std::array::from_fn(|k| c_in[k] - c_out[k]);
        let d2 = d.iter().map(|x| x * x).sum::<f32>();
        if d2 < 0.008 * 0.008 || chroma(&c_in) <= chroma(&c_out) || green(&c_in) <= 0.0 {
            continue;
        }
        // How wide the edge is (blur, a shaded limb): the 75 % to 25 % distance of the samples
        // projected on the segment between the two colours, about its first crossing.
        let mut width = None;
        let band = |j: usize| {
            (0..3)
                .map(|k| (colours[j][k] - c_out[k]) * d[k])
                .sum::<f32>()
                / d2
        };
        if let Some(x) = crossing(len, start(len), run, |j, _| band(j)) {
            let i = x as usize;
            let at = |j: usize, level: f32| {
                j as f64 + ((band(j) - level) / (band(j) - band(j + 1))) as f64
            };
            let above = (0..i.min(len - 1)).rev().find(|&j| band(j) >= 0.75);
            let below = (i..len - 1).find(|&j| band(j + 1) <= 0.25);
            if let (Some(above), Some(below)) = (above, below) {
                width = Some((at(below, 0.25) - at(above, 0.75)) * step);
            }
        }
        rays.push(Ray {
            dx,
            dy,
            colours,
            c_in,
            width,
        });
    }
    // The outside colour is read beyond the edge's width (the median over the rays: the blur
    // is the frame's).
    let mut widths: Vec<f64> = rays.iter().filter_map(|ray| ray.width).collect();
    widths.sort_by(f64::total_cmp);
    let width = widths.get(widths.len() / 2).copied().unwrap_or(0.0);
    let span = ((1.0 / step).ceil() as usize).max(1);
    let mut out = Vec::with_capacity(rays.len());
    for ray in &rays {
        let (colours, c_in) = (&ray.colours, ray.c_in);
        let len = colours.len();
        let ahead =
            ((LOOKAHEAD_MIN_PX.max(1.5 * ray.width.unwrap_or(width))) / step).round() as usize;
        // Beyond the edge may lie a third colour (a dark line, a checker square): each sample
        // is judged against the colour a little further out, the one an edge there would mix
        // with; a sample off the line between the inside and that colour is outside, one that
        // colour's chroma calls the ball is inside.
        // Per sample: the colour ahead, its step from the inside colour, and whether it is
        // still the ball (then no edge lies before it).
        let ahead_colour: Vec<([f32; 3], [f32; 3], f32, bool)> = (0..len)
            .map(|i| {
                let j0 = (i + ahead).min(len - 1);
                let j1 = (j0 + span).min(len);
                let m = (j1 - j0) as f32;
                let x: [f32; 3] =
                    std::array::from_fn(|k| colours[j0..j1].iter().map(|c| c[k]).sum::<f32>() / m);
                let e: [f32; 3] = std::array::from_fn(|k| c_in[k] - x[k]);
                let e2 = e.iter().map(|v| v * v).sum::<f32>();
                let ball = e2 < MIN_STEP * MIN_STEP || chroma(&x) >= INSIDE_CHROMA * chroma(&c_in);
                (x, e, e2, ball)
            })
            .collect();
        let mix = |c: &[f32; 3], &(x, e, e2, ball): &([f32; 3], [f32; 3], f32, bool)| -> f32 {
            if ball {
                return 1.0;
            }
            let t = (0..3).map(|k| (c[k] - x[k]) * e[k]).sum::<f32>() / e2;
            let perp2 = (0..3)
                .map(|k| (c[k] - x[k] - t * e[k]).powi(2))
                .sum::<f32>();
            if perp2 > OFF_LINE * OFF_LINE * e2 {
                0.0
            } else {
                t
            }
        };
        if let Some(x) = crossing(len, start(len), run, |j, i| {
            mix(&colours[j], &ahead_colour[i - 1])
        }) {
            let s = s_of(x);
            out.push((uc + s * ray.dx, vc + s * ray.dy));
        }
    }
    (out, rays.len())
}

/// The aspect `r_u/r_v` of a ball's image centred at `(u, v)` (bearing `α`, elevation `e` in
/// the column's vertical plane), to first order in its angular size: `(f_x/f_y) cos e / cos α`.
/// The vertical planes tangent to a ball of radius `r` at horizontal distance `R` lie at
/// bearings `α ± r/R`, `r/R · f_x sec²α` apart; in the vertical plane through its centre the
/// tangent rays lie at elevations `e ± r cos e / R` (the ball is `R / cos e` away), and a row is
/// `c_y + f_y tan(el) / cos α`, so they are `r cos e / R · f_y sec²e / cos α` apart.
pub(crate) fn predicted_aspect(camera: &Camera, u: f64, v: f64) -> f64 {
    let alpha = camera.bearing_of_column(u);
    let e = ((v - camera.cy) * alpha.cos() / camera.fy).atan();
    camera.fx / camera.fy * e.cos() / alpha.cos()
}

/// Sub-pixel ball fit from a coarse candidate: three passes of ray edges and a RANSAC ellipse,
/// each from the last fit; the aspect fixed from the camera once the ball looks occluded, cut
/// off or small.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Target;
    use crate::synth::ideal_features;

    /// Against the exact tangent planes and rays of `synth::ideal_features` (an independent
    /// computation of the silhouette), over the frame: off-axis in both directions, near and far.
    #[test]
    fn predicted_aspect_matches_the_exact_silhouette() {
        let camera = Camera::thesis();
        let target = Target::default();
        let mut worst: f64 = 0.0;
        for range_m in [0.5, 1.0, 3.0, 11.0] {
            for bearing_deg in [-18.0, -9.0, 0.0, 9.0, 18.0] {
                for height_m in [-0.4, -0.1, 0.0, 0.1, 0.4] {
                    let f = ideal_features(
                        &camera,
                        &target,
                        range_m,
                        f64::to_radians(bearing_deg),
                        height_m * range_m,
                    );
                    let truth = f.radius_u / f.radius_v;
                    let predicted = predicted_aspect(&camera, f.center_u, f.center_v);
                    worst = worst.max((predicted / truth - 1.0).abs());
                }
            }
        }
        // First order in the ball's angular size: at 0.5 m (3.6°) within a few 1e-4.
        assert!(worst < 1e-3, "worst relative error {worst}");
    }
}
