//! The σ inflation a run asks for: how much wider every σ of the fusion would have to be for
//! the landmark smoother's position errors to fit their covariance, from its position NEES
//! against the truth. Measured on a log with ground truth, it is what `sigma_inflation`
//! (`twobot mrclam --sigma-inflation`) then takes on logs of the same robots without it.

use crate::{ConfigResult, Mode, Sources};

/// `K · √(NEES_pos / 2)`: the inflation the landmark smoother of `results` asks for, `K` the
/// inflation those runs already had (scaling every σ by `k` scales the covariance by `k²` and
/// leaves the estimate, so the position NEES falls by `k²`). `None` without a landmark
/// smoother with covariances among `results`.
pub fn inflation_asked(results: &[ConfigResult], current: f64) -> Option<f64> {
    let c = ConfigResult::find(results, Sources::Landmarks, Mode::Smoother)?;
    let nees = c.evaluation.team.nees_position?.mean;
    (nees.is_finite() && nees > 0.0).then(|| current * (nees / 2.0).sqrt())
}
