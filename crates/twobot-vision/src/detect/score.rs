//! The confidence: the ball's colour and the six scores that multiply into it.

use super::{BallFit, View};

/// Median greenness `G − (R+B)/2` and luminance (linear light) inside 0.6 of a fitted ball.
pub(crate) fn ball_colour(view: &View, fit: &BallFit) -> (f64, f64) {
    let mut g = Vec::new();
    let mut y = Vec::new();
    let n = 9;
    let (w, h) = view.size();
    for j in 0..n {
        for i in 0..n {
            let (x, z) = (
                2.0 * i as f64 / (n - 1) as f64 - 1.0,
                2.0 * j as f64 / (n - 1) as f64 - 1.0,
            );
            if x * x + z * z > 1.0 {
                continue;
            }
            let (u, v) = (fit.uc + 0.6 * x * fit.ru, fit.vc + 0.6 * z * fit.rv);
            if u < 0.0 || v < 0.0 || u > (w - 1) as f64 || v > (h - 1) as f64 {
                continue;
            }
            let (u, v) = (u.round() as usize, v.round() as usize);
            g.push(view.green(u, v) as f64);
            y.push(view.luminance(u, v) as f64);
        }
    }
    if g.is_empty() {
        return (0.0, 0.0);
    }
    g.sort_by(f64::total_cmp);
    y.sort_by(f64::total_cmp);
    (g[g.len() / 2], y[y.len() / 2])
}

/// The scores that make up a candidate's confidence, each in [0, 1].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scores {
    /// Edge points on the ellipse.
    pub shape: f64,
    /// Outline covered.
    pub arc: f64,
    /// Aspect `r_u/r_v` near the camera's `f_x/f_y`.
    pub aspect: f64,
    /// Body darker than the background above it.
    pub body: f64,
    /// Body darker than the ball.
    pub contrast: f64,
    /// Ball chroma: greenness over luminance.
    pub chroma: f64,
}

impl Scores {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        inlier_fraction: f64,
        coverage: f64,
        aspect_ratio: f64,
        expected_aspect: f64,
        body_ratio: f64,
        body_to_ball: f64,
        chroma: f64,
        min_chroma: f64,
    ) -> Self {
        let c = |x: f64| x.clamp(0.0, 1.0);
        Self {
            shape: c((inlier_fraction - 0.35) / 0.35),
            arc: c((coverage - 0.3) / 0.35),
            aspect: c(1.0 - ((aspect_ratio / expected_aspect).ln().abs() - 0.12) / 0.15),
            body: c((0.5 - body_ratio) / 0.25),
            contrast: c((0.4 - body_to_ball) / 0.2),
            chroma: c((chroma - 0.5 * min_chroma) / (0.5 * min_chroma)),
        }
    }

    pub(crate) fn confidence(&self) -> f64 {
        self.shape * self.arc * self.aspect * self.body * self.contrast * self.chroma
    }
}
