//! Odometry speed scales estimated with the smoother: each robot's true speed is taken as
//! `s · commanded`, `s` unknown. For fixed poses the scale that fits a robot's odometry
//! increments best is a weighted least-squares ratio; for a fixed scale the poses are the
//! smoother's. Alternating the two (with a secant step on each robot's fixed-point residual
//! `F(s) − s`, which plain alternation closes only slowly when poses and scale are
//! correlated) reaches their joint optimum: the smoother whose increments agree with the
//! scales they were solved with.
//!
//! A scale stretches only the increment's translation: under velocity commands the heading
//! at every instant does not depend on the speed, so the path from `t₀` to `t₁` is the
//! commanded one scaled by `s` about its start. Each increment's covariance is kept as it was
//! integrated (its dependence on `s` is second order).

use nalgebra::Vector3;
use twobot_geom::{Se2, wrap_angle};

use crate::{Factor, FuseError, PoseKey, Smoothed, SolveOptions, StepLog};

/// How the scales are sought.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedOptions {
    /// Most smoother solves.
    pub max_rounds: usize,
    /// Done when no robot's scale moves the fit by more than this (`|F(s) − s|`).
    pub tolerance: f64,
    /// One scale per robot; otherwise one for the whole team (robots of one build, whose
    /// common error readings between them see only through the team's motion: on MRCLAM
    /// dataset 6 the shared scale is the better determined, docs/mrclam.md).
    pub per_robot: bool,
}

impl Default for SpeedOptions {
    fn default() -> Self {
        Self {
            max_rounds: 10,
            tolerance: 1e-3,
            per_robot: false,
        }
    }
}

/// The scales found.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedScales {
    /// `(robot, s)` for every robot with odometry that moved.
    pub scales: Vec<(u32, f64)>,
    /// Smoother solves run.
    pub rounds: usize,
    /// The largest `|F(s) − s|` at the last solve.
    pub residual: f64,
    /// Smoother iterations over all rounds.
    pub iterations: usize,
}

/// Scales are kept inside this range (a safeguard for the secant step).
const SCALE_RANGE: (f64, f64) = (0.5, 2.0);

impl StepLog {
    /// The log with every robot's odometry translations multiplied by its scale (robots not
    /// listed keep theirs).
    pub fn with_speed_scales(&self, scales: &[(u32, f64)]) -> StepLog {
        let mut out = self.clone();
        for step in &mut out.steps {
            for o in &mut step.odometry {
                if let Some(&(_, s)) = scales.iter().find(|(r, _)| *r == o.robot) {
                    o.delta = Se2::new(s * o.delta.x, s * o.delta.y, o.delta.theta);
                }
            }
        }
        out
    }

    /// The smoother with each robot's speed scale estimated too (see the module's text),
    /// started from `start` (as [`StepLog::smooth_from`]) without the `gated` measurements.
    /// Returns the last solve, whose log is [`StepLog::with_speed_scales`] of the scales.
    pub fn smooth_estimating_speed(
        &self,
        start: &[(PoseKey, Se2)],
        gated: &[u64],
        o: &SolveOptions,
        so: &SpeedOptions,
    ) -> Result<(Smoothed, SpeedScales), FuseError> {
        if so.max_rounds == 0 || !(so.tolerance > 0.0 && so.tolerance.is_finite()) {
            return Err(FuseError::Invalid {
                what: "speed-scale search",
                why: format!(
                    "needs at least one round and a positive tolerance, got {} and {}",
                    so.max_rounds, so.tolerance
                ),
            });
        }
        let mut robots: Vec<u32> = self
            .steps
            .iter()
            .flat_map(|s| s.odometry.iter().map(|o| o.robot))
            .collect();
        robots.sort_unstable();
        robots.dedup();
        let mut scales: Vec<(u32, f64)> = robots.into_iter().map(|r| (r, 1.0)).collect();
        // Per robot: the previous scale and its residual, for the secant step.
        let mut previous: Vec<Option<(f64, f64)>> = vec![None; scales.len()];
        let mut start = start.to_vec();
        let mut iterations = 0;
        let mut round = 0;
        loop {
            round += 1;
            let used = scales.clone();
            let sm = self
                .with_speed_scales(&used)
                .smooth_from(&start, gated, o)?;
            iterations += sm.solution.iterations;
            let fits = best_scales(&sm, &used, so.per_robot);
            let mut residual: f64 = 0.0;
            for (i, (_, s)) in scales.iter_mut().enumerate() {
                let Some(f) = fits[i] else { continue };
                let g = f - *s;
                residual = residual.max(g.abs());
                let next = match previous[i] {
                    Some((s0, g0)) if (g - g0).abs() > 1e-15 => *s - g * (*s - s0) / (g - g0),
                    _ => f,
                };
                previous[i] = Some((*s, g));
                *s = next.clamp(SCALE_RANGE.0, SCALE_RANGE.1);
            }
            if residual <= so.tolerance || round == so.max_rounds {
                // The scales the returned solve used.
                return Ok((
                    sm,
                    SpeedScales {
                        scales: used,
                        rounds: round,
                        residual,
                        iterations,
                    },
                ));
            }
            start = sm
                .graph
                .keys()
                .zip(&sm.solution.poses)
                .map(|(k, p)| (k, *p))
                .collect();
        }
    }
}

/// Per robot of `scales` (in order): the scale that fits its odometry increments best at the
/// smoothed poses (all robots' increments together unless `per_robot`), `None` for a robot
/// that did not move. The increments in `sm`'s graph are the log's scaled by `scales`.
fn best_scales(sm: &Smoothed, scales: &[(u32, f64)], per_robot: bool) -> Vec<Option<f64>> {
    let keys: Vec<PoseKey> = sm.graph.keys().collect();
    let x = &sm.solution.poses;
    let mut sums = vec![(0.0, 0.0); scales.len()];
    for (f, _) in sm.graph.factors() {
        let Factor::Odometry {
            from,
            to,
            delta,
            covariance,
        } = f
        else {
            continue;
        };
        let robot = keys[*from].robot;
        let Some(i) = scales.iter().position(|(r, _)| *r == robot) else {
            continue;
        };
        let Some(info) = covariance.try_inverse() else {
            continue;
        };
        let s = scales[i].1;
        // The residual log(Δ(s)⁻¹ ∘ z), to first order a − s·b in the increment's end frame.
        let z = x[*from].between(&x[*to]);
        let (sn, cs) = delta.theta.sin_cos();
        let rot = |vx: f64, vy: f64| Vector3::new(cs * vx + sn * vy, -sn * vx + cs * vy, 0.0);
        let mut a = rot(z.x, z.y);
        a[2] = wrap_angle(z.theta - delta.theta);
        let b = rot(delta.x / s, delta.y / s);
        sums[i].0 += (b.transpose() * info * a)[0];
        sums[i].1 += (b.transpose() * info * b)[0];
    }
    if !per_robot {
        let all = sums.iter().fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        sums.iter_mut().for_each(|v| *v = all);
    }
    sums.iter()
        .map(|&(ab, bb)| (bb > 1e-12 * (1.0 + ab.abs())).then(|| ab / bb))
        .collect()
}
