//! The control law of eq. 63-78 and the gain designs of eq. 83-86 (pole placement) and LQR on the
//! path-parameterised system eq. 75.

use crate::FollowError;
use crate::path::DesiredPath;
use crate::polar::PolarState;

/// Feedback gains of `u = −k1 e_r − k2 e_φ` (eq. 70), per metre of path (eq. 75).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Position-error gain, 1/m².
    pub k1: f64,
    /// Heading-error gain, 1/m.
    pub k2: f64,
}

impl Gains {
    /// Pole placement (eq. 83-86): damping ratio `zeta` (0 < ζ < 1; 0.6 gives 9.5 % overshoot,
    /// eq. 83) and 5 % settling after `settle_distance` metres of path (eq. 84:
    /// `ω_n = −ln 0.05 / (ζ · settle_distance)`), so `k1 = ω_n²`, `k2 = 2ζω_n` (eq. 85).
    pub fn pole_placement(zeta: f64, settle_distance: f64) -> Result<Self, FollowError> {
        if !(zeta.is_finite() && zeta > 0.0 && zeta < 1.0) {
            return Err(FollowError::Invalid(format!(
                "damping ratio must be in (0, 1), got {zeta}"
            )));
        }
        if !(settle_distance.is_finite() && settle_distance > 0.0) {
            return Err(FollowError::Invalid(format!(
                "settling distance must be positive, got {settle_distance}"
            )));
        }
        let wn = -(0.05f64.ln()) / (zeta * settle_distance);
        Ok(Self {
            k1: wn * wn,
            k2: 2.0 * zeta * wn,
        })
    }

    /// The thesis' rounded values for a path of length `d` (eq. 86): `k1 = 100/d²`, `k2 = 12/d`.
    pub fn thesis(d: f64) -> Self {
        Self {
            k1: 100.0 / (d * d),
            k2: 12.0 / d,
        }
    }

    /// LQR on eq. 75 (`e′ = A e + B u`, double integrator in the path variable) with
    /// `Q = diag(q1, q2)`, `R = rho`: the Riccati solution gives `k1 = √(q1/ρ)`,
    /// `k2 = √(q2/ρ + 2 k1)`.
    pub fn lqr(q1: f64, q2: f64, rho: f64) -> Result<Self, FollowError> {
        if !(q1 > 0.0
            && q2 >= 0.0
            && rho > 0.0
            && q1.is_finite()
            && q2.is_finite()
            && rho.is_finite())
        {
            return Err(FollowError::Invalid(format!(
                "LQR weights need q1 > 0, q2 ≥ 0, ρ > 0, got {q1}, {q2}, {rho}"
            )));
        }
        let k1 = (q1 / rho).sqrt();
        Ok(Self {
            k1,
            k2: (q2 / rho + 2.0 * k1).sqrt(),
        })
    }

    /// Damping ratio and natural frequency (per metre) of `s² + k2 s + k1` (eq. 85).
    pub fn zeta_wn(&self) -> (f64, f64) {
        let wn = self.k1.sqrt();
        (self.k2 / (2.0 * wn), wn)
    }
}

/// Path-following errors (eq. 63, 65).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Errors {
    /// `e_r = r − f(α)`, m.
    pub e_r: f64,
    /// `e_φ = sin φ − f′(α) cos φ / r`.
    pub e_phi: f64,
}

/// The errors of a state against a path.
pub fn errors(path: &dyn DesiredPath, s: &PolarState) -> Errors {
    let (f, d1, _) = path.eval(s.alpha);
    let (sp, cp) = s.phi.sin_cos();
    Errors {
        e_r: s.r - f,
        e_phi: sp - d1 * cp / s.r,
    }
}

/// One control decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Speed, m/s (≤ the requested speed).
    pub v: f64,
    /// Angular rate in the polar frame, rad/s (counter-clockwise in the world for the thesis'
    /// clockwise-α frame; see [`crate::PolarFrame::world_rate`]).
    pub w: f64,
    /// The singularity guard of eq. 77-78 was active.
    pub near_singular: bool,
    /// |ω| was limited by lowering v.
    pub saturated: bool,
}

/// Controller settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    /// Feedback gains.
    pub gains: Gains,
    /// Requested speed, m/s (> 0).
    pub v: f64,
    /// Largest |ω|, rad/s (`f64::INFINITY` for none).
    pub w_max: f64,
    /// Singularity guard: the denominator of eq. 76 divided by r, `cos(φ_d − φ)/cos φ_d`, is
    /// kept at least this far from zero (default 1e-3).
    pub min_denominator: f64,
}

impl Controller {
    /// Eq. 76: `ω = r/(f′ sin φ + r cos φ) · (f″ cos²φ/r² − 2 f′ cos φ sin φ/r² − cos²φ/r + u) · v`
    /// with `u = −k1 e_r − k2 e_φ`.
    ///
    /// Singularity (eq. 77-78): when the heading is nearly perpendicular to the desired direction
    /// the denominator `D = f′ sin φ + r cos φ` vanishes and either turning direction converges.
    /// `D/r` is then clamped to `±min_denominator`, keeping its sign (a defined side: the one the
    /// robot is already turning towards; `+` exactly at zero), so ω stays finite.
    ///
    /// Saturation: ω is proportional to v (the commanded curvature `ω/v` does not depend on v),
    /// so when |ω| would exceed `w_max`, v is lowered to `v·w_max/|ω|`: the same curvature, so
    /// the same path, driven more slowly (the thesis' suggestion in sec. 7.3.1).
    pub fn command(&self, path: &dyn DesiredPath, s: &PolarState) -> Command {
        let (f, d1, d2) = path.eval(s.alpha);
        let (sp, cp) = s.phi.sin_cos();
        let r = s.r;
        let e_r = r - f;
        let e_phi = sp - d1 * cp / r;
        let u = -self.gains.k1 * e_r - self.gains.k2 * e_phi;
        let mut den = (d1 * sp + r * cp) / r;
        let near_singular = den.abs() < self.min_denominator;
        if near_singular {
            den = if den < 0.0 {
                -self.min_denominator
            } else {
                self.min_denominator
            };
        }
        let inner = d2 * cp * cp / (r * r) - 2.0 * d1 * cp * sp / (r * r) - cp * cp / r + u;
        let curvature = inner / den;
        let mut v = self.v;
        let mut w = curvature * v;
        let saturated = w.abs() > self.w_max;
        if saturated {
            v *= self.w_max / w.abs();
            w = self.w_max * w.signum();
        }
        Command {
            v,
            w,
            near_singular,
            saturated,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pole_placement_reproduces_eq_86() {
        // ζ = 0.6 and settling at d/2 give ω_n = 2·ln 20/(0.6 d) = 9.986/d (eq. 84 rounds to 10/d).
        let d = 14.99;
        let g = Gains::pole_placement(0.6, d / 2.0).unwrap();
        let t = Gains::thesis(d);
        assert!((g.k1 / t.k1 - 1.0).abs() < 0.003 && (g.k2 / t.k2 - 1.0).abs() < 0.002);
        let (z, _) = g.zeta_wn();
        assert!((z - 0.6).abs() < 1e-12);
        // Eq. 83: 0.6 → 9.5 % overshoot.
        let mp = (-std::f64::consts::PI * 0.6 / (1.0f64 - 0.36).sqrt()).exp();
        assert!((mp - 0.0948).abs() < 1e-3);
        assert!(Gains::pole_placement(1.2, 1.0).is_err());
    }

    #[test]
    fn lqr_solves_the_riccati_equation() {
        // AᵀP + PA − PBBᵀP/ρ + Q = 0 for A = [[0,1],[0,0]], B = [0,1]ᵀ, with K = BᵀP/ρ.
        let (q1, q2, rho) = (4.0, 1.5, 0.7);
        let g = Gains::lqr(q1, q2, rho).unwrap();
        let p12 = g.k1 * rho;
        let p22 = g.k2 * rho;
        let p11 = p12 * p22 / rho + 0.0; // from the (1,2) entry: p11 − p12 p22/ρ = 0
        let r11 = -p12 * p12 / rho + q1;
        let r12 = p11 - p12 * p22 / rho;
        let r22 = 2.0 * p12 - p22 * p22 / rho + q2;
        assert!(r11.abs() < 1e-12 && r12.abs() < 1e-12 && r22.abs() < 1e-12);
        assert!(p11 > 0.0 && p11 * p22 - p12 * p12 > 0.0);
    }
}
