//! The configurations a user compares on a dataset, each run and evaluated against the Vicon
//! truth at the node times: dead reckoning (odometry only), + robot-to-robot readings, +
//! landmarks, each with the fixed-lag filter (what the robots knew online) and the smoother
//! (started from the filter: a batch solve from dead reckoning stalls in a local minimum).

use std::collections::BTreeMap;
use std::time::Instant;

use twobot_eval::{Evaluation, Options, Sample, Trajectory, evaluate};
use twobot_fuse::{FilterOptions, Kernel, SolveOptions, SpeedOptions};

use crate::fit::Fit;
use crate::{BuildOptions, Dataset, MrclamError, build};

/// What a configuration fuses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Sources {
    /// Odometry alone: dead reckoning.
    Odometry,
    /// Odometry and robot-to-robot range and bearing.
    RobotToRobot,
    /// Odometry, robot-to-robot and landmark readings.
    Landmarks,
}

impl Sources {
    /// A short name for files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Odometry => "odometry",
            Self::RobotToRobot => "robots",
            Self::Landmarks => "landmarks",
        }
    }

    /// What it fuses, in words.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Odometry => "odometry only (dead reckoning)",
            Self::RobotToRobot => "odometry + robot-to-robot",
            Self::Landmarks => "odometry + robot-to-robot + landmarks",
        }
    }
}

/// Filter or smoother.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Mode {
    /// Online, fixed lag.
    Filter,
    /// Batch, from the filter's estimate.
    Smoother,
}

impl Mode {
    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Filter => "filter",
            Self::Smoother => "smoother",
        }
    }
}

/// How to run the configurations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// The log (window, sensors, nodes); its `robot_to_robot` and `landmarks` are set per
    /// configuration.
    pub build: BuildOptions,
    /// Run the landmark configurations too.
    pub landmarks: bool,
    /// Robust kernel on the readings.
    pub kernel: Kernel,
    /// χ² gate probability for the readings.
    pub gate: Option<f64>,
    /// The filter's lag, steps.
    pub lag_steps: usize,
    /// The smoother stops when a step lowers the cost by at most this fraction of it.
    pub tolerance: f64,
    /// Truth is interpolated between Vicon samples at most this far from a node, s.
    pub truth_max_dt_s: f64,
    /// What the smoother estimates of the commands' speed scale (on top of
    /// `build.speed_scale`) with the poses; the filter runs without.
    pub speed: SpeedEstimate,
}

/// The smoother's estimate of the commands' speed scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedEstimate {
    /// None: the commands' speeds as given.
    Off,
    /// One scale for the whole team.
    Team,
    /// One scale per robot.
    PerRobot,
}

impl SpeedEstimate {
    /// Its name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Off => "none",
            Self::Team => "team",
            Self::PerRobot => "robot",
        }
    }
}

impl RunOptions {
    /// The settings the report uses by default: the whole log, the measured sensor model
    /// ([`crate::Sensors::measured`]), no time-stamp lag on the readings, the commands followed
    /// [`crate::COMMAND_LAG_S`] late, nodes every 0.5 s, landmarks, Huber (k = 1.345) on
    /// the readings, a 0.999 gate, a 5-step filter window, the smoother stopped when a step
    /// lowers the cost by under 1e-6 of it, truth within 0.05 s of a node, the smoother
    /// estimating one speed scale for the team, range readings of one subject by one robot
    /// within 3 s sharing one reading's information.
    pub fn recommended() -> Self {
        Self {
            build: BuildOptions {
                robot_to_robot: true,
                landmarks: true,
                start_s: 0.0,
                duration_s: None,
                node_period_s: 0.5,
                sensors: crate::Sensors::measured(),
                reading_lag_s: 0.0,
                turn_offset_rad_s: 0.0,
                command_lag_s: crate::COMMAND_LAG_S,
                speed_scale: 1.0,
                burst_s: 3.0,
                sigma_inflation: 1.0,
                range_sigma_of_measured: false,
            },
            landmarks: true,
            kernel: Kernel::Huber(1.345),
            gate: Some(0.999),
            lag_steps: 5,
            tolerance: 1e-6,
            truth_max_dt_s: 0.05,
            speed: SpeedEstimate::Team,
        }
    }
}

/// Seconds spent in each stage of a configuration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Timings {
    /// Building the log (integrating odometry).
    pub build_s: f64,
    /// The filter.
    pub filter_s: f64,
    /// The smoother (0 for a filter configuration).
    pub smoother_s: f64,
    /// Evaluation.
    pub evaluate_s: f64,
}

/// One configuration's result.
#[derive(Debug, Clone)]
pub struct ConfigResult {
    /// What it fused.
    pub sources: Sources,
    /// Filter or smoother.
    pub mode: Mode,
    /// Every robot's estimate at the node times.
    pub estimates: Vec<Trajectory>,
    /// Against the truth.
    pub evaluation: Evaluation,
    /// Readings used.
    pub readings: usize,
    /// Readings the gate set aside.
    pub gated: usize,
    /// Filter steps that ran out of iterations.
    pub unconverged_steps: usize,
    /// Smoother iterations (all its rounds).
    pub iterations: usize,
    /// The speed scales the smoother estimated, `(robot, s)` (empty when it did not), and its
    /// rounds.
    pub speed_scales: (Vec<(u32, f64)>, usize),
    /// Where the time went.
    pub timings: Timings,
    /// The smoother's fit to its measurements (`None` for a filter).
    pub fit: Option<Fit>,
}

impl ConfigResult {
    /// `sources / mode`, e.g. `robots / smoother`.
    pub fn label(&self) -> String {
        format!("{} / {}", self.sources.name(), self.mode.name())
    }

    /// The run of `results` that fused `sources` in `mode`, if there is one.
    pub fn find(results: &[ConfigResult], sources: Sources, mode: Mode) -> Option<&ConfigResult> {
        results
            .iter()
            .find(|c| c.sources == sources && c.mode == mode)
    }
}

fn trajectories(per: BTreeMap<u32, Vec<Sample>>) -> Result<Vec<Trajectory>, MrclamError> {
    per.into_iter()
        .map(|(r, s)| {
            Trajectory::new(r, s).map_err(|e| MrclamError::invalid("estimate", e.to_string()))
        })
        .collect()
}

/// Runs every configuration on `ds` (dead reckoning is one: its filter and smoother agree)
/// and calls `progress` with each finished label.
pub fn run(
    ds: &Dataset,
    o: &RunOptions,
    progress: impl FnMut(&str),
) -> Result<Vec<ConfigResult>, MrclamError> {
    let mut sources = vec![Sources::Odometry, Sources::RobotToRobot];
    if o.landmarks {
        sources.push(Sources::Landmarks);
    }
    run_sources(ds, o, &sources, progress)
}

/// Runs the configurations of `sources` (each as a filter and a smoother; dead reckoning as
/// the smoother alone) on `ds`, calling `progress` with each finished label.
pub(crate) fn run_sources(
    ds: &Dataset,
    o: &RunOptions,
    sources: &[Sources],
    mut progress: impl FnMut(&str),
) -> Result<Vec<ConfigResult>, MrclamError> {
    let truth: Vec<Trajectory> = ds.robots.iter().map(|r| r.truth.clone()).collect();
    let eval_options = Options {
        max_dt_s: o.truth_max_dt_s,
        ..Options::default()
    };
    let mut out = Vec::new();
    for &src in sources {
        let t = Instant::now();
        let b = build(
            ds,
            &BuildOptions {
                robot_to_robot: src != Sources::Odometry,
                landmarks: src == Sources::Landmarks,
                ..o.build
            },
        )?;
        let readings = b.counts.robot_to_robot + b.counts.landmarks;
        if src != Sources::Odometry && readings == 0 {
            return Err(MrclamError::invalid(
                "window",
                format!(
                    "no {} readings between {:.1} s and {:.1} s of the log",
                    if src == Sources::Landmarks {
                        "robot-to-robot or landmark"
                    } else {
                        "robot-to-robot"
                    },
                    o.build.start_s,
                    o.build.start_s + (b.window.1 - b.window.0)
                ),
            ));
        }
        let landmark_tags: std::collections::HashSet<u64> =
            b.log.landmarks.iter().map(|l| l.tag).collect();
        let (log, times) = b.log.to_steps()?;
        let build_s = t.elapsed().as_secs_f64();
        let node_steps: BTreeMap<usize, f64> = {
            let nodes: std::collections::HashSet<u64> =
                b.nodes.iter().map(|t| t.to_bits()).collect();
            times
                .iter()
                .enumerate()
                .filter(|(_, t)| nodes.contains(&t.to_bits()))
                .map(|(k, t)| (k, *t))
                .collect()
        };
        let t = Instant::now();
        // Dead reckoning needs no filter: the smoother's incremental start is its solution.
        let (est, stats) = if src == Sources::Odometry {
            (Vec::new(), twobot_fuse::FilterStats::default())
        } else {
            log.filter(&FilterOptions {
                lag_steps: o.lag_steps,
                kernel: o.kernel,
                gate: o.gate,
                ..FilterOptions::default()
            })?
        };
        let filter_s = t.elapsed().as_secs_f64();
        let mut per: BTreeMap<u32, Vec<Sample>> = BTreeMap::new();
        for e in &est {
            if e.key.index == e.step
                && let Some(&t) = node_steps.get(&e.step)
            {
                per.entry(e.key.robot).or_default().push(Sample {
                    t,
                    pose: e.pose,
                    covariance: Some(e.covariance),
                });
            }
        }
        if src != Sources::Odometry {
            let filtered = trajectories(per)?;
            let t = Instant::now();
            let evaluation = evaluate(&truth, &filtered, &eval_options)
                .map_err(|e| MrclamError::invalid("evaluation", e.to_string()))?;
            let evaluate_s = t.elapsed().as_secs_f64();
            let r = ConfigResult {
                sources: src,
                mode: Mode::Filter,
                estimates: filtered,
                evaluation,
                readings,
                gated: stats.gated.len(),
                unconverged_steps: stats.unconverged_steps,
                iterations: stats.iterations,
                speed_scales: (Vec::new(), 0),
                timings: Timings {
                    build_s,
                    filter_s,
                    smoother_s: 0.0,
                    evaluate_s,
                },
                fit: None,
            };
            progress(&r.label());
            out.push(r);
        }
        let t = Instant::now();
        let so = SolveOptions {
            kernel: o.kernel,
            gate: o.gate,
            tolerance: 1e-10,
            cost_tolerance: o.tolerance,
            max_iterations: 500,
        };
        let start: Vec<_> = est.iter().map(|e| (e.key, e.pose)).collect();
        let (sm, speed_scales, iterations) =
            if o.speed != SpeedEstimate::Off && src != Sources::Odometry {
                let speed = SpeedOptions {
                    per_robot: o.speed == SpeedEstimate::PerRobot,
                    ..SpeedOptions::default()
                };
                let (sm, found) = log.smooth_estimating_speed(&start, &stats.gated, &so, &speed)?;
                (sm, (found.scales, found.rounds), found.iterations)
            } else {
                let sm = log.smooth_from(&start, &stats.gated, &so)?;
                let it = sm.solution.iterations;
                (sm, (Vec::new(), 0), it)
            };
        let smoother_s = t.elapsed().as_secs_f64();
        let mut per: BTreeMap<u32, Vec<Sample>> = BTreeMap::new();
        for (&k, &t) in &node_steps {
            for &(r, _) in &b.initial {
                if let Some((key, pose, c)) = sm.at(r, k)
                    && key.index == k
                {
                    per.entry(r).or_default().push(Sample {
                        t,
                        pose,
                        covariance: Some(c),
                    });
                }
            }
        }
        let smoothed = trajectories(per)?;
        let t = Instant::now();
        let evaluation = evaluate(&truth, &smoothed, &eval_options)
            .map_err(|e| MrclamError::invalid("evaluation", e.to_string()))?;
        let r = ConfigResult {
            sources: src,
            mode: Mode::Smoother,
            estimates: smoothed,
            evaluation,
            readings,
            gated: stats.gated.len() + sm.solution.residuals.iter().filter(|r| r.gated).count(),
            unconverged_steps: 0,
            iterations,
            speed_scales,
            timings: Timings {
                build_s,
                filter_s,
                smoother_s,
                evaluate_s: t.elapsed().as_secs_f64(),
            },
            fit: Some(crate::fit::fit(
                &sm.solution.residuals,
                &landmark_tags,
                sm.solution.chi2_per_dof(),
            )),
        };
        progress(&r.label());
        out.push(r);
    }
    Ok(out)
}
