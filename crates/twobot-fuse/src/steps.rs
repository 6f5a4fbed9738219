//! Building a graph step by step, as the robots take their measurements: at each step some
//! robots move (each gets a new pose), the others keep theirs (the same variable), and then
//! measurements are taken among the current poses.

use std::collections::BTreeMap;

use nalgebra::Matrix3;
use twobot_geom::Se2;

use crate::{FuseError, Graph, Observation, ObservationNoise, PoseKey};

/// What a team's measurements are fed into, step by step: a graph being built
/// ([`StepGraph`], for the smoother) or the online [`Filter`](crate::Filter).
pub trait StepSink {
    /// Adds a robot's step-0 pose: known exactly (`Some`) or to be found from the measurements.
    fn add_robot(&mut self, robot: u32, initial: Option<Se2>) -> Result<(), FuseError>;
    /// Starts step `step` (greater than the last): each of `movers` gets a new pose.
    fn begin_step(&mut self, step: usize, movers: &[u32]) -> Result<(), FuseError>;
    /// A measurement between two robots' current poses.
    fn observe(
        &mut self,
        observer: u32,
        target: u32,
        observation: Observation,
        noise: ObservationNoise,
        tag: u64,
    ) -> Result<(), FuseError>;
    /// A measurement of a landmark (world metres) from a robot's current pose.
    fn observe_landmark(
        &mut self,
        observer: u32,
        point: [f64; 2],
        observation: Observation,
        noise: ObservationNoise,
        tag: u64,
    ) -> Result<(), FuseError>;
    /// Odometry of a robot that moved in this step: from its previous pose to its current
    /// one, in the previous pose's frame.
    fn odometry(
        &mut self,
        robot: u32,
        delta: Se2,
        covariance: Matrix3<f64>,
        tag: u64,
    ) -> Result<(), FuseError>;
}

/// A graph built in steps (the generalisation of the thesis' steps to N robots).
#[derive(Debug, Clone, Default)]
pub struct StepGraph {
    graph: Graph,
    current: BTreeMap<u32, PoseKey>,
    step: usize,
    /// `(step, factors so far, poses so far)` at the end of each step.
    ends: Vec<(usize, usize, usize)>,
}

impl StepGraph {
    /// An empty graph at step 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// The robots, in id order.
    pub fn robots(&self) -> impl Iterator<Item = u32> + '_ {
        self.current.keys().copied()
    }

    /// The current step (0 before the first [`StepGraph::begin_step`]).
    pub fn step(&self) -> usize {
        self.step
    }

    fn close_step(&mut self) {
        let mark = (self.step, self.graph.factor_count(), self.graph.len());
        match self.ends.last_mut() {
            Some(last) if last.0 == self.step => *last = mark,
            _ => self.ends.push(mark),
        }
    }

    /// The current pose of `robot`.
    pub fn current(&self, robot: u32) -> Result<PoseKey, FuseError> {
        self.current
            .get(&robot)
            .copied()
            .ok_or(FuseError::UnknownPose(PoseKey::new(robot, 0)))
    }

    /// The pose `robot` held at `step` (its latest pose at or before that step).
    pub fn pose_at(&self, robot: u32, step: usize) -> Option<PoseKey> {
        self.graph.latest(robot, step)
    }

    /// The graph so far.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// The graph and the step boundaries `(step, factors, poses)` (every factor and pose
    /// before the marks belongs to that step or an earlier one).
    pub fn finish(mut self) -> (Graph, Vec<(usize, usize, usize)>) {
        self.close_step();
        (self.graph, self.ends)
    }
}

impl StepSink for StepGraph {
    fn add_robot(&mut self, robot: u32, initial: Option<Se2>) -> Result<(), FuseError> {
        let key = PoseKey::new(robot, 0);
        if self.step > 0 {
            return Err(FuseError::Invalid {
                what: "robot",
                why: format!("robot {robot} added after step 0"),
            });
        }
        match initial {
            Some(p) => self.graph.add_fixed_pose(key, p)?,
            None => self.graph.add_pose(key, None)?,
        };
        self.current.insert(robot, key);
        Ok(())
    }

    fn begin_step(&mut self, step: usize, movers: &[u32]) -> Result<(), FuseError> {
        if step <= self.step {
            return Err(FuseError::Invalid {
                what: "step",
                why: format!("steps must increase: {step} after {}", self.step),
            });
        }
        self.close_step();
        self.step = step;
        for &m in movers {
            if !self.current.contains_key(&m) {
                return Err(FuseError::UnknownPose(PoseKey::new(m, 0)));
            }
            let key = PoseKey::new(m, step);
            if self.graph.contains(key) {
                return Err(FuseError::DuplicatePose(key));
            }
            self.graph.add_pose(key, None)?;
            self.current.insert(m, key);
        }
        Ok(())
    }

    fn observe(
        &mut self,
        observer: u32,
        target: u32,
        observation: Observation,
        noise: ObservationNoise,
        tag: u64,
    ) -> Result<(), FuseError> {
        let (o, t) = (self.current(observer)?, self.current(target)?);
        self.graph
            .add_robot_observation(o, t, observation, noise, tag)
    }

    fn observe_landmark(
        &mut self,
        observer: u32,
        point: [f64; 2],
        observation: Observation,
        noise: ObservationNoise,
        tag: u64,
    ) -> Result<(), FuseError> {
        let o = self.current(observer)?;
        self.graph
            .add_landmark_observation(o, point, observation, noise, tag)
    }

    fn odometry(
        &mut self,
        robot: u32,
        delta: Se2,
        covariance: Matrix3<f64>,
        tag: u64,
    ) -> Result<(), FuseError> {
        let to = self.current(robot)?;
        if to.index != self.step || self.step == 0 {
            return Err(FuseError::Invalid {
                what: "odometry",
                why: format!("robot {robot} did not move in step {}", self.step),
            });
        }
        let from = self
            .graph
            .latest(robot, to.index - 1)
            .ok_or(FuseError::UnknownPose(PoseKey::new(robot, 0)))?;
        self.graph.add_odometry(from, to, delta, covariance, tag)
    }
}
