//! The rigid SE(2) transform that best maps estimated positions onto true ones (least squares,
//! no scale: Umeyama's method in the plane).

use twobot_geom::Se2;

use crate::EvalError;

/// `g` minimising `Σ |g·pᵢ − qᵢ|²` over estimated positions `p` and true positions `q`
/// (pairs in the same order). Needs two distinct positions.
pub fn align_se2(pairs: &[([f64; 2], [f64; 2])]) -> Result<Se2, EvalError> {
    let n = pairs.len() as f64;
    let mean = |k: usize, which: usize| {
        pairs
            .iter()
            .map(|(p, q)| if which == 0 { p[k] } else { q[k] })
            .sum::<f64>()
            / n
    };
    if pairs.len() < 2 {
        return Err(EvalError::invalid(
            "alignment",
            format!("needs two matched positions, got {}", pairs.len()),
        ));
    }
    let (px, py, qx, qy) = (mean(0, 0), mean(1, 0), mean(0, 1), mean(1, 1));
    let (mut dot, mut cross, mut spread) = (0.0, 0.0, 0.0);
    for (p, q) in pairs {
        let (ax, ay) = (p[0] - px, p[1] - py);
        let (bx, by) = (q[0] - qx, q[1] - qy);
        dot += ax * bx + ay * by;
        cross += ax * by - ay * bx;
        spread += ax * ax + ay * ay;
    }
    if spread < 1e-18 {
        return Err(EvalError::invalid(
            "alignment",
            "the estimated positions are all the same point",
        ));
    }
    let theta = cross.atan2(dot);
    let (s, c) = theta.sin_cos();
    Ok(Se2::new(
        qx - (c * px - s * py),
        qy - (s * px + c * py),
        theta,
    ))
}
