//! The measurement graph: pose variables keyed by (robot, index), poses known exactly, and
//! factors between them.

use std::collections::HashMap;

use nalgebra::Matrix3;
use twobot_geom::Se2;

use crate::factor::whitening;
use crate::{Factor, FuseError, Observation, ObservationNoise};

/// A pose of one robot: `index` counts the robot's poses (a step, or a time node).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PoseKey {
    /// Robot id (≥ 1 in files).
    pub robot: u32,
    /// The pose's index along the robot's sequence.
    pub index: usize,
}

impl PoseKey {
    /// A key.
    pub fn new(robot: u32, index: usize) -> Self {
        Self { robot, index }
    }
}

/// One pose of the graph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PoseNode {
    pub key: PoseKey,
    /// Known exactly (not estimated).
    pub fixed: bool,
    /// A starting value, if the caller has one (fixed poses always do).
    pub guess: Option<Se2>,
}

/// A factor and the caller's tag for it (e.g. the line of the file it came from).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Entry {
    pub factor: Factor,
    pub tag: u64,
    /// Whitening of odometry and prior covariances, computed once.
    pub w: Option<Matrix3<f64>>,
}

/// A measurement graph.
#[derive(Debug, Clone, Default)]
pub struct Graph {
    pub(crate) nodes: Vec<PoseNode>,
    pub(crate) index: HashMap<PoseKey, usize>,
    pub(crate) entries: Vec<Entry>,
    /// Each robot's pose indices, sorted: `(index, pose)`.
    by_robot: HashMap<u32, Vec<(usize, usize)>>,
}

fn finite(what: &'static str, v: f64) -> Result<f64, FuseError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(FuseError::NonFinite { what, value: v })
    }
}

fn positive(what: &'static str, v: f64) -> Result<f64, FuseError> {
    finite(what, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(FuseError::NonPositive { what, value: v })
    }
}

fn finite_pose(p: &Se2) -> Result<(), FuseError> {
    finite("pose x", p.x)?;
    finite("pose y", p.y)?;
    finite("pose heading", p.theta)?;
    Ok(())
}

/// Checks an observation's values and standard deviations.
pub(crate) fn check_observation(o: &Observation, n: &ObservationNoise) -> Result<(), FuseError> {
    if let Some(r) = o.range() {
        positive("range", r)?;
        positive("range sigma", n.sigma_range)?;
    }
    if let Some(b) = o.bearing() {
        finite("bearing", b)?;
        positive("bearing sigma", n.sigma_bearing)?;
    }
    Ok(())
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a pose to estimate, with an optional starting value.
    pub fn add_pose(&mut self, key: PoseKey, guess: Option<Se2>) -> Result<usize, FuseError> {
        if let Some(g) = &guess {
            finite_pose(g)?;
        }
        self.push(PoseNode {
            key,
            fixed: false,
            guess,
        })
    }

    /// Adds a pose known exactly (a reference: not estimated, zero covariance).
    pub fn add_fixed_pose(&mut self, key: PoseKey, pose: Se2) -> Result<usize, FuseError> {
        finite_pose(&pose)?;
        self.push(PoseNode {
            key,
            fixed: true,
            guess: Some(pose),
        })
    }

    fn push(&mut self, node: PoseNode) -> Result<usize, FuseError> {
        if self.index.contains_key(&node.key) {
            return Err(FuseError::DuplicatePose(node.key));
        }
        let i = self.nodes.len();
        self.index.insert(node.key, i);
        let list = self.by_robot.entry(node.key.robot).or_default();
        let at = list.partition_point(|(k, _)| *k < node.key.index);
        list.insert(at, (node.key.index, i));
        self.nodes.push(node);
        Ok(i)
    }

    /// The index of a pose.
    pub fn pose(&self, key: PoseKey) -> Result<usize, FuseError> {
        self.index
            .get(&key)
            .copied()
            .ok_or(FuseError::UnknownPose(key))
    }

    /// The latest pose of `robot` whose index is at most `index` (e.g. the pose a robot held
    /// at a step), if any.
    pub fn latest(&self, robot: u32, index: usize) -> Option<PoseKey> {
        let list = self.by_robot.get(&robot)?;
        let n = list.partition_point(|(k, _)| *k <= index);
        n.checked_sub(1).map(|j| self.nodes[list[j].1].key)
    }

    /// Whether the graph has this pose.
    pub fn contains(&self, key: PoseKey) -> bool {
        self.index.contains_key(&key)
    }

    /// The keys of all poses, in the order they were added.
    pub fn keys(&self) -> impl Iterator<Item = PoseKey> + '_ {
        self.nodes.iter().map(|n| n.key)
    }

    /// Number of poses.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no poses.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The factors, in the order they were added, with their tags.
    pub fn factors(&self) -> impl Iterator<Item = (&Factor, u64)> {
        self.entries.iter().map(|e| (&e.factor, e.tag))
    }

    /// Number of factors.
    pub fn factor_count(&self) -> usize {
        self.entries.len()
    }

    /// Adds a measurement of `target`'s position from `observer`'s pose.
    pub fn add_robot_observation(
        &mut self,
        observer: PoseKey,
        target: PoseKey,
        observation: Observation,
        noise: ObservationNoise,
        tag: u64,
    ) -> Result<(), FuseError> {
        if observer == target {
            return Err(FuseError::SelfMeasurement(observer));
        }
        check_observation(&observation, &noise)?;
        let (observer, target) = (self.pose(observer)?, self.pose(target)?);
        self.entries.push(Entry {
            factor: Factor::Robot {
                observer,
                target,
                observation,
                noise,
            },
            tag,
            w: None,
        });
        Ok(())
    }

    /// Adds a measurement of a known point (a landmark, world metres) from `observer`.
    pub fn add_landmark_observation(
        &mut self,
        observer: PoseKey,
        point: [f64; 2],
        observation: Observation,
        noise: ObservationNoise,
        tag: u64,
    ) -> Result<(), FuseError> {
        finite("landmark x", point[0])?;
        finite("landmark y", point[1])?;
        check_observation(&observation, &noise)?;
        let observer = self.pose(observer)?;
        self.entries.push(Entry {
            factor: Factor::Landmark {
                observer,
                point,
                observation,
                noise,
            },
            tag,
            w: None,
        });
        Ok(())
    }

    /// Adds an odometry increment `delta ≈ from⁻¹ ∘ to` with the covariance of its coordinates.
    pub fn add_odometry(
        &mut self,
        from: PoseKey,
        to: PoseKey,
        delta: Se2,
        covariance: Matrix3<f64>,
        tag: u64,
    ) -> Result<(), FuseError> {
        if from == to {
            return Err(FuseError::SelfMeasurement(from));
        }
        finite_pose(&delta)?;
        let w = whitening(&covariance, "odometry covariance")?;
        let (from, to) = (self.pose(from)?, self.pose(to)?);
        self.entries.push(Entry {
            factor: Factor::Odometry {
                from,
                to,
                delta,
                covariance,
            },
            tag,
            w: Some(w),
        });
        Ok(())
    }

    /// Adds a Gaussian prior on a pose (world axes).
    pub fn add_prior(
        &mut self,
        key: PoseKey,
        mean: Se2,
        covariance: Matrix3<f64>,
        tag: u64,
    ) -> Result<(), FuseError> {
        finite_pose(&mean)?;
        let w = whitening(&covariance, "prior covariance")?;
        let pose = self.pose(key)?;
        self.entries.push(Entry {
            factor: Factor::Prior {
                pose,
                mean,
                covariance,
            },
            tag,
            w: Some(w),
        });
        Ok(())
    }
}
