//! Camera and target geometry, and the two range/bearing models (eq. 47-49 and an exact pinhole
//! inversion).
//!
//! Image coordinates: `u` = column (right), `v` = row (down), pixel centres at integer
//! coordinates, so the geometric centre of a `W × H` frame is `((W−1)/2, (H−1)/2)`.
//! Camera frame: `X` right, `Y` down, `Z` along the optical axis, which is horizontal (the turret
//! camera is level). A target left of the image centre has a positive bearing (counter-clockwise,
//! as in `twobot-geom`; Appendix C: `x = N/2 − xCenter`).

use serde::{Deserialize, Serialize};

use crate::VisionError;

/// A pinhole camera: resolution, fields of view and intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Image width `N_x`, px.
    pub width: u32,
    /// Image height `N_y`, px.
    pub height: u32,
    /// Horizontal field of view `γ_x`, rad.
    pub fov_x: f64,
    /// Vertical field of view `γ_y`, rad.
    pub fov_y: f64,
    /// Focal length in pixels along `u`.
    pub fx: f64,
    /// Focal length in pixels along `v`.
    pub fy: f64,
    /// Principal point, column.
    pub cx: f64,
    /// Principal point, row.
    pub cy: f64,
}

impl Camera {
    /// The thesis' camera (sec. 6.1): 1080 × 1920 portrait frames, γ_x = 40°, γ_y = 70°, with the
    /// intrinsics that follow from both fields of view (`f_x ≈ 1483.6`, `f_y ≈ 1371.0` px).
    pub fn thesis() -> Self {
        // Infallible for these constants.
        Self::from_fov(1080, 1920, 40f64.to_radians(), 70f64.to_radians()).unwrap_or(Self {
            width: 1080,
            height: 1920,
            fov_x: 40f64.to_radians(),
            fov_y: 70f64.to_radians(),
            fx: 1483.6,
            fy: 1371.0,
            cx: 539.5,
            cy: 959.5,
        })
    }

    /// Intrinsics from the fields of view: `f = (N/2)/tan(γ/2)` on each axis, principal point
    /// at the image centre.
    pub fn from_fov(width: u32, height: u32, fov_x: f64, fov_y: f64) -> Result<Self, VisionError> {
        if width < 8 || height < 8 {
            return Err(VisionError::Config {
                field: "camera.width_px, height_px",
                reason: format!("{width} x {height} px is too small (at least 8 x 8)"),
            });
        }
        for (field, fov) in [("camera.fov_x_deg", fov_x), ("camera.fov_y_deg", fov_y)] {
            if !(fov.is_finite() && fov > 0.0 && fov < std::f64::consts::PI) {
                return Err(VisionError::Config {
                    field,
                    reason: format!("must be in (0°, 180°), got {}°", fov.to_degrees()),
                });
            }
        }
        Ok(Self {
            width,
            height,
            fov_x,
            fov_y,
            fx: (width as f64 / 2.0) / (fov_x / 2.0).tan(),
            fy: (height as f64 / 2.0) / (fov_y / 2.0).tan(),
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
        })
    }

    /// Image point of a camera-frame point `(X, Y, Z)`, `None` behind the camera.
    pub fn project(&self, p: [f64; 3]) -> Option<(f64, f64)> {
        (p[2] > 1e-9).then(|| {
            (
                self.cx + self.fx * p[0] / p[2],
                self.cy + self.fy * p[1] / p[2],
            )
        })
    }

    /// Bearing of image column `u`, counter-clockwise positive (eq. 47 with `b_x = c_x − u`):
    /// `atan((c_x − u)/f_x)`. With the default intrinsics `f_x = (N_x/2)/tan(γ_x/2)` this is
    /// exactly eq. 47.
    pub fn bearing_of_column(&self, u: f64) -> f64 {
        ((self.cx - u) / self.fx).atan()
    }

    /// Image column of a bearing (inverse of [`Camera::bearing_of_column`]).
    pub fn column_of_bearing(&self, alpha: f64) -> f64 {
        self.cx - self.fx * alpha.tan()
    }
}

/// The target carried by the other robot's turret: a ball above a dark body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Target {
    /// Ball diameter, m (thesis: 6.2 cm tennis ball).
    pub ball_diameter_m: f64,
    /// `L`: vertical distance from the body's top surface to the top of the ball, m (thesis
    /// 0.21 m).
    pub l_m: f64,
    /// Radius of the (cylindrical) body whose top surface is measured, m. Used by the pinhole
    /// model to tell the top surface's near or far rim from the axis; 0 for a thin plate.
    pub body_radius_m: f64,
}

impl Default for Target {
    fn default() -> Self {
        Self {
            ball_diameter_m: 0.062,
            l_m: 0.21,
            body_radius_m: 0.05,
        }
    }
}

impl Target {
    /// Ball radius, m.
    pub fn ball_radius(&self) -> f64 {
        self.ball_diameter_m / 2.0
    }

    /// Checks the dimensions.
    pub fn validate(&self) -> Result<(), VisionError> {
        let ok = |x: f64| x.is_finite() && x >= 0.0;
        if !(ok(self.ball_diameter_m) && self.ball_diameter_m > 0.0) {
            return Err(VisionError::Config {
                field: "target.ball_diameter_m",
                reason: format!("must be positive, got {}", self.ball_diameter_m),
            });
        }
        if !(ok(self.l_m) && self.l_m > self.ball_diameter_m) {
            return Err(VisionError::Config {
                field: "target.l_m",
                reason: format!("must exceed the ball diameter, got {}", self.l_m),
            });
        }
        if !ok(self.body_radius_m) {
            return Err(VisionError::Config {
                field: "target.body_radius_m",
                reason: format!("must be >= 0, got {}", self.body_radius_m),
            });
        }
        Ok(())
    }
}

/// Which formulas turn a detection into bearing and range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RangeModel {
    /// The thesis' eq. 47-49: bearing from the ball's centre column, `α_L = N_L/N_y · γ_y`
    /// (a constant angle per pixel) and `r = L / tan(α_L)`.
    Thesis,
    /// Exact pinhole inversion for a level camera: bearing from the bisector of the ball's left
    /// and right silhouette tangents; range from the ball centre's elevation and the body's top
    /// rim (near or far rim by the sign of its elevation), horizontal distance to the target's
    /// vertical axis.
    #[default]
    Pinhole,
}

impl std::str::FromStr for RangeModel {
    type Err = VisionError;
    fn from_str(s: &str) -> Result<Self, VisionError> {
        match s {
            "thesis" => Ok(Self::Thesis),
            "pinhole" => Ok(Self::Pinhole),
            other => Err(VisionError::Config {
                field: "range model",
                reason: format!("'{other}' is unknown (expected 'thesis' or 'pinhole')"),
            }),
        }
    }
}

/// The image features a range/bearing model needs, in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Features {
    /// Ball centre column.
    pub center_u: f64,
    /// Ball centre row.
    pub center_v: f64,
    /// Half width of the ball's image, px.
    pub radius_u: f64,
    /// Half height of the ball's image, px.
    pub radius_v: f64,
    /// Row of the body's top surface below the ball.
    pub surface_v: f64,
}

impl Features {
    /// `N_L`: pixel height from the body's top surface to the top of the ball (eq. 49).
    pub fn n_l(&self) -> f64 {
        self.surface_v - (self.center_v - self.radius_v)
    }
}

/// Bearing (rad, counter-clockwise) and range (m) from image features.
pub fn bearing_and_range(
    camera: &Camera,
    target: &Target,
    model: RangeModel,
    f: &Features,
) -> Result<(f64, f64), VisionError> {
    match model {
        RangeModel::Thesis => {
            // eq. 47: b_x measured from the image centre.
            let alpha = camera.bearing_of_column(f.center_u);
            // eq. 49 then eq. 48.
            let alpha_l = f.n_l() / camera.height as f64 * camera.fov_y;
            if !(alpha_l > 0.0 && alpha_l < std::f64::consts::FRAC_PI_2) {
                return Err(VisionError::FeatureLength { n_l_px: f.n_l() });
            }
            Ok((alpha, target.l_m / alpha_l.tan()))
        }
        RangeModel::Pinhole => pinhole(camera, target, f),
    }
}

/// Standard deviations `(σ_α, σ_r)` (rad, m) of [`bearing_and_range`] from independent pixel
/// errors of the ball centre (both axes) and the top-surface row, to first order (central
/// differences of half the σ's).
pub fn bearing_and_range_sigma(
    camera: &Camera,
    target: &Target,
    model: RangeModel,
    f: &Features,
    sigma: &crate::FeatureSigma,
) -> Result<(f64, f64), VisionError> {
    let perturbed = |du: f64, dv: f64, ds: f64| {
        let g = Features {
            center_u: f.center_u + du,
            center_v: f.center_v + dv,
            surface_v: f.surface_v + ds,
            ..*f
        };
        bearing_and_range(camera, target, model, &g)
    };
    let (mut var_a, mut var_r) = (0.0, 0.0);
    for (du, dv, ds, s) in [
        (1.0, 0.0, 0.0, sigma.center_px),
        (0.0, 1.0, 0.0, sigma.center_px),
        (0.0, 0.0, 1.0, sigma.surface_px),
    ] {
        let h = 0.5 * s.max(1e-3);
        let (a1, r1) = perturbed(du * h, dv * h, ds * h)?;
        let (a0, r0) = perturbed(-du * h, -dv * h, -ds * h)?;
        var_a += ((a1 - a0) / (2.0 * h) * s).powi(2);
        var_r += ((r1 - r0) / (2.0 * h) * s).powi(2);
    }
    Ok((var_a.sqrt(), var_r.sqrt()))
}

/// The exact inversion. Columns: the left/right silhouette columns lie in the two vertical
/// planes through the camera tangent to the ball, whose bisector is the ball centre's
/// direction. Rows, in the vertical plane through that direction (`tan e = (v − c_y)·cos α /
/// f_y`): the centre's elevation is the mean of the top and bottom tangent elevations; the ball
/// centre is `L − R` above the top surface; the body's top rim seen at the axis column is at
/// depth `D cos α + ρ` (camera above it: far rim) or `D cos α − ρ` (camera below: near rim).
/// Eliminating the unknown camera height `h`:
/// `D = (L − R − |a_s| ρ) / (a_s cos α − tan e_c)` with `a_s = (v_s − c_y)/f_y`.
fn pinhole(camera: &Camera, target: &Target, f: &Features) -> Result<(f64, f64), VisionError> {
    let left = camera.bearing_of_column(f.center_u - f.radius_u);
    let right = camera.bearing_of_column(f.center_u + f.radius_u);
    let alpha = 0.5 * (left + right);
    let c = alpha.cos();
    let elev = |v: f64| ((v - camera.cy) * c / camera.fy).atan();
    let e_c = 0.5 * (elev(f.center_v - f.radius_v) + elev(f.center_v + f.radius_v));
    let a_s = (f.surface_v - camera.cy) / camera.fy;
    let denom = a_s * c - e_c.tan();
    let num = target.l_m - target.ball_radius() - a_s.abs() * target.body_radius_m;
    let d = num / denom;
    if !(d.is_finite() && d > 0.0 && denom > 0.0) {
        return Err(VisionError::Rows {
            center_v_px: f.center_v,
            surface_v_px: f.surface_v,
        });
    }
    Ok((alpha, d))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_intrinsics() {
        // Issue / sec. 6.1: f_x = 540/tan(20°) ≈ 1483.6, f_y = 960/tan(35°) ≈ 1371.0.
        let c = Camera::thesis();
        assert!((c.fx - 1483.6).abs() < 0.05, "{}", c.fx);
        assert!((c.fy - 1371.0).abs() < 0.05, "{}", c.fy);
        assert_eq!((c.cx, c.cy), (539.5, 959.5));
        // The edge of the image is at half the field of view.
        assert!((c.bearing_of_column(c.cx - 540.0) - 20f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn pinhole_inverts_projected_geometry() {
        // Independent forward model: project the tangent columns/rows of a ball and the far rim
        // of the body for a known pose, invert.
        let cam = Camera::thesis();
        let t = Target::default();
        let r_ball = t.ball_radius();
        for &(d, alpha_deg, h) in &[(2.0, 10.0, 0.03), (0.8, -15.0, -0.04), (6.0, 0.0, 0.0)] {
            let alpha: f64 = f64::to_radians(alpha_deg);
            let (s, co) = alpha.sin_cos();
            // Ball centre, camera frame (X right = -sin, Z = cos).
            let yc = h - (t.l_m - r_ball);
            // Horizontal tangent directions.
            let delta = (r_ball / d).asin();
            let ul = cam.column_of_bearing(alpha + delta);
            let ur = cam.column_of_bearing(alpha - delta);
            // Vertical tangents in the plane through the centre direction.
            let dist = (d * d + yc * yc).sqrt();
            let e = (yc / d).atan();
            let dv = (r_ball / dist).asin();
            let row = |el: f64| cam.cy + cam.fy * el.tan() / co;
            let (vt, vb) = (row(e - dv), row(e + dv));
            let rim = if h >= 0.0 {
                d * co + t.body_radius_m
            } else {
                d * co - t.body_radius_m
            };
            let vs = cam.cy + cam.fy * h / rim;
            let f = Features {
                center_u: 0.5 * (ul + ur),
                center_v: 0.5 * (vt + vb),
                radius_u: 0.5 * (ur - ul),
                radius_v: 0.5 * (vb - vt),
                surface_v: vs,
            };
            let _ = s;
            let (a, r) = bearing_and_range(&cam, &t, RangeModel::Pinhole, &f).unwrap();
            assert!((a - alpha).abs() < 1e-9, "{a} vs {alpha}");
            assert!((r - d).abs() < 1e-9 * d, "{r} vs {d}");
            // The thesis model over-estimates range (roughly 5-15 % on this camera).
            let (_, rt) = bearing_and_range(&cam, &t, RangeModel::Thesis, &f).unwrap();
            assert!(rt > d, "thesis {rt} vs {d}");
        }
    }
}
