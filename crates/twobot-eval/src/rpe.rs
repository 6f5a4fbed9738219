//! Relative pose error over a distance window, as evo computes it (`evo_rpe --delta D
//! --delta_unit m --pairs_from_reference`): the true path is cut into consecutive pieces, each ending at the
//! first pose at least the window further along it than the piece's start; each piece's error
//! is that of the estimated motion across it, `(Tᵢ⁻¹ Tⱼ)⁻¹ (T̂ᵢ⁻¹ T̂ⱼ)`.

use serde::Serialize;
use twobot_geom::Se2;

use crate::ErrorStats;

/// Relative pose error statistics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rpe {
    /// The window, m travelled.
    pub window_m: f64,
    /// Translation error of the relative motion, m.
    pub translation_m: ErrorStats,
    /// Rotation error of the relative motion, rad.
    pub rotation_rad: ErrorStats,
}

/// RPE of matched poses `(distance travelled, truth, estimate)` in time order; `None` when the
/// path is shorter than the window.
pub fn rpe(matched: &[(f64, Se2, Se2)], window_m: f64) -> Option<Rpe> {
    let mut trans = Vec::new();
    let mut rot = Vec::new();
    let mut i = 0;
    for j in 1..matched.len() {
        if matched[j].0 - matched[i].0 < window_m {
            continue;
        }
        let truth = matched[i].1.between(&matched[j].1);
        let est = matched[i].2.between(&matched[j].2);
        let e = truth.between(&est);
        trans.push(e.x.hypot(e.y));
        rot.push(e.theta);
        i = j;
    }
    Some(Rpe {
        window_m,
        translation_m: ErrorStats::of(trans)?,
        rotation_rad: ErrorStats::of(rot)?,
    })
}
