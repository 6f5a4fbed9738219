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

impl QualityReport {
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
        match (truth.features, result) {
            (None, Ok(m)) => {
                rep.wrong += 1;
                let d = m.detection;
                rep.failures.push((i, format!(
                    "detection at ({:.1}, {:.1}) r {:.1} on a frame without target (confidence {:.2})",
                    d.features.center_u, d.features.center_v, d.features.radius_u, d.confidence
                )));
            }
            (None, Err(_)) => {}
            (Some(f), r) => {
                rep.with_target += 1;
                if let Ok(m) = &r {
                    let d = m.detection.features;
                    let off = (d.center_u - f.center_u).hypot(d.center_v - f.center_v);
                    if off <= (0.5 * f.radius_u).max(3.0) {
                        rep.found += 1;
                        rep.bearing_err_deg
                            .push((m.alpha_image - truth.bearing).to_degrees().abs());
                        rep.range_rel_err
                            .push((m.range_m - truth.range_m).abs() / truth.range_m);
                    } else {
                        rep.wrong += 1;
                        rep.failures.push((
                            i,
                            format!(
                                "wrong object at ({:.1}, {:.1}), target at ({:.1}, {:.1})",
                                d.center_u, d.center_v, f.center_u, f.center_v
                            ),
                        ));
                    }
                } else if let Err(e) = r {
                    rep.failures.push((
                        i,
                        format!(
                            "missed target at ({:.1}, {:.1}) r {:.1}: {e}",
                            f.center_u, f.center_v, f.radius_u
                        ),
                    ));
                }
            }
        }
    }
    rep.bearing_err_deg.sort_by(f64::total_cmp);
    rep.range_rel_err.sort_by(f64::total_cmp);
    Ok(rep)
}
