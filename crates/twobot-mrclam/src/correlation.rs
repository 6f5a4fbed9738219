//! How long a reading's error lasts: the landmark readings' residuals against an estimate (its
//! poses interpolated at the readings' times) correlated between pairs of readings of the same
//! landmark by the same robot, by the time between them. No truth enters: the estimate is the
//! fusion's own.

use twobot_eval::Trajectory;

use crate::calibration::{reading_error, robust_sigma};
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

/// A landmark reading's residuals against an estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LandmarkResidual {
    /// The observing robot.
    pub robot: u32,
    /// The landmark.
    pub landmark: u32,
    /// The reading's time, s.
    pub t_s: f64,
    /// Relative range residual.
    pub range: f64,
    /// Bearing residual, rad.
    pub bearing: f64,
}

/// Every landmark reading's residuals against `estimates` (one trajectory per robot; poses
/// interpolated between samples at most `max_dt_s` from a reading), robot by robot in time
/// order.
pub(crate) fn landmark_residuals(
    ds: &Dataset,
    estimates: &[Trajectory],
    max_dt_s: f64,
) -> Vec<LandmarkResidual> {
    let mut out = Vec::new();
    for r in &ds.robots {
        let Some(est) = estimates.iter().find(|e| e.robot() == r.id) else {
            continue;
        };
        for m in &r.readings {
            let Some(Subject::Landmark(l)) = ds.subject(m.barcode) else {
                continue;
            };
            let (Some(q), Some((p, _))) = (ds.landmarks.get(&l), est.at(m.t_s, max_dt_s)) else {
                continue;
            };
            if let Some((range, bearing)) = reading_error(m, &p, *q) {
                out.push(LandmarkResidual {
                    robot: r.id,
                    landmark: l,
                    t_s: m.t_s,
                    range,
                    bearing,
                });
            }
        }
    }
    out
}

/// The landmark readings' residual correlation against `estimates` (one trajectory per robot)
/// in the bins of [`LAG_BINS_S`]; poses are interpolated between samples at most `max_dt_s`
/// from a reading.
pub fn residual_correlation(
    ds: &Dataset,
    estimates: &[Trajectory],
    max_dt_s: f64,
) -> Vec<LagCorrelation> {
    let residuals = landmark_residuals(ds, estimates, max_dt_s);
    // Per (robot, landmark), in time order.
    let mut series: std::collections::BTreeMap<(u32, u32), Vec<LandmarkResidual>> =
        Default::default();
    for e in &residuals {
        series.entry((e.robot, e.landmark)).or_default().push(*e);
    }
    let all = |f: fn(&LandmarkResidual) -> f64| -> Vec<f64> { residuals.iter().map(f).collect() };
    let (rm, rs) = robust_sigma(&all(|e| e.range));
    let (bm, bs) = robust_sigma(&all(|e| e.bearing));
    let z = |v: f64, m: f64, s: f64| ((v - m) / s).clamp(-CLIP, CLIP);
    LAG_BINS_S
        .windows(2)
        .map(|w| {
            let (lo, hi) = (w[0], w[1]);
            let (mut range, mut bearing) = (Vec::new(), Vec::new());
            for s in series.values() {
                for (i, a) in s.iter().enumerate() {
                    for b in s[i + 1..].iter().take_while(|b| b.t_s - a.t_s <= hi) {
                        if b.t_s - a.t_s > lo {
                            range.push((z(a.range, rm, rs), z(b.range, rm, rs)));
                            bearing.push((z(a.bearing, bm, bs), z(b.bearing, bm, bs)));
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
