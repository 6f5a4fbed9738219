//! Detection quality on seeded synthetic frame sets (the quality bars of `docs/performance.md`).

use statrs::statistics::{Data, OrderStatistics};

use crate::synth::{Difficulty, random_scene, render};
use crate::{Detector, RangeModel, VisionConfig, VisionError, measure};

/// Outcome of a detector on one synthetic set.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QualityReport {
    /// Frames in the set.
    pub frames: usize,
    /// Frames with a target.
    pub with_target: usize,
    /// Correct detections (within `max(3 px, r/2)` of the true ball centre).
    pub found: usize,
    /// Detections of something else (any detection on a frame without a target).
    pub wrong: usize,
    /// `|bearing error|` of the correct detections, degrees, sorted.
    pub bearing_err_deg: Vec<f64>,
    /// `|range error| / range` of the correct detections, sorted.
    pub range_rel_err: Vec<f64>,
    /// Frame index and what went wrong, for misses and wrong objects.
    pub failures: Vec<(usize, String)>,
}

/// The `q`-quantile of the data (statrs' definition, R's type 8: median-unbiased linear
/// interpolation between order statistics), `NaN` when empty or `q ∉ [0, 1]`.
pub fn quantile(data: &[f64], q: f64) -> f64 {
    Data::new(data.to_vec()).quantile(q)
}

/// What a scored frame's truth holds (pixels, rad, m).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Truth {
    pub center_u: f64,
    pub center_v: f64,
    pub radius_u: f64,
    pub bearing: f64,
    pub range_m: f64,
}

impl QualityReport {
    /// Scores one frame's result: `truth = None` for a frame without the target. A detection
    /// counts as the target within `max(3 px, r/2)` of the true ball centre.
    pub(crate) fn score(
        &mut self,
        i: usize,
        truth: Option<Truth>,
        result: &Result<crate::FrameMeasurement, VisionError>,
    ) {
        match (truth, result) {
            (None, Ok(m)) => {
                self.wrong += 1;
                let d = m.detection;
                self.failures.push((i, format!(
                    "detection at ({:.1}, {:.1}) r {:.1} on a frame without target (confidence {:.2})",
                    d.features.center_u, d.features.center_v, d.features.radius_u, d.confidence
                )));
            }
            (None, Err(_)) => {}
            (Some(f), Ok(m)) => {
                self.with_target += 1;
                let d = m.detection.features;
                let off = (d.center_u - f.center_u).hypot(d.center_v - f.center_v);
                if off <= (0.5 * f.radius_u).max(3.0) {
                    self.found += 1;
                    self.bearing_err_deg
                        .push((m.alpha_image - f.bearing).to_degrees().abs());
                    self.range_rel_err
                        .push((m.range_m - f.range_m).abs() / f.range_m);
                } else {
                    self.wrong += 1;
                    self.failures.push((
                        i,
                        format!(
                            "wrong object at ({:.1}, {:.1}), target at ({:.1}, {:.1})",
                            d.center_u, d.center_v, f.center_u, f.center_v
                        ),
                    ));
                }
            }
            (Some(f), Err(e)) => {
                self.with_target += 1;
                self.failures.push((
                    i,
                    format!(
                        "missed target at ({:.1}, {:.1}) r {:.1}: {e}",
                        f.center_u, f.center_v, f.radius_u
                    ),
                ));
            }
        }
    }

    /// Sorts the error lists (for quantiles).
    pub(crate) fn finish(&mut self) {
        self.bearing_err_deg.sort_by(f64::total_cmp);
        self.range_rel_err.sort_by(f64::total_cmp);
    }

    /// Found fraction among frames with a target (1 when there are none).
    pub fn found_fraction(&self) -> f64 {
        if self.with_target == 0 {
            1.0
        } else {
            self.found as f64 / self.with_target as f64
        }
    }
}

/// Renders `n` frames of a class (seeded) and scores a detector on them with `model`.
pub fn evaluate(
    detector: &dyn Detector,
    config: &VisionConfig,
    model: RangeModel,
    difficulty: Difficulty,
    n: usize,
    seed: u64,
) -> Result<QualityReport, VisionError> {
    let mut rep = QualityReport {
        frames: n,
        ..QualityReport::default()
    };
    for i in 0..n {
        let scene = random_scene(difficulty, i, seed);
        let (frame, truth) = render(&scene)?;
        let result = measure(detector, config, model, &frame);
        let truth = truth.features.map(|f| Truth {
            center_u: f.center_u,
            center_v: f.center_v,
            radius_u: f.radius_u,
            bearing: truth.bearing,
            range_m: truth.range_m,
        });
        rep.score(i, truth, &result);
    }
    rep.finish();
    Ok(rep)
}
