//! The cubic Hermite interpolant of a segment: the collocation polynomial of Hermite–Simpson.

use crate::layout::Layout;

/// The cubic Hermite basis `(h00, h10, h01, h11)` at `tau`: `p(τ) = h00 p_k + h10 h ṗ_k +
/// h01 p_{k+1} + h11 h ṗ_{k+1}`.
fn basis(tau: f64) -> [f64; 4] {
    let (t2, t3) = (tau * tau, tau * tau * tau);
    [
        2.0 * t3 - 3.0 * t2 + 1.0,
        t3 - 2.0 * t2 + tau,
        -2.0 * t3 + 3.0 * t2,
        t3 - t2,
    ]
}

/// The position at fraction `tau` of segment `k` on the Hermite cubic through both nodes'
/// positions and velocities (eq. 50: `ẋ = v sin θ`, `ẏ = v cos θ`).
pub(crate) fn position(l: &Layout, z: &[f64], k: usize, tau: f64) -> [f64; 2] {
    let h = z[l.t()] / l.n as f64;
    let [h00, h10, h01, h11] = basis(tau);
    let (v0, v1) = (z[l.v(k)], z[l.v(k + 1)]);
    let (s0, c0) = z[l.th(k)].sin_cos();
    let (s1, c1) = z[l.th(k + 1)].sin_cos();
    [
        h00 * z[l.x(k)] + h01 * z[l.x(k + 1)] + h * (h10 * v0 * s0 + h11 * v1 * s1),
        h00 * z[l.y(k)] + h01 * z[l.y(k + 1)] + h * (h10 * v0 * c0 + h11 * v1 * c1),
    ]
}

/// Partial derivatives of a position: `(variable index, ∂x/∂var, ∂y/∂var)`, the first `len`.
pub(crate) type PointDerivatives = ([(usize, f64, f64); 9], usize);

/// [`position`] and its partial derivatives (no allocation: this runs for every constraint row
/// of every evaluation).
pub(crate) fn point(l: &Layout, z: &[f64], k: usize, tau: f64) -> ([f64; 2], PointDerivatives) {
    if tau == 0.0 {
        let mut d = [(0, 0.0, 0.0); 9];
        d[0] = (l.x(k), 1.0, 0.0);
        d[1] = (l.y(k), 0.0, 1.0);
        return ([z[l.x(k)], z[l.y(k)]], (d, 2));
    }
    let n = l.n as f64;
    let h = z[l.t()] / n;
    let [h00, h10, h01, h11] = basis(tau);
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
    (position(l, z, k, tau), (d, 9))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cubic interpolates both nodes and their velocities `h (v sin θ, v cos θ)`.
    #[test]
    fn the_cubic_meets_both_nodes_with_their_velocities() {
        let l = Layout { n: 2 };
        let mut z = vec![0.0; l.len()];
        z[l.x(1)] = 1.0;
        z[l.y(1)] = 2.0;
        z[l.th(0)] = 0.4;
        z[l.th(1)] = -0.3;
        z[l.v(0)] = 1.5;
        z[l.v(1)] = 0.5;
        z[l.t()] = 3.0;
        let h = 1.5;
        assert_eq!(position(&l, &z, 0, 0.0), [0.0, 0.0]);
        let end = position(&l, &z, 0, 1.0);
        assert!((end[0] - 1.0).abs() < 1e-15 && (end[1] - 2.0).abs() < 1e-15);
        let d = 1e-7;
        for (tau, v, th) in [(0.0, 1.5f64, 0.4f64), (1.0, 0.5, -0.3)] {
            let (a, b) = (tau - d * tau, tau + d * (1.0 - tau));
            let (pa, pb) = (position(&l, &z, 0, a), position(&l, &z, 0, b));
            let slope = [(pb[0] - pa[0]) / (b - a), (pb[1] - pa[1]) / (b - a)];
            assert!((slope[0] - h * v * th.sin()).abs() < 1e-5, "{slope:?}");
            assert!((slope[1] - h * v * th.cos()).abs() < 1e-5, "{slope:?}");
        }
    }
}
