//! With two robots and the thesis' three measurements per step, the fused estimate is
//! `twobot-geom`'s chain (eq. 25, 35-37): the same poses and covariances, any mover sequence.

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use twobot_fuse::{Observation, ObservationNoise, SolveOptions, StepGraph, StepSink, solve};
use twobot_geom::{MeasurementNoise, PoseEstimate, Robot, Se2, Step, StepMeasurement};

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-9 * scale.max(1.0)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(17),
        ..ProptestConfig::default()
    })]

    #[test]
    fn two_robots_three_measurements_equal_the_chain(
        init2 in (-20.0f64..20.0, -20.0f64..20.0, -3.1f64..3.1),
        steps in proptest::collection::vec(
            (any::<bool>(), 2.0f64..25.0, -3.1f64..3.1, -3.1f64..3.1), 1..30),
        sigma_d in 0.001f64..0.05,
        sigma_alpha_deg in 0.05f64..2.0,
    ) {
        let initial = [Se2::new(0.0, 0.0, 0.3), Se2::new(init2.0, init2.1, init2.2)];
        let noise = MeasurementNoise::new(sigma_d, sigma_alpha_deg.to_radians()).unwrap();
        let geom_steps: Vec<Step> = steps
            .iter()
            .map(|&(one, r, a_s, a_t)| {
                let mover = if one { Robot::One } else { Robot::Two };
                Step::new(mover, StepMeasurement::new(r, a_s, a_t).unwrap())
            })
            .collect();
        let chain = twobot_geom::localize_with_covariance(
            initial.map(PoseEstimate::exact),
            &geom_steps,
            &noise,
        );
        let mut g = StepGraph::new();
        g.add_robot(1, Some(initial[0])).unwrap();
        g.add_robot(2, Some(initial[1])).unwrap();
        for (k, s) in geom_steps.iter().enumerate() {
            let (mover, stat) = (u32::from(s.mover.number()), u32::from(s.mover.other().number()));
            g.begin_step(k + 1, &[mover]).unwrap();
            let m = &s.measurement;
            let n = ObservationNoise::fixed(sigma_d * m.r(), noise.sigma_alpha());
            g.observe(stat, mover, Observation::RangeBearing { range: m.r(), bearing: m.alpha_s() }, n, 2 * k as u64).unwrap();
            g.observe(mover, stat, Observation::Bearing(m.alpha_t()), n, 2 * k as u64 + 1).unwrap();
        }
        let graph = g.finish().0;
        let sol = solve(&graph, &SolveOptions::default()).unwrap();
        for (k, (s, want)) in geom_steps.iter().zip(&chain).enumerate() {
            let p = graph.pose(twobot_fuse::PoseKey::new(u32::from(s.mover.number()), k + 1)).unwrap();
            let got = sol.poses[p];
            let scale = got.x.abs().max(got.y.abs());
            prop_assert!(close(got.x, want.pose.x, scale) && close(got.y, want.pose.y, scale), "step {}: {got:?} vs {:?}", k + 1, want.pose);
            prop_assert!(twobot_geom::wrap_angle(got.theta - want.pose.theta).abs() < 1e-9);
            let cov = sol.marginals.covariance(p);
            let cscale = want.covariance.abs().max();
            for i in 0..3 {
                for j in 0..3 {
                    prop_assert!(
                        (cov[(i, j)] - want.covariance[(i, j)]).abs() <= 1e-9 * cscale.max(1e-12),
                        "step {} cov({i},{j}): {} vs {}", k + 1, cov[(i, j)], want.covariance[(i, j)]
                    );
                }
            }
        }
        prop_assert_eq!(sol.dof, 0);
    }
}
