#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod ball_model;
mod camera;
mod color;
mod config;
mod detect;
mod error;
pub mod labelled;
#[cfg(feature = "opencv")]
mod opencv_backend;
pub mod quality;
pub mod steps;
pub mod synth;

pub use camera::{
    Camera, Features, RangeModel, Target, bearing_and_range, bearing_and_range_sigma,
};
pub use config::{CameraSpec, ColorMask, DetectorSpec, VisionConfig};
pub use detect::{Detection, Detector, FeatureSigma, RustDetector};
#[cfg(feature = "opencv")]
pub use opencv_backend::OpenCvDetector;

pub use error::VisionError;

/// Decodes an encoded frame (PNG or JPEG) into 8-bit RGB.
pub fn decode(bytes: &[u8]) -> Result<image::RgbImage, VisionError> {
    if bytes.is_empty() {
        return Err(VisionError::Decode {
            reason: "empty file".into(),
        });
    }
    let format = image::guess_format(bytes).map_err(|e| VisionError::Decode {
        reason: e.to_string(),
    })?;
    if !matches!(format, image::ImageFormat::Png | image::ImageFormat::Jpeg) {
        return Err(VisionError::Decode {
            reason: format!("unsupported format {format:?} (PNG or JPEG)"),
        });
    }
    // JPEG decoders fill a truncated scan with grey instead of failing; a complete file ends
    // with the end-of-image marker (allowing a little trailing padding).
    if format == image::ImageFormat::Jpeg {
        let tail = &bytes[bytes.len().saturating_sub(1024)..];
        if !tail.windows(2).any(|w| w == [0xFF, 0xD9]) {
            return Err(VisionError::Decode {
                reason: "truncated JPEG (no end-of-image marker)".into(),
            });
        }
    }
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(16_384);
    limits.max_image_height = Some(16_384);
    limits.max_alloc = Some(1 << 30);
    reader.limits(limits);
    let img = reader.decode().map_err(|e| VisionError::Decode {
        reason: e.to_string(),
    })?;
    Ok(img.to_rgb8())
}

/// Bearing and range from one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameMeasurement {
    /// The detection it came from.
    pub detection: Detection,
    /// `α_image` (eq. 47 or the pinhole bisector), rad, counter-clockwise.
    pub alpha_image: f64,
    /// Horizontal range to the target's axis, m.
    pub range_m: f64,
    /// Standard deviation of `alpha_image` from the features' pixel σ's, rad.
    pub sigma_alpha_image: f64,
    /// Standard deviation of `range_m` from the features' pixel σ's, m.
    pub sigma_range_m: f64,
}

/// Detects the target in a frame and converts it with the chosen model.
pub fn measure(
    detector: &dyn Detector,
    config: &VisionConfig,
    model: RangeModel,
    frame: &image::RgbImage,
) -> Result<FrameMeasurement, VisionError> {
    let camera = config.camera.camera()?;
    if frame.width() != camera.width || frame.height() != camera.height {
        return Err(VisionError::FrameSize {
            got_w: frame.width(),
            got_h: frame.height(),
            want_w: camera.width,
            want_h: camera.height,
        });
    }
    let detection = detector.detect(frame)?;
    let (alpha_image, range_m) =
        bearing_and_range(&camera, &config.target, model, &detection.features)?;
    let (sigma_alpha_image, sigma_range_m) = bearing_and_range_sigma(
        &camera,
        &config.target,
        model,
        &detection.features,
        &detection.sigma,
    )?;
    Ok(FrameMeasurement {
        detection,
        alpha_image,
        range_m,
        sigma_alpha_image,
        sigma_range_m,
    })
}
