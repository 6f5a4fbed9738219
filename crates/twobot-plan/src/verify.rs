//! Verification of a transcribed solution: its controls re-integrated with RK4 and checked
//! against every constraint.

use crate::layout::Layout;
use crate::{Constraint, Scenario};

/// What the re-integration found.
pub(crate) struct Verification {
    /// Smallest signed clearance over every substep and constraint, m.
    pub min_clearance: f64,
    /// The constraint it belongs to.
    pub tightest: Constraint,
    /// Distance of the end point from the target, m.
    pub final_error: f64,
}

/// Re-integrates the controls of `z` (linear between nodes) with RK4, `sub` substeps per
/// interval, from the start and measures the clearance against every constraint.
pub(crate) fn verify(s: &Scenario, n: usize, z: &[f64], sub: usize) -> Verification {
    let l = Layout { n };
    let h = z[l.t()] / n as f64 / sub as f64;
    let mut st = s.start;
    let mut min_clearance = f64::INFINITY;
    let mut tightest = Constraint::VisibilityRange;
    // Eq. 50: heading clockwise from +y.
    let f = |st: [f64; 3], v: f64, w: f64| [v * st[2].sin(), v * st[2].cos(), w];
    for k in 0..n {
        let (v0, v1) = (z[l.v(k)], z[l.v(k + 1)]);
        let (w0, w1) = (z[l.w(k)], z[l.w(k + 1)]);
        for i in 0..sub {
            let a = i as f64 / sub as f64;
            let u = |t: f64| (v0 + (v1 - v0) * t, w0 + (w1 - w0) * t);
            let (va, wa) = u(a);
            let (vm, wm) = u(a + 0.5 / sub as f64);
            let (vb, wb) = u(a + 1.0 / sub as f64);
            let k1 = f(st, va, wa);
            let s2 = [
                st[0] + 0.5 * h * k1[0],
                st[1] + 0.5 * h * k1[1],
                st[2] + 0.5 * h * k1[2],
            ];
            let k2 = f(s2, vm, wm);
            let s3 = [
                st[0] + 0.5 * h * k2[0],
                st[1] + 0.5 * h * k2[1],
                st[2] + 0.5 * h * k2[2],
            ];
            let k3 = f(s3, vm, wm);
            let s4 = [st[0] + h * k3[0], st[1] + h * k3[1], st[2] + h * k3[2]];
            let k4 = f(s4, vb, wb);
            for j in 0..3 {
                st[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            let (m, c) = s.min_margin([st[0], st[1]]);
            if m < min_clearance {
                min_clearance = m;
                tightest = c;
            }
        }
    }
    Verification {
        min_clearance,
        tightest,
        final_error: (st[0] - s.target[0]).hypot(st[1] - s.target[1]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight drive at constant speed and heading re-integrates exactly: the end point is
    /// `t_f v (sin θ, cos θ)`; leaving the stationary robot's position (ε = 0), the tightest
    /// point is the first substep, `v h = 2 m/s × (2 s / 4 / 5) = 0.2 m` out (the ring's
    /// clearance at the far end is 1 m).
    #[test]
    fn a_straight_drive_ends_where_it_should() {
        let th = 0.3f64;
        let end = [4.0 * th.sin(), 4.0 * th.cos()];
        let s = Scenario {
            start: [0.0, 0.0, th],
            v_max: 2.0,
            w_max: 1.0,
            stationary: [0.0, 0.0],
            r_max: 5.0,
            eps: 0.0,
            x_bounds: [-10.0, 10.0],
            y_bounds: [-10.0, 10.0],
            heading_bounds: None,
            target: end,
            ellipses: vec![],
            rectangles: vec![],
        };
        let n = 4;
        let l = Layout { n };
        let mut z = vec![0.0; l.len()];
        for k in 0..=n {
            z[l.th(k)] = th;
            z[l.v(k)] = 2.0;
        }
        z[l.t()] = 2.0;
        let v = verify(&s, n, &z, 5);
        assert!(v.final_error < 1e-12, "{}", v.final_error);
        assert!((v.min_clearance - 0.2).abs() < 1e-12, "{}", v.min_clearance);
        assert_eq!(v.tightest, Constraint::Clearance);
    }
}
