//! The polar frame of sec. 7.2 and its conversions — the one place where this crate changes
//! angle conventions.
//!
//! World frame: x, y in metres; heading ψ counter-clockwise from +x; ω counter-clockwise
//! positive (as in twobot-geom). Polar frame (eq. 62, Fig. 7.9): origin at the stationary robot
//! `P_r`; `α` measured **clockwise** from the initial radius `P_r → P_0` (so a target at `α_e`
//! has world bearing `β_0 − α_e`, Appendix D's `θ_e = α_0 − α_e`); `r = |P − P_r|`; `φ` the
//! heading measured from the perpendicular to the radius, `φ = π/2 + ψ − β` with `β` the world
//! bearing of the robot from `P_r`. With these signs eq. 62 holds with ω counter-clockwise:
//! `α̇ = (v/r) cos φ`, `ṙ = v sin φ`, `φ̇ = ω + (v/r) cos φ`.

use std::f64::consts::{FRAC_PI_2, PI};

use twobot_geom::{Se2, wrap_angle as wrap};

/// Polar state `(α, r, φ)` of eq. 62.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolarState {
    /// Angle from the initial radius, clockwise, rad (not wrapped: it is the path parameter).
    pub alpha: f64,
    /// Range from the stationary robot, m.
    pub r: f64,
    /// Heading from the perpendicular to the radius, rad.
    pub phi: f64,
}

/// The polar frame: the stationary robot's position, the world bearing `β_0` of the initial
/// radius, and the sense in which α is counted.
///
/// The thesis counts α clockwise (`dir = +1`). A target counter-clockwise of the start is handled
/// by the mirror image (`dir = −1`): α counter-clockwise, `φ = π/2 − ψ + β`, and the frame's ω is
/// the world's ω with the sign flipped ([`PolarFrame::world_rate`]); eq. 62 holds unchanged in
/// the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolarFrame {
    /// Stationary robot, world x, m.
    pub xr: f64,
    /// Stationary robot, world y, m.
    pub yr: f64,
    /// World bearing of `P_0` from `P_r`, rad.
    pub beta0: f64,
    /// `+1`: α clockwise (the thesis); `−1`: counter-clockwise (mirror image).
    pub dir: f64,
}

impl PolarFrame {
    /// The thesis' frame of a step (α clockwise): stationary robot at `(xr, yr)`, mover
    /// starting at `(x0, y0)`.
    pub fn new(xr: f64, yr: f64, x0: f64, y0: f64) -> Self {
        Self {
            xr,
            yr,
            beta0: (y0 - yr).atan2(x0 - xr),
            dir: 1.0,
        }
    }

    /// The frame whose α runs from the start towards the target `(xe, ye)`: clockwise as in the
    /// thesis when the target is clockwise of the start (seen from the stationary robot),
    /// counter-clockwise (mirrored) otherwise.
    pub fn towards(xr: f64, yr: f64, x0: f64, y0: f64, xe: f64, ye: f64) -> Self {
        let mut f = Self::new(xr, yr, x0, y0);
        let be = (ye - yr).atan2(xe - xr);
        if wrap(f.beta0 - be) < 0.0 {
            f.dir = -1.0;
        }
        f
    }

    /// The frame whose α runs along a path given by its points (first = start): clockwise when
    /// the path sweeps clockwise around the stationary robot (its total winding), as in the
    /// thesis, counter-clockwise otherwise. Unlike [`PolarFrame::towards`] this also settles a
    /// target diametrically opposite the start.
    pub fn along(xr: f64, yr: f64, points: &[(f64, f64)]) -> Self {
        let (x0, y0) = points.first().copied().unwrap_or((xr + 1.0, yr));
        let mut f = Self::new(xr, yr, x0, y0);
        let mut winding = 0.0;
        for w in points.windows(2) {
            let a = (w[0].1 - yr).atan2(w[0].0 - xr);
            let b = (w[1].1 - yr).atan2(w[1].0 - xr);
            winding += wrap(b - a);
        }
        if winding > 0.0 {
            f.dir = -1.0;
        }
        f
    }

    /// World ω (counter-clockwise) of the frame's ω.
    pub fn world_rate(&self, w_frame: f64) -> f64 {
        self.dir * w_frame
    }

    /// World position of a polar point `(α, r)`.
    pub fn point(&self, alpha: f64, r: f64) -> (f64, f64) {
        let b = self.beta0 - self.dir * alpha;
        (self.xr + r * b.cos(), self.yr + r * b.sin())
    }

    /// Polar state of a world pose. `alpha_hint` selects the branch of α (the unwrapped value
    /// nearest to it), so that α stays continuous along a path.
    pub fn to_polar(&self, p: &Se2, alpha_hint: f64) -> PolarState {
        let dx = p.x - self.xr;
        let dy = p.y - self.yr;
        let beta = dy.atan2(dx);
        let a = wrap(self.dir * (self.beta0 - beta));
        let alpha = a + 2.0 * PI * ((alpha_hint - a) / (2.0 * PI)).round();
        PolarState {
            alpha,
            r: dx.hypot(dy),
            phi: wrap(FRAC_PI_2 + self.dir * (p.theta - beta)),
        }
    }

    /// World pose of a polar state.
    pub fn to_world(&self, s: &PolarState) -> Se2 {
        let beta = self.beta0 - self.dir * s.alpha;
        Se2 {
            x: self.xr + s.r * beta.cos(),
            y: self.yr + s.r * beta.sin(),
            theta: wrap(beta + self.dir * (s.phi - FRAC_PI_2)),
        }
    }
}

/// Eq. 62: `(α̇, ṙ, φ̇)` for speed `v` and angular rate `ω` (counter-clockwise).
pub fn polar_rates(s: &PolarState, v: f64, w: f64) -> (f64, f64, f64) {
    let (sp, cp) = s.phi.sin_cos();
    (v / s.r * cp, v * sp, w + v / s.r * cp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_table_7_8_target() {
        let f = PolarFrame::new(0.0, 0.0, -15.0, 0.0);
        // Appendix D: θ_e = α_0 − α_e → the target at r = 21.2, α = 45° is ≈ (−14.99, 14.99).
        let (x, y) = f.point(45f64.to_radians(), 21.2);
        assert!(
            (x + 14.990).abs() < 1e-3 && (y - 14.990).abs() < 1e-3,
            "{x} {y}"
        );
        let p = Se2 {
            x: -3.0,
            y: 7.0,
            theta: 0.4,
        };
        let s = f.to_polar(&p, 0.0);
        let q = f.to_world(&s);
        assert!(
            (q.x - p.x).abs() < 1e-12
                && (q.y - p.y).abs() < 1e-12
                && wrap(q.theta - p.theta).abs() < 1e-12
        );
    }

    #[test]
    fn eq62_matches_cartesian_unicycle() {
        // Finite-difference the polar state of a unicycle moving with (v, ω).
        let f = PolarFrame::new(1.0, -2.0, -10.0, 3.0);
        let p = Se2 {
            x: -6.0,
            y: 5.0,
            theta: 1.1,
        };
        let (v, w, h) = (2.0, 0.3, 1e-6);
        let s0 = f.to_polar(&p, 0.0);
        let p1 = Se2 {
            x: p.x + v * p.theta.cos() * h,
            y: p.y + v * p.theta.sin() * h,
            theta: p.theta + w * h,
        };
        let s1 = f.to_polar(&p1, s0.alpha);
        let (da, dr, dp) = polar_rates(&s0, v, w);
        assert!(((s1.alpha - s0.alpha) / h - da).abs() < 1e-5);
        assert!(((s1.r - s0.r) / h - dr).abs() < 1e-5);
        assert!((wrap(s1.phi - s0.phi) / h - dp).abs() < 1e-5);
        // The mirrored frame: the same equations with the frame's ω = −(world ω).
        let m = PolarFrame { dir: -1.0, ..f };
        let s0 = m.to_polar(&p, 0.0);
        let s1 = m.to_polar(&p1, s0.alpha);
        let (da, dr, dp) = polar_rates(&s0, v, -w);
        assert!(((s1.alpha - s0.alpha) / h - da).abs() < 1e-5);
        assert!(((s1.r - s0.r) / h - dr).abs() < 1e-5);
        assert!((wrap(s1.phi - s0.phi) / h - dp).abs() < 1e-5);
        let q = m.to_world(&s0);
        assert!(
            (q.x - p.x).abs() < 1e-12
                && (q.y - p.y).abs() < 1e-12
                && wrap(q.theta - p.theta).abs() < 1e-12
        );
        assert!((m.world_rate(0.3) + 0.3).abs() < 1e-15);
    }
}
