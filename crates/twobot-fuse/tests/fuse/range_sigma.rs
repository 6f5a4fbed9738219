//! A range σ that grows with the range: of the range the poses predict
//! (`ObservationNoise::range_fraction`) against one fixed at each reading's measured range.
//!
//! Robot 1 stands at the origin; robot 2 stands 10 m along +x, its position unknown (both
//! commanded to stand still). At 1 s
//! robot 1 reads robot 2's range `N` times, each `r (1 + f z)` with `z` standard normal and `f` = 0.1,
//! and its bearing; robot 2 reads robot 1's bearing (its heading). Robot 2's estimated x is
//! then the least-squares range of the readings, which for `N` readings `rᵢ` is, to order
//! `f²` (a derivation, not a fit):
//! - σ = f·r̂ at the predicted range: `Σ (1 − rᵢ / r̂)²` is least at `r̂ = Σ rᵢ² / Σ rᵢ`, whose
//!   expectation is `r (1 + f²)`: long by `f²`;
//! - σ = f·rᵢ at each measured range: `Σ ((rᵢ − r̂) / rᵢ)²` is least at
//!   `r̂ = Σ rᵢ⁻¹ / Σ rᵢ⁻²`, about `r (1 + f²) / (1 + 3 f²) ≈ r (1 − 2 f²)`: short by `2 f²`.
//!
//! With `N` = 4000 the estimate's spread is `f r / √N` = 1.6 cm, the two biases +10 cm and
//! −20 cm.

use std::collections::BTreeMap;

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use twobot_fuse::odometry::{Command, VelocityNoise};
use twobot_fuse::{Observation, ObservationNoise, SolveOptions, TimeLog, TimedObservation};
use twobot_geom::Se2;

const N: usize = 4000;
const F: f64 = 0.1;
const RANGE_M: f64 = 10.0;

/// Robot 2's estimated distance from robot 1, the range σ of the predicted range or of the
/// measured one.
fn estimated_range(of_predicted: bool) -> f64 {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let bearing_sigma = 1e-3;
    let mut observations = Vec::new();
    for k in 0..N {
        let z: f64 = StandardNormal.sample(&mut rng);
        let r = RANGE_M * (1.0 + F * z);
        let noise = if of_predicted {
            ObservationNoise {
                sigma_range: 1e-3,
                sigma_bearing: bearing_sigma,
                range_fraction: F,
            }
        } else {
            ObservationNoise::fixed(F * r, bearing_sigma)
        };
        observations.push(TimedObservation {
            t_s: 1.0,
            observer: 1,
            target: 2,
            observation: Observation::RangeBearing {
                range: r,
                bearing: 0.0,
            },
            noise,
            tag: k as u64,
        });
    }
    observations.push(TimedObservation {
        t_s: 1.0,
        observer: 2,
        target: 1,
        observation: Observation::Bearing(std::f64::consts::PI),
        noise: ObservationNoise::fixed(1.0, bearing_sigma),
        tag: N as u64,
    });
    let log = TimeLog {
        robots: vec![(1, Some(Se2::new(0.0, 0.0, 0.0))), (2, None)],
        observations,
        landmarks: Vec::new(),
        commands: [1, 2]
            .into_iter()
            .map(|r| {
                (
                    r,
                    vec![Command {
                        t_s: 0.0,
                        v_m_s: 0.0,
                        w_rad_s: 0.0,
                    }],
                )
            })
            .collect::<BTreeMap<_, _>>(),
        velocity_noise: Some(VelocityNoise::new(0.01, 0.01)),
        start_s: Some(0.0),
        nodes_s: Vec::new(),
    };
    let (steps, times) = log.to_steps().expect("steps");
    let s = steps.smooth(&SolveOptions::default()).expect("smoother");
    let (_, p, _) = s.at(2, times.len() - 1).expect("robot 2");
    p.x.hypot(p.y)
}

#[test]
fn a_sigma_of_the_predicted_range_biases_less_than_one_of_the_measured() {
    let spread = F * RANGE_M / (N as f64).sqrt();
    let predicted = estimated_range(true);
    let measured = estimated_range(false);
    let (want_p, want_m) = (RANGE_M * (1.0 + F * F), RANGE_M * (1.0 - 2.0 * F * F));
    assert!(
        (predicted - want_p).abs() < 4.0 * spread,
        "predicted-range σ: {predicted} m, expected {want_p} ± {spread}"
    );
    assert!(
        (measured - want_m).abs() < 4.0 * spread,
        "measured-range σ: {measured} m, expected {want_m} ± {spread}"
    );
}
