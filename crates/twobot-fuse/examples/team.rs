//! Three robots leapfrog 200 m along the thesis' straight path with the thesis' sensors
//! (σ_d = 1 %, σ_α = 0.3°): the fused marginal σ of each robot's final pose, with and without
//! the mover's range, next to the two-robot method; then the fixed-lag filter's cost per step
//! from 10² to 10⁵ steps (measurements drawn with their noise, seed 7), with a known landmark
//! seen every tenth step (without any absolute
//! reference the heading error of a 600 km leapfrog grows past any linearization: the filter
//! then reports the pose as undetermined).
//!
//! `cargo run --release -p twobot-fuse --example team`

use std::time::Instant;

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use twobot_fuse::nalgebra::Vector2;
use twobot_fuse::{
    FilterOptions, LoggedLandmark, Observation, ObservationNoise, SolveOptions, StepLog, Team,
    TeamSensors,
};

fn main() -> Result<(), twobot_fuse::FuseError> {
    let sensors = |mover_range| TeamSensors {
        sigma_d: 0.01,
        sigma_alpha: 0.3f64.to_radians(),
        mover_range,
        odometry_per_sqrt_m: None,
    };
    for (n, advance) in [(2, 16.0), (3, 24.0)] {
        let team = Team::straight_leapfrog(n, 25, advance, 6.0);
        for mover_range in [false, true] {
            let s = StepLog::from_team(&team, &sensors(mover_range), true)?
                .smooth(&SolveOptions::default())?;
            let finals: Vec<String> = (1..=n as u32)
                .filter_map(|r| s.at(r, 25))
                .map(|(k, _, c)| {
                    format!(
                        "robot {}: σ_total {:.3} m",
                        k.robot,
                        (c[(0, 0)] + c[(1, 1)]).sqrt()
                    )
                })
                .collect();
            println!(
                "{n} robots, mover range {mover_range}: {}",
                finals.join(", ")
            );
        }
    }
    println!("filter (lag 5), 3 robots, mover range, odometry, a landmark every 10th step:");
    for steps in [100, 1_000, 10_000, 100_000] {
        let team = Team::straight_leapfrog(3, steps, 6.0, 6.0);
        let s = TeamSensors {
            odometry_per_sqrt_m: Some([0.02, 0.02, 0.004]),
            ..sensors(true)
        };
        let mut log = StepLog::from_team(&team, &s, false)?;
        let truth = team.poses();
        for st in log.steps.iter_mut().step_by(10) {
            let m = st.movers[0];
            let p = truth[st.step][m as usize - 1];
            let point = [p.x - 3.0, p.y + 2.0];
            let observation = Observation::RangeBearing {
                range: 0.0,
                bearing: 0.0,
            }
            .predicted(&p, &Vector2::new(point[0], point[1]));
            let noise = ObservationNoise::fixed(0.05, 0.3f64.to_radians());
            st.landmarks.push(LoggedLandmark {
                observer: m,
                point,
                observation,
                noise,
                tag: 0,
            });
        }
        let log = log.perturbed(&mut Xoshiro256PlusPlus::seed_from_u64(7));
        let t0 = Instant::now();
        let (est, stats) = log.filter(&FilterOptions::default())?;
        let us = t0.elapsed().as_secs_f64() * 1e6 / steps as f64;
        println!(
            "  {steps:>7} steps: {us:.1} µs per step, {:.2} Gauss-Newton iterations per step, window ≤ {} poses, {} estimates",
            stats.iterations as f64 / steps as f64,
            stats.max_window,
            est.len()
        );
    }
    Ok(())
}
