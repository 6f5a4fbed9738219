//! The two-point measurement approach of sec. 3.3 (eq. 19-21): the baseline that the relative
//! orientation method improves on. The observer measures range and bearing to two marked points
//! on the other robot and infers its centre and orientation from them.

use crate::{GeomError, Se2, check_finite};

/// Range (m) and bearing (rad) of one marked point, in the observer's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointObservation {
    /// Range, m.
    pub r: f64,
    /// Bearing, rad.
    pub alpha: f64,
}

/// Centre and orientation from two point observations (eq. 19-20):
/// `x = (r1 cos α1 + r2 cos α2)/2`, `y = (r1 sin α1 + r2 sin α2)/2`,
/// `θ = −atan((r2 cos α2 − r1 cos α1)/(r2 sin α2 − r1 sin α1))`.
///
/// Eq. 20's `−atan(Δx/Δy)` is evaluated as `atan2(−Δx, Δy)`, which equals it for `Δy > 0` and stays
/// defined (with the quadrant kept) elsewhere; the orientation is that of the normal to the line
/// through the two points.
pub fn two_point_pose(p1: PointObservation, p2: PointObservation) -> Result<Se2, GeomError> {
    for (what, v) in [
        ("r1", p1.r),
        ("alpha1", p1.alpha),
        ("r2", p2.r),
        ("alpha2", p2.alpha),
    ] {
        check_finite(what, v)?;
    }
    let (x1, y1) = (p1.r * p1.alpha.cos(), p1.r * p1.alpha.sin());
    let (x2, y2) = (p2.r * p2.alpha.cos(), p2.r * p2.alpha.sin());
    if x1 == x2 && y1 == y2 {
        return Err(GeomError::CoincidentPositions { x: x1, y: y1 });
    }
    Ok(Se2::new(
        0.5 * (x1 + x2),
        0.5 * (y1 + y2),
        (-(x2 - x1)).atan2(y2 - y1),
    ))
}

/// Eq. 21: the maximal orientation error of the two-point approach from range errors alone,
/// `Δθ ≈ (|Δr1| + |Δr2|) / (l cos(α − θ))`, rad. `l` is the distance between the two points (m),
/// `alpha` the bearing and `theta` the orientation (rad).
///
/// ```
/// // The thesis' example: l = 0.5 m, r = 10 m, 0.2 % → Δr = 2 cm, α = 45°, θ = 30° → ≈ 4.8°.
/// let dth = twobot_geom::two_point::max_heading_error(
///     0.02, 0.02, 0.5, 45f64.to_radians(), 30f64.to_radians()).unwrap();
/// assert!((dth.to_degrees() - 4.8).abs() < 0.1);
/// ```
pub fn max_heading_error(
    dr1: f64,
    dr2: f64,
    l: f64,
    alpha: f64,
    theta: f64,
) -> Result<f64, GeomError> {
    for (what, v) in [
        ("dr1", dr1),
        ("dr2", dr2),
        ("l", l),
        ("alpha", alpha),
        ("theta", theta),
    ] {
        check_finite(what, v)?;
    }
    if l <= 0.0 {
        return Err(GeomError::Negative {
            what: "l (must be positive)",
            value: l,
        });
    }
    Ok((dr1.abs() + dr2.abs()) / (l * (alpha - theta).cos()).abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_centre_and_normal_orientation() {
        // Points at (10, -0.25) and (10, 0.25): the line is along +y, its normal along +x → θ = 0.
        let p1 = PointObservation {
            r: 10f64.hypot(0.25),
            alpha: (-0.25f64).atan2(10.0),
        };
        let p2 = PointObservation {
            r: 10f64.hypot(0.25),
            alpha: 0.25f64.atan2(10.0),
        };
        let pose = two_point_pose(p1, p2).unwrap();
        assert!((pose.x - 10.0).abs() < 1e-12 && pose.y.abs() < 1e-12 && pose.theta.abs() < 1e-12);
        assert!(two_point_pose(p1, p1).is_err());
    }

    #[test]
    fn eq21_example_independent_arithmetic() {
        // (0.02 + 0.02) / (0.5 cos 15°) = 0.08282 rad = 4.745°.
        let d = max_heading_error(0.02, 0.02, 0.5, 45f64.to_radians(), 30f64.to_radians())
            .unwrap()
            .to_degrees();
        assert!((d - 4.745).abs() < 1e-3, "{d}");
        assert!(max_heading_error(0.02, 0.02, 0.0, 0.0, 0.0).is_err());
    }
}
