//! Ground-truth paths of the two robots, and generators for the thesis' path families
//! (sec. 5.1, 5.4, Fig. 5.2 and 5.7).

use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt;
use std::str::FromStr;

use twobot_geom::{Robot, Se2, Step, StepMeasurement};

use crate::McError;

/// One step of a ground-truth path: which robot moved and where it stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathStep {
    /// The robot that moved (the other one stood still).
    pub mover: Robot,
    /// The mover's true pose at the end of the step.
    pub pose: Se2,
}

/// Both robots' true pose sequences: their initial poses and, per step, the mover and its new
/// pose. Any mover sequence is allowed. The noise-free measurements are derived once, at
/// construction, so a `Path` always has a positive range at every step.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    initial: [Se2; 2],
    steps: Vec<PathStep>,
    measurements: Vec<Step>,
    stationary: Vec<Se2>,
}

impl Path {
    /// A path from initial poses (robot 1, robot 2) and steps. Fails on non-finite values, an
    /// empty step list, or a step whose mover stops on the stationary robot (zero range).
    pub fn new(initial: [Se2; 2], steps: Vec<PathStep>) -> Result<Self, McError> {
        if steps.is_empty() {
            return Err(McError::EmptyPath);
        }
        for p in initial.iter().chain(steps.iter().map(|s| &s.pose)) {
            Se2::try_new(p.x, p.y, p.theta)?;
        }
        let mut current = initial;
        let mut measurements = Vec::with_capacity(steps.len());
        let mut stationary = Vec::with_capacity(steps.len());
        for (k, s) in steps.iter().enumerate() {
            let st = current[s.mover.other().index()];
            let m = StepMeasurement::from_poses(&st, &s.pose).map_err(|source| McError::Step {
                step: k + 1,
                source,
            })?;
            measurements.push(Step::new(s.mover, m));
            stationary.push(st);
            current[s.mover.index()] = s.pose;
        }
        Ok(Self {
            initial,
            steps,
            measurements,
            stationary,
        })
    }

    /// Initial poses of robot 1 and robot 2.
    pub fn initial(&self) -> [Se2; 2] {
        self.initial
    }

    /// The steps in order (step `k` is `steps()[k - 1]`).
    pub fn steps(&self) -> &[PathStep] {
        &self.steps
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// Always false: a path has at least one step.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// The noise-free measurement of each step (what `path_to_steps`, Appendix B3, computes).
    pub fn measurements(&self) -> &[Step] {
        &self.measurements
    }

    /// The stationary robot's true pose during each step.
    pub fn stationary_poses(&self) -> &[Se2] {
        &self.stationary
    }

    /// Each robot's true pose sequence (initial pose first), as polylines for plotting.
    pub fn robot_tracks(&self) -> [Vec<Se2>; 2] {
        let mut tracks = [vec![self.initial[0]], vec![self.initial[1]]];
        for s in &self.steps {
            tracks[s.mover.index()].push(s.pose);
        }
        tracks
    }

    /// The same path seen in another world frame: every pose `p` becomes `frame ∘ p` (e.g. a
    /// rotation of the whole path about the origin). Localization errors transform with it.
    pub fn transformed(&self, frame: &Se2) -> Result<Path, McError> {
        Path::new(
            self.initial.map(|p| frame.compose(&p)),
            self.steps
                .iter()
                .map(|s| PathStep {
                    mover: s.mover,
                    pose: frame.compose(&s.pose),
                })
                .collect(),
        )
    }

    /// Total distance travelled by the movers (sum of straight segments between stops), m.
    pub fn travelled(&self) -> f64 {
        let mut current = self.initial;
        let mut d = 0.0;
        for s in &self.steps {
            let p = &mut current[s.mover.index()];
            d += (s.pose.x - p.x).hypot(s.pose.y - p.y);
            *p = s.pose;
        }
        d
    }
}

/// A team's true motion: every robot's initial pose (robot `k` at index `k − 1`) and, per
/// step, the mover (numbered from 1) and its new pose.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamPath {
    /// Initial poses.
    pub initial: Vec<Se2>,
    /// `(mover, pose)` per step.
    pub steps: Vec<(usize, Se2)>,
}

/// Shape of the formation's reference curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// A straight line along +y (Fig. 5.2).
    Straight,
    /// An 'S' of two semicircles advancing along +x: first turning right, then left.
    S,
    /// A closed square loop, counter-clockwise, starting along +x.
    Square,
}

/// How the two robots advance relative to each other (Fig. 5.7 columns).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Advance {
    /// Leapfrog on two lanes `spacing` apart, centred on the reference curve: robot 1 on the
    /// left lane, robot 2 on the right one (the other way round when `spacing` is negative).
    Parallel,
    /// Both robots change lane at every move (lanes 0, 1, 1, 0, 0, 1, 1, …).
    Alternating,
    /// Single file on the reference curve, robot 1 in front: robot 2 (the rear) closes to
    /// `spacing` behind robot 1, then robot 1 moves to `2·Δ + spacing` ahead of robot 2
    /// (ranges 2 m, 18 m, 2 m, … on the thesis' straight path; Table 5.2).
    Following,
    /// Single file, robot 2 in front and moving first: it moves to `2·Δ + spacing` ahead of
    /// robot 1, then robot 1 closes to `spacing` behind it (ranges 2Δ + s, s, …). This order fits
    /// the thesis' straight following *experiment* (Table 6.3), not its simulation (Table 5.2).
    FollowingLeadFirst,
}

macro_rules! parse_enum {
    ($t:ty, $what:literal, $($name:literal => $v:expr),+) => {
        impl FromStr for $t {
            type Err = McError;
            fn from_str(s: &str) -> Result<Self, McError> {
                match s.to_ascii_lowercase().as_str() {
                    $($name => Ok($v),)+
                    _ => Err(McError::InvalidSpec {
                        field: $what,
                        reason: format!("unknown value '{s}' (expected one of: {})", [$($name),+].join(", ")),
                    }),
                }
            }
        }
    };
}
parse_enum!(Shape, "shape", "straight" => Shape::Straight, "s" => Shape::S, "square" => Shape::Square);
parse_enum!(Advance, "advance", "parallel" => Advance::Parallel, "alternating" => Advance::Alternating, "following" => Advance::Following, "following-lead-first" => Advance::FollowingLeadFirst);

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Shape::Straight => "straight",
            Shape::S => "s",
            Shape::Square => "square",
        })
    }
}

impl fmt::Display for Advance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Advance::Parallel => "parallel",
            Advance::Alternating => "alternating",
            Advance::Following => "following",
            Advance::FollowingLeadFirst => "following-lead-first",
        })
    }
}

/// Parameters of a generated path. The system advances `Δ = length / steps` along the reference
/// curve per step; robots alternate strictly, robot 2 first. Two-lane formations are centred on
/// the reference curve; the path is translated so that robot 1 starts at the origin (the thesis'
/// frame), with its heading along the curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSpec {
    /// Reference-curve shape.
    pub shape: Shape,
    /// Advancing pattern.
    pub advance: Advance,
    /// Number of steps (≥ 1).
    pub steps: usize,
    /// Arc length of the reference curve covered by the system, m (> 0).
    pub length: f64,
    /// Lane spacing (parallel, alternating: the lanes lie ±spacing/2 about the reference curve,
    /// robot 2's lane to the right when positive, to the left when negative) or closed-up gap
    /// (following, > 0), m.
    pub spacing: f64,
}

impl PathSpec {
    /// The thesis' straight 200 m, 25-step path (sec. 5.1) with the given advancing pattern:
    /// 6 m lanes for parallel/alternating (r = 10 m / 8-10 m), a 2 m gap for following.
    pub fn thesis_straight(advance: Advance) -> Self {
        Self {
            shape: Shape::Straight,
            advance,
            steps: 25,
            length: 200.0,
            spacing: match advance {
                Advance::Following | Advance::FollowingLeadFirst => 2.0,
                _ => 6.0,
            },
        }
    }

    /// Most steps a path may have: far beyond any exploration (a 200 m path has 25), and
    /// about 100 MB of poses and measurements.
    pub const MAX_STEPS: usize = 1_000_000;

    /// Generates the path.
    pub fn generate(&self) -> Result<Path, McError> {
        if self.steps == 0 || self.steps > Self::MAX_STEPS {
            return Err(McError::InvalidSpec {
                field: "steps",
                reason: format!(
                    "must be from 1 to {} (each step holds a pose and a measurement), got {}",
                    Self::MAX_STEPS,
                    self.steps
                ),
            });
        }
        if !(self.length.is_finite() && self.length > 0.0) {
            return Err(McError::InvalidSpec {
                field: "length",
                reason: format!(
                    "must be a positive finite number of metres, got {}",
                    self.length
                ),
            });
        }
        // Lanes may lie on either side (negative = to the left); a gap must be positive.
        let lanes = matches!(self.advance, Advance::Parallel | Advance::Alternating);
        let ok = self.spacing.is_finite() && (self.spacing > 0.0 || (lanes && self.spacing < 0.0));
        if !ok {
            return Err(McError::InvalidSpec {
                field: "spacing",
                reason: if lanes {
                    format!(
                        "must be a finite non-zero number of metres, got {}",
                        self.spacing
                    )
                } else {
                    format!(
                        "the gap must be a positive finite number of metres, got {}",
                        self.spacing
                    )
                },
            });
        }
        let delta = self.length / self.steps as f64;
        let w = self.spacing;
        // (arc position, lane) of robot 1 and robot 2 at the start.
        let (init1, init2) = match self.advance {
            Advance::Parallel | Advance::Alternating => ((0.0, 0), (-delta, 1)),
            Advance::Following => ((0.0, 0), (-(2.0 * delta + w), 0)),
            Advance::FollowingLeadFirst => ((0.0, 0), (w, 0)),
        };
        // Two lanes lie ±w/2 about the reference curve, its centre line (a single file runs on
        // it). The whole path is then translated so that robot 1 starts at the origin, the
        // thesis' frame.
        let lanes = matches!(self.advance, Advance::Parallel | Advance::Alternating);
        let offset = |lane: i32| {
            if lanes {
                (f64::from(lane) - 0.5) * w
            } else {
                0.0
            }
        };
        let o = self.curve_pose(init1.0, offset(init1.1));
        let place = |(s, lane): (f64, i32)| {
            let p = self.curve_pose(s, offset(lane));
            Se2::new(p.x - o.x, p.y - o.y, p.theta)
        };
        let mut steps = Vec::with_capacity(self.steps);
        for k in 1..=self.steps {
            let mover = if k % 2 == 1 { Robot::Two } else { Robot::One };
            let kd = k as f64 * delta;
            let at = match self.advance {
                Advance::Parallel => (kd, mover.index() as i32),
                Advance::Alternating => (kd, ((k / 2) % 2) as i32),
                Advance::Following => {
                    if mover == Robot::Two {
                        (kd - delta - w, 0)
                    } else {
                        (kd, 0)
                    }
                }
                Advance::FollowingLeadFirst => {
                    if mover == Robot::Two {
                        (kd + delta + w, 0)
                    } else {
                        (kd, 0)
                    }
                }
            };
            steps.push(PathStep {
                mover,
                pose: place(at),
            });
        }
        Path::new([place(init1), place(init2)], steps)
    }

    /// Most robots of a team formation ([`PathSpec::team`]).
    pub const MAX_ROBOTS: usize = 8;

    /// A formation of `robots` robots (2 to [`PathSpec::MAX_ROBOTS`]) along the curve. Two
    /// robots give [`PathSpec::generate`]'s path. More robots leapfrog on `robots` parallel
    /// lanes `spacing` apart (centred on the curve; `parallel` advancing only): robot `k`
    /// starts `(k − 1)·Δ` behind robot 1, and at step `j` the rearmost robot (robot `n`, then
    /// `n − 1`, …, round robin) moves to arc position `j·Δ`, ahead of all the others.
    pub fn team(&self, robots: usize) -> Result<TeamPath, McError> {
        let two = self.generate()?;
        if robots == 2 {
            return Ok(TeamPath {
                initial: two.initial().to_vec(),
                steps: two
                    .steps()
                    .iter()
                    .map(|s| (usize::from(s.mover.number()), s.pose))
                    .collect(),
            });
        }
        if !(2..=Self::MAX_ROBOTS).contains(&robots) {
            return Err(McError::InvalidSpec {
                field: "robots",
                reason: format!("from 2 to {}, got {robots}", Self::MAX_ROBOTS),
            });
        }
        if self.advance != Advance::Parallel {
            return Err(McError::InvalidSpec {
                field: "advance",
                reason: format!(
                    "{robots} robots leapfrog on parallel lanes only (advance 'parallel'), got '{}'",
                    self.advance
                ),
            });
        }
        let delta = self.length / self.steps as f64;
        let n = robots as f64;
        let offset = |lane: usize| (lane as f64 - 0.5 * (n - 1.0)) * self.spacing;
        let o = self.curve_pose(0.0, offset(0));
        let place = |s: f64, lane: usize| {
            let p = self.curve_pose(s, offset(lane));
            Se2::new(p.x - o.x, p.y - o.y, p.theta)
        };
        let initial = (0..robots).map(|k| place(-(k as f64) * delta, k)).collect();
        let steps = (1..=self.steps)
            .map(|j| {
                let k = robots - 1 - (j - 1) % robots;
                (k + 1, place(j as f64 * delta, k))
            })
            .collect();
        Ok(TeamPath { initial, steps })
    }

    /// Pose on the reference curve at arc position `s`, shifted `right` metres to the right of the
    /// direction of travel; heading along the curve. Outside `[0, length]` the straight and 'S'
    /// curves continue along their end tangents; the square is periodic.
    fn curve_pose(&self, s: f64, right: f64) -> Se2 {
        let l = self.length;
        let (x, y, h) = match self.shape {
            Shape::Straight => (0.0, s, FRAC_PI_2),
            Shape::S => {
                let rad = l / (2.0 * PI);
                if s <= 0.0 {
                    (0.0, s, FRAC_PI_2)
                } else if s <= 0.5 * l {
                    // Clockwise around (rad, 0), from angle π.
                    let a = PI - s / rad;
                    (rad + rad * a.cos(), rad * a.sin(), a - FRAC_PI_2)
                } else if s <= l {
                    // Counter-clockwise around (3 rad, 0), from angle π (heading −y).
                    let a = PI + (s - 0.5 * l) / rad;
                    (3.0 * rad + rad * a.cos(), rad * a.sin(), a + FRAC_PI_2)
                } else {
                    (4.0 * rad, s - l, FRAC_PI_2)
                }
            }
            Shape::Square => {
                let side = 0.25 * l;
                let u = s.rem_euclid(l);
                let edge = ((u / side).floor() as i32).min(3);
                let t = u - f64::from(edge) * side;
                match edge {
                    0 => (t, 0.0, 0.0),
                    1 => (side, t, FRAC_PI_2),
                    2 => (side - t, side, PI),
                    _ => (0.0, side - t, -FRAC_PI_2),
                }
            }
        };
        let (sh, ch) = h.sin_cos();
        Se2::new(x + right * sh, y - right * ch, h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(shape: Shape, advance: Advance) -> PathSpec {
        PathSpec {
            shape,
            advance,
            steps: 25,
            length: 200.0,
            spacing: if advance == Advance::Following {
                2.0
            } else {
                6.0
            },
        }
    }

    #[test]
    fn a_three_robot_leapfrog_keeps_its_lanes_and_leaps_to_the_front() {
        let spec = spec(Shape::Straight, Advance::Parallel);
        let t = spec.team(3).unwrap();
        // Lanes 6 m apart centred on x = 6 (robot 1 at the origin); Δ = 8 m.
        assert_eq!(t.initial[1], Se2::new(6.0, -8.0, FRAC_PI_2));
        assert_eq!(t.initial[2], Se2::new(12.0, -16.0, FRAC_PI_2));
        assert_eq!(t.steps[0], (3, Se2::new(12.0, 8.0, FRAC_PI_2)));
        assert_eq!(t.steps[1], (2, Se2::new(6.0, 16.0, FRAC_PI_2)));
        assert_eq!(t.steps[2], (1, Se2::new(0.0, 24.0, FRAC_PI_2)));
        let two = spec.team(2).unwrap();
        let p = spec.generate().unwrap();
        assert_eq!(two.initial, p.initial().to_vec());
        assert!(spec.team(9).is_err());
        assert!(
            PathSpec {
                advance: Advance::Following,
                ..spec
            }
            .team(3)
            .is_err()
        );
    }

    #[test]
    fn straight_parallel_is_the_issue_geometry() {
        // Robot 1 at (0, 16k), robot 2 at (6, 8 + 16k): r ≡ 10 m.
        let p = PathSpec::thesis_straight(Advance::Parallel)
            .generate()
            .unwrap();
        for (k, s) in p.steps().iter().enumerate() {
            let k1 = k + 1;
            let expect_x = if k1 % 2 == 1 { 6.0 } else { 0.0 };
            assert!((s.pose.x - expect_x).abs() < 1e-12);
            assert!((s.pose.y - 8.0 * k1 as f64).abs() < 1e-12);
            assert!((p.measurements()[k].measurement.r() - 10.0).abs() < 1e-12);
        }
        assert!((p.steps()[24].pose.y - 200.0).abs() < 1e-12);
    }

    #[test]
    fn straight_alternating_and_following_ranges() {
        let p = PathSpec::thesis_straight(Advance::Alternating)
            .generate()
            .unwrap();
        let xs: Vec<f64> = p.steps().iter().take(4).map(|s| s.pose.x).collect();
        assert_eq!(xs, vec![0.0, 6.0, 6.0, 0.0]);
        for (k, m) in p.measurements().iter().enumerate() {
            let expect = if k % 2 == 0 { 8.0 } else { 10.0 };
            assert!((m.measurement.r() - expect).abs() < 1e-12, "step {}", k + 1);
        }
        let f = PathSpec::thesis_straight(Advance::Following)
            .generate()
            .unwrap();
        for (k, m) in f.measurements().iter().enumerate() {
            let expect = if k % 2 == 0 { 2.0 } else { 18.0 };
            assert!((m.measurement.r() - expect).abs() < 1e-12, "step {}", k + 1);
        }
        // The first move is the rear robot closing up behind robot 1 (bearing straight back).
        assert!((f.steps()[0].pose.y + 2.0).abs() < 1e-12);
    }

    #[test]
    fn every_family_generates_with_positive_ranges() {
        for shape in [Shape::Straight, Shape::S, Shape::Square] {
            for adv in [
                Advance::Parallel,
                Advance::Alternating,
                Advance::Following,
                Advance::FollowingLeadFirst,
            ] {
                let p = spec(shape, adv).generate().unwrap();
                assert_eq!(p.len(), 25);
                assert!(p.measurements().iter().all(|m| m.measurement.r() > 0.5));
            }
        }
    }

    #[test]
    fn s_and_square_end_points() {
        let p = spec(Shape::S, Advance::Parallel).generate().unwrap();
        let last = p.steps()[24].pose; // robot 2, lane 1, at s = 200 = end of the S
        let rad = 200.0 / (2.0 * PI);
        assert!((last.x - (4.0 * rad + 6.0)).abs() < 1e-9 && last.y.abs() < 1e-9);
        let q = spec(Shape::Square, Advance::Following).generate().unwrap();
        // Robot 1 (front, lane 0) at step 24 is at s = 192 on the 50 m-sided loop: (0, 8).
        let p24 = q.steps()[23].pose;
        assert!(p24.x.abs() < 1e-9 && (p24.y - 8.0).abs() < 1e-9);
    }

    #[test]
    fn bad_specs_are_rejected() {
        let mut s = spec(Shape::Straight, Advance::Parallel);
        s.steps = 0;
        assert!(s.generate().is_err());
        s.steps = 3;
        s.length = f64::NAN;
        assert!(s.generate().is_err());
        assert!("circle".parse::<Shape>().is_err());
        assert_eq!("S".parse::<Shape>().unwrap(), Shape::S);
    }
}
