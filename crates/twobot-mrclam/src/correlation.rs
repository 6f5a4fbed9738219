//! How long a reading's error lasts: the landmark readings' residuals against an estimate (its
//! poses interpolated at the readings' times) correlated between pairs of readings of the same
//! landmark by the same robot, by the time between them. No truth enters: the estimate is the
//! fusion's own.

use twobot_eval::Trajectory;
use twobot_geom::wrap_angle;

use crate::{Dataset, Subject};

/// Correlation of the residuals of pairs of readings `lo_s < Δt ≤ hi_s` apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LagCorrelation {
    /// Lower end of the lag bin, s.
    pub lo_s: f64,
    /// Upper end, s.
    pub hi_s: f64,
    /// Pairs in the bin.
    pub pairs: usize,
    /// Correlation of the relative range residuals.
    pub range: f64,
    /// Correlation of the bearing residuals.
    pub bearing: f64,
}

/// The lag bins' edges, s.
pub const LAG_BINS_S: [f64; 7] = [0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0];

/// Residuals beyond this many robust σ are clipped (a gross reading would dominate a bin).
pub(crate) const CLIP: f64 = 4.0;

/// Pearson correlation of `(a, b)` pairs.
fn pearson(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    if pairs.len() < 2 {
        return f64::NAN;
    }
    let (ma, mb) = pairs
        .iter()
        .fold((0.0, 0.0), |s, p| (s.0 + p.0 / n, s.1 + p.1 / n));
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (a, b) in pairs {
        sab += (a - ma) * (b - mb);
        saa += (a - ma).powi(2);
        sbb += (b - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

/// Median and robust σ (1.4826 × median absolute deviation).
fn robust(v: &[f64]) -> (f64, f64) {
    let median = |x: &mut Vec<f64>| {
        x.sort_by(f64::total_cmp);
        x.get(x.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let m = median(&mut v.to_vec());
    let s = 1.4826 * median(&mut v.iter().map(|x| (x - m).abs()).collect());
    (m, s)
}

/// The landmark readings' residual correlation against `estimates` (one trajectory per robot)
/// in the bins of [`LAG_BINS_S`]; poses are interpolated between samples at most `max_dt_s`
/// from a reading.
pub fn residual_correlation(
    ds: &Dataset,
    estimates: &[Trajectory],
    max_dt_s: f64,
) -> Vec<LagCorrelation> {
    // Per (robot, landmark): time-ordered (t, range residual, bearing residual).
    let mut series: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    for r in &ds.robots {
        let Some(est) = estimates.iter().find(|e| e.robot() == r.id) else {
            continue;
        };
        let mut by_landmark: std::collections::BTreeMap<u32, Vec<(f64, f64, f64)>> =
            Default::default();
        for m in &r.readings {
            let Some(Subject::Landmark(l)) = ds.subject(m.barcode) else {
                continue;
            };
            let (Some(q), Some((p, _))) = (ds.landmarks.get(&l), est.at(m.t_s, max_dt_s)) else {
                continue;
            };
            let (dx, dy) = (q[0] - p.x, q[1] - p.y);
            let range = dx.hypot(dy);
            if range < 1e-6 {
                continue;
            }
            by_landmark.entry(l).or_default().push((
                m.t_s,
                m.range_m / range - 1.0,
                wrap_angle(m.bearing_rad - (dy.atan2(dx) - p.theta)),
            ));
        }
        series.extend(by_landmark.into_values());
    }
    let all = |k: usize| -> Vec<f64> {
        series
            .iter()
            .flatten()
            .map(|v| if k == 0 { v.1 } else { v.2 })
            .collect()
    };
    let (rm, rs) = robust(&all(0));
    let (bm, bs) = robust(&all(1));
    let z = |v: f64, m: f64, s: f64| ((v - m) / s).clamp(-CLIP, CLIP);
    LAG_BINS_S
        .windows(2)
        .map(|w| {
            let (lo, hi) = (w[0], w[1]);
            let (mut range, mut bearing) = (Vec::new(), Vec::new());
            for s in &series {
                for (i, a) in s.iter().enumerate() {
                    for b in s[i + 1..].iter().take_while(|b| b.0 - a.0 <= hi) {
                        if b.0 - a.0 > lo {
                            range.push((z(a.1, rm, rs), z(b.1, rm, rs)));
                            bearing.push((z(a.2, bm, bs), z(b.2, bm, bs)));
                        }
                    }
                }
            }
            LagCorrelation {
                lo_s: lo,
                hi_s: hi,
                pairs: range.len(),
                range: pearson(&range),
                bearing: pearson(&bearing),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pearson_of_a_line_is_one_and_of_its_mirror_minus_one() {
        let up: Vec<(f64, f64)> = (0..10)
            .map(|i| (f64::from(i), 2.0 * f64::from(i) + 1.0))
            .collect();
        let down: Vec<(f64, f64)> = up.iter().map(|&(a, b)| (a, -b)).collect();
        assert!((pearson(&up) - 1.0).abs() < 1e-12);
        assert!((pearson(&down) + 1.0).abs() < 1e-12);
        assert!(pearson(&up[..1]).is_nan());
    }
}
