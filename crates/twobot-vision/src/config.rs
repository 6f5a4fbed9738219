//! `CAMERA.toml`: the camera, the target and the detector's colour mask and limits.
//!
//! Every section and field is optional; missing ones take the thesis' values (sec. 6.1,
//! Appendix C). See `docs/vision.md` for the documented file.

use serde::{Deserialize, Serialize};

use crate::{Camera, Target, VisionError};

/// The `[camera]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// Image width, px (thesis 1080, portrait).
    pub width_px: u32,
    /// Image height, px (thesis 1920).
    pub height_px: u32,
    /// Horizontal field of view, degrees (thesis 40).
    pub fov_x_deg: f64,
    /// Vertical field of view, degrees (thesis 70).
    pub fov_y_deg: f64,
    /// Optional focal length along `u`, px (default from `fov_x_deg`).
    pub fx_px: Option<f64>,
    /// Optional focal length along `v`, px (default from `fov_y_deg`).
    pub fy_px: Option<f64>,
    /// Optional principal point column (default `(width − 1)/2`).
    pub cx_px: Option<f64>,
    /// Optional principal point row (default `(height − 1)/2`).
    pub cy_px: Option<f64>,
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            width_px: 1080,
            height_px: 1920,
            fov_x_deg: 40.0,
            fov_y_deg: 70.0,
            fx_px: None,
            fy_px: None,
            cx_px: None,
            cy_px: None,
        }
    }
}

impl CameraSpec {
    /// The camera this table describes.
    pub fn camera(&self) -> Result<Camera, VisionError> {
        let mut c = Camera::from_fov(
            self.width_px,
            self.height_px,
            self.fov_x_deg.to_radians(),
            self.fov_y_deg.to_radians(),
        )?;
        let positive = |field: &'static str, x: Option<f64>, dflt: f64| match x {
            None => Ok(dflt),
            Some(v) if v.is_finite() && v > 0.0 => Ok(v),
            Some(v) => Err(VisionError::Config {
                field,
                reason: format!("must be positive, got {v}"),
            }),
        };
        c.fx = positive("camera.fx_px", self.fx_px, c.fx)?;
        c.fy = positive("camera.fy_px", self.fy_px, c.fy)?;
        c.cx = positive("camera.cx_px", self.cx_px, c.cx)?;
        c.cy = positive("camera.cy_px", self.cy_px, c.cy)?;
        Ok(c)
    }
}

/// The `[color]` table: the HSV mask of the ball (Appendix C's `findCenter`: hue 45/256 …
/// 100/256 of the circle, saturation 25/256 … 200/256), plus a minimum value that Appendix C
/// does not have (near-black pixels have an arbitrary hue).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ColorMask {
    /// Hue range, degrees in [0, 360).
    pub hue_deg: [f64; 2],
    /// Saturation range in [0, 1].
    pub saturation: [f64; 2],
    /// Minimum HSV value (max channel) in [0, 1].
    pub value_min: f64,
}

impl Default for ColorMask {
    fn default() -> Self {
        Self {
            hue_deg: [45.0 / 256.0 * 360.0, 100.0 / 256.0 * 360.0],
            saturation: [25.0 / 256.0, 200.0 / 256.0],
            value_min: 0.06,
        }
    }
}

impl ColorMask {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), VisionError> {
        let [h0, h1] = self.hue_deg;
        let [s0, s1] = self.saturation;
        if !(h0.is_finite()
            && h1.is_finite()
            && (0.0..=360.0).contains(&h0)
            && h0 < h1
            && h1 <= 360.0)
        {
            return Err(VisionError::Config {
                field: "color.hue_deg",
                reason: format!("must be an increasing pair in [0, 360], got [{h0}, {h1}]"),
            });
        }
        if !((0.0..=1.0).contains(&s0) && (0.0..=1.0).contains(&s1) && s0 < s1) {
            return Err(VisionError::Config {
                field: "color.saturation",
                reason: format!("must be an increasing pair in [0, 1], got [{s0}, {s1}]"),
            });
        }
        if !(0.0..1.0).contains(&self.value_min) {
            return Err(VisionError::Config {
                field: "color.value_min",
                reason: format!("must be in [0, 1), got {}", self.value_min),
            });
        }
        Ok(())
    }

    /// Whether an sRGB pixel is in the mask.
    #[inline]
    pub fn contains(&self, r: u8, g: u8, b: u8) -> bool {
        if (r.max(g).max(b) as f32) < self.value_min as f32 * 255.0 {
            return false;
        }
        let Some((h, s)) = crate::color::hue_saturation(r, g, b) else {
            return false;
        };
        s >= self.saturation[0] as f32
            && s <= self.saturation[1] as f32
            && h >= self.hue_deg[0] as f32
            && h <= self.hue_deg[1] as f32
    }
}

/// The `[detector]` table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorSpec {
    /// Smallest ball radius considered, px.
    pub min_radius_px: f64,
    /// Largest ball radius considered, px.
    pub max_radius_px: f64,
    /// Detections below this confidence are reported as not found.
    pub min_confidence: f64,
    /// Minimum ball chroma: median `(G − (R+B)/2) / luminance` in linear light inside the
    /// ball (a tennis ball ≈ 0.8-1; pale greenish walls ≈ 0.1). Confidence falls off below it;
    /// the colour mask keeps only pixels of at least half of it.
    pub min_chroma: f64,
}

impl Default for DetectorSpec {
    fn default() -> Self {
        Self {
            min_radius_px: 2.5,
            max_radius_px: 260.0,
            min_confidence: 0.5,
            min_chroma: 0.4,
        }
    }
}

/// A whole `CAMERA.toml`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisionConfig {
    /// `[camera]`.
    pub camera: CameraSpec,
    /// `[target]`.
    pub target: Target,
    /// `[color]`.
    pub color: ColorMask,
    /// `[detector]`.
    pub detector: DetectorSpec,
}

impl VisionConfig {
    /// Parses and validates a `CAMERA.toml`.
    pub fn from_toml(text: &str) -> Result<Self, VisionError> {
        let c: Self = toml::from_str(text).map_err(|e| VisionError::Parse {
            message: e.to_string(),
        })?;
        c.validate()?;
        Ok(c)
    }

    /// Checks every table.
    pub fn validate(&self) -> Result<(), VisionError> {
        self.camera.camera()?;
        self.target.validate()?;
        self.color.validate()?;
        let d = &self.detector;
        if !(d.min_radius_px.is_finite()
            && d.min_radius_px >= 1.0
            && d.max_radius_px > d.min_radius_px)
        {
            return Err(VisionError::Config {
                field: "detector.min_radius_px, max_radius_px",
                reason: format!(
                    "must satisfy 1 <= min_radius_px < max_radius_px, got {} and {}",
                    d.min_radius_px, d.max_radius_px
                ),
            });
        }
        if !(0.0..=1.0).contains(&d.min_confidence) {
            return Err(VisionError::Config {
                field: "detector.min_confidence",
                reason: format!("must be in [0, 1], got {}", d.min_confidence),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hsv_mask_matches_appendix_c() {
        let m = ColorMask::default();
        // Pure green: hue 120°, s = 1 > 200/256 -> rejected (Appendix C's sathigh).
        assert!(!m.contains(0, 255, 0));
        // A tennis-ball green (hue ~105°, s ~0.6) is in.
        assert!(m.contains(97, 179, 69));
        // Grey has no hue; red, blue are out.
        assert!(!m.contains(120, 120, 120));
        assert!(!m.contains(200, 40, 40));
        assert!(!m.contains(40, 40, 200));
        // Hue limits: 63.28° .. 140.63°.
        assert!((m.hue_deg[0] - 63.28125).abs() < 1e-9 && (m.hue_deg[1] - 140.625).abs() < 1e-9);
    }

    #[test]
    fn toml_defaults_and_errors() {
        let c = VisionConfig::from_toml("").unwrap();
        assert_eq!(c.camera.width_px, 1080);
        let e = VisionConfig::from_toml("[camera]\nfov_x_deg = 200.0").unwrap_err();
        assert!(e.to_string().contains("fov_x"), "{e}");
        let e = VisionConfig::from_toml("[target]\nl_m = 0.01").unwrap_err();
        assert!(e.to_string().contains("l_m"), "{e}");
        let e = VisionConfig::from_toml("[camera]\nzoom = 2").unwrap_err();
        assert!(e.to_string().contains("zoom"), "{e}");
    }
}
