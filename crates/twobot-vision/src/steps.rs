//! From a step's two frames and turret angles to a [`twobot_geom::StepMeasurement`].
//!
//! Per step, the stationary robot's frame sees the mover and the mover's frame sees the
//! stationary robot. Bearings add the turret encoder angle (eq. 46): `α_s = α_turret,s +
//! α_image,s`, `α_t = α_turret,m + α_image,m`; the range is the mean of both frames' ranges (as
//! the thesis did, sec. 6.1 and Appendix C's `singleExp`: `r = (rL + rR)/2`).
//!
//! Experiment folders name frames `step<NNN>_robot<K>.<ext>`: step number zero-padded to at
//! least three digits, robot 1 or 2, extension `png`, `jpg` or `jpeg` (any case), e.g.
//! `step001_robot2.jpg`.

use std::path::{Path, PathBuf};

use twobot_geom::{Robot, StepMeasurement};

use crate::{FrameMeasurement, VisionError};

/// Frame extensions looked for, in order.
pub const EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// The frame file stem of a step and robot: `step001_robot1`.
pub fn frame_stem(step: u32, robot: Robot) -> String {
    format!("step{step:03}_robot{}", robot.number())
}

/// The frame of a step and robot in `dir`, if there is exactly one (any supported extension,
/// any case). Two files for the same frame are an error.
pub fn find_frame(dir: &Path, step: u32, robot: Robot) -> Result<Option<PathBuf>, VisionError> {
    let stem = frame_stem(step, robot);
    let entries = std::fs::read_dir(dir).map_err(|e| VisionError::Folder {
        dir: dir.to_path_buf(),
        reason: e.to_string(),
    })?;
    let mut found = Vec::new();
    for entry in entries.flatten() {
        let path = entry.path();
        let (Some(s), Some(ext)) = (
            path.file_stem().and_then(|s| s.to_str()),
            path.extension().and_then(|e| e.to_str()),
        ) else {
            continue;
        };
        if s == stem && EXTENSIONS.contains(&ext.to_ascii_lowercase().as_str()) {
            found.push(path);
        }
    }
    found.sort();
    match found.len() {
        0 => Ok(None),
        1 => Ok(found.pop()),
        _ => Err(VisionError::AmbiguousFrame {
            stem,
            dir: dir.to_path_buf(),
            files: found,
        }),
    }
}

/// One step's measurement from both frames (eq. 46, range averaged over both frames).
/// `turret_*` in rad, counter-clockwise from each robot's heading.
pub fn step_measurement(
    stationary: &FrameMeasurement,
    turret_stationary: f64,
    mover: &FrameMeasurement,
    turret_mover: f64,
) -> Result<StepMeasurement, VisionError> {
    let r = 0.5 * (stationary.range_m + mover.range_m);
    StepMeasurement::new(
        r,
        turret_stationary + stationary.alpha_image,
        turret_mover + mover.alpha_image,
    )
    .map_err(VisionError::from)
}

/// Standard deviation of the step's range (the mean of both frames' ranges, errors
/// independent), m.
pub fn step_range_sigma(stationary: &FrameMeasurement, mover: &FrameMeasurement) -> f64 {
    0.5 * stationary.sigma_range_m.hypot(mover.sigma_range_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Detection, FeatureSigma, Features};

    fn fm(alpha_image: f64, range_m: f64) -> FrameMeasurement {
        let features = Features {
            center_u: 0.0,
            center_v: 0.0,
            radius_u: 1.0,
            radius_v: 1.0,
            surface_v: 5.0,
        };
        FrameMeasurement {
            detection: Detection {
                features,
                sigma: FeatureSigma {
                    center_px: 0.1,
                    surface_px: 0.1,
                },
                confidence: 1.0,
                inlier_fraction: 1.0,
                arc_coverage: 1.0,
                body_ratio: 0.1,
            },
            alpha_image,
            range_m,
            sigma_alpha_image: 1e-4,
            sigma_range_m: 0.01 * range_m,
        }
    }

    #[test]
    fn eq_46_and_mean_range() {
        let m = step_measurement(&fm(0.1, 2.0), 0.5, &fm(-0.2, 2.2), 3.0).unwrap();
        assert!((m.r() - 2.1).abs() < 1e-12);
        assert!((m.alpha_s() - 0.6).abs() < 1e-12);
        assert!((m.alpha_t() - 2.8).abs() < 1e-12);
        // σ of the mean of 2.0 ± 0.02 and 2.2 ± 0.022: ½·√(0.02² + 0.022²).
        let s = step_range_sigma(&fm(0.1, 2.0), &fm(-0.2, 2.2));
        assert!((s - 0.5 * (0.02f64.powi(2) + 0.022f64.powi(2)).sqrt()).abs() < 1e-15);
        assert_eq!(frame_stem(7, Robot::Two), "step007_robot2");
        assert_eq!(frame_stem(1234, Robot::One), "step1234_robot1");
    }
}
