//! The dataset as a time-stamped measurement log for twobot-fuse: every robot's velocity
//! commands as odometry, its camera's readings of other robots and (optionally) of landmarks,
//! the robots' poses at the window's start from the first ground truth (the only use of
//! truth before evaluation), and a regular grid of extra poses for evaluation.

use twobot_fuse::odometry::VelocityNoise;
use twobot_fuse::{Observation, ObservationNoise, TimeLog, TimedLandmark, TimedObservation};
use twobot_geom::Se2;

use crate::{Dataset, MrclamError, Reading, Subject};

/// Noise of the sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensors {
    /// Range error as a fraction of the range.
    pub range_fraction: f64,
    /// Smallest range error, m (a floor for close readings).
    pub range_floor_m: f64,
    /// Bearing error far from the subject, rad.
    pub bearing_rad: f64,
    /// The bearing error's near-range part, m: a lateral error of this size at the subject
    /// (the camera's offset from the robot's centre, the barcode's width), so that a reading at
    /// range `r` has bearing σ `√(bearing_rad² + (bearing_offset_m / r)²)`; 0: none.
    pub bearing_offset_m: f64,
    /// White-noise densities of the velocity commands.
    pub velocity: VelocityNoise,
}

/// Robot-to-robot range error measured on MRCLAM datasets 6-7, as a fraction of the range
/// (docs/mrclam.md).
pub const MEASURED_RANGE_FRACTION: f64 = 0.043;
/// Robot-to-robot bearing error measured on MRCLAM datasets 6-7, degrees (docs/mrclam.md).
pub const MEASURED_BEARING_DEG: f64 = 0.79;
/// The velocity commands' noise density: speed, m/√s — the spread of the forward error over
/// 1 s windows measured on MRCLAM dataset 6 against Vicon ([`crate::calibrate`];
/// docs/mrclam.md).
pub const VELOCITY_SIGMA_V_M: f64 = 0.011;
/// The velocity commands' noise density: turn rate, degrees/√s — measured as
/// [`VELOCITY_SIGMA_V_M`] is, with the commands at their stamps. Followed
/// [`COMMAND_LAG_S`] late, as the fusion follows them, the commands' turn error is 1.55°/√s
/// over 1 s and grows to 2.29°/√s over 64 s (`OdometryStats::turn_drift`): the error lasts,
/// and the 1 s figure at the stamps is near its long-run size (docs/mrclam.md).
pub const VELOCITY_SIGMA_W_DEG: f64 = 2.4;
/// The delay with which MRCLAM's robots follow their velocity commands, s: the shift that
/// brings the commanded turn rate nearest the truth's, 0.18 s for the team of dataset 6 and
/// 0.17-0.19 s for each robot ([`crate::calibrate`]; docs/mrclam.md).
pub const COMMAND_LAG_S: f64 = 0.18;
/// The velocity commands' slip, m/√s: the truth's sideways motion beyond what a unicycle with
/// its heading change would make, over 2 s windows on MRCLAM dataset 6 ([`crate::calibrate`];
/// docs/mrclam.md). It grows faster than white noise with the window (a tracked point off the
/// axle moves across for as long as a turn lasts): 1.3 mm/√s over 0.5 s, 3 mm/√s over 2 s.
pub const VELOCITY_SIGMA_SLIP_M: f64 = 0.003;

impl Sensors {
    /// The σ's of the errors that last times `k`: the range's (and its floor), the speed's and
    /// the slip's. On dataset 6 the range residuals stay correlated for seconds
    /// ([`crate::residual_correlation`]), the commands' speed error grows from 10.8 mm/√s over
    /// 1 s to 19.9 mm/√s over 16 s and the slip from 1.3 mm/√s over 0.5 s to 2.8 mm/√s over
    /// 2 s ([`crate::calibrate`]), so readings and commands used as independent count their
    /// information too often. The bearing σ's (their residuals' correlation is under 0.1 after
    /// half a second) and the turn rate's ([`VELOCITY_SIGMA_W_DEG`] is already above the 2.29°/√s
    /// the turn error reaches over 64 s) stay as given: inflated, they make the heading
    /// covariance several times too wide (docs/mrclam.md).
    pub fn inflated(&self, k: f64) -> Self {
        Self {
            range_fraction: k * self.range_fraction,
            range_floor_m: k * self.range_floor_m,
            velocity: VelocityNoise {
                sigma_v: k * self.velocity.sigma_v,
                sigma_slip: k * self.velocity.sigma_slip,
                ..self.velocity
            },
            ..*self
        }
    }

    /// The σ's of one camera reading at range `range_m`: of its range (`range_fraction` of
    /// it, at least `range_floor_m`) and of its bearing (`bearing_rad` with the offset's
    /// share, `bearing_offset_m` over the range, added in quadrature), m and rad.
    pub fn reading_sigmas(&self, range_m: f64) -> (f64, f64) {
        let floored = range_m.max(self.range_floor_m);
        (
            (self.range_fraction * range_m).max(self.range_floor_m),
            self.bearing_rad.hypot(self.bearing_offset_m / floored),
        )
    }

    /// The robot-to-robot errors measured on MRCLAM datasets 6-7 ([`MEASURED_RANGE_FRACTION`],
    /// [`MEASURED_BEARING_DEG`]) and the velocity-command noise ([`VELOCITY_SIGMA_V_M`],
    /// [`VELOCITY_SIGMA_W_DEG`], [`VELOCITY_SIGMA_SLIP_M`]).
    pub fn measured() -> Self {
        Self {
            range_fraction: MEASURED_RANGE_FRACTION,
            range_floor_m: 0.02,
            bearing_rad: MEASURED_BEARING_DEG.to_radians(),
            bearing_offset_m: 0.0,
            velocity: VelocityNoise {
                sigma_v: VELOCITY_SIGMA_V_M,
                sigma_w: VELOCITY_SIGMA_W_DEG.to_radians(),
                sigma_slip: VELOCITY_SIGMA_SLIP_M,
            },
        }
    }
}

/// What goes into the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildOptions {
    /// Robot-to-robot range and bearing.
    pub robot_to_robot: bool,
    /// Range and bearing to the known landmarks.
    pub landmarks: bool,
    /// Window start, s after the first time every robot has ground truth.
    pub start_s: f64,
    /// Window length, s (`None`: to the end of the ground truth).
    pub duration_s: Option<f64>,
    /// Every robot gets a pose this often (evaluation points; dead reckoning's poses), s.
    pub node_period_s: f64,
    /// Sensor noise.
    pub sensors: Sensors,
    /// The camera's time-stamp lag, s: a reading stamped `t` was taken at `t − lag`.
    pub reading_lag_s: f64,
    /// A turn-rate offset added to every command that moves the robot, rad/s (the truth turns
    /// by `ω + offset` where `ω` is commanded; [`crate::calibrate`] measures it).
    pub turn_offset_rad_s: f64,
    /// The delay between a velocity command's stamp and the robot's following it, s: a
    /// command stamped `t` moves the robot from `t + command_lag_s` ([`crate::calibrate`]
    /// measures it).
    pub command_lag_s: f64,
    /// The speed the robot drives at for a commanded speed of 1 (the truth drives `scale · v`
    /// where `v` is commanded; [`crate::calibrate`] measures it).
    pub speed_scale: f64,
    /// Range readings of one subject by one robot less than this apart share their
    /// information: each range σ is multiplied by `√n`, `n` the robot's readings of that
    /// subject within `± burst_s / 2` of it (range errors last for seconds, bearing errors do
    /// not: [`crate::residual_correlation`]), s; 0: off.
    pub burst_s: f64,
    /// The σ's of the errors that last ([`Sensors::inflated`]: range, speed, slip) multiplied
    /// by this. A model of independent errors counts the information of readings and commands
    /// whose errors are correlated too often; this spreads the covariance accordingly (1: the
    /// σ's as given). The thesis' single steps, which use each reading once, are not built from
    /// this log and keep the σ's as given. [`SIGMA_INFLATION`] is what the first half of
    /// dataset 6 asks for (the second half, held out, checks it; [`crate::fit_inflation`]
    /// measures it on any log with truth).
    pub sigma_inflation: f64,
    /// Each reading's range σ of its measured range, fixed (the thesis' single steps' way);
    /// otherwise it is the σ fraction of the range the poses predict, at least the floor
    /// (`twobot_fuse::ObservationNoise::range_fraction`): a σ of the measured range trusts
    /// the readings that read short more, and makes the covariance too small where the range
    /// error is large.
    pub range_sigma_of_measured: bool,
}

/// The σ inflation MRCLAM dataset 6's first 450 s ask for: the factor on the lasting σ's at
/// which the landmark smoother's position NEES there is its ideal 2 ([`crate::fit_inflation`];
/// docs/mrclam.md, where the second half checks it).
pub const SIGMA_INFLATION: f64 = 1.87;

/// How many of each thing went into a log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Robot-to-robot readings used.
    pub robot_to_robot: usize,
    /// Landmark readings used.
    pub landmarks: usize,
    /// Velocity commands inside the window.
    pub commands: usize,
    /// Readings of barcodes not in `Barcodes.dat` (whole dataset).
    pub unknown_barcodes: usize,
    /// Readings of a robot's own barcode or of a landmark without ground truth.
    pub unusable: usize,
}

/// A log ready for twobot-fuse.
#[derive(Debug, Clone)]
pub struct Built {
    /// The log.
    pub log: TimeLog,
    /// Window start and end, Unix s.
    pub window: (f64, f64),
    /// The node grid's times.
    pub nodes: Vec<f64>,
    /// Every robot's pose at the start (from ground truth).
    pub initial: Vec<(u32, Se2)>,
    /// What went in.
    pub counts: Counts,
}

fn check(o: &BuildOptions) -> Result<(), MrclamError> {
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !(o.start_s.is_finite() && o.start_s >= 0.0) {
        return Err(MrclamError::invalid(
            "start",
            format!("must be ≥ 0 s, got {}", o.start_s),
        ));
    }
    if o.duration_s.is_some_and(|d| !positive(d)) {
        return Err(MrclamError::invalid(
            "duration",
            format!("must be positive, got {:?}", o.duration_s),
        ));
    }
    if !(o.reading_lag_s.is_finite() && o.reading_lag_s.abs() < 1.0) {
        return Err(MrclamError::invalid(
            "reading lag",
            format!("must be under 1 s either way, got {}", o.reading_lag_s),
        ));
    }
    if !(o.turn_offset_rad_s.is_finite() && o.turn_offset_rad_s.abs() < 1.0) {
        return Err(MrclamError::invalid(
            "turn offset",
            format!(
                "must be under 1 rad/s either way, got {}",
                o.turn_offset_rad_s
            ),
        ));
    }
    if !(o.command_lag_s.is_finite() && (0.0..2.0).contains(&o.command_lag_s)) {
        return Err(MrclamError::invalid(
            "command lag",
            format!("must lie in [0, 2) s, got {}", o.command_lag_s),
        ));
    }
    if !(o.speed_scale.is_finite() && o.speed_scale > 0.5 && o.speed_scale < 2.0) {
        return Err(MrclamError::invalid(
            "speed scale",
            format!("must lie between 0.5 and 2, got {}", o.speed_scale),
        ));
    }
    if !(o.burst_s.is_finite() && (0.0..=60.0).contains(&o.burst_s)) {
        return Err(MrclamError::invalid(
            "burst",
            format!("must lie between 0 and 60 s, got {}", o.burst_s),
        ));
    }
    if !positive(o.node_period_s) {
        return Err(MrclamError::invalid(
            "node period",
            format!("must be positive, got {}", o.node_period_s),
        ));
    }
    if !(o.sigma_inflation.is_finite() && o.sigma_inflation > 0.0 && o.sigma_inflation <= 100.0) {
        return Err(MrclamError::invalid(
            "σ inflation",
            format!("must be in (0, 100], got {}", o.sigma_inflation),
        ));
    }
    let s = &o.sensors;
    for (what, v) in [
        ("range fraction", s.range_fraction),
        ("bearing σ", s.bearing_rad),
        ("velocity σ", s.velocity.sigma_v),
        ("turn-rate σ", s.velocity.sigma_w),
        ("slip σ", s.velocity.sigma_slip),
    ] {
        if !positive(v) {
            return Err(MrclamError::invalid(
                what,
                format!("must be positive, got {v}"),
            ));
        }
    }
    if !(s.bearing_offset_m.is_finite() && (0.0..1.0).contains(&s.bearing_offset_m)) {
        return Err(MrclamError::invalid(
            "bearing offset",
            format!("must lie in [0, 1) m, got {}", s.bearing_offset_m),
        ));
    }
    Ok(())
}

/// Most poses a log may ask for (nodes × robots), to refuse a grid no machine can solve.
pub const MAX_NODES: usize = 2_000_000;

/// Builds the log of `ds` for `o`.
pub fn build(ds: &Dataset, o: &BuildOptions) -> Result<Built, MrclamError> {
    check(o)?;
    let (first, last) = ds.span();
    let start = first + o.start_s;
    let end = o.duration_s.map_or(last, |d| (start + d).min(last));
    if end <= start || end.is_nan() {
        return Err(MrclamError::invalid(
            "window",
            format!(
                "starts {:.1} s into the log, which has ground truth for {:.1} s",
                o.start_s,
                last - first
            ),
        ));
    }
    let n_nodes = ((end - start) / o.node_period_s).floor() as usize;
    if n_nodes == 0 {
        return Err(MrclamError::invalid(
            "window",
            format!(
                "{:.3} s long, shorter than the node period ({} s): no pose to estimate",
                end - start,
                o.node_period_s
            ),
        ));
    }
    if n_nodes.saturating_mul(ds.robots.len()) > MAX_NODES {
        return Err(MrclamError::invalid(
            "node period",
            format!(
                "{} s over {:.0} s gives {} poses per robot; at most {} in all",
                o.node_period_s,
                end - start,
                n_nodes,
                MAX_NODES
            ),
        ));
    }
    // On the logs' millisecond grid, so that a node falls on a reading's time or ≥ 1 ms from it.
    let nodes: Vec<f64> = (1..=n_nodes)
        .map(|k| ((start + k as f64 * o.node_period_s) * 1e3).round() / 1e3)
        .filter(|t| *t < end)
        .collect();
    let mut initial = Vec::new();
    for r in &ds.robots {
        let (p, _) = r.truth.at(start, 1.0).ok_or_else(|| {
            MrclamError::invalid(
                "window",
                format!("robot {} has no ground truth within 1 s of the start", r.id),
            )
        })?;
        initial.push((r.id, p));
    }
    let s = &o.sensors.inflated(o.sigma_inflation);
    // Bursts: the n readings of one subject within the window share one reading's information.
    let noise = |range: f64, n: usize| {
        let burst = (n.max(1) as f64).sqrt();
        let (sigma_range, sigma_bearing) = s.reading_sigmas(range);
        if o.range_sigma_of_measured {
            ObservationNoise::fixed(burst * sigma_range, sigma_bearing)
        } else {
            ObservationNoise {
                sigma_range: burst * s.range_floor_m,
                sigma_bearing,
                range_fraction: burst * s.range_fraction,
            }
        }
    };
    let mut counts = Counts {
        unknown_barcodes: ds.unknown_barcodes.values().sum(),
        ..Counts::default()
    };
    let mut observations = Vec::new();
    let mut landmarks = Vec::new();
    let inside = |t: f64| t > start && t < end;
    for r in &ds.robots {
        let burst = burst_counts(&r.readings, 0.5 * o.burst_s);
        for (m, &n) in r
            .readings
            .iter()
            .zip(&burst)
            .map(|(m, n)| {
                (
                    Reading {
                        t_s: m.t_s - o.reading_lag_s,
                        ..*m
                    },
                    n,
                )
            })
            .filter(|(m, _)| inside(m.t_s))
        {
            let observation = Observation::RangeBearing {
                range: m.range_m,
                bearing: m.bearing_rad,
            };
            let tag = (u64::from(r.id) << 32) | m.line as u64;
            match ds.subject(m.barcode) {
                Some(Subject::Robot(target)) if target != r.id && ds.robot(target).is_some() => {
                    if o.robot_to_robot {
                        counts.robot_to_robot += 1;
                        observations.push(TimedObservation {
                            t_s: m.t_s,
                            observer: r.id,
                            target,
                            observation,
                            noise: noise(m.range_m, n),
                            tag,
                        });
                    }
                }
                Some(Subject::Landmark(l)) if ds.landmarks.contains_key(&l) => {
                    if o.landmarks {
                        counts.landmarks += 1;
                        landmarks.push(TimedLandmark {
                            t_s: m.t_s,
                            observer: r.id,
                            point: ds.landmarks[&l],
                            observation,
                            noise: noise(m.range_m, n),
                            tag,
                        });
                    }
                }
                _ => counts.unusable += 1,
            }
        }
    }
    let commands = ds
        .robots
        .iter()
        .map(|r| {
            // The command in force at the start, and every later one up to the end.
            let lag = o.command_lag_s;
            let from = r
                .odometry
                .partition_point(|c| c.t_s + lag <= start)
                .saturating_sub(1);
            let to = r.odometry.partition_point(|c| c.t_s + lag < end);
            let cmds: Vec<_> = r.odometry[from..to.max(from)]
                .iter()
                .map(|c| {
                    let moving = c.v_m_s != 0.0 || c.w_rad_s != 0.0;
                    twobot_fuse::odometry::Command {
                        t_s: c.t_s + lag,
                        v_m_s: c.v_m_s * o.speed_scale,
                        w_rad_s: c.w_rad_s + if moving { o.turn_offset_rad_s } else { 0.0 },
                    }
                })
                .collect();
            counts.commands += cmds.len();
            (r.id, cmds)
        })
        .collect();
    let log = TimeLog {
        robots: initial.iter().map(|(r, p)| (*r, Some(*p))).collect(),
        observations,
        landmarks,
        commands,
        velocity_noise: Some(s.velocity),
        start_s: Some(start),
        nodes_s: nodes.clone(),
    };
    Ok(Built {
        log,
        window: (start, end),
        nodes,
        initial,
        counts,
    })
}

/// For each reading (in time order): how many readings of the same barcode lie within
/// `± half` s of it, itself included (1 everywhere when `half` is 0).
fn burst_counts(readings: &[Reading], half: f64) -> Vec<usize> {
    let mut out = vec![1; readings.len()];
    if half <= 0.0 {
        return out;
    }
    let mut by_barcode: std::collections::BTreeMap<u32, Vec<usize>> = Default::default();
    for (i, m) in readings.iter().enumerate() {
        by_barcode.entry(m.barcode).or_default().push(i);
    }
    for idx in by_barcode.values() {
        let t: Vec<f64> = idx.iter().map(|&i| readings[i].t_s).collect();
        let (mut lo, mut hi) = (0, 0);
        for (k, &i) in idx.iter().enumerate() {
            while t[lo] < t[k] - half {
                lo += 1;
            }
            while hi < t.len() && t[hi] <= t[k] + half {
                hi += 1;
            }
            out[i] = hi - lo;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn burst_counts_are_per_barcode_within_the_window() {
        let r = |t_s: f64, barcode: u32| Reading {
            t_s,
            barcode,
            range_m: 1.0,
            bearing_rad: 0.0,
            line: 0,
        };
        // Barcode 7 at 0, 0.4, 0.9 and 5 s; barcode 8 at 0.5 s.
        let readings = [r(0.0, 7), r(0.4, 7), r(0.5, 8), r(0.9, 7), r(5.0, 7)];
        assert_eq!(burst_counts(&readings, 0.0), vec![1; 5]);
        // ± 0.5 s: 0 sees 0.4; 0.4 sees 0 and 0.9; 0.9 sees 0.4; 5 alone.
        assert_eq!(burst_counts(&readings, 0.5), vec![2, 3, 1, 2, 1]);
        assert_eq!(burst_counts(&readings, 10.0), vec![4, 4, 1, 4, 4]);
    }
}
