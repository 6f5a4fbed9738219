//! The sensors measured against the truth: each reading's range and bearing error (the truth
//! interpolated at the reading's time), their bias and spread, and the camera's time-stamp lag
//! as the shift that makes the bearing errors tightest. This uses the truth, so it is a
//! calibration of the sensor model, reported beside the results and never used by them unless
//! a user passes its figures as flags.

use statrs::statistics::{Data, OrderStatistics};
use twobot_geom::{Se2, wrap_angle};

use twobot_fuse::odometry::Command;

use crate::{Dataset, Reading, RobotLog, Subject};

/// Errors of one kind of reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorStats {
    /// Readings with truth.
    pub n: usize,
    /// Median of `measured/true − 1`.
    pub range_bias: f64,
    /// Standard deviation of the relative range error without gross errors (beyond 5 robust
    /// σ of the median).
    pub range_sigma: f64,
    /// Its robust σ (1.4826 × median absolute deviation).
    pub range_mad: f64,
    /// Median bearing error, rad.
    pub bearing_bias_rad: f64,
    /// Standard deviation of the bearing error without gross errors, rad.
    pub bearing_sigma_rad: f64,
    /// Its robust σ, rad.
    pub bearing_mad_rad: f64,
    /// Fraction of readings whose range or bearing error is gross.
    pub gross: f64,
}

/// The range readings of one kind against the depth model ([`crate::RangeCorrection`]): the
/// relative range error `e(β) = reading/true − 1` fitted by least squares as `e₀ + e₂ β²` (a
/// depth reads `cos β ≈ 1 − β²/2` of the range, so `e₂ ≈ −(1 + e₀)/2`), and the readings
/// divided by `cos β` against the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthStats {
    /// `e₀` of the fit.
    pub offset: f64,
    /// `e₂` of the fit, per rad².
    pub curvature: f64,
    /// Median of `reading / (true · cos β)`: the scale for [`crate::RangeCorrection`].
    pub scale: f64,
    /// Standard deviation of `reading / (scale · true · cos β) − 1` without gross errors (beyond
    /// 5 robust σ of the median).
    pub sigma: f64,
    /// Its robust σ.
    pub mad: f64,
}

/// The velocity commands against the truth over 1 s windows: the motion they integrate to
/// against the motion Vicon saw.
#[derive(Debug, Clone, PartialEq)]
pub struct OdometryStats {
    /// Windows (all robots).
    pub n: usize,
    /// Mean forward error (true − commanded distance along the start heading), m per s.
    pub forward_bias_m_s: f64,
    /// Its standard deviation over a 1 s window, m/√s.
    pub forward_sigma_m_sqrt_s: f64,
    /// Mean turn error (true − commanded heading change), rad per s.
    pub turn_bias_rad_s: f64,
    /// Its standard deviation over a 1 s window, rad/√s.
    pub turn_sigma_rad_sqrt_s: f64,
    /// The speed scale that fits the truth best: the least-squares factor `s` in
    /// `true forward ≈ s · commanded forward` over the windows.
    pub speed_scale: f64,
    /// The same per robot: `(robot, s)`.
    pub speed_scales: Vec<(u32, f64)>,
    /// The delay with which the robots follow their commands, s: the shift of the commands
    /// (0 to 0.5 s in 10 ms steps) that minimises the squared difference of the commanded turn
    /// rate and the truth's (its heading change over ± 0.1 s), all robots every 20 ms.
    pub command_lag_s: f64,
    /// The same per robot: `(robot, s)`.
    pub command_lags: Vec<(u32, f64)>,
    /// The commands' speed error over longer windows: over consecutive windows of each length,
    /// the truth's path length (on a 0.1 s grid) less the speed scale times the commanded distance (`∫ |v| dt`,
    /// each command held to the next), its standard deviation divided by the window's root:
    /// `(window s, m/√s)` for each of [`DRIFT_WINDOWS_S`] the log holds two of. White speed
    /// noise keeps it constant; it grows for as long as the speed error lasts.
    pub speed_drift: Vec<(f64, f64)>,
    /// The commands' turn error over the same windows, with the commands followed
    /// [`OdometryStats::command_lag_s`] late as the fusion follows them: the truth's heading
    /// change (summed on a 0.1 s grid) less the commanded one, its standard deviation divided by
    /// the window's root: `(window s, rad/√s)`.
    pub turn_drift: Vec<(f64, f64)>,
    /// The truth's slip: over consecutive windows of each length, the sideways motion beyond
    /// what a unicycle turning as the truth turned makes (`y − x tan(θ/2)` of the window's
    /// increment), its standard deviation divided by the window's root: `(window s, m/√s)`.
    pub slip: Vec<(f64, f64)>,
}

/// For every robot of `ds`, the squared differences of the commanded turn
/// rate shifted by each candidate lag and the truth's, summed: `(robot, sums)`.
fn turn_misfit(ds: &Dataset) -> Vec<(u32, Vec<f64>)> {
    const LAGS: usize = 51;
    let mut out = Vec::new();
    for r in &ds.robots {
        let samples = r.truth.samples();
        let (Some(first), Some(last), Some(c0)) =
            (samples.first(), samples.last(), r.odometry.first())
        else {
            continue;
        };
        let mut sums = vec![0.0; LAGS];
        let mut k = 0u64;
        loop {
            let t = first.t.max(c0.t_s) + 1.0 + 0.02 * k as f64;
            k += 1;
            if t + 1.0 > last.t {
                break;
            }
            let (Some((a, _)), Some((b, _))) = (r.truth.at(t - 0.1, 0.1), r.truth.at(t + 0.1, 0.1))
            else {
                continue;
            };
            let w_true = wrap_angle(b.theta - a.theta) / 0.2;
            for (i, sum) in sums.iter_mut().enumerate() {
                let lag = 0.01 * i as f64;
                let j = r.odometry.partition_point(|c| c.t_s <= t - lag);
                let w = j.checked_sub(1).map_or(0.0, |j| r.odometry[j].w_rad_s);
                *sum += (w_true - w).powi(2);
            }
        }
        out.push((r.id, sums));
    }
    out
}

/// The lag of least misfit, s.
fn best_lag(sums: &[f64]) -> f64 {
    let i = (0..sums.len())
        .min_by(|a, b| sums[*a].total_cmp(&sums[*b]))
        .unwrap_or(0);
    0.01 * i as f64
}

/// The windows [`OdometryStats::speed_drift`] measures over, s.
pub const DRIFT_WINDOWS_S: [f64; 4] = [1.0, 4.0, 16.0, 64.0];

/// `∫ f(command) dt` from `a` to `b` under `commands` (each held to the next; nothing before
/// the first).
fn commanded_integral(commands: &[Command], a: f64, b: f64, f: impl Fn(&Command) -> f64) -> f64 {
    let mut d = 0.0;
    let start = commands.partition_point(|c| c.t_s <= a).saturating_sub(1);
    for (i, c) in commands.iter().enumerate().skip(start) {
        if c.t_s >= b {
            break;
        }
        let until = commands.get(i + 1).map_or(b, |n| n.t_s.min(b));
        let from = c.t_s.max(a);
        if until > from {
            d += f(c) * (until - from);
        }
    }
    d
}

/// Over consecutive windows of `w` s of every robot (from 1 s after both its first command and
/// its first truth sample to the last of either), `error(robot, start, grid)` with the truth
/// on a 0.1 s grid over the window (Vicon's jitter would lengthen a path of every sample);
/// its standard deviation divided by `√w`, `None` when the log holds fewer than two windows.
fn drift(ds: &Dataset, w: f64, error: impl Fn(&RobotLog, f64, &[Se2]) -> f64) -> Option<f64> {
    let steps = (w / 0.1).round() as usize;
    let mut err = Vec::new();
    for r in &ds.robots {
        let (Some(first), Some(last)) = (r.odometry.first(), r.truth.samples().last()) else {
            continue;
        };
        let end = last.t.min(r.odometry.last().map_or(0.0, |c| c.t_s));
        let mut t = first.t_s.max(r.truth.samples()[0].t) + 1.0;
        while t + w <= end {
            let grid: Option<Vec<Se2>> = (0..=steps)
                .map(|k| r.truth.at(t + 0.1 * k as f64, 0.1).map(|(p, _)| p))
                .collect();
            if let Some(grid) = grid {
                err.push(error(r, t, &grid));
            }
            t += w;
        }
    }
    (err.len() >= 2).then(|| mean_sd(&err).1 / w.sqrt())
}

/// The speed drift over windows of `w` s with speed scale `scale` (see
/// [`OdometryStats::speed_drift`]).
fn speed_drift(ds: &Dataset, w: f64, scale: f64) -> Option<f64> {
    drift(ds, w, |r, t, grid| {
        let path: f64 = grid
            .windows(2)
            .map(|p| (p[1].x - p[0].x).hypot(p[1].y - p[0].y))
            .sum();
        path - scale * commanded_integral(&r.odometry, t, t + w, |c| c.v_m_s.abs())
    })
}

/// The turn drift over windows of `w` s with the commands followed `lag` s late (see
/// [`OdometryStats::turn_drift`]).
fn turn_drift(ds: &Dataset, w: f64, lag: f64) -> Option<f64> {
    drift(ds, w, |r, t, grid| {
        let turned: f64 = grid
            .windows(2)
            .map(|p| wrap_angle(p[1].theta - p[0].theta))
            .sum();
        turned - commanded_integral(&r.odometry, t - lag, t + w - lag, |c| c.w_rad_s)
    })
}

/// The windows [`OdometryStats::slip`] measures over, s.
pub const SLIP_WINDOWS_S: [f64; 3] = [0.5, 1.0, 2.0];

/// The truth's slip density over windows of `w` s (see [`OdometryStats::slip`]).
fn slip(ds: &Dataset, w: f64) -> f64 {
    let mut lateral = Vec::new();
    for r in &ds.robots {
        let samples = r.truth.samples();
        let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
            continue;
        };
        let mut t = first.t;
        while t + w <= last.t {
            if let (Some((a, _)), Some((b, _))) = (r.truth.at(t, 0.1), r.truth.at(t + w, 0.1)) {
                let m = a.between(&b);
                lateral.push(m.y - m.x * (0.5 * m.theta).tan());
            }
            t += w;
        }
    }
    mean_sd(&lateral).1 / w.sqrt()
}

/// Both kinds of reading, the lag, and the odometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The time-stamp lag that minimises the robot-to-robot bearing errors' robust σ, s
    /// (searched from −0.2 to 0.2 s in 5 ms steps).
    pub lag_s: f64,
    /// Robot-to-robot readings at that lag.
    pub robots: SensorStats,
    /// Landmark readings at that lag.
    pub landmarks: SensorStats,
    /// The landmark readings at that lag per observing robot, `(robot, stats)`: a bias common
    /// to one robot's readings (its camera's mounting, its range scale) does not average out
    /// over landmarks.
    pub landmarks_per_robot: Vec<(u32, SensorStats)>,
    /// The robot-to-robot range readings against the depth model, at that lag.
    pub robots_depth: Option<DepthStats>,
    /// The landmark range readings against the depth model, at that lag.
    pub landmarks_depth: Option<DepthStats>,
    /// The velocity commands.
    pub odometry: OdometryStats,
}

fn median(v: &[f64]) -> f64 {
    Data::new(v.to_vec()).median()
}

/// Median and robust σ (1.4826 × median absolute deviation).
pub(crate) fn robust_sigma(v: &[f64]) -> (f64, f64) {
    let m = median(v);
    let dev: Vec<f64> = v.iter().map(|x| (x - m).abs()).collect();
    (m, 1.4826 * median(&dev))
}

/// A reading's relative range error and bearing error (rad) seen from pose `p` of a subject at
/// `q` (world m); `None` when the two coincide.
pub(crate) fn reading_error(m: &Reading, p: &Se2, q: [f64; 2]) -> Option<(f64, f64)> {
    let (dx, dy) = (q[0] - p.x, q[1] - p.y);
    let range = dx.hypot(dy);
    (range >= 1e-6).then(|| {
        (
            m.range_m / range - 1.0,
            wrap_angle(m.bearing_rad - (dy.atan2(dx) - p.theta)),
        )
    })
}

/// The readings of one kind at `lag`, of every robot or of robot `only`: their relative range
/// errors, bearing errors (rad) and bearings as read (rad).
struct Errors {
    range: Vec<f64>,
    bearing: Vec<f64>,
    read_bearing: Vec<f64>,
}

fn errors(ds: &Dataset, lag: f64, landmarks: bool, only: Option<u32>) -> Errors {
    let (mut er, mut eb, mut rb) = (Vec::new(), Vec::new(), Vec::new());
    for r in ds
        .robots
        .iter()
        .filter(|r| only.is_none_or(|id| id == r.id))
    {
        for m in &r.readings {
            let t = m.t_s - lag;
            let target = match ds.subject(m.barcode) {
                Some(Subject::Robot(s)) if !landmarks && s != r.id => ds
                    .robot(s)
                    .and_then(|o| o.truth.at(t, 0.1))
                    .map(|(p, _)| [p.x, p.y]),
                Some(Subject::Landmark(l)) if landmarks => ds.landmarks.get(&l).copied(),
                _ => None,
            };
            let (Some(q), Some((p, _))) = (target, r.truth.at(t, 0.1)) else {
                continue;
            };
            if let Some((r_err, b_err)) = reading_error(m, &p, q) {
                er.push(r_err);
                eb.push(b_err);
                rb.push(m.bearing_rad);
            }
        }
    }
    Errors {
        range: er,
        bearing: eb,
        read_bearing: rb,
    }
}

/// Mean and standard deviation of the values within 5 robust σ of their median.
fn trimmed_sd(v: &[f64]) -> f64 {
    let (m, s) = robust_sigma(v);
    let kept: Vec<f64> = v
        .iter()
        .copied()
        .filter(|x| (x - m).abs() <= 5.0 * s)
        .collect();
    mean_sd(&kept).1
}

/// The depth model fitted to readings' relative range errors `er` at bearings `beta`.
fn depth(er: &[f64], beta: &[f64]) -> Option<DepthStats> {
    if er.len() < 3 {
        return None;
    }
    // Least squares of e = e0 + e2 x, x = β², over the readings without gross range errors.
    let (m, s) = robust_sigma(er);
    let (mut n, mut sx, mut sxx, mut sy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (e, b) in er.iter().zip(beta) {
        if (e - m).abs() <= 5.0 * s {
            let x = b * b;
            n += 1.0;
            sx += x;
            sxx += x * x;
            sy += e;
            sxy += x * e;
        }
    }
    let det = n * sxx - sx * sx;
    if det.abs() < 1e-12 {
        return None;
    }
    let curvature = (n * sxy - sx * sy) / det;
    let offset = (sy - curvature * sx) / n;
    let ratio: Vec<f64> = er
        .iter()
        .zip(beta)
        .map(|(e, b)| (1.0 + e) / b.cos())
        .collect();
    let scale = median(&ratio);
    let rel: Vec<f64> = ratio.iter().map(|q| q / scale - 1.0).collect();
    Some(DepthStats {
        offset,
        curvature,
        scale,
        sigma: trimmed_sd(&rel),
        mad: robust_sigma(&rel).1,
    })
}

fn stats(er: &[f64], eb: &[f64]) -> Option<SensorStats> {
    if er.is_empty() {
        return None;
    }
    let (rm, rs) = robust_sigma(er);
    let (bm, bs) = robust_sigma(eb);
    let ok: Vec<bool> = er
        .iter()
        .zip(eb)
        .map(|(r, b)| (r - rm).abs() <= 5.0 * rs && (b - bm).abs() <= 5.0 * bs)
        .collect();
    let sd = |v: &[f64]| {
        let kept: Vec<f64> = v
            .iter()
            .zip(&ok)
            .filter(|(_, k)| **k)
            .map(|(x, _)| *x)
            .collect();
        let n = kept.len().max(2) as f64;
        let mean = kept.iter().sum::<f64>() / n;
        (kept.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    };
    Some(SensorStats {
        n: er.len(),
        range_bias: rm,
        range_sigma: sd(er),
        range_mad: rs,
        bearing_bias_rad: bm,
        bearing_sigma_rad: sd(eb),
        bearing_mad_rad: bs,
        gross: ok.iter().filter(|k| !**k).count() as f64 / er.len() as f64,
    })
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(2) as f64;
    let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

/// The commands integrated over consecutive 1 s windows against the truth.
fn odometry(ds: &Dataset) -> OdometryStats {
    let noise = twobot_fuse::odometry::VelocityNoise::new(1.0, 1.0);
    let (mut fwd, mut turn) = (Vec::new(), Vec::new());
    let (mut cross, mut square) = (0.0, 0.0);
    let mut speed_scales = Vec::new();
    for r in &ds.robots {
        let (mut rc, mut rs) = (0.0, 0.0);
        let (Some(first), Some(last)) = (r.odometry.first(), r.truth.samples().last()) else {
            continue;
        };
        let mut t = first.t_s.max(r.truth.samples()[0].t) + 1.0;
        while t + 1.0 <= last.t.min(r.odometry.last().map_or(t, |c| c.t_s)) {
            if let (Some((a, _)), Some((b, _)), Ok((d, _))) = (
                r.truth.at(t, 0.1),
                r.truth.at(t + 1.0, 0.1),
                twobot_fuse::odometry::integrate(&r.odometry, t, t + 1.0, &noise),
            ) {
                let m = a.between(&b);
                fwd.push(m.x - d.x);
                rc += m.x * d.x;
                rs += d.x * d.x;
                turn.push(wrap_angle(m.theta - d.theta));
            }
            t += 1.0;
        }
        cross += rc;
        square += rs;
        if rs > 0.0 {
            speed_scales.push((r.id, rc / rs));
        }
    }
    let (fb, fs) = mean_sd(&fwd);
    let (tb, ts) = mean_sd(&turn);
    let scale = if square > 0.0 { cross / square } else { 1.0 };
    let misfit = turn_misfit(ds);
    let team: Vec<f64> = (0..misfit.first().map_or(0, |(_, m)| m.len()))
        .map(|i| misfit.iter().map(|(_, m)| m[i]).sum())
        .collect();
    let command_lag = best_lag(&team);
    OdometryStats {
        n: fwd.len(),
        forward_bias_m_s: fb,
        forward_sigma_m_sqrt_s: fs,
        turn_bias_rad_s: tb,
        turn_sigma_rad_sqrt_s: ts,
        speed_scale: scale,
        speed_scales,
        slip: SLIP_WINDOWS_S.iter().map(|&w| (w, slip(ds, w))).collect(),
        speed_drift: DRIFT_WINDOWS_S
            .iter()
            .filter_map(|&w| speed_drift(ds, w, scale).map(|d| (w, d)))
            .collect(),
        turn_drift: DRIFT_WINDOWS_S
            .iter()
            .filter_map(|&w| turn_drift(ds, w, command_lag).map(|d| (w, d)))
            .collect(),
        command_lag_s: command_lag,
        command_lags: misfit.iter().map(|(id, m)| (*id, best_lag(m))).collect(),
    }
}

/// Measures the sensors of `ds` against its truth; `None` without robot-to-robot readings.
pub fn calibrate(ds: &Dataset) -> Option<Calibration> {
    let mut best: Option<(f64, f64)> = None;
    for k in -40..=40 {
        let lag = 0.005 * f64::from(k);
        let e = errors(ds, lag, false, None);
        if e.bearing.is_empty() {
            return None;
        }
        let (_, s) = robust_sigma(&e.bearing);
        if best.is_none_or(|(_, b)| s < b) {
            best = Some((lag, s));
        }
    }
    let (lag_s, _) = best?;
    let e = errors(ds, lag_s, false, None);
    let robots = stats(&e.range, &e.bearing)?;
    let robots_depth = depth(&e.range, &e.read_bearing);
    let landmarks_per_robot = ds
        .robots
        .iter()
        .filter_map(|r| {
            let e = errors(ds, lag_s, true, Some(r.id));
            stats(&e.range, &e.bearing).map(|st| (r.id, st))
        })
        .collect();
    let e = errors(ds, lag_s, true, None);
    let landmarks_depth = depth(&e.range, &e.read_bearing);
    let landmarks = stats(&e.range, &e.bearing).unwrap_or(SensorStats {
        n: 0,
        range_bias: f64::NAN,
        range_sigma: f64::NAN,
        range_mad: f64::NAN,
        bearing_bias_rad: f64::NAN,
        bearing_sigma_rad: f64::NAN,
        bearing_mad_rad: f64::NAN,
        gross: f64::NAN,
    });
    Some(Calibration {
        lag_s,
        robots,
        landmarks,
        landmarks_per_robot,
        robots_depth,
        landmarks_depth,
        odometry: odometry(ds),
    })
}
