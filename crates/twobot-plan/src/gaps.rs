//! Narrow gaps between keep-out sets, found from their geometry rather than from a grid: the
//! initialisation's grid keeps a margin and has 0.2 m cells, so a gap of a few centimetres —
//! between the stationary robot's ε disc and an ellipse, between two ellipses, between an
//! obstacle and a wall or the visibility ring — is closed on it, and the way through it would
//! never be tried.
//!
//! Every keep-out set is convex (the ε disc, each ellipse and rectangle grown by ε, eqs. 59-61);
//! the other sides are the x walls (ε inside), the y bounds and the ring `r = r_max`. The gap
//! between two sets is the distance between their boundaries, found on a sampled
//! parametrisation refined twice around the best pair; it counts when its midpoint is free
//! (two overlapping or nested sets have none) and it is narrower than [`NARROW_M`].

use crate::scenario::Scenario;

/// Gaps at least this wide are left to the grid (a 0.2 m cell and a 0.15 m margin each side
/// leave such a gap open on it).
pub(crate) const NARROW_M: f64 = 0.8;

/// Boundary samples of a set in the coarse search.
const SAMPLES: usize = 96;

/// A narrow free passage between two sides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Gap {
    /// The midpoint of the two closest points, m.
    pub mid: [f64; 2],
    /// The direction through the gap (unit, perpendicular to the line of the closest points).
    pub through: [f64; 2],
    /// The distance between the sides, m.
    pub width_m: f64,
}

/// A convex keep-out set, by its boundary's parametrisation over `t ∈ [0, 1)`.
#[derive(Debug, Clone, Copy)]
enum Set {
    /// Centre, semi-axes (grown by ε), axis direction `(cos ρ, sin ρ)`.
    Ellipse([f64; 2], [f64; 2], [f64; 2]),
    /// Centre and half sizes (grown by ε), axis-aligned.
    Box([f64; 2], [f64; 2]),
}

impl Set {
    fn at(&self, t: f64) -> [f64; 2] {
        match *self {
            Set::Ellipse(c, [a, b], [cr, sr]) => {
                let (s, co) = (std::f64::consts::TAU * t).sin_cos();
                let (u, w) = (a * co, b * s);
                // u along (cos ρ, sin ρ), w along (sin ρ, −cos ρ) (eq. 60 as `ellipse_level`).
                [c[0] + u * cr + w * sr, c[1] + u * sr - w * cr]
            }
            Set::Box(c, [p, q]) => {
                let per = 4.0 * (p + q);
                let mut d = t.rem_euclid(1.0) * per;
                let legs = [
                    (2.0 * p, [c[0] - p, c[1] - q], [1.0, 0.0]),
                    (2.0 * q, [c[0] + p, c[1] - q], [0.0, 1.0]),
                    (2.0 * p, [c[0] + p, c[1] + q], [-1.0, 0.0]),
                    (2.0 * q, [c[0] - p, c[1] + q], [0.0, -1.0]),
                ];
                for (len, o, dir) in legs {
                    if d <= len {
                        return [o[0] + d * dir[0], o[1] + d * dir[1]];
                    }
                    d -= len;
                }
                [c[0] - p, c[1] - q]
            }
        }
    }

    /// The support function: the largest `p · n` over the set.
    fn support(&self, n: [f64; 2]) -> f64 {
        match *self {
            Set::Ellipse(c, [a, b], [cr, sr]) => {
                let (nu, nw) = (n[0] * cr + n[1] * sr, n[0] * sr - n[1] * cr);
                c[0] * n[0] + c[1] * n[1] + (a * nu).hypot(b * nw)
            }
            Set::Box(c, [p, q]) => c[0] * n[0] + c[1] * n[1] + p * n[0].abs() + q * n[1].abs(),
        }
    }

    /// A circle around the set (centre, radius).
    fn bound(&self) -> ([f64; 2], f64) {
        match *self {
            Set::Ellipse(c, [a, b], _) => (c, a.max(b)),
            Set::Box(c, [p, q]) => (c, p.hypot(q)),
        }
    }
}

/// An open side: where the free region ends other than at a convex set.
#[derive(Debug, Clone, Copy)]
enum Side {
    /// `x ≥ v` (`lower`) or `x ≤ v`.
    X(f64, bool),
    /// `y ≥ v` (`lower`) or `y ≤ v`.
    Y(f64, bool),
    /// Within `r` of the centre.
    Ring([f64; 2], f64),
}

impl Side {
    /// The free distance of `p` from the side and the side's point nearest `p`.
    fn from(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        match *self {
            Side::X(v, lower) => ((p[0] - v) * if lower { 1.0 } else { -1.0 }, [v, p[1]]),
            Side::Y(v, lower) => ((p[1] - v) * if lower { 1.0 } else { -1.0 }, [p[0], v]),
            Side::Ring(c, r) => {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                let d = dx.hypot(dy).max(1e-12);
                (r - d, [c[0] + r * dx / d, c[1] + r * dy / d])
            }
        }
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The parameter minimising `f` on the sampled circle of parameters, refined twice around the
/// best sample.
fn argmin_param(f: impl Fn(f64) -> f64) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    for i in 0..SAMPLES {
        let t = i as f64 / SAMPLES as f64;
        let v = f(t);
        if v < best.0 {
            best = (v, t);
        }
    }
    let mut half = 1.5 / SAMPLES as f64;
    for _ in 0..2 {
        let centre = best.1;
        for i in 0..=24 {
            let t = centre - half + 2.0 * half * i as f64 / 24.0;
            let v = f(t);
            if v < best.0 {
                best = (v, t);
            }
        }
        half /= 8.0;
    }
    best.1
}

/// The closest points of two convex sets' boundaries (alternating minimisation from the best
/// coarse pair).
fn closest(a: &Set, b: &Set) -> ([f64; 2], [f64; 2]) {
    let mut best = (f64::INFINITY, 0.0, 0.0);
    for i in 0..SAMPLES {
        let pa = a.at(i as f64 / SAMPLES as f64);
        for j in 0..SAMPLES {
            let d = dist(pa, b.at(j as f64 / SAMPLES as f64));
            if d < best.0 {
                best = (d, i as f64 / SAMPLES as f64, j as f64 / SAMPLES as f64);
            }
        }
    }
    let (mut ta, mut tb) = (best.1, best.2);
    for _ in 0..3 {
        let pb = b.at(tb);
        ta = argmin_param(|t| dist(a.at(t), pb));
        let pa = a.at(ta);
        tb = argmin_param(|t| dist(pa, b.at(t)));
    }
    (a.at(ta), b.at(tb))
}

/// The gap between the points `pa` and `pb` when it is narrow, with a free midpoint.
fn gap(s: &Scenario, pa: [f64; 2], pb: [f64; 2]) -> Option<Gap> {
    let w = dist(pa, pb);
    let mid = [(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0];
    if !(w > 1e-6 && w < NARROW_M && s.min_margin(mid).0 > 0.0) {
        return None;
    }
    let n = [(pb[0] - pa[0]) / w, (pb[1] - pa[1]) / w];
    Some(Gap {
        mid,
        through: [-n[1], n[0]],
        width_m: w,
    })
}

/// Every narrow gap of the scenario's free region: between each pair of keep-out sets (the ε
/// disc, ellipses, rectangles) and between each set and each open side (walls, y bounds, ring).
pub(crate) fn narrow_gaps(s: &Scenario) -> Vec<Gap> {
    let e = s.eps;
    let mut sets = vec![Set::Ellipse(s.stationary, [e, e], [1.0, 0.0])];
    sets.extend(s.ellipses.iter().map(|o| {
        let (sr, cr) = o.rho.sin_cos();
        Set::Ellipse([o.cx, o.cy], [o.a + e, o.b + e], [cr, sr])
    }));
    sets.extend(
        s.rectangles
            .iter()
            .map(|r| Set::Box([r.cx, r.cy], [r.p + e, r.q + e])),
    );
    let sides = [
        Side::X(s.x_bounds[0] + e, true),
        Side::X(s.x_bounds[1] - e, false),
        Side::Y(s.y_bounds[0], true),
        Side::Y(s.y_bounds[1], false),
        Side::Ring(s.stationary, s.r_max),
    ];
    // Only sets that reach into the ring matter.
    let (ring_c, ring_r) = (s.stationary, s.r_max);
    let near: Vec<&Set> = sets
        .iter()
        .filter(|st| {
            let (c, r) = st.bound();
            dist(c, ring_c) < ring_r + r
        })
        .collect();
    let mut out = Vec::new();
    for (i, a) in near.iter().enumerate() {
        for b in &near[i + 1..] {
            let ((ca, ra), (cb, rb)) = (a.bound(), b.bound());
            if dist(ca, cb) - ra - rb >= NARROW_M {
                continue;
            }
            let (pa, pb) = closest(a, b);
            // Disjoint sets only: along the line of the closest points the sets are separated
            // by the gap (support functions); overlapping ones are not, whatever the samples.
            let w = dist(pa, pb);
            if w > 0.0 {
                let n = [(pb[0] - pa[0]) / w, (pb[1] - pa[1]) / w];
                let separation = -(a.support(n) + b.support([-n[0], -n[1]]));
                if separation > 0.5 * w {
                    out.extend(gap(s, pa, pb));
                }
            }
        }
        for side in &sides {
            let t = argmin_param(|t| side.from(a.at(t)).0);
            let pa = a.at(t);
            let (d, pb) = side.from(pa);
            if d > 0.0 {
                out.extend(gap(s, pa, pb));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Ellipse, Rectangle};

    fn scenario(ellipses: Vec<Ellipse>, rectangles: Vec<Rectangle>) -> Scenario {
        Scenario {
            start: [-3.5, -2.2, 0.0],
            v_max: 5.0,
            w_max: 22.5f64.to_radians(),
            stationary: [0.0, 0.0],
            r_max: 5.0,
            eps: 1.0,
            x_bounds: [-10.0, 10.0],
            y_bounds: [-10.0, 10.0],
            heading_bounds: None,
            target: [3.5, -0.6],
            ellipses,
            rectangles,
        }
    }

    /// An ellipse (semi-axes 1.5 × 0.5, grown by ε = 1 to 2.5 × 1.5) whose top lies 3 cm below
    /// the stationary robot's ε disc: one gap, at (0, −1.015), 3 cm wide, passing along x (the
    /// 0.97 m between the ellipse and the ring is wider than `NARROW_M`, left to the grid). A
    /// box 2 cm beside the disc and 2 cm from a wall: two gaps, placed by hand.
    #[test]
    fn gaps_between_disc_ellipse_box_and_wall_are_found_to_a_millimetre() {
        let s = scenario(
            vec![Ellipse {
                cx: 0.0,
                cy: -1.0 - 0.03 - 1.5,
                a: 1.5,
                b: 0.5,
                rho: 0.0,
            }],
            vec![],
        );
        let g = narrow_gaps(&s);
        assert_eq!(g.len(), 1, "{g:?}");
        assert!((g[0].width_m - 0.03).abs() < 1e-3, "{g:?}");
        assert!(dist(g[0].mid, [0.0, -1.015]) < 1e-3, "{g:?}");
        assert!(g[0].through[1].abs() < 1e-3);
        // A box (half sizes 0.5 × 0.5, grown to 1.5) 2 cm right of the disc; a wall 2 cm right
        // of the box: two gaps.
        let mut s = scenario(
            vec![],
            vec![Rectangle {
                cx: 1.0 + 0.02 + 1.5,
                cy: 0.0,
                p: 0.5,
                q: 0.5,
            }],
        );
        s.x_bounds[1] = 1.0 + 0.02 + 3.0 + 0.02 + 1.0;
        let mut g = narrow_gaps(&s);
        g.sort_by(|a, b| a.mid[0].total_cmp(&b.mid[0]));
        assert_eq!(g.len(), 2, "{g:?}");
        for (k, x) in [1.01, 4.03].into_iter().enumerate() {
            assert!((g[k].width_m - 0.02).abs() < 1e-3, "{g:?}");
            assert!((g[k].mid[0] - x).abs() < 1e-3, "{g:?}");
        }
        // Overlapping sets leave no gap.
        let s = scenario(
            vec![Ellipse {
                cx: 0.0,
                cy: -2.0,
                a: 1.5,
                b: 0.5,
                rho: 0.3,
            }],
            vec![],
        );
        assert!(narrow_gaps(&s).is_empty());
    }
}
