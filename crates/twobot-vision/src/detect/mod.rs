//! Ball and body detection: the [`Detector`] trait, the pure-Rust backend and the stages both
//! backends share (sub-pixel ball edges, body top surface, confidence), one module each.
//!
//! Pure-Rust pipeline:
//! 1. HSV mask (Appendix C thresholds, [`crate::ColorMask`]) with a chroma floor on 2 × 2 block
//!    means, connected components → candidate blobs.
//! 2. For each candidate, rays from its centre; on each ray the colours just inside and just
//!    beyond the nominal edge (linear light: a mixed edge pixel is a linear mix of both colours
//!    only there) and the edge's width; every sample projected on the segment from the inside
//!    colour to the colour a little beyond it (so a third colour past the edge does not move the
//!    crossing), and the first 50 % crossing that stays outside for a tenth of the radius,
//!    interpolated to sub-pixel.
//! 3. RANSAC then least squares of an axis-aligned ellipse `((u−u_c)/r_u)² + ((v−v_c)/r_v)² = 1`
//!    to the crossings (rays cut by an occluder or the frame border are outliers or dropped);
//!    three passes, each from the last fit. Balls under 4 px are then refined by the blur-aware
//!    model fit of `ball_model`.
//! 4. The body's top surface: in two bands beside the stick, below the ball, the row that best
//!    separates background above from a dark body below (mean linear luminance), refined to the
//!    50 % crossing.
//! 5. Confidence from the fraction of edge points on the ellipse, the arc they cover, the aspect
//!    and the body's darkness; the most confident candidate above `min_confidence` wins,
//!    otherwise [`VisionError::NotFound`].

mod blobs;
mod ellipse;
mod rays;
mod score;
mod surface;
mod view;

use image::RgbImage;

pub(crate) use ellipse::solve;
#[cfg(feature = "opencv")]
pub(crate) use rays::center_sigma;
pub(crate) use rays::{BallFit, Candidate, predicted_aspect, refine_ball};
use score::{Scores, ball_colour};
use surface::find_surface;
pub(crate) use view::{View, greenness, srgb_lut};

use crate::{Camera, Features, VisionConfig, VisionError};
use blobs::blobs;

/// A detected target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Ball centre, radii and the body's top surface row.
    pub features: Features,
    /// Their standard deviations.
    pub sigma: FeatureSigma,
    /// In [0, 1].
    pub confidence: f64,
    /// Fraction of the ball's edge points on the fitted ellipse.
    pub inlier_fraction: f64,
    /// Fraction of the ball's outline covered by edge points.
    pub arc_coverage: f64,
    /// Mean luminance below the top surface over that above (dark body: small).
    pub body_ratio: f64,
}

/// Standard deviations of a detection's features, px: from the ball's edge residuals (or the
/// blur-aware fit of a small ball) and the spread of the top-surface edge across the body's
/// columns. Noise and texture show in them; a bias of the edge model does not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureSigma {
    /// Ball centre, either axis.
    pub center_px: f64,
    /// Top-surface row.
    pub surface_px: f64,
}

/// A target detector (one per backend).
pub trait Detector: Send + Sync {
    /// Backend name.
    fn name(&self) -> &'static str;
    /// Finds the target, or [`VisionError::NotFound`] when there is none.
    fn detect(&self, frame: &RgbImage) -> Result<Detection, VisionError>;
}

/// The pure-Rust backend.
#[derive(Debug, Clone)]
pub struct RustDetector {
    setup: Setup,
}

/// What every backend holds: the validated configuration, its camera and the sRGB table.
#[derive(Debug, Clone)]
pub(crate) struct Setup {
    pub config: VisionConfig,
    pub camera: Camera,
    pub lut: [f32; 256],
}

impl Setup {
    pub(crate) fn new(config: &VisionConfig) -> Result<Self, VisionError> {
        config.validate()?;
        Ok(Self {
            config: *config,
            camera: config.camera.camera()?,
            lut: srgb_lut(),
        })
    }
}

impl RustDetector {
    /// A detector for a configuration.
    pub fn new(config: &VisionConfig) -> Result<Self, VisionError> {
        Ok(Self {
            setup: Setup::new(config)?,
        })
    }

    fn candidates(&self, frame: &RgbImage) -> Vec<Candidate> {
        blobs(
            frame,
            &self.setup.config.color,
            (&self.setup.lut, 0.5 * self.setup.config.detector.min_chroma),
            2,
            self.setup.config.detector.min_radius_px,
            self.setup.config.detector.max_radius_px,
        )
    }
}

/// Balls whose ray fit is smaller than this radius (px) are refined by the blur-aware model
/// fit. Above it the ray edges are the better estimate (seeded synthetic sets, 200 frames per
/// class, balls under 8 px: mean |range error| medium 0.33 % by rays, 0.43 % by the model, hard
/// 0.44 % and 0.62 %); below it, on a blurred
/// JPEG ball a few pixels across, the rays fit too small (the development set's `dev_003`:
/// −6.4 % by rays, −1.2 % by the model).
const SMALL_BALL_PX: f64 = 4.0;

/// One fitted ball as a detection: radius range (when `check_radius`), body below, confidence
/// above the minimum; or why not.
fn assess(
    view: &View,
    config: &VisionConfig,
    camera: &Camera,
    fit: &BallFit,
    check_radius: bool,
) -> Result<Detection, String> {
    let r = fit.ru.max(fit.rv);
    if check_radius && (r < config.detector.min_radius_px || r > config.detector.max_radius_px) {
        return Err(format!("ball radius {r:.1} px out of range"));
    }
    let surface =
        find_surface(view, &config.target, (fit.uc, fit.vc, fit.ru, fit.rv)).ok_or_else(|| {
            format!(
                "no dark body below the green blob at ({:.0}, {:.0})",
                fit.uc, fit.vc
            )
        })?;
    let (green, lum) = ball_colour(view, fit);
    let scores = Scores::new(
        fit.inlier_fraction,
        fit.coverage,
        fit.ru / fit.rv,
        predicted_aspect(camera, fit.uc, fit.vc),
        surface.ratio,
        surface.body_luminance / lum.max(1e-6),
        green / lum.max(1e-6),
        config.detector.min_chroma,
    );
    let conf = scores.confidence();
    if conf < config.detector.min_confidence {
        return Err(format!(
            "blob at ({:.0}, {:.0}) has confidence {conf:.2} (shape {:.2}, arc {:.2}, aspect {:.2}, body {:.2}, contrast {:.2}, chroma {:.2})",
            fit.uc,
            fit.vc,
            scores.shape,
            scores.arc,
            scores.aspect,
            scores.body,
            scores.contrast,
            scores.chroma
        ));
    }
    Ok(Detection {
        features: Features {
            center_u: fit.uc,
            center_v: fit.vc,
            radius_u: fit.ru,
            radius_v: fit.rv,
            surface_v: surface.row,
        },
        sigma: FeatureSigma {
            center_px: fit.center_sigma_px,
            surface_px: surface.sigma_px,
        },
        confidence: conf,
        inlier_fraction: fit.inlier_fraction,
        arc_coverage: fit.coverage,
        body_ratio: surface.ratio,
    })
}

/// Shared verification of ball fits: body search, confidence, best candidate.
pub(crate) fn verify(
    view: &View,
    config: &VisionConfig,
    camera: &Camera,
    fits: impl IntoIterator<Item = BallFit>,
) -> Result<Detection, VisionError> {
    let mut best: Option<Detection> = None;
    let mut reasons = Vec::new();
    for fit in fits {
        let small = fit.ru.max(fit.rv) < SMALL_BALL_PX;
        // A small ball's model fit is costly: only for a candidate that passes as it is (its
        // radius aside: rays fit a blurred small ball too small).
        let assessed = if small {
            assess(view, config, camera, &fit, false).and_then(|_| {
                let refined = crate::ball_model::fit(
                    view,
                    (fit.uc, fit.vc, fit.ru, fit.rv),
                    predicted_aspect(camera, fit.uc, fit.vc),
                )
                .map_or(fit, |m| BallFit {
                    uc: m.uc,
                    vc: m.vc,
                    ru: m.ru,
                    rv: m.rv,
                    // The model's formal σ does not see its own misfit: never below the edge
                    // fit's.
                    center_sigma_px: fit.center_sigma_px.max(m.sigma_u_px.max(m.sigma_v_px)),
                    ..fit
                });
                assess(view, config, camera, &refined, true)
            })
        } else {
            assess(view, config, camera, &fit, true)
        };
        match assessed {
            Ok(d) => {
                if best.is_none_or(|b| d.confidence > b.confidence) {
                    best = Some(d);
                }
            }
            Err(why) => reasons.push(why),
        }
    }
    best.ok_or_else(|| VisionError::NotFound {
        reasons: reasons.into_iter().take(12).collect(),
    })
}

impl Detector for RustDetector {
    fn name(&self) -> &'static str {
        "rust"
    }

    fn detect(&self, frame: &RgbImage) -> Result<Detection, VisionError> {
        let view = View::new(frame, &self.setup.lut);
        let fits: Vec<BallFit> = self
            .candidates(frame)
            .into_iter()
            .enumerate()
            .filter_map(|(i, c)| refine_ball(&view, c, &self.setup.camera, i as u64))
            .collect();
        verify(&view, &self.setup.config, &self.setup.camera, fits)
    }
}
