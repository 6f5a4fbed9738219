//! Closed-loop simulation: a Cartesian unicycle as the truth, integrated with fixed-step RK4 at a
//! configurable control rate (thesis: 10⁴ control loops per metre), the controller fed with the
//! polar measurements `(r, α, φ)` of each tick (optionally noisy).

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;

use crate::FollowError;
use crate::control::{Command, Controller, Errors, Gains, errors};
use crate::path::DesiredPath;
use twobot_geom::{Se2, wrap_angle as wrap};

use crate::polar::{PolarFrame, PolarState};

/// Measurement noise on the polar measurements: the sensor model of twobot-mc
/// (`twobot_geom::MeasurementNoise`: σ = σ_d · r on the range, σ_α on each bearing) applied to
/// `r`, to `α` (the stationary robot's bearing) and to `φ` (which follows from the mover's
/// bearing), with a seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeededNoise {
    /// The sensor model.
    pub model: twobot_geom::MeasurementNoise,
    /// Seed of the noise stream.
    pub seed: u64,
}

/// Fastest speed simulated, m/s (the thesis' robots drive 1 m/s).
pub const MAX_SPEED_M_S: f64 = 100.0;

/// Most control ticks of one run (rate per metre × the longest distance allowed): the thesis'
/// Table 7.8 run needs about 10⁶.
pub const MAX_TICKS: f64 = 1e8;

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Control loops per metre of travel at the requested speed (thesis: 10⁴).
    pub rate_per_m: f64,
    /// Optional measurement noise.
    pub noise: Option<SeededNoise>,
    /// Keep every n-th tick in the time series (the summary uses every tick).
    pub record_every: usize,
    /// Give up after this multiple of the straight-line distance to the target.
    pub max_distance_factor: f64,
    /// Closest allowed approach to the stationary robot, m.
    pub eps: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            rate_per_m: 1e4,
            noise: None,
            record_every: 100,
            max_distance_factor: 4.0,
            eps: 1e-3,
        }
    }
}

/// One recorded tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Distance travelled, m.
    pub s: f64,
    /// True pose.
    pub pose: Se2,
    /// True polar state.
    pub polar: PolarState,
    /// Errors of the true state against the path.
    pub errors: Errors,
    /// Command applied during the tick.
    pub command: Command,
}

/// Summary of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Largest distance from the desired path, m.
    pub max_cross_track_m: f64,
    /// Distance from the target when the run stopped, m.
    pub final_position_error_m: f64,
    /// Travelled distance after which |e_φ| stays below 5 % of its initial value (the thesis'
    /// "5 % angular error"), m; 0 when the run starts on the path.
    pub settling_distance_m: f64,
    /// Largest excursion of e_r past zero, % of the peak |e_r|.
    pub overshoot_pct: f64,
    /// Largest |ω|, rad/s.
    pub peak_w: f64,
    /// Distance travelled, m.
    pub path_length_m: f64,
    /// Time taken, s.
    pub time_s: f64,
    /// ω was limited (v lowered) at some tick.
    pub saturated: bool,
    /// Lowest speed commanded, m/s.
    pub min_v: f64,
    /// Ticks where the singularity guard was active.
    pub near_singular_ticks: usize,
    /// The target's α was reached (otherwise the run gave up).
    pub reached: bool,
}

/// A run's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// Recorded ticks.
    pub series: Vec<Sample>,
    /// Summary.
    pub summary: Summary,
}

/// The solution `P` of `ÃᵀP + PÃ = −I` for `Ã = [[0, 1], [−k1, −k2]]` (eq. 71-73): the Lyapunov
/// function `V = eᵀ P e` of the error dynamics in the path variable.
pub fn lyapunov_matrix(g: &Gains) -> [[f64; 2]; 2] {
    let (k1, k2) = (g.k1, g.k2);
    let p12 = 1.0 / (2.0 * k1);
    let p22 = (1.0 + 2.0 * p12) / (2.0 * k2);
    let p11 = k1 * p22 + k2 * p12;
    [[p11, p12], [p12, p22]]
}

/// Simulates the robot from `start` following `path` (described in `frame`) to the target.
pub fn simulate(
    frame: &PolarFrame,
    start: &Se2,
    path: &dyn DesiredPath,
    controller: &Controller,
    cfg: &SimConfig,
) -> Result<SimResult, FollowError> {
    for (what, v) in [
        ("x", start.x),
        ("y", start.y),
        ("heading", start.theta),
        ("v", controller.v),
    ] {
        if !v.is_finite() {
            return Err(FollowError::NonFinite(what));
        }
    }
    if controller.v <= 0.0 {
        return Err(FollowError::Invalid(format!(
            "speed must be positive, got {}",
            controller.v
        )));
    }
    if !(cfg.rate_per_m.is_finite() && cfg.rate_per_m > 0.0) {
        return Err(FollowError::Invalid("control rate must be positive".into()));
    }
    if controller.v > MAX_SPEED_M_S {
        return Err(FollowError::Limit {
            what: "speed [m/s]",
            requested: controller.v,
            limit: MAX_SPEED_M_S,
            why: "the control period 1/(rate·v) must stay resolvable",
        });
    }
    let alpha_e = path.alpha_end();
    let (f_e, _, _) = path.eval(alpha_e);
    let target = frame.point(alpha_e, f_e);
    let s0 = frame.to_polar(start, 0.0);
    if s0.r <= cfg.eps {
        return Err(FollowError::OnStationaryRobot);
    }
    let direct = (target.0 - start.x).hypot(target.1 - start.y);
    if direct < 1e-9 {
        return Err(FollowError::TargetIsStart);
    }
    let dt = 1.0 / (cfg.rate_per_m * controller.v);
    let max_s = cfg.max_distance_factor * direct.max(path_chord(frame, path));
    let ticks = max_s * cfg.rate_per_m;
    if ticks.is_nan() || ticks > MAX_TICKS {
        return Err(FollowError::Limit {
            what: "control ticks (rate per metre × the longest distance allowed)",
            requested: ticks,
            limit: MAX_TICKS,
            why: "about 0.1 µs… 1 µs each: the run would not finish in reasonable time",
        });
    }
    let desired = Polyline::new(frame, path);
    let mut rng = cfg.noise.map(|n| Xoshiro256PlusPlus::seed_from_u64(n.seed));

    let mut pose = *start;
    let mut alpha_hint = 0.0;
    let (mut t, mut s) = (0.0, 0.0);
    let mut series = Vec::new();
    let e0 = errors(path, &s0);
    let mut sum = Summary {
        max_cross_track_m: 0.0,
        final_position_error_m: f64::NAN,
        settling_distance_m: 0.0,
        overshoot_pct: 0.0,
        peak_w: 0.0,
        path_length_m: 0.0,
        time_s: 0.0,
        saturated: false,
        min_v: controller.v,
        near_singular_ticks: 0,
        reached: false,
    };
    let mut peak_er = (0.0f64, 0.0f64); // (|e_r|, signed)
    let mut past_peak_opposite: f64 = 0.0;
    let mut tick = 0usize;
    loop {
        let truth = frame.to_polar(&pose, alpha_hint);
        alpha_hint = truth.alpha;
        if truth.r <= cfg.eps {
            return Err(FollowError::Invalid(format!(
                "the robot came within {} m of the stationary robot at s = {s:.3} m",
                cfg.eps
            )));
        }
        let err = errors(path, &truth);
        // Metrics on the true state.
        sum.max_cross_track_m =
            sum.max_cross_track_m
                .max(desired.distance(pose.x, pose.y, truth.alpha));
        // A run that starts on the path (|e_φ(0)| at rounding level) has nothing to settle.
        if e0.e_phi.abs() > 1e-9 && err.e_phi.abs() > 0.05 * e0.e_phi.abs() {
            sum.settling_distance_m = s;
        }
        if err.e_r.abs() > peak_er.0 {
            peak_er = (err.e_r.abs(), err.e_r);
            past_peak_opposite = 0.0;
        } else if peak_er.1 != 0.0 {
            past_peak_opposite = past_peak_opposite.max(-err.e_r * peak_er.1.signum());
        }
        if truth.alpha >= alpha_e {
            sum.reached = true;
            sum.final_position_error_m = (pose.x - target.0).hypot(pose.y - target.1);
            break;
        }
        if s > max_s {
            sum.final_position_error_m = (pose.x - target.0).hypot(pose.y - target.1);
            break;
        }
        // Measurement → command.
        let measured = match (&mut rng, cfg.noise) {
            (Some(rng), Some(n)) => {
                let z: [f64; 3] = [
                    StandardNormal.sample(rng),
                    StandardNormal.sample(rng),
                    StandardNormal.sample(rng),
                ];
                let (sd, sa) = (n.model.sigma_d(), n.model.sigma_alpha());
                PolarState {
                    alpha: truth.alpha + sa * z[0],
                    r: (truth.r * (1.0 + sd * z[1])).max(cfg.eps),
                    phi: wrap(truth.phi + sa * z[2]),
                }
            }
            _ => truth,
        };
        let cmd = controller.command(path, &measured);
        sum.peak_w = sum.peak_w.max(cmd.w.abs());
        sum.saturated |= cmd.saturated;
        sum.min_v = sum.min_v.min(cmd.v);
        sum.near_singular_ticks += usize::from(cmd.near_singular);
        if tick.is_multiple_of(cfg.record_every.max(1)) {
            series.push(Sample {
                t,
                s,
                pose,
                polar: truth,
                errors: err,
                command: cmd,
            });
        }
        pose = rk4(&pose, cmd.v, frame.world_rate(cmd.w), dt);
        t += dt;
        s += cmd.v * dt;
        tick += 1;
    }
    let last = frame.to_polar(&pose, alpha_hint);
    series.push(Sample {
        t,
        s,
        pose,
        polar: last,
        errors: errors(path, &last),
        command: series.last().map_or(
            Command {
                v: 0.0,
                w: 0.0,
                near_singular: false,
                saturated: false,
            },
            |x| x.command,
        ),
    });
    sum.path_length_m = s;
    sum.time_s = t;
    sum.overshoot_pct = if peak_er.0 > 0.0 {
        100.0 * past_peak_opposite.max(0.0) / peak_er.0
    } else {
        0.0
    };
    Ok(SimResult {
        series,
        summary: sum,
    })
}

/// One RK4 step of the unicycle `ẋ = v cos ψ, ẏ = v sin ψ, ψ̇ = ω` with constant `(v, ω)`.
fn rk4(p: &Se2, v: f64, w: f64, h: f64) -> Se2 {
    let f = |psi: f64| (v * psi.cos(), v * psi.sin());
    let k1 = f(p.theta);
    let k2 = f(p.theta + 0.5 * h * w);
    let k3 = k2;
    let k4 = f(p.theta + h * w);
    Se2 {
        x: p.x + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
        y: p.y + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
        theta: p.theta + h * w,
    }
}

fn path_chord(frame: &PolarFrame, path: &dyn DesiredPath) -> f64 {
    let (a, b) = (
        frame.point(0.0, path.eval(0.0).0),
        frame.point(path.alpha_end(), path.eval(path.alpha_end()).0),
    );
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// The desired path as a dense polyline, uniform in α, for cross-track distances.
struct Polyline {
    pts: Vec<(f64, f64)>,
    alpha_e: f64,
}

const POLY_N: usize = 4000;

impl Polyline {
    fn new(frame: &PolarFrame, path: &dyn DesiredPath) -> Self {
        let alpha_e = path.alpha_end();
        let pts = (0..=POLY_N)
            .map(|i| {
                let a = alpha_e * i as f64 / POLY_N as f64;
                frame.point(a, path.eval(a).0)
            })
            .collect();
        Self { pts, alpha_e }
    }

    /// Distance from `(x, y)` to the polyline: a descent along the vertices from the one at
    /// `alpha` finds the nearest vertex (the distance is unimodal along a smooth path near its
    /// minimum), then its two adjacent segments are measured.
    fn distance(&self, x: f64, y: f64, alpha: f64) -> f64 {
        let d2 = |i: usize| {
            let p = self.pts[i];
            (p.0 - x).powi(2) + (p.1 - y).powi(2)
        };
        let mut i = ((alpha / self.alpha_e).clamp(0.0, 1.0) * POLY_N as f64) as usize;
        loop {
            if i > 0 && d2(i - 1) < d2(i) {
                i -= 1;
            } else if i < POLY_N && d2(i + 1) < d2(i) {
                i += 1;
            } else {
                break;
            }
        }
        let mut best = d2(i).sqrt();
        for k in [i.saturating_sub(1), i] {
            if k >= POLY_N {
                continue;
            }
            let (a, b) = (self.pts[k], self.pts[k + 1]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let l2 = dx * dx + dy * dy;
            let t = if l2 > 0.0 {
                (((x - a.0) * dx + (y - a.1) * dy) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            best = best.min((x - a.0 - t * dx).hypot(y - a.1 - t * dy));
        }
        best
    }
}
