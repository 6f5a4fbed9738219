//! Where each segment comes closest to violating each position row: the point whose row keeps
//! the whole segment clear, not just its ends (the gradient there, at fixed τ*, is the
//! gradient of the minimum by the envelope theorem).

use crate::Constraint;
use crate::hermite;
use crate::scenario::Rectangle;
use crate::transcription::Transcription;

/// Samples per segment of the search (at τ = 0, 1/9, …, 1).
pub(crate) const SAMPLES: usize = 9;

/// How near activity (row value at some sample) a convex obstacle's row must come for its
/// midpoint row (see [`Closest::Midpoint`]).
const MIDPOINT_NEAR: f64 = 0.02;

/// The closest point of one segment to one position row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Closest {
    /// At fraction τ ∈ [0, 1] of the segment. At a node (0 or 1) the node's own row carries it
    /// and the segment's row is left out.
    At(f64),
    /// A convex obstacle's contact at a node, held at the segment's midpoint: along a contact
    /// arc the row is nearly flat over the segment, and its minimum jumps between a node and
    /// the interior from one iterate to the next, so a row the QP never saw would be violated
    /// after the step.
    Midpoint,
    /// A rectangle's corner crossing (eq. 61's kink), found at τ_c and followed to the
    /// current trajectory when the row is evaluated.
    Crossing(f64),
}

impl Transcription<'_> {
    /// For every segment and position row, the closest point: sampled at ninths, refined by a
    /// parabola through the best sample and its neighbours; near activity, smooth rows by
    /// Newton's method (a best sample at a node checked for a dip between it and the next
    /// sample, [`Transcription::edge_minimum`]) and rectangles at their corner crossing.
    pub fn closest_points(&self, z: &[f64]) -> Vec<Closest> {
        let stride = self.row_count();
        let mut out = Vec::with_capacity(self.l.n * stride);
        let mut vals = vec![[0.0f64; SAMPLES + 1]; stride];
        let at = |i: usize| i as f64 / SAMPLES as f64;
        for k in 0..self.l.n {
            for i in 0..=SAMPLES {
                let p = hermite::position(&self.l, z, k, at(i));
                for (j, v) in vals.iter_mut().enumerate() {
                    v[i] = self.row_value(self.row(j), p).0;
                }
            }
            for (j, v) in vals.iter().enumerate() {
                let c = self.row(j);
                let best = (0..=SAMPLES)
                    .min_by(|&a, &b| v[a].total_cmp(&v[b]))
                    .unwrap_or(0);
                let mut tau = at(best);
                if best > 0 && best < SAMPLES {
                    let (a, b, cc) = (v[best - 1], v[best], v[best + 1]);
                    let den = a - 2.0 * b + cc;
                    if den > 0.0 {
                        tau += 0.5 * (a - cc) / den / SAMPLES as f64;
                    }
                }
                let mut tau = tau.clamp(0.0, 1.0);
                let mut crossing = None;
                if v.iter().any(|&x| x < 1.0) {
                    match c {
                        Constraint::Rectangle(r) => {
                            let r = &self.s.rectangles[r];
                            for (lo, hi) in [
                                (best.saturating_sub(1), best),
                                (best, (best + 1).min(SAMPLES)),
                            ] {
                                if lo == hi {
                                    continue;
                                }
                                let bound = crossing.map_or(v[best] + 1e-12, |f: (f64, f64)| f.1);
                                if let Some(found) =
                                    self.bracket_crossing(z, k, r, (at(lo), at(hi)), bound)
                                {
                                    crossing = Some(found);
                                }
                            }
                        }
                        _ if tau > 0.0 && tau < 1.0 => tau = self.refine_tau(z, k, c, tau, 3),
                        _ => tau = self.edge_minimum(z, k, c, tau, v[best]),
                    }
                }
                out.push(match crossing {
                    Some((tc, _)) => Closest::Crossing(tc),
                    None if self.midpoints
                        && (tau == 0.0 || tau == 1.0)
                        && c.is_contact()
                        && v.iter().any(|&x| x < MIDPOINT_NEAR) =>
                    {
                        Closest::Midpoint
                    }
                    None => Closest::At(tau),
                });
            }
        }
        out
    }

    /// Where segment `k` passes rectangle `r`'s corner, `max(U(τ), W(τ))` of eq. 61 is smallest
    /// at a kink, the crossing `U = W` on the corner's diagonal. Held at a fixed τ, that row
    /// would take one face's gradient and flip faces from one iterate to the next; instead its
    /// value is taken at the crossing `τ_c(z)` itself, `h(z) = U(τ_c(z), z)`, which is smooth
    /// (implicit function theorem) with gradient `β ∇U + α ∇W`, `α = U'/(U' − W')`,
    /// `β = −W'/(U' − W')` (primes: ∂/∂τ). From `tau0`, Newton's method on `U − W = 0`
    /// (τ-derivatives by central differences). Returns `(τ_c, value, position gradient)`, or
    /// `None` when the crossing is lost or is not a minimum of the max (then `α ∉ [0, 1]`).
    pub fn rectangle_crossing(
        &self,
        z: &[f64],
        k: usize,
        r: &Rectangle,
        tau0: f64,
    ) -> Option<(f64, f64, [f64; 2])> {
        const D: f64 = 1e-6;
        let faces = |t: f64| self.rectangle_faces(r, hermite::position(&self.l, z, k, t));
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

    /// The crossing of segment `k` with rectangle `r`'s corner diagonal inside the sample
    /// bracket `[lo, hi]` (where the larger face changes), if it is a minimum of the max and
    /// lower than `value`: `(τ_c, value there)`.
    fn bracket_crossing(
        &self,
        z: &[f64],
        k: usize,
        r: &Rectangle,
        (lo, hi): (f64, f64),
        value: f64,
    ) -> Option<(f64, f64)> {
        let diff = |t: f64| {
            let [u, w] = self.rectangle_faces(r, hermite::position(&self.l, z, k, t));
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
        let (tau, v, _) = self.rectangle_crossing(z, k, r, 0.5 * (a + b))?;
        (v < value).then_some((tau, v))
    }

    /// The minimum of smooth row `c` on segment `k` when its best sample is the node at `tau`
    /// (0 or 1, value `at_node`): the row can still dip between that node and the next sample,
    /// a ninth of the segment away, where no sample sees it (and a row the QP never sees is
    /// violated after every step, however small). If it falls from the node inwards, the
    /// interior minimum is found by Newton's method from half-way to the next sample and taken
    /// when it is lower than the node's value.
    fn edge_minimum(&self, z: &[f64], k: usize, c: Constraint, tau: f64, at_node: f64) -> f64 {
        const D: f64 = 1e-4;
        let g = |t: f64| self.row_at(z, k, c, t);
        let inward = if tau == 0.0 { D } else { 1.0 - D };
        if g(inward) >= at_node {
            return tau;
        }
        let half = 0.5 / SAMPLES as f64;
        let start = if tau == 0.0 { half } else { 1.0 - half };
        let t = self.refine_tau(z, k, c, start, 6);
        if t > 0.0 && t < 1.0 && g(t) < at_node {
            t
        } else {
            tau
        }
    }

    /// Newton's method on `∂g_c(p(τ))/∂τ = 0` from `tau` (derivatives in τ by central
    /// differences), `iterations` steps; stays inside `[0, 1]`. Used for the closest points of
    /// the smooth rows: at the base point to locate the minimum accurately, and inside the
    /// Hessian's finite differences so that τ* follows the perturbed trajectory — the
    /// minimum's curvature then includes the envelope term `−g_zτ g_ττ⁻¹ g_τz` that a fixed τ*
    /// would miss.
    pub fn refine_tau(
        &self,
        z: &[f64],
        k: usize,
        c: Constraint,
        mut tau: f64,
        iterations: usize,
    ) -> f64 {
        const D: f64 = 1e-4;
        let g = |t: f64| self.row_at(z, k, c, t);
        for _ in 0..iterations {
            let (a, b, cc) = (g(tau - D), g(tau), g(tau + D));
            let d2 = (a - 2.0 * b + cc) / (D * D);
            if d2.is_nan() || d2 <= 0.0 {
                break;
            }
            let step = (cc - a) / (2.0 * D) / d2;
            tau = (tau - step).clamp(D, 1.0 - D);
            if step.abs() < 1e-14 {
                break;
            }
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::Layout;
    use crate::transcription::Eval;
    use crate::{Ellipse, Rectangle, Scenario};

    /// The transcription of `s` on layout `l` without back-off.
    fn plain(s: &Scenario, l: Layout, midpoints: bool) -> Transcription<'_> {
        Transcription {
            s,
            l,
            backoff: 0.0,
            midpoints,
        }
    }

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

    /// Row `c` of the one-segment scenario `s`: its closest point is the end node, so it is
    /// left out without midpoint rows and held at the midpoint (where it is clear by more than
    /// 0.01) with them; no other row changes.
    fn assert_held_at_midpoint(s: &Scenario, l: &Layout, z: &[f64], c: Constraint) {
        let j = s.constraints().position(|x| x == c).unwrap_or(usize::MAX);
        let without = plain(s, *l, false).closest_points(z);
        let with = plain(s, *l, true).closest_points(z);
        assert_eq!(
            without[j],
            Closest::At(1.0),
            "closest point not at the end node"
        );
        assert_eq!(with[j], Closest::Midpoint);
        for (i, (a, b)) in without.iter().zip(&with).enumerate() {
            if i != j {
                assert_eq!(a, b, "row {i} changed");
            }
        }
        let rows = |closest: &[Closest]| {
            let mut ev = Eval::default();
            plain(s, *l, false).segment(z, 0, closest, None, &mut ev);
            ev.g
        };
        assert!(
            rows(&without)[j].is_infinite(),
            "a node contact is the node's row"
        );
        let at_mid = plain(s, *l, false).row_at(z, 0, c, 0.5);
        assert_eq!(rows(&with)[j], at_mid);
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
        assert_held_at_midpoint(&s, &l, &z, Constraint::Ellipse(0));
    }

    #[test]
    fn a_contact_with_the_stationary_robot_at_a_node_is_held_at_the_midpoint() {
        // The stationary robot straight ahead of the segment's end, 1 cm beyond its clearance
        // ε = 0.5 m (r ≥ ε).
        let (l, z) = arc_segment();
        let (sn, cs) = z[l.th(1)].sin_cos();
        let s = around_arc([4.0 + 0.51 * sn, 1.0 + 0.51 * cs], 20.0, vec![], vec![]);
        assert_held_at_midpoint(&s, &l, &z, Constraint::Clearance);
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
            let tr = plain(&s, l, false);
            for (c, point) in s.constraints().zip(tr.closest_points(&z)) {
                let g = |t: f64| tr.row_at(&z, 0, c, t);
                let (best_t, best) = brute_force_min(g);
                if !c.is_smooth() || best >= 1.0 || best_t == 0.0 || best_t == 1.0 {
                    continue;
                }
                checked.insert(c);
                let Closest::At(tau) = point else {
                    panic!("{c}: {point:?}");
                };
                assert!(
                    (tau - best_t).abs() < 1e-4,
                    "{c}: τ* {tau} vs brute force {best_t}"
                );
                assert!(g(tau) <= best + 1e-12, "{c}");
            }
        }
        assert_eq!(
            checked.into_iter().collect::<Vec<_>>(),
            vec![
                Constraint::VisibilityRange,
                Constraint::Clearance,
                Constraint::Ellipse(0)
            ]
        );
    }

    /// A clearance minimum between the end node and the last interior sample (τ = 8/9): the
    /// best sample is the node, yet the segment comes 8 cm closer than the node at τ = 0.95.
    /// The closest point must be found there, not left at the node (where the QP would not
    /// see the dip).
    #[test]
    fn a_dip_between_a_node_and_the_next_sample_is_found() {
        let (l, z) = arc_segment();
        let at = |t: f64| hermite::position(&l, &z, 0, t);
        let (p, q) = (at(0.95), at(0.95 + 1e-6));
        let (tx, ty) = (q[0] - p[0], q[1] - p[1]);
        let norm = tx.hypot(ty);
        // On the left of the direction of travel: the segment bends away from it (clockwise).
        let gap = 0.5 + 0.02;
        let stationary = [p[0] - ty / norm * gap, p[1] + tx / norm * gap];
        let s = around_arc(stationary, 20.0, vec![], vec![]);
        let g = |t: f64| {
            plain(&s, l, false)
                .row_value(Constraint::Clearance, at(t))
                .0
        };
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
            let Closest::At(tau) = plain(&s, l, midpoints).closest_points(&z)[1] else {
                panic!("not a point of the segment");
            };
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
        let tr = plain(&s, l, false);
        let eval = |z: &[f64], closest: &[Closest]| {
            let mut ev = Eval::default();
            tr.segment(z, 0, closest, None, &mut ev);
            ev
        };
        let closest = tr.closest_points(&z);
        let Closest::Crossing(tc) = closest[j] else {
            panic!("no crossing: {:?}", closest[j]);
        };
        let g = |t: f64| tr.row_at(&z, 0, Constraint::Rectangle(0), t);
        let (best_t, best) = brute_force_min(g);
        assert!((tc - best_t).abs() < 1e-4, "τ_c {tc} vs {best_t}");
        let ev = eval(&z, &closest);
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
            let fd = (eval(&zp, &closest).g[j] - eval(&zm, &closest).g[j]) / (2.0 * h);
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
}
