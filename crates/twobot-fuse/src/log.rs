//! A log of measurements in steps (the in-memory form of `twobot fuse`'s step-form CSV), run
//! through the smoother or the filter, made from a team's true poses, or perturbed with its own
//! noise for Monte Carlo.

use nalgebra::Matrix3;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use twobot_geom::{Se2, wrap_angle};

use crate::{
    Filter, FilterEstimate, FilterOptions, FilterStats, FuseError, Graph, Observation,
    ObservationNoise, PoseKey, Solution, SolveOptions, StepGraph, StepSink,
};

/// A measurement between two robots in a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoggedObservation {
    /// Observing robot.
    pub observer: u32,
    /// Observed robot.
    pub target: u32,
    /// What was measured.
    pub observation: Observation,
    /// Its noise.
    pub noise: ObservationNoise,
    /// The caller's tag (e.g. the file line).
    pub tag: u64,
}

/// A mover's odometry from its previous pose, in that pose's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoggedOdometry {
    /// The robot.
    pub robot: u32,
    /// The measured increment.
    pub delta: Se2,
    /// The covariance of its error `log(delta⁻¹ ∘ true increment)` (m², m·rad, rad²).
    pub covariance: Matrix3<f64>,
    /// The caller's tag.
    pub tag: u64,
}

/// A measurement of a known landmark (world metres) in a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoggedLandmark {
    /// Observing robot.
    pub observer: u32,
    /// The landmark's position.
    pub point: [f64; 2],
    /// What was measured.
    pub observation: Observation,
    /// Its noise.
    pub noise: ObservationNoise,
    /// The caller's tag.
    pub tag: u64,
}

/// One step: who moved, then what was measured.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedStep {
    /// Step number (increasing, ≥ 1).
    pub step: usize,
    /// Robots that moved before this step's measurements.
    pub movers: Vec<u32>,
    /// Measurements among the robots' current poses.
    pub observations: Vec<LoggedObservation>,
    /// Odometry of movers.
    pub odometry: Vec<LoggedOdometry>,
    /// Landmark measurements.
    pub landmarks: Vec<LoggedLandmark>,
}

/// A whole log: the robots (step-0 poses known exactly, or not) and the steps.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepLog {
    /// Robot ids with their known initial poses.
    pub robots: Vec<(u32, Option<Se2>)>,
    /// The steps in order.
    pub steps: Vec<LoggedStep>,
}

/// The smoother's result on a log.
pub struct Smoothed {
    /// The graph (pose keys `(robot, step)`).
    pub graph: Graph,
    /// The solution.
    pub solution: Solution,
}

impl Smoothed {
    /// The estimate of `robot` at `step` (its latest pose at or before the step) with its
    /// marginal covariance, if the robot is in the graph.
    pub fn at(&self, robot: u32, step: usize) -> Option<(PoseKey, Se2, Matrix3<f64>)> {
        let key = self.graph.latest(robot, step)?;
        let p = self.graph.pose(key).ok()?;
        Some((
            key,
            self.solution.poses[p],
            self.solution.marginals.covariance(p),
        ))
    }
}

/// An observation with a draw of its noise added.
fn perturb(o: Observation, n: &ObservationNoise, z: &mut impl FnMut() -> f64) -> Observation {
    match o {
        Observation::RangeBearing { range, bearing } => Observation::RangeBearing {
            range: (range + n.sigma_range * z()).max(1e-9),
            bearing: wrap_angle(bearing + n.sigma_bearing * z()),
        },
        Observation::Range(r) => Observation::Range((r + n.sigma_range * z()).max(1e-9)),
        Observation::Bearing(b) => Observation::Bearing(wrap_angle(b + n.sigma_bearing * z())),
    }
}

impl StepLog {
    /// The log's graph.
    pub fn graph(&self) -> Result<Graph, FuseError> {
        let mut g = StepGraph::new();
        self.feed(&mut g, |_| Ok(()))?;
        Ok(g.finish().0)
    }

    /// Feeds the robots and every step into `sink`, calling `end` after each step.
    fn feed<S: StepSink>(
        &self,
        sink: &mut S,
        mut end: impl FnMut(&mut S) -> Result<(), FuseError>,
    ) -> Result<(), FuseError> {
        for &(r, p) in &self.robots {
            sink.add_robot(r, p)?;
        }
        for s in &self.steps {
            sink.begin_step(s.step, &s.movers)?;
            for o in &s.observations {
                sink.observe(o.observer, o.target, o.observation, o.noise, o.tag)?;
            }
            for o in &s.odometry {
                sink.odometry(o.robot, o.delta, o.covariance, o.tag)?;
            }
            for o in &s.landmarks {
                sink.observe_landmark(o.observer, o.point, o.observation, o.noise, o.tag)?;
            }
            end(sink)?;
        }
        Ok(())
    }

    /// The smoother: every pose from every measurement.
    pub fn smooth(&self, o: &SolveOptions) -> Result<Smoothed, FuseError> {
        let graph = self.graph()?;
        let solution = crate::solve(&graph, o)?;
        Ok(Smoothed { graph, solution })
    }

    /// The smoother started from a filter run's estimates (each pose's last, i.e. most
    /// smoothed, estimate; poses without one start from the incremental initial values),
    /// without the measurements the filter's gate set aside (`gated` tags): on long real logs
    /// the filter's start is near the optimum where dead reckoning is not, and an outlier left
    /// in can drag the batch solution into a wrong minimum before a gate sees it.
    pub fn smooth_from_filter(
        &self,
        estimates: &[FilterEstimate],
        gated: &[u64],
        o: &SolveOptions,
    ) -> Result<Smoothed, FuseError> {
        let start: Vec<(PoseKey, Se2)> = estimates.iter().map(|e| (e.key, e.pose)).collect();
        self.smooth_from(&start, gated, o)
    }

    /// The smoother started from given poses (a later entry for the same pose wins; poses
    /// without one start from the incremental initial values), without the measurements
    /// tagged `gated`.
    pub fn smooth_from(
        &self,
        start: &[(PoseKey, Se2)],
        gated: &[u64],
        o: &SolveOptions,
    ) -> Result<Smoothed, FuseError> {
        let gated: std::collections::HashSet<u64> = gated.iter().copied().collect();
        let mut kept = self.clone();
        for s in &mut kept.steps {
            s.observations.retain(|m| !gated.contains(&m.tag));
            s.landmarks.retain(|m| !gated.contains(&m.tag));
        }
        let graph = kept.graph()?;
        let mut x = crate::init::initial_values(&graph);
        for (key, pose) in start {
            if let Ok(p) = graph.pose(*key) {
                x[p] = *pose;
            }
        }
        let solution = crate::solve_from(&graph, x, o)?;
        Ok(Smoothed { graph, solution })
    }

    /// The filter: after each step, every robot's current pose from the measurements so far.
    pub fn filter(
        &self,
        o: &FilterOptions,
    ) -> Result<(Vec<FilterEstimate>, FilterStats), FuseError> {
        if !self.robots.iter().any(|(_, p)| p.is_some()) {
            return Err(FuseError::NoReferenceFrame);
        }
        let mut f = Filter::new(*o)?;
        let mut out = Vec::new();
        self.feed(&mut f, |f| {
            out.extend(f.end_step()?);
            Ok(())
        })?;
        Ok((out, f.stats().clone()))
    }

    /// The same log with every measurement perturbed by a draw of its own noise (range and
    /// bearing errors independent normal; odometry errors normal with its covariance).
    pub fn perturbed(&self, rng: &mut impl Rng) -> StepLog {
        let mut z = || -> f64 { StandardNormal.sample(&mut *rng) };
        let mut log = self.clone();
        for s in &mut log.steps {
            for o in &mut s.observations {
                o.observation = perturb(o.observation, &o.noise, &mut z);
            }
            for o in &mut s.landmarks {
                o.observation = perturb(o.observation, &o.noise, &mut z);
            }
            for o in &mut s.odometry {
                let l = o
                    .covariance
                    .cholesky()
                    .map_or_else(Matrix3::zeros, |c| c.l());
                let e = l * nalgebra::Vector3::new(z(), z(), z());
                o.delta = o.delta.compose(&Se2::exp(&e));
            }
        }
        log
    }
}

/// How a team measures itself at each step (for [`StepLog::from_team`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamSensors {
    /// Range error, as a fraction of the range (σ_d).
    pub sigma_d: f64,
    /// Bearing error, rad (σ_α).
    pub sigma_alpha: f64,
    /// The mover also measures the range back to each stationary robot.
    pub mover_range: bool,
    /// Mover odometry with these standard deviations per √m driven of `(x, y, θ)` (m/√m,
    /// m/√m, rad/√m); `None`: no odometry.
    pub odometry_per_sqrt_m: Option<[f64; 3]>,
}

/// A team's true motion: initial poses of robots `1..=n`, then per step the mover and its new
/// pose (one robot moves at a time, the others stand).
#[derive(Debug, Clone, PartialEq)]
pub struct Team {
    /// Robot `k + 1`'s initial pose at index `k`.
    pub initial: Vec<Se2>,
    /// `(mover, new pose)` per step; movers numbered from 1.
    pub steps: Vec<(u32, Se2)>,
}

impl Team {
    /// A straight leapfrog along +y: robot `k` on lane `k` (`spacing` m apart along +x),
    /// starting `(k − 1)·advance/n` behind robot 1 at the origin; at each step the rearmost
    /// robot moves `advance` m ahead (so it passes all the others), round robin from robot `n`.
    /// (`twobot path --robots N` builds the same formation along the thesis' curves, from
    /// twobot-mc.)
    pub fn straight_leapfrog(n: usize, steps: usize, advance: f64, spacing: f64) -> Team {
        let heading = std::f64::consts::FRAC_PI_2;
        let initial: Vec<Se2> = (0..n)
            .map(|k| {
                Se2::new(
                    spacing * k as f64,
                    -(k as f64) * advance / n as f64,
                    heading,
                )
            })
            .collect();
        let mut cur = initial.clone();
        let steps = (0..steps)
            .map(|s| {
                let m = n - 1 - s % n;
                cur[m] = Se2::new(cur[m].x, cur[m].y + advance, heading);
                ((m + 1) as u32, cur[m])
            })
            .collect();
        Team { initial, steps }
    }

    /// Every robot's true pose after each step (index 0: the initial poses).
    pub fn poses(&self) -> Vec<Vec<Se2>> {
        let mut cur = self.initial.clone();
        let mut all = vec![cur.clone()];
        for &(m, p) in &self.steps {
            cur[m as usize - 1] = p;
            all.push(cur.clone());
        }
        all
    }
}

impl StepLog {
    /// The noise-free log of a team's leapfrog: at each step every stationary robot measures
    /// range and bearing to the mover, the mover the bearing (and optionally the range) back
    /// to each, with the σ's of `sensors`; robot 1's initial pose is the reference (known
    /// exactly), the others' initial poses are known exactly too when `all_known`.
    pub fn from_team(
        team: &Team,
        sensors: &TeamSensors,
        all_known: bool,
    ) -> Result<StepLog, FuseError> {
        let n = team.initial.len();
        let mut cur = team.initial.clone();
        let robots = (0..n)
            .map(|k| {
                (
                    (k + 1) as u32,
                    (k == 0 || all_known).then_some(team.initial[k]),
                )
            })
            .collect();
        let mut steps = Vec::with_capacity(team.steps.len());
        let mut tag = 0;
        for (k, &(m, pose)) in team.steps.iter().enumerate() {
            let mi = m as usize - 1;
            if mi >= n {
                return Err(FuseError::UnknownPose(PoseKey::new(m, k + 1)));
            }
            let before = cur[mi];
            cur[mi] = pose;
            let mut observations = Vec::new();
            for (si, st) in cur.iter().enumerate() {
                if si == mi {
                    continue;
                }
                let s = (si + 1) as u32;
                let fwd = Observation::RangeBearing {
                    range: 0.0,
                    bearing: 0.0,
                }
                .predicted(st, &pose.translation());
                let back_rb = Observation::RangeBearing {
                    range: 0.0,
                    bearing: 0.0,
                }
                .predicted(&pose, &st.translation());
                let r = fwd.range().unwrap_or(0.0);
                let noise = ObservationNoise::fixed(sensors.sigma_d * r, sensors.sigma_alpha);
                tag += 1;
                observations.push(LoggedObservation {
                    observer: s,
                    target: m,
                    observation: fwd,
                    noise,
                    tag,
                });
                let back = if sensors.mover_range {
                    back_rb
                } else {
                    Observation::Bearing(back_rb.bearing().unwrap_or(0.0))
                };
                tag += 1;
                observations.push(LoggedObservation {
                    observer: m,
                    target: s,
                    observation: back,
                    noise,
                    tag,
                });
            }
            let mut odometry = Vec::new();
            if let Some(sig) = sensors.odometry_per_sqrt_m {
                let delta = before.between(&pose);
                let d = delta.x.hypot(delta.y).max(1e-3);
                let covariance = Matrix3::from_diagonal(&nalgebra::Vector3::new(
                    sig[0] * sig[0] * d,
                    sig[1] * sig[1] * d,
                    sig[2] * sig[2] * d,
                ));
                tag += 1;
                odometry.push(LoggedOdometry {
                    robot: m,
                    delta,
                    covariance,
                    tag,
                });
            }
            steps.push(LoggedStep {
                step: k + 1,
                movers: vec![m],
                observations,
                odometry,
                landmarks: Vec::new(),
            });
        }
        Ok(StepLog { robots, steps })
    }
}
