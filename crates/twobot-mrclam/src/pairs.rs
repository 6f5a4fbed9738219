//! The thesis' method on the dataset: mutual robot-to-robot readings (robot A sees B and B
//! sees A within a time tolerance) taken as single localization steps. A stands (its true pose
//! at A's reading), B is the mover; `(r, α_s, α_t)` = (A's range, A's bearing to B, B's
//! bearing to A) gives B's pose by eq. 23-24 with the first-order covariance of eq. 35, to be
//! compared with B's true pose at the same time.

use statrs::statistics::{Data, OrderStatistics};
use twobot_geom::{MeasurementNoise, PoseEstimate, Se2, StepMeasurement, propagate_covariance};

use crate::{Dataset, MrclamError, Reading, Subject};

/// One ordered mutual pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MutualPair {
    /// The stationary robot.
    pub a: u32,
    /// The mover.
    pub b: u32,
    /// A's reading of B.
    pub from_a: Reading,
    /// B's reading of A (the nearest in time).
    pub from_b: Reading,
    /// A's true pose at A's reading.
    pub truth_a: Se2,
    /// B's true pose at A's reading.
    pub truth_b: Se2,
}

impl MutualPair {
    /// `t_b − t_a`, s.
    pub fn dt(&self) -> f64 {
        self.from_b.t_s - self.from_a.t_s
    }

    /// The step measurement, with A's range or the mean of both robots' ranges.
    pub fn measurement(&self, average_range: bool) -> Result<StepMeasurement, MrclamError> {
        let r = if average_range {
            0.5 * (self.from_a.range_m + self.from_b.range_m)
        } else {
            self.from_a.range_m
        };
        StepMeasurement::new(r, self.from_a.bearing_rad, self.from_b.bearing_rad)
            .map_err(|e| MrclamError::invalid("mutual pair", e.to_string()))
    }
}

/// Every ordered pair `(A, B)` of robots where B read A within `max_dt_s` of A's reading of B
/// (the nearest such reading), with the truth at A's time interpolated from samples at most
/// `truth_gap_s` away.
pub fn mutual_pairs(
    ds: &Dataset,
    max_dt_s: f64,
    truth_gap_s: f64,
) -> Result<Vec<MutualPair>, MrclamError> {
    if !(max_dt_s.is_finite() && max_dt_s >= 0.0) {
        return Err(MrclamError::invalid(
            "pair dt",
            format!("must be finite and ≥ 0, got {max_dt_s}"),
        ));
    }
    let target = |r: &Reading| match ds.subject(r.barcode) {
        Some(Subject::Robot(t)) => Some(t),
        _ => None,
    };
    let mut out = Vec::new();
    for a in &ds.robots {
        for ra in &a.readings {
            let Some(b_id) = target(ra).filter(|t| *t != a.id) else {
                continue;
            };
            let Some(b) = ds.robot(b_id) else { continue };
            let nearest = b
                .readings
                .iter()
                .filter(|rb| target(rb) == Some(a.id))
                .min_by(|x, y| (x.t_s - ra.t_s).abs().total_cmp(&(y.t_s - ra.t_s).abs()));
            let Some(rb) = nearest.filter(|rb| (rb.t_s - ra.t_s).abs() <= max_dt_s) else {
                continue;
            };
            let (Some((truth_a, _)), Some((truth_b, _))) = (
                a.truth.at(ra.t_s, truth_gap_s),
                b.truth.at(ra.t_s, truth_gap_s),
            ) else {
                continue;
            };
            out.push(MutualPair {
                a: a.id,
                b: b_id,
                from_a: *ra,
                from_b: *rb,
                truth_a,
                truth_b,
            });
        }
    }
    out.sort_by(|x, y| x.from_a.t_s.total_cmp(&y.from_a.t_s).then(x.a.cmp(&y.a)));
    Ok(out)
}

/// The single steps' errors against the truth, for one sensor model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleStepStats {
    /// Steps.
    pub n: usize,
    /// Position error: mean, m.
    pub position_mean_m: f64,
    /// Median (R type 8), m.
    pub position_median_m: f64,
    /// RMS, m.
    pub position_rms_m: f64,
    /// 95th percentile (R type 8), m.
    pub position_p95_m: f64,
    /// Standard deviation of the heading error, rad.
    pub heading_std_rad: f64,
    /// Mean 2-D position NEES (ideal 2).
    pub nees_position: f64,
    /// Fraction of position errors inside the 68.27 % ellipse (χ²₂ ≤ 2.279).
    pub inside_68: f64,
    /// Fraction inside the 95.45 % ellipse (χ²₂ ≤ 6.180).
    pub inside_95: f64,
    /// Fraction of heading errors within 1σ.
    pub heading_1sigma: f64,
    /// Within 2σ.
    pub heading_2sigma: f64,
}

/// Localizes B from A's true pose for every pair (eq. 23-24, covariance eq. 35) and compares
/// with B's true pose. With `average_range` the range is the mean of both readings, whose error
/// has σ_d/√2 (the caller's `noise` should say so).
pub fn single_steps(
    pairs: &[MutualPair],
    noise: &MeasurementNoise,
    average_range: bool,
) -> Result<SingleStepStats, MrclamError> {
    if pairs.is_empty() {
        return Err(MrclamError::invalid("mutual pairs", "none to localize"));
    }
    let mut pos = Vec::new();
    let mut heads = Vec::new();
    let (mut nees, mut d68, mut d95, mut e1, mut e2) = (0.0, 0, 0, 0, 0);
    for p in pairs {
        let m = p.measurement(average_range)?;
        let est = propagate_covariance(&PoseEstimate::exact(p.truth_a), &m, noise);
        let e = est.pose.error_from(&p.truth_b);
        pos.push(e.x.hypot(e.y));
        heads.push(e.z);
        let c = est.covariance;
        let det = c[(0, 0)] * c[(1, 1)] - c[(0, 1)] * c[(1, 0)];
        if det <= 0.0 {
            return Err(MrclamError::invalid(
                "mutual pair",
                format!("degenerate covariance at t = {} s", p.from_a.t_s),
            ));
        }
        let d2 =
            (c[(1, 1)] * e.x * e.x - 2.0 * c[(0, 1)] * e.x * e.y + c[(0, 0)] * e.y * e.y) / det;
        nees += d2;
        d68 += usize::from(d2 <= 2.279);
        d95 += usize::from(d2 <= 6.180);
        let sth = c[(2, 2)].sqrt();
        e1 += usize::from(e.z.abs() <= sth);
        e2 += usize::from(e.z.abs() <= 2.0 * sth);
    }
    let n = pos.len();
    let nf = n as f64;
    let frac = |k: usize| k as f64 / nf;
    let hm = heads.iter().sum::<f64>() / nf;
    let hs = if n > 1 {
        (heads.iter().map(|h| (h - hm).powi(2)).sum::<f64>() / (nf - 1.0)).sqrt()
    } else {
        0.0
    };
    let mean = pos.iter().sum::<f64>() / nf;
    let rms = (pos.iter().map(|p| p * p).sum::<f64>() / nf).sqrt();
    let mut data = Data::new(pos);
    Ok(SingleStepStats {
        n,
        position_mean_m: mean,
        position_median_m: data.quantile(0.5),
        position_rms_m: rms,
        position_p95_m: data.quantile(0.95),
        heading_std_rad: hs,
        nees_position: nees / nf,
        inside_68: frac(d68),
        inside_95: frac(d95),
        heading_1sigma: frac(e1),
        heading_2sigma: frac(e2),
    })
}
