//! The one place where headings change convention. The crate's public types use REP-103 —
//! heading θ counter-clockwise from +x, ω counter-clockwise positive — as every file the
//! workspace reads or writes; the planner's equations use the thesis' eq. 50 convention —
//! heading clockwise from +y, ω clockwise positive (`ẋ = v sin θ_p`, `ẏ = v cos θ_p`). Both
//! headings are related by `θ_p = π/2 − θ` (an involution), the turn rates by `ω_p = −ω`.
//! [`crate::plan`] converts its scenario in and its plan out here.

use std::f64::consts::FRAC_PI_2;

use twobot_geom::wrap_angle;

/// A heading in the other convention: REP-103 ↔ planner (`π/2 − θ`; the same map both ways),
/// not wrapped (the planner's headings are continuous along a trajectory).
pub(crate) fn swap_heading(theta: f64) -> f64 {
    FRAC_PI_2 - theta
}

/// A planner heading as a REP-103 heading wrapped to `[-π, π)`.
pub(crate) fn heading_from_planner(theta_p: f64) -> f64 {
    wrap_angle(swap_heading(theta_p))
}

/// Heading bounds `[lo, hi]` in the other convention (the interval reverses).
pub(crate) fn swap_bounds([lo, hi]: [f64; 2]) -> [f64; 2] {
    [swap_heading(hi), swap_heading(lo)]
}

/// A turn rate in the other convention (`ω_p = −ω`).
pub(crate) fn swap_rate(w: f64) -> f64 {
    -w
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Facing +y is 90° in REP-103 and 0 for the planner; facing +x is 0 and 90°; facing −y
    /// −90° and 180°. A unit step along each heading goes the same way in both conventions
    /// (`(cos θ, sin θ)` = `(sin θ_p, cos θ_p)`, eq. 50), and the bounds keep their meaning.
    #[test]
    fn both_conventions_point_the_same_way() {
        for (rep, planner) in [(FRAC_PI_2, 0.0), (0.0, FRAC_PI_2), (-FRAC_PI_2, PI)] {
            assert!((swap_heading(rep) - planner).abs() < 1e-15);
            assert!((heading_from_planner(planner) - wrap_angle(rep)).abs() < 1e-15);
        }
        for theta in [-3.0f64, -1.0, 0.2, 2.5] {
            let p = swap_heading(theta);
            assert!((theta.cos() - p.sin()).abs() < 1e-15 && (theta.sin() - p.cos()).abs() < 1e-15);
            assert!((swap_heading(p) - theta).abs() < 1e-15);
        }
        // A counter-clockwise turn (REP-103 ω > 0) raises θ and lowers θ_p.
        let (theta, w, dt) = (0.3, 0.5, 0.1);
        let after = swap_heading(theta + w * dt);
        assert!((after - (swap_heading(theta) + swap_rate(w) * dt)).abs() < 1e-15);
        let [lo, hi] = swap_bounds([-0.2, 0.4]);
        assert!(lo < hi && (lo - (FRAC_PI_2 - 0.4)).abs() < 1e-15);
    }
}
