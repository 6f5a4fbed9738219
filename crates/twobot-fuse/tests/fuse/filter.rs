//! The fixed-lag filter: the chain again with the thesis' measurements; on a redundant team the
//! final step agrees with the smoother; the window stays bounded.

use twobot_fuse::{FilterOptions, SolveOptions, StepLog, Team, TeamSensors};

fn leapfrog(n: usize, steps: usize, advance: f64) -> Team {
    Team::straight_leapfrog(n, steps, advance, 6.0)
}

fn thesis_sensors() -> TeamSensors {
    TeamSensors {
        sigma_d: 0.01,
        sigma_alpha: 0.3f64.to_radians(),
        mover_range: false,
        odometry_per_sqrt_m: None,
    }
}

#[test]
fn with_the_thesis_measurements_the_filter_is_the_chain() {
    let team = leapfrog(2, 25, 8.0);
    let log = StepLog::from_team(&team, &thesis_sensors(), true).unwrap();
    let smoothed = log.smooth(&SolveOptions::default()).unwrap();
    let (est, stats) = log
        .filter(&FilterOptions {
            lag_steps: 0,
            ..FilterOptions::default()
        })
        .unwrap();
    for e in &est {
        let (_, p, c) = smoothed.at(e.key.robot, e.step).unwrap();
        assert!(
            (e.pose.x - p.x).abs() < 1e-9 && (e.pose.y - p.y).abs() < 1e-9,
            "{e:?}"
        );
        let scale = c.abs().max().max(1e-12);
        assert!(
            (e.covariance - c).abs().max() <= 1e-9 * scale,
            "step {}: {} vs {}",
            e.step,
            e.covariance,
            c
        );
    }
    assert!(stats.max_window <= 3, "{stats:?}");
}

#[test]
fn on_a_redundant_team_the_last_step_agrees_with_the_smoother() {
    let team = leapfrog(3, 30, 6.0);
    let sensors = TeamSensors {
        mover_range: true,
        odometry_per_sqrt_m: Some([0.02, 0.02, 0.01]),
        ..thesis_sensors()
    };
    let log = StepLog::from_team(&team, &sensors, false).unwrap();
    let smoothed = log.smooth(&SolveOptions::default()).unwrap();
    let (est, stats) = log
        .filter(&FilterOptions {
            lag_steps: 3,
            ..FilterOptions::default()
        })
        .unwrap();
    let last = 30;
    let finals: Vec<_> = est.iter().filter(|e| e.step == last).collect();
    assert_eq!(finals.len(), 3);
    for e in finals {
        let (_, p, c) = smoothed.at(e.key.robot, last).unwrap();
        assert!((e.pose.x - p.x).abs() < 1e-8 && (e.pose.y - p.y).abs() < 1e-8);
        let scale = c.abs().max();
        assert!(
            (e.covariance - c).abs().max() <= 1e-8 * scale,
            "robot {}: {} vs {}",
            e.key.robot,
            e.covariance,
            c
        );
    }
    // Earlier steps know less than the smoother does later.
    let mid: Vec<_> = est
        .iter()
        .filter(|e| e.step == 10 && e.key.robot == 2)
        .collect();
    let (_, _, c) = smoothed.at(2, 10).unwrap();
    assert!(mid[0].covariance[(0, 0)] >= c[(0, 0)] * (1.0 - 1e-9));
    assert!(stats.max_window <= 3 + 3 * 4, "{stats:?}");
}
