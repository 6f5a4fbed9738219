//! The camera's range reading as a depth: on MRCLAM the reading of a subject at bearing `β`
//! is close to `s · r · cos β` (the distance along the optical axis, times a scale `s` for the
//! kind of subject), not the range `r` itself — the relative range error falls from +3 % at
//! the image centre to −10 % at its edges (±33°), a parabola in `β` whose curvature is the
//! cosine's (docs/mrclam.md). [`RangeCorrection`] undoes that; [`crate::calibrate`] measures
//! it against the truth.

use crate::{Dataset, MrclamError, Subject};

/// How range readings are turned back into ranges: `r = reading / (s · cos β)` with `depth`,
/// `r = reading / s` without, `s` the scale of the subject's kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeCorrection {
    /// The readings are depths along the optical axis (divide by `cos β`).
    pub depth: bool,
    /// Scale of the readings of robots.
    pub robot_scale: f64,
    /// Scale of the readings of landmarks.
    pub landmark_scale: f64,
}

impl Default for RangeCorrection {
    /// The readings as logged.
    fn default() -> Self {
        Self {
            depth: false,
            robot_scale: 1.0,
            landmark_scale: 1.0,
        }
    }
}

/// Largest bearing the depth correction accepts, rad (`cos β` ≥ 0.5; MRCLAM's camera sees
/// ±34°).
pub const MAX_DEPTH_BEARING_RAD: f64 = std::f64::consts::FRAC_PI_3;

impl RangeCorrection {
    /// Whether this leaves every reading as it is.
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// The range of a reading `reading_m` at bearing `bearing_rad`, of a landmark or a robot;
    /// `None` past [`MAX_DEPTH_BEARING_RAD`] when `depth` is set.
    pub fn range(&self, reading_m: f64, bearing_rad: f64, landmark: bool) -> Option<f64> {
        let scale = if landmark {
            self.landmark_scale
        } else {
            self.robot_scale
        };
        if !self.depth {
            return Some(reading_m / scale);
        }
        (bearing_rad.abs() <= MAX_DEPTH_BEARING_RAD)
            .then(|| reading_m / (scale * bearing_rad.cos()))
    }

    fn check(&self) -> Result<(), MrclamError> {
        for (what, s) in [
            ("robot range scale", self.robot_scale),
            ("landmark range scale", self.landmark_scale),
        ] {
            if !(s.is_finite() && (0.5..=2.0).contains(&s)) {
                return Err(MrclamError::invalid(
                    what,
                    format!("must lie between 0.5 and 2, got {s}"),
                ));
            }
        }
        Ok(())
    }
}

impl Dataset {
    /// The dataset with every range reading of a known subject corrected by `c`; readings the
    /// correction cannot serve (past [`MAX_DEPTH_BEARING_RAD`]) are dropped, and their number
    /// returned beside it.
    pub fn with_range_correction(
        &self,
        c: &RangeCorrection,
    ) -> Result<(Dataset, usize), MrclamError> {
        c.check()?;
        let mut out = self.clone();
        let mut dropped = 0;
        for r in &mut out.robots {
            r.readings.retain_mut(|m| {
                let landmark = match self.subject(m.barcode) {
                    Some(Subject::Landmark(_)) => true,
                    Some(Subject::Robot(_)) => false,
                    None => return true,
                };
                match c.range(m.range_m, m.bearing_rad, landmark) {
                    Some(range) => {
                        m.range_m = range;
                        true
                    }
                    None => {
                        dropped += 1;
                        false
                    }
                }
            });
        }
        Ok((out, dropped))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_depth_reading_comes_back_as_the_range() {
        // A subject 3 m away at 30°: its depth along the axis is 3 cos 30° = 2.598 m; a camera
        // reading 4 % long logs 1.04 × 2.598 m.
        let c = RangeCorrection {
            depth: true,
            robot_scale: 1.04,
            landmark_scale: 1.02,
        };
        let beta = 30f64.to_radians();
        let reading = 1.04 * 3.0 * (3f64.sqrt() / 2.0);
        assert!((c.range(reading, beta, false).unwrap() - 3.0).abs() < 1e-12);
        assert!((c.range(1.02 * 2.0, 0.0, true).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(c.range(1.0, 1.2, true), None);
        assert!(RangeCorrection::default().is_identity());
        assert_eq!(RangeCorrection::default().range(2.5, 0.4, true), Some(2.5));
    }

    #[test]
    fn scales_outside_reason_are_refused() {
        let c = RangeCorrection {
            robot_scale: 0.0,
            ..RangeCorrection::default()
        };
        assert!(c.check().is_err());
    }
}
