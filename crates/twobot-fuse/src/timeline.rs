//! Measurements with time stamps (real logs) turned into steps: every robot has a pose at the
//! start time and one at each later time it takes part in a measurement; consecutive poses of
//! a robot are linked by its odometry, integrated from its velocity commands.

use std::collections::{BTreeMap, BTreeSet};

use twobot_geom::Se2;

use crate::odometry::{Command, VelocityNoise, integrate};
use crate::{
    FuseError, LoggedLandmark, LoggedObservation, LoggedOdometry, LoggedStep, Observation,
    ObservationNoise, StepLog,
};

/// A robot-to-robot measurement at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedObservation {
    /// Time, s.
    pub t_s: f64,
    /// Observing robot.
    pub observer: u32,
    /// Observed robot.
    pub target: u32,
    /// What was measured.
    pub observation: Observation,
    /// Its noise.
    pub noise: ObservationNoise,
    /// The caller's tag.
    pub tag: u64,
}

/// A landmark measurement at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedLandmark {
    /// Time, s.
    pub t_s: f64,
    /// Observing robot.
    pub observer: u32,
    /// The landmark's position, m.
    pub point: [f64; 2],
    /// What was measured.
    pub observation: Observation,
    /// Its noise.
    pub noise: ObservationNoise,
    /// The caller's tag.
    pub tag: u64,
}

/// A log with time stamps.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TimeLog {
    /// Robots and their poses at the start time, where known exactly.
    pub robots: Vec<(u32, Option<Se2>)>,
    /// Robot-to-robot measurements.
    pub observations: Vec<TimedObservation>,
    /// Landmark measurements.
    pub landmarks: Vec<TimedLandmark>,
    /// Each robot's velocity commands, sorted by time.
    pub commands: BTreeMap<u32, Vec<Command>>,
    /// Noise of the commands.
    pub velocity_noise: Option<VelocityNoise>,
    /// Start time, s (the robots' first poses); `None`: the earliest time in the log.
    pub start_s: Option<f64>,
    /// More times at which every robot gets a pose (e.g. a regular grid for evaluation, or
    /// the poses of dead reckoning when there are no measurements), s.
    pub nodes_s: Vec<f64>,
}

/// Smallest variance of an increment in any direction, m² and rad² (a robot standing still
/// for no time still has an odometry factor, which must stay invertible).
const MIN_VARIANCE: f64 = 1e-12;

/// Times closer than this, s, are the same step.
const SAME_TIME_S: f64 = 1e-6;

/// `c` with every eigenvalue raised to at least [`MIN_VARIANCE`].
fn floored(c: &nalgebra::Matrix3<f64>) -> nalgebra::Matrix3<f64> {
    let e = ((c + c.transpose()) * 0.5).symmetric_eigen();
    let d = e.eigenvalues.map(|v| v.max(MIN_VARIANCE));
    e.eigenvectors * nalgebra::Matrix3::from_diagonal(&d) * e.eigenvectors.transpose()
}

impl TimeLog {
    /// The log as steps (step `k` at `times[k]`; step 0 is the start time) and the times.
    pub fn to_steps(&self) -> Result<(StepLog, Vec<f64>), FuseError> {
        let first = self
            .observations
            .iter()
            .map(|o| o.t_s)
            .chain(self.landmarks.iter().map(|o| o.t_s))
            .chain(self.nodes_s.iter().copied())
            .chain(
                self.commands
                    .values()
                    .flat_map(|c| c.first().map(|c| c.t_s)),
            )
            .fold(f64::INFINITY, f64::min);
        let start = self.start_s.unwrap_or(first);
        if !start.is_finite() {
            return Err(FuseError::Invalid {
                what: "time log",
                why: "no measurements".into(),
            });
        }
        // Distinct measurement times after the start.
        let mut times: Vec<f64> = self
            .observations
            .iter()
            .map(|o| o.t_s)
            .chain(self.landmarks.iter().map(|o| o.t_s))
            .chain(self.nodes_s.iter().copied())
            .filter(|&t| t > start)
            .collect();
        times.sort_by(f64::total_cmp);
        // Times closer than this are one step (a node time computed in floating point next
        // to a logged time).
        times.dedup_by(|b, a| *b - *a < SAME_TIME_S);
        let step_of = |t: f64| -> usize {
            if t <= start {
                0
            } else {
                times.partition_point(|&x| x < t - SAME_TIME_S) + 1
            }
        };
        let mut steps: Vec<LoggedStep> = (1..=times.len())
            .map(|k| LoggedStep {
                step: k,
                movers: Vec::new(),
                observations: Vec::new(),
                odometry: Vec::new(),
                landmarks: Vec::new(),
            })
            .collect();
        let mut movers: Vec<BTreeSet<u32>> = vec![BTreeSet::new(); times.len() + 1];
        for &t in &self.nodes_s {
            let k = step_of(t);
            movers[k].extend(self.robots.iter().map(|r| r.0));
        }
        for o in &self.observations {
            let k = step_of(o.t_s);
            movers[k].insert(o.observer);
            movers[k].insert(o.target);
            if k > 0 {
                steps[k - 1].observations.push(LoggedObservation {
                    observer: o.observer,
                    target: o.target,
                    observation: o.observation,
                    noise: o.noise,
                    tag: o.tag,
                });
            }
        }
        for o in &self.landmarks {
            let k = step_of(o.t_s);
            movers[k].insert(o.observer);
            if k > 0 {
                steps[k - 1].landmarks.push(LoggedLandmark {
                    observer: o.observer,
                    point: o.point,
                    observation: o.observation,
                    noise: o.noise,
                    tag: o.tag,
                });
            }
        }
        // Measurements at the start time act on the robots' first poses: a step 0 of their own
        // is not needed; they are placed into step 1's list before its movers move.
        let at_start: Vec<&TimedObservation> = self
            .observations
            .iter()
            .filter(|o| o.t_s <= start)
            .collect();
        if !at_start.is_empty() {
            return Err(FuseError::Invalid {
                what: "time log",
                why: format!(
                    "{} measurements at or before the start time {start} s (give a start before them)",
                    at_start.len()
                ),
            });
        }
        let mut last_t: BTreeMap<u32, f64> = self.robots.iter().map(|r| (r.0, start)).collect();
        for (k, step) in steps.iter_mut().enumerate() {
            let t = times[k];
            step.movers = movers[k + 1].iter().copied().collect();
            if let Some(noise) = &self.velocity_noise {
                for &m in &step.movers {
                    let Some(cmds) = self.commands.get(&m) else {
                        continue;
                    };
                    let t0 = last_t.get(&m).copied().unwrap_or(start);
                    let (delta, mut covariance) = integrate(cmds, t0, t, noise)?;
                    // Slip, which the velocity model leaves out, in every horizontal
                    // direction.
                    let slip = noise.sigma_slip.powi(2) * (t - t0);
                    covariance[(0, 0)] += slip;
                    covariance[(1, 1)] += slip;
                    let covariance = floored(&covariance);
                    step.odometry.push(LoggedOdometry {
                        robot: m,
                        delta,
                        covariance,
                        tag: 0,
                    });
                }
            }
            for &m in &step.movers {
                last_t.insert(m, t);
            }
        }
        let mut all_times = vec![start];
        all_times.extend(times);
        Ok((
            StepLog {
                robots: self.robots.clone(),
                steps,
            },
            all_times,
        ))
    }
}
