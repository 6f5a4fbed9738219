//! The smoother's result does not depend on the thread count: the factors are linearized in two
//! fixed halves, summed the same way on one thread or two.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use twobot_fuse::{SolveOptions, StepLog, Team, TeamSensors};

#[test]
fn one_thread_and_two_give_the_same_bits() {
    let team = Team::straight_leapfrog(3, 60, 6.0, 6.0);
    let sensors = TeamSensors {
        sigma_d: 0.02,
        sigma_alpha: 0.5f64.to_radians(),
        mover_range: true,
        odometry_per_sqrt_m: Some([0.02, 0.02, 0.004]),
    };
    let log = StepLog::from_team(&team, &sensors, false)
        .unwrap()
        .perturbed(&mut Xoshiro256PlusPlus::seed_from_u64(3));
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let s = log.smooth(&SolveOptions::default()).unwrap();
            let n = s.graph.len();
            let covariances: Vec<_> = (0..n).map(|p| s.solution.marginals.covariance(p)).collect();
            (s.solution.poses, covariances, s.solution.iterations)
        })
    };
    let (one, two) = (run(1), run(2));
    assert!(one.2 > 1, "a solve of more than one iteration");
    for (a, b) in one.0.iter().zip(&two.0) {
        assert_eq!(
            [a.x.to_bits(), a.y.to_bits(), a.theta.to_bits()],
            [b.x.to_bits(), b.y.to_bits(), b.theta.to_bits()]
        );
    }
    for (a, b) in one.1.iter().zip(&two.1) {
        assert!(
            a.iter()
                .zip(b.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits())
        );
    }
    assert_eq!(one.2, two.2);
}
