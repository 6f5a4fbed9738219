//! The OpenCV backend (cargo feature `opencv`): `cvtColor` to HSV, `inRange` with the same
//! Appendix C thresholds and the same chroma floor (`LUT`, `transform`, `compare`),
//! `findContours` (external, full chain), `fitEllipse` per contour with two trimming passes
//! (contour points off the ellipse, e.g. along an occluder, are dropped and the ellipse
//! refitted). From each contour's ellipse on, the stages are the pure-Rust backend's: the
//! sub-pixel ray edges and RANSAC ellipse, the small-ball model fit, the body's top surface,
//! the chroma check, the σ's and the confidence; so both backends differ only in how the ball
//! is found (mask and contours) and in the start of its fit.

use image::RgbImage;
use opencv::core::{self, Mat, Point, Scalar, Vec3b, Vector};
use opencv::imgproc;

use crate::detect::{BallFit, Candidate, Setup, View, center_sigma, refine_ball, verify};
use crate::{Detection, Detector, VisionConfig, VisionError};

/// The OpenCV backend.
#[derive(Debug, Clone)]
pub struct OpenCvDetector {
    setup: Setup,
}

impl OpenCvDetector {
    /// A detector for a configuration.
    pub fn new(config: &VisionConfig) -> Result<Self, VisionError> {
        Ok(Self {
            setup: Setup::new(config)?,
        })
    }

    fn fits(&self, frame: &RgbImage, view: &View) -> opencv::Result<Vec<BallFit>> {
        let (w, h) = (frame.width() as i32, frame.height() as i32);
        let rgb = Mat::new_rows_cols_with_bytes::<Vec3b>(h, w, frame.as_raw())?;
        let mut hsv = Mat::default();
        imgproc::cvt_color_def(&rgb, &mut hsv, imgproc::COLOR_RGB2HSV)?;
        // 8-bit OpenCV HSV: H = hue/2 in [0, 180), S and V in [0, 255].
        let c = &self.setup.config.color;
        let lower = Scalar::new(
            (c.hue_deg[0] / 2.0).ceil(),
            (c.saturation[0] * 255.0).ceil(),
            (c.value_min * 255.0).ceil(),
            0.0,
        );
        let upper = Scalar::new(
            (c.hue_deg[1] / 2.0).floor(),
            (c.saturation[1] * 255.0).floor(),
            255.0,
            0.0,
        );
        let mut hue_mask = Mat::default();
        core::in_range(&hsv, &lower, &upper, &mut hue_mask)?;
        // The chroma floor shared with the pure-Rust backend, in linear light:
        // (1 − k)·G − (R + B)/2 ≥ 0 with k = min_chroma/2 (`LUT` decodes sRGB, `transform`
        // mixes the channels).
        let lut = Mat::from_slice(&self.setup.lut)?;
        let mut linear = Mat::default();
        core::lut(&rgb, &lut, &mut linear)?;
        let k = 0.5 * self.setup.config.detector.min_chroma as f32;
        let mix = Mat::from_slice_2d(&[[-0.5f32, 1.0 - k, -0.5]])?;
        let mut chroma = Mat::default();
        core::transform(&linear, &mut chroma, &mix)?;
        let mut chroma_mask = Mat::default();
        core::compare(&chroma, &Scalar::all(0.0), &mut chroma_mask, core::CMP_GE)?;
        let mut mask = Mat::default();
        core::bitwise_and(&hue_mask, &chroma_mask, &mut mask, &core::no_array())?;
        let mut contours: Vector<Vector<Point>> = Vector::new();
        imgproc::find_contours(
            &mask,
            &mut contours,
            imgproc::RETR_EXTERNAL,
            imgproc::CHAIN_APPROX_NONE,
            Point::new(0, 0),
        )?;
        let d = &self.setup.config.detector;
        let mut scored: Vec<(f64, Vector<Point>)> = Vec::new();
        for contour in contours.iter() {
            if contour.len() < 8 {
                continue;
            }
            let area = imgproc::contour_area_def(&contour)?;
            let r = (area / std::f64::consts::PI).sqrt();
            if r < 0.7 * d.min_radius_px || r > 1.3 * d.max_radius_px {
                continue;
            }
            scored.push((area, contour));
        }
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        scored.truncate(32);
        let mut fits = Vec::new();
        for (area, contour) in scored {
            // Points on the frame border are not the ball's outline.
            let mut pts: Vector<Point> = contour
                .iter()
                .filter(|p| p.x > 0 && p.y > 0 && p.x < w - 1 && p.y < h - 1)
                .collect();
            let total = pts.len();
            let mut model = None;
            for _ in 0..3 {
                if pts.len() < 6 {
                    break;
                }
                let e = imgproc::fit_ellipse(&pts)?;
                let (a, b) = (e.size.width as f64 / 2.0, e.size.height as f64 / 2.0);
                let th = (e.angle as f64).to_radians();
                // Contour points are the outermost mask pixel centres: the edge is half a pixel out.
                let ru = (a * th.cos()).hypot(b * th.sin()) + 0.5;
                let rv = (a * th.sin()).hypot(b * th.cos()) + 0.5;
                let m = (e.center.x as f64, e.center.y as f64, ru, rv);
                let tol = (0.05 * ru.max(rv)).clamp(1.0, 3.0);
                // Distance of a contour point (a pixel centre) from the ellipse through the
                // pixel centres.
                let residual = |p: &Point| {
                    let (du, dv) = (p.x as f64 - m.0, p.y as f64 - m.1);
                    let q = ((du / (m.2 - 0.5)).powi(2) + (dv / (m.3 - 0.5)).powi(2)).sqrt();
                    (du.hypot(dv) * (1.0 - 1.0 / q.max(1e-9))).abs()
                };
                let kept: Vector<Point> = pts.iter().filter(|p| residual(p) < tol).collect();
                let rms = (kept.iter().map(|p| residual(&p).powi(2)).sum::<f64>()
                    / kept.len().max(1) as f64)
                    .sqrt();
                model = Some((m, kept.len(), rms));
                pts = kept;
            }
            let Some(((uc, vc, ru, rv), inliers, rms)) = model else {
                continue;
            };
            if !(ru.is_finite() && rv.is_finite() && ru > 0.5 && rv > 0.5) {
                continue;
            }
            // Arc covered: perimeter points kept against the ellipse's perimeter.
            let perimeter = std::f64::consts::PI
                * (3.0 * (ru + rv) - ((3.0 * ru + rv) * (ru + 3.0 * rv)).sqrt());
            let coverage = (inliers as f64 / perimeter).min(1.0);
            let filled = (area / (std::f64::consts::PI * ru * rv)).min(1.0);
            // The sub-pixel stage shared with the pure-Rust backend (colour-projected edge
            // crossings along rays, RANSAC ellipse) from the contour's ellipse; the contour fit
            // where it finds no edge.
            let candidate = Candidate {
                uc,
                vc,
                r: (ru * rv).sqrt(),
            };
            if let Some(fit) = refine_ball(view, candidate, &self.setup.camera, fits.len() as u64) {
                fits.push(fit);
                continue;
            }
            fits.push(BallFit {
                uc,
                vc,
                ru,
                rv,
                inlier_fraction: if total == 0 {
                    0.0
                } else {
                    inliers as f64 / total as f64
                },
                coverage: coverage.min(filled.max(coverage)),
                // Contour points are whole pixels: at least the quantisation's 1/√12 px.
                center_sigma_px: center_sigma(rms.max(12f64.sqrt().recip()), inliers),
            });
        }
        Ok(fits)
    }
}

impl Detector for OpenCvDetector {
    fn name(&self) -> &'static str {
        "opencv"
    }

    fn detect(&self, frame: &RgbImage) -> Result<Detection, VisionError> {
        let view = View::new(frame, &self.setup.lut);
        let fits = self.fits(frame, &view).map_err(|e| VisionError::Backend {
            reason: e.to_string(),
        })?;
        verify(&view, &self.setup.config, &self.setup.camera, fits)
    }
}
